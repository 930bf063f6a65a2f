"""Posing a written rig through real UsdSkel, for tests and benchmarks.

Joints are turned in their own (rest) frame, skinning transforms are composed by UsdSkel and
points are skinned by ``UsdSkelSkinningQuery.ComputeSkinnedPoints``: the same code path a USD
consumer runs, not a re-implementation of linear blend skinning.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from pxr import Gf, Usd, UsdGeom, UsdSkel, Vt


@dataclass(frozen=True)
class RigView:
    """A written rig as read back from USD: one skeleton and its skinned meshes."""

    stage: Usd.Stage
    root: UsdSkel.Root
    skeleton: UsdSkel.Skeleton
    joints: tuple[str, ...]
    bind_world: np.ndarray  # (j, 4, 4) row-vector world bind transforms
    skel_to_world: np.ndarray  # (4, 4)
    meshes: tuple[str, ...]  # paths of the skinned meshes
    rest_world: Mapping[str, np.ndarray]  # mesh path -> (n, 3) world rest points

    @property
    def parents(self) -> np.ndarray:
        topo = UsdSkel.Topology(list(self.joints))
        return np.asarray(topo.GetParentIndices(), dtype=np.int64)


def _rotation(axis: tuple[float, float, float], degrees: float) -> np.ndarray:
    m = Gf.Matrix4d().SetRotate(Gf.Rotation(Gf.Vec3d(*axis), degrees))
    return np.asarray(m)


def open_rig(stage_or_path: Usd.Stage | str) -> RigView:
    stage = (
        stage_or_path
        if isinstance(stage_or_path, Usd.Stage)
        else Usd.Stage.Open(str(stage_or_path))
    )
    skel_prim = next(p for p in stage.Traverse() if p.IsA(UsdSkel.Skeleton))
    root_prim = skel_prim.GetParent()
    while root_prim and not root_prim.IsA(UsdSkel.Root):
        root_prim = root_prim.GetParent()
    skel = UsdSkel.Skeleton(skel_prim)
    t = Usd.TimeCode.Default()
    s2w = np.asarray(UsdGeom.Xformable(skel_prim).ComputeLocalToWorldTransform(t))
    bind = np.asarray(skel.GetBindTransformsAttr().Get(), dtype=np.float64) @ s2w
    cache = UsdSkel.Cache()
    root = UsdSkel.Root(root_prim)
    cache.Populate(root, Usd.PrimDefaultPredicate)
    meshes, rest = [], {}
    for binding in cache.ComputeSkelBindings(root, Usd.PrimDefaultPredicate):
        for target in binding.GetSkinningTargets():
            prim = target.GetPrim()
            pts = np.asarray(prim.GetAttribute("points").Get(), dtype=np.float64)
            xf = np.asarray(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(t))
            meshes.append(str(prim.GetPath()))
            rest[str(prim.GetPath())] = pts @ xf[:3, :3] + xf[3, :3]
    joints = tuple(str(j) for j in skel.GetJointsAttr().Get())
    return RigView(stage, root, skel, joints, bind, s2w, tuple(meshes), rest)


def pose(
    view: RigView, turns: Mapping[int, tuple[tuple[float, float, float], float]]
) -> dict[str, np.ndarray]:
    """World points of every skinned mesh with joints turned: ``{joint: (local axis, degrees)}``.

    Raises AssertionError if UsdSkel reports that it could not skin a mesh.
    """
    t = Usd.TimeCode.Default()
    cache = UsdSkel.Cache()
    cache.Populate(view.root, Usd.PrimDefaultPredicate)
    query = cache.GetSkelQuery(view.skeleton)
    assert query, "skeleton query is invalid"
    local = np.asarray(view.skeleton.GetRestTransformsAttr().Get(), dtype=np.float64).copy()
    for j, (axis, degrees) in turns.items():
        local[j] = _rotation(axis, degrees) @ local[j]
    skel_space = UsdSkel.ConcatJointTransforms(
        query.GetTopology(), Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(local))
    )
    bind = np.asarray(view.skeleton.GetBindTransformsAttr().Get(), dtype=np.float64)
    skinning = np.linalg.inv(bind) @ np.asarray(skel_space)
    xforms = Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(skinning))
    out = {}
    for binding in cache.ComputeSkelBindings(view.root, Usd.PrimDefaultPredicate):
        for target in binding.GetSkinningTargets():
            prim = target.GetPrim()
            pts = Vt.Vec3fArray(prim.GetAttribute("points").Get())
            assert target.ComputeSkinnedPoints(xforms, pts, t), f"{prim.GetPath()} not skinned"
            p = np.asarray(pts, dtype=np.float64)
            s2w = view.skel_to_world
            out[str(prim.GetPath())] = p @ s2w[:3, :3] + s2w[3, :3]
    return out


def rigid_turn(
    points: np.ndarray, joint_world: np.ndarray, axis: tuple[float, float, float], degrees: float
) -> np.ndarray:
    """Where ``points`` would go if turned rigidly with the joint whose world frame is given."""
    m = np.linalg.inv(joint_world) @ _rotation(axis, degrees) @ joint_world
    return points @ m[:3, :3] + m[3, :3]


def _evaluated(stage: Usd.Stage, times):
    """Every skeleton bound under a SkelRoot, evaluated through UsdSkel with its animation at
    each time code of ``times``: (skeleton path, joint tokens, skeleton-to-world (4, 4), joint
    skeleton-space transforms (t, j, 4, 4), {mesh path: skinned skeleton-space points
    (t, n, 3)}). Raises AssertionError if UsdSkel cannot skin a mesh."""
    cache = UsdSkel.Cache()
    for prim in stage.Traverse():
        if not prim.IsA(UsdSkel.Root):
            continue
        root = UsdSkel.Root(prim)
        cache.Populate(root, Usd.PrimDefaultPredicate)
        for binding in cache.ComputeSkelBindings(root, Usd.PrimDefaultPredicate):
            skel = binding.GetSkeleton()
            query = cache.GetSkelQuery(skel)
            assert query, "skeleton query is invalid"
            s2w = np.asarray(
                UsdGeom.Xformable(skel.GetPrim()).ComputeLocalToWorldTransform(
                    Usd.TimeCode.Default()
                )
            )
            xfs, points = [], {}
            for t in times:
                tc = Usd.TimeCode(float(t))
                xfs.append(np.asarray(query.ComputeJointSkelTransforms(tc), dtype=np.float64))
                skinning = query.ComputeSkinningTransforms(tc)
                for target in binding.GetSkinningTargets():
                    mp = target.GetPrim()
                    pts = Vt.Vec3fArray(mp.GetAttribute("points").Get())
                    assert target.ComputeSkinnedPoints(skinning, pts, tc), f"{mp.GetPath()}"
                    points.setdefault(str(mp.GetPath()), []).append(np.asarray(pts, np.float64))
            tokens = [str(j) for j in query.GetJointOrder()]
            yield (
                str(skel.GetPrim().GetPath()),
                tokens,
                s2w,
                np.asarray(xfs),
                {k: np.asarray(v) for k, v in points.items()},
            )


def animated(stage: Usd.Stage, times) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Through UsdSkel with the skeleton's animation: joint skeleton-space positions
    ``{skeleton path: (t, j, 3)}`` and skinned world points ``{mesh path: (t, n, 3)}`` at
    each time code of ``times``. Raises AssertionError if UsdSkel cannot skin a mesh."""
    joints: dict[str, np.ndarray] = {}
    points: dict[str, np.ndarray] = {}
    for key, _, s2w, xfs, skinned in _evaluated(stage, times):
        if len(xfs):
            joints[key] = xfs[:, :, 3, :3].copy()
        for path, p in skinned.items():
            points[path] = p @ s2w[:3, :3] + s2w[3, :3]
    return joints, points


def skinned_over_time(
    stage: Usd.Stage, times
) -> tuple[dict[str, np.ndarray], dict[str, tuple[str, np.ndarray]]]:
    """Through UsdSkel with the skeletons' animations, in skeleton space: every skinned mesh's
    points ``{mesh path: (t, n, 3)}`` and every skeleton's joint skeleton-space transforms
    ``{skeleton path: (joint tokens, (t, j, 4, 4))}`` at each time code of ``times``."""
    points: dict[str, np.ndarray] = {}
    joints: dict[str, tuple[str, np.ndarray]] = {}
    for key, tokens, _, xfs, skinned in _evaluated(stage, times):
        points.update(skinned)
        joints[key] = (tokens, xfs)
    return points, joints


def follow_error(points: np.ndarray, head: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """How far ``points`` ((t, n, 3), skeleton space, frame 0 the head at rest) stray from
    riding rigidly on the head (``head``: (t, 4, 4) its skeleton-space transforms): per frame
    the largest distance to where the head's motion since frame 0 carries them, and the largest
    distance that motion carries them (the head's own displacement there)."""
    rel = np.einsum("ij,tjk->tik", np.linalg.inv(head[0]), head)  # row vectors: p @ rel
    p0 = points[0]
    carried = np.einsum("ni,tij->tnj", p0, rel[:, :3, :3]) + rel[:, None, 3, :3]
    err = np.linalg.norm(points - carried, axis=2).max(axis=1)
    disp = np.linalg.norm(carried - p0[None], axis=2).max(axis=1)
    return err, disp
