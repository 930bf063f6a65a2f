"""A hand-built UsdSkel character for tests: a body skeleton with an animated head, hair joints
appended under the head joint by the skeleton contract, and a ribbon of hair on every chain.

This is the layout a rig that extends a character's own skeleton has (``hairrig:headJoint`` is
the character's head joint, ``hairrig:hairJointsStart`` the first appended joint), written
without the rigger so the preview can be tested against it alone.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt

BODY = ("hips", "hips/spine", "hips/spine/neck", "hips/spine/neck/head")
BODY_POS = ((0.0, 1.0, 0.0), (0.0, 1.2, 0.0), (0.0, 1.45, 0.0), (0.0, 1.55, 0.0))
HEAD_CENTER = (0.0, 1.65, 0.0)
HEAD_RADIUS = 0.1


def _translate(p) -> np.ndarray:
    m = np.eye(4)
    m[3, :3] = p
    return m


def write_character(
    path: str | Path,
    chains: Sequence[np.ndarray],
    head_keys: Mapping[float, tuple[tuple[float, float, float], float]] | None = None,
    *,
    fps: float = 24.0,
    springs: bool = True,
    stiffness: float = 60.0,
    damping: float = 6.0,
) -> Path:
    """Write the character to ``path`` and return it.

    ``chains``: (k, 3) joint positions of each hair chain (world = skeleton space), root first.
    ``head_keys``: time code -> (axis, degrees) of the head joint's turn from rest; the
    animation holds the body's rest elsewhere. ``springs``: author the ``HairRigSkeletonAPI``
    arrays (else the preview falls back to defaults).
    """
    path = Path(path)
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.SetTimeCodesPerSecond(fps)
    stage.SetFramesPerSecond(fps)
    if head_keys:
        stage.SetStartTimeCode(min(head_keys))
        stage.SetEndTimeCode(max(head_keys))
    root = UsdSkel.Root.Define(stage, "/Char")
    stage.SetDefaultPrim(root.GetPrim())
    skel = UsdSkel.Skeleton.Define(stage, "/Char/Skel")
    joints = list(BODY)
    bind = [_translate(p) for p in BODY_POS]
    firsts = []
    for c, pts in enumerate(chains):
        parent = BODY[-1]
        for i, p in enumerate(np.asarray(pts, float)):
            parent = f"{parent}/hair_{c}_{i}"
            if i == 0:
                firsts.append(parent)
            joints.append(parent)
            bind.append(_translate(p))
    bind_a = np.asarray(bind)
    topo = UsdSkel.Topology(joints)
    parents = np.asarray(topo.GetParentIndices())
    rest = bind_a.copy()
    for j, p in enumerate(parents):
        if p >= 0:
            rest[j] = bind_a[j] @ np.linalg.inv(bind_a[p])
    skel.CreateJointsAttr(Vt.TokenArray(joints))
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray.FromNumpy(bind_a))
    skel.CreateRestTransformsAttr(Vt.Matrix4dArray.FromNumpy(rest))
    prim = skel.GetPrim()
    prim.SetCustomDataByKey("hairrig:headJoint", Vt.Token(BODY[-1]))
    prim.SetCustomDataByKey("hairrig:hairJointsStart", len(BODY))
    if springs:
        n = len(chains)
        uniform = Sdf.VariabilityUniform
        t = Sdf.ValueTypeNames
        prim.CreateAttribute("hairRig:springs:chains", t.TokenArray, False, uniform).Set(firsts)
        for name, v in (("stiffness", stiffness), ("damping", damping), ("gravity", 1.0),
                        ("radius", 0.005)):  # fmt: skip
            prim.CreateAttribute(f"hairRig:springs:{name}", t.FloatArray, False, uniform).Set(
                Vt.FloatArray([v] * n)
            )
        prim.CreateAttribute("hairRig:springs:gravityDir", t.Vector3fArray, False, uniform).Set(
            Vt.Vec3fArray([Gf.Vec3f(0, -1, 0)] * n)
        )
        prim.CreateAttribute("hairRig:collider:center", t.Point3f, False, uniform).Set(
            Gf.Vec3f(*HEAD_CENTER)
        )
        prim.CreateAttribute("hairRig:collider:radius", t.Float, False, uniform).Set(HEAD_RADIUS)

    if head_keys:
        anim = UsdSkel.Animation.Define(stage, "/Char/Shot")
        anim.CreateJointsAttr(Vt.TokenArray(list(BODY)))
        body_rest = rest[: len(BODY)]
        for code, (axis, degrees) in sorted(head_keys.items()):
            local = body_rest.copy()
            turn = np.asarray(Gf.Matrix4d().SetRotate(Gf.Rotation(Gf.Vec3d(*axis), degrees)))
            local[-1] = turn @ body_rest[-1]
            tr, rot, sc = UsdSkel.DecomposeTransforms(Vt.Matrix4dArray.FromNumpy(local))
            anim.CreateTranslationsAttr().Set(tr, code)
            anim.CreateRotationsAttr().Set(rot, code)
            anim.CreateScalesAttr().Set(sc, code)
        UsdSkel.BindingAPI.Apply(prim).CreateAnimationSourceRel().SetTargets([anim.GetPath()])

    # A ribbon along each chain, every vertex on the joint at or above it.
    for c, pts in enumerate(chains):
        pts = np.asarray(pts, float)
        side = np.array([0.004, 0.0, 0.0]) if abs(pts[-1, 0] - pts[0, 0]) < 1e-9 else np.array(
            [0.0, 0.0, 0.004])  # fmt: skip
        verts = np.concatenate([pts - side, pts + side])
        k = len(pts)
        quads = [(i, i + 1, k + i + 1, k + i) for i in range(k - 1)]
        mesh = UsdGeom.Mesh.Define(stage, f"/Char/hair_{c}")
        mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(verts.astype(np.float32)))
        mesh.CreateFaceVertexCountsAttr([4] * len(quads))
        mesh.CreateFaceVertexIndicesAttr([v for q in quads for v in q])
        binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
        binding.CreateSkeletonRel().SetTargets([skel.GetPath()])
        first = joints.index(firsts[c])
        idx = np.concatenate([np.arange(k), np.arange(k)]) + first
        binding.CreateJointIndicesPrimvar(False, 1).Set(Vt.IntArray([int(i) for i in idx]))
        binding.CreateJointWeightsPrimvar(False, 1).Set(Vt.FloatArray([1.0] * len(idx)))
        binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1.0))
    stage.GetRootLayer().Save()
    return path
