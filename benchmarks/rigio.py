"""Write a rig made elsewhere (an oracle, a peer) as a UsdSkel layer shaped like ``usdrig``'s.

Peers and hand-made reference rigs go through this, so the one metric code in ``metrics.py``
scores them exactly as it scores the rigger's own output: a layer over the input, the input's
hair Xform retyped to a ``SkelRoot``, a ``Skeleton`` with one hub joint ``hair_root`` at the head
centre and every chain hanging from it, ``primvars:skel:jointIndices/jointWeights`` per mesh.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt

ROOT_JOINT = "hair_root"


def chain_starts(chains: Sequence[np.ndarray]) -> list[int]:
    """Skeleton index of each chain's first joint (joint 0 is the hub ``hair_root``)."""
    starts, k = [], 1
    for c in chains:
        starts.append(k)
        k += len(c)
    return starts


def chain_frames(joints: np.ndarray) -> np.ndarray:
    """Row-vector world matrices ``(j, 4, 4)``: +Y toward the child, always orthonormal.

    A zero-length bone takes the previous bone's direction (or +Y); +X is the world axis least
    aligned with +Y, made perpendicular. Only the positions matter to the metrics; the frames
    just have to be valid transforms.
    """
    joints = np.asarray(joints, float)
    y = np.zeros_like(joints)
    if len(joints) > 1:
        y[:-1] = np.diff(joints, axis=0)
        y[-1] = y[-2]
    last = np.array([0.0, 1.0, 0.0])
    for i in range(len(y)):  # joints of one chain
        n = np.linalg.norm(y[i])
        if n > 1e-12:
            y[i] /= n
            last = y[i]
        else:
            y[i] = last
    ref = np.eye(3)[np.argmin(np.abs(y), axis=1)]
    x = ref - np.sum(ref * y, axis=1, keepdims=True) * y
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    m = np.zeros((len(joints), 4, 4))
    m[:, 0, :3] = x
    m[:, 1, :3] = y
    m[:, 2, :3] = np.cross(x, y)
    m[:, 3, :3] = joints
    m[:, 3, 3] = 1.0
    return m


def build_skeleton(
    chains: Sequence[np.ndarray], head_center: np.ndarray
) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Joint paths, parents ``(j,) int`` and world bind matrices ``(j, 4, 4)`` (row vectors)."""
    names, parents = [ROOT_JOINT], [-1]
    hub = np.eye(4)
    hub[3, :3] = head_center
    binds = [hub[None]]
    for ci, c in enumerate(chains):
        path, parent = ROOT_JOINT, 0
        for i in range(len(c)):
            path = f"{path}/c{ci}_{i}"
            names.append(path)
            parents.append(parent)
            parent = len(names) - 1
        binds.append(chain_frames(np.asarray(c, float)))
    return names, np.asarray(parents, np.int64), np.concatenate(binds)


def write_rig(
    source: str | Path,
    output: str | Path,
    chains: Sequence[np.ndarray],
    weights: Mapping[str, tuple[np.ndarray, np.ndarray]],
    head_center: np.ndarray,
    *,
    skel_root: str = "/Hair",
) -> Path:
    """Write ``chains`` (each ``(j, 3)`` world joints, root first) and per-mesh weights.

    ``weights[prim_path] = (indices (n, k) int, weights (n, k) float)``, indices into the
    skeleton as :func:`chain_starts` lays it out (0 = hub). The layer sublayers ``source``; the
    meshes and the SkelRoot are assumed to have identity transforms (as the synthetic stages do).
    """
    source, output = Path(source), Path(output)
    layer = Sdf.Layer.CreateNew(str(output))
    layer.subLayerPaths.append(os.path.relpath(source.resolve(), output.resolve().parent))
    stage = Usd.Stage.Open(layer)
    src = Usd.Stage.Open(str(source))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.GetStageUpAxis(src))
    UsdGeom.SetStageMetersPerUnit(stage, UsdGeom.GetStageMetersPerUnit(src))
    if src.GetRootLayer().HasDefaultPrim():
        layer.defaultPrim = src.GetRootLayer().defaultPrim
    stage.OverridePrim(skel_root).SetTypeName("SkelRoot")
    skel_path = Sdf.Path(skel_root).AppendChild("HairSkeleton")
    skel = UsdSkel.Skeleton.Define(stage, skel_path)
    names, parents, bind = build_skeleton(chains, np.asarray(head_center, float))
    rest = bind.copy()
    has = parents >= 0
    rest[has] = bind[has] @ np.linalg.inv(bind[parents[has]])
    skel.CreateJointsAttr(Vt.TokenArray(names))
    skel.CreateJointNamesAttr(Vt.TokenArray([n.rsplit("/", 1)[-1] for n in names]))
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(bind)))
    skel.CreateRestTransformsAttr(Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(rest)))
    for path, (idx, w) in weights.items():
        idx = np.asarray(idx, np.int32)
        w = np.asarray(w, np.float32)
        prim = stage.OverridePrim(path)
        binding = UsdSkel.BindingAPI.Apply(prim)
        binding.CreateSkeletonRel().SetTargets([skel_path])
        k = idx.shape[1]
        binding.CreateJointIndicesPrimvar(False, k).Set(Vt.IntArray.FromNumpy(idx.ravel()))
        binding.CreateJointWeightsPrimvar(False, k).Set(Vt.FloatArray.FromNumpy(w.ravel()))
        binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1.0))
    layer.Save()
    return output


def rigid_weights(n: int, joint: np.ndarray | int) -> tuple[np.ndarray, np.ndarray]:
    """One influence per vertex: ``joint`` (scalar or ``(n,)``) with weight 1."""
    idx = np.broadcast_to(np.asarray(joint, np.int32), (n,)).reshape(n, 1).copy()
    return idx, np.ones((n, 1), np.float32)
