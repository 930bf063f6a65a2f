"""Hand-built UsdSkel characters for tests.

:func:`write_character`: a body skeleton with an animated head, hair joints appended under the
head joint by the skeleton contract, and a ribbon of hair on every chain: the layout a rig that
extends a character's own skeleton has (``hairrig:headJoint`` is the character's head joint,
``hairrig:hairJointsStart`` the first appended joint), written without the rigger so the
preview can be tested against it alone.

:func:`write_shot`: a shot to rig into, as a DCC exports it: one Skeleton with a SkelAnimation
turning the head, every mesh skinned to it; :func:`issue_scene` (issue 13's: four hair meshes
found by name, skin and shape, two accessories) and :func:`mixed_scene` (hair faces inside
bigger meshes) are its parts.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, UsdSkel, Vt

from ..usd.character import rest_from_bind
from .usdstage import uv_sphere

BODY = ("hips", "hips/spine", "hips/spine/neck", "hips/spine/neck/head")
BODY_POS = ((0.0, 1.0, 0.0), (0.0, 1.2, 0.0), (0.0, 1.45, 0.0), (0.0, 1.55, 0.0))
HEAD_CENTER = (0.0, 1.65, 0.0)
HEAD_RADIUS = 0.1


def _translate(p) -> np.ndarray:
    m = np.eye(4)
    m[3, :3] = p
    return m


def _new_stage(path: Path, fps: float, frames: tuple[float, float] | None) -> Usd.Stage:
    """A new Y-up, metre stage at ``fps``, over ``frames`` (first, last) when given."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.SetTimeCodesPerSecond(fps)
    stage.SetFramesPerSecond(fps)
    if frames is not None:
        stage.SetStartTimeCode(frames[0])
        stage.SetEndTimeCode(frames[1])
    return stage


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
    stage = _new_stage(path, fps, (min(head_keys), max(head_keys)) if head_keys else None)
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
    parents = np.asarray(UsdSkel.Topology(joints).GetParentIndices())
    rest = rest_from_bind(bind_a, parents)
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


# ------------------------------------------------------------------ a shot to rig into
# A character as a DCC exports it for a shot: one Skeleton with a SkelAnimation turning the
# head, every mesh skinned to it, hair included (rigidly on the head, or on joints of its own),
# accessories on the head. Nothing of the rig's own: the rigger extends this skeleton.

SHOT_BODY = ("hips", "hips/spine", "hips/spine/chest", "hips/spine/chest/neck",
             "hips/spine/chest/neck/head")  # fmt: skip
SHOT_BODY_POS = ((0.0, 1.0, 0.0), (0.0, 1.2, 0.0), (0.0, 1.35, 0.0), (0.0, 1.43, 0.0),
                 (0.0, 1.5, 0.0))  # fmt: skip
SHOT_HEAD = len(SHOT_BODY) - 1
SHOT_HEAD_CENTER = (0.0, 1.6, 0.0)  # the synthetic hair's head (testing.synth)


@dataclass(frozen=True)
class Part:
    """One mesh of a shot: faces, and its skin on the shot's skeleton: ``rigid`` (a joint
    index: constant interpolation) or per vertex ``joints`` / ``weights`` (n, k); ``subsets``
    are materialBind GeomSubsets ``(name, faces, material)``."""

    name: str
    points: np.ndarray
    counts: np.ndarray
    indices: np.ndarray
    rigid: int | None = None
    joints: np.ndarray | None = None
    weights: np.ndarray | None = None
    subsets: tuple[tuple[str, np.ndarray, str], ...] = ()
    bound: bool = True  # False: not skinned at all (no SkelBindingAPI)
    joint_order: tuple[str, ...] | None = None  # skel:joints: ``joints`` index this order


def write_shot(
    path: str | Path,
    parts: Sequence[Part],
    extra_joints: Sequence[tuple[str, tuple[float, float, float]]] = (),
    *,
    frames: int = 24,
    degrees: float = 35.0,
    fps: float = 24.0,
    root: str = "/Char",
) -> Path:
    """Write a shot: the body joints (:data:`SHOT_BODY`), ``extra_joints`` (token, world
    position), a SkelAnimation naming every joint that turns the head ``degrees`` about +Y
    over frames 1..``frames`` (the rest held elsewhere), and ``parts`` skinned to it."""
    path = Path(path)
    stage = _new_stage(path, fps, (1, frames))
    skel_root = UsdSkel.Root.Define(stage, root)
    stage.SetDefaultPrim(skel_root.GetPrim())
    skel = UsdSkel.Skeleton.Define(stage, f"{root}/Skel")
    joints = list(SHOT_BODY) + [j for j, _ in extra_joints]
    bind = np.array([_translate(p) for p in list(SHOT_BODY_POS) + [p for _, p in extra_joints]])
    parents = np.asarray(UsdSkel.Topology(joints).GetParentIndices())
    rest = rest_from_bind(bind, parents)
    skel.CreateJointsAttr(Vt.TokenArray(joints))
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray.FromNumpy(bind))
    skel.CreateRestTransformsAttr(Vt.Matrix4dArray.FromNumpy(rest))
    anim = UsdSkel.Animation.Define(stage, f"{root}/Skel/Shot")
    anim.CreateJointsAttr(Vt.TokenArray(joints))
    for f in range(1, frames + 1):
        local = rest.copy()
        deg = degrees * (f - 1) / max(frames - 1, 1)
        turn = np.asarray(Gf.Matrix4d().SetRotate(Gf.Rotation(Gf.Vec3d(0, 1, 0), deg)))
        local[SHOT_HEAD] = turn @ rest[SHOT_HEAD]
        tr, rot, sc = UsdSkel.DecomposeTransforms(Vt.Matrix4dArray.FromNumpy(local))
        anim.CreateTranslationsAttr().Set(tr, f)
        anim.CreateRotationsAttr().Set(rot, f)
        anim.CreateScalesAttr().Set(sc, f)
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])
    for part in parts:
        mesh = UsdGeom.Mesh.Define(stage, f"{root}/{part.name}")
        pts = np.ascontiguousarray(part.points, np.float32)
        mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(pts))
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.asarray(part.counts, np.int32)))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(np.asarray(part.indices, np.int32)))
        mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        if part.subsets:
            mb = UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim())
            for name, faces, material in part.subsets:
                mat = UsdShade.Material.Define(stage, f"{root}/Looks/{material}")
                sub = mb.CreateMaterialBindSubset(name, Vt.IntArray([int(f) for f in faces]))
                UsdShade.MaterialBindingAPI.Apply(sub.GetPrim()).Bind(mat)
        if not part.bound:
            continue
        binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
        binding.CreateSkeletonRel().SetTargets([skel.GetPath()])
        binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1.0))
        if part.joint_order is not None:
            binding.CreateJointsAttr(Vt.TokenArray(list(part.joint_order)))
        if part.rigid is not None:
            binding.CreateJointIndicesPrimvar(True, 1).Set(Vt.IntArray([int(part.rigid)]))
            binding.CreateJointWeightsPrimvar(True, 1).Set(Vt.FloatArray([1.0]))
        elif part.joints is not None:
            k = part.joints.shape[1]
            binding.CreateJointIndicesPrimvar(False, k).Set(
                Vt.IntArray.FromNumpy(np.ascontiguousarray(part.joints.ravel(), np.int32))
            )
            binding.CreateJointWeightsPrimvar(False, k).Set(
                Vt.FloatArray.FromNumpy(np.ascontiguousarray(part.weights.ravel(), np.float32))
            )
    stage.GetRootLayer().Save()
    return path


def _sphere(center, radius, n_lat=8, n_lon=16) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    unit, counts, indices = uv_sphere(n_lat, n_lon)
    return np.asarray(center) + radius * unit, counts, indices


def _box(lo, hi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    c = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return lo + c * (hi - lo), np.full(6, 4), np.asarray(quads).ravel()


def _tube_part(line: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    from .shapes import tube

    pts, quads = tube(np.asarray(line, float), radius, 8)
    return pts, np.full(len(quads), 4), quads.ravel()


def _one(n: int, joint: int) -> tuple[np.ndarray, np.ndarray]:
    return np.full((n, 1), joint, np.int64), np.ones((n, 1), np.float32)


def issue_scene(seed: int = 3):
    """The scene of issue 13: four hair meshes (``hair_front`` rigid on the head,
    ``hair_back`` on hair joints of its own, ``tail`` on non-hair-named joints below the head,
    ``tail_bottom`` rigid on the head, hanging below it) and two accessories on the head
    (``hairband``, ``hair_accce``), with a body and a head. Returns ``(parts, extra_joints,
    hair)``: ``hair`` maps each hair part to its synthetic strands (or None)."""
    from .synth import make_hair

    parts: list[Part] = []
    body = _box((-0.15, 0.9, -0.1), (0.15, 1.45, 0.1))
    bj = np.where(body[0][:, 1] > 1.3, 2, np.where(body[0][:, 1] > 1.1, 1, 0))[:, None]
    parts.append(Part("body", *body, joints=bj, weights=np.ones((8, 1), np.float32)))
    head = _sphere(SHOT_HEAD_CENTER, 0.097)
    parts.append(Part("head", *head, joints=_one(len(head[0]), SHOT_HEAD)[0],
                      weights=_one(len(head[0]), SHOT_HEAD)[1]))  # fmt: skip
    front = make_hair(("card", "ribbon"), n_strands=5, seed=seed, length=(0.12, 0.2))
    parts.append(Part("hair_front", front.points, front.face_counts, front.face_indices,
                      rigid=SHOT_HEAD))  # fmt: skip
    back = make_hair(("tube",), n_strands=4, seed=seed + 1, length=(0.2, 0.28))
    extra: list[tuple[str, tuple[float, float, float]]] = []
    owner = back.vertex_strand()
    bj = np.zeros((len(back.points), 1), np.int64)
    base = len(SHOT_BODY)
    for i, s in enumerate(back.strands):
        extra.append((f"{SHOT_BODY[-1]}/J_Sec_Hair{i + 1}_01", tuple(map(float, s.centerline[0]))))
        bj[owner == i, 0] = base + i
    parts.append(Part("hair_back", back.points, back.face_counts, back.face_indices, joints=bj,
                      weights=np.ones_like(bj, np.float32)))  # fmt: skip
    # A ponytail from the back of the head on joints of its own (not named like hair), and
    # its lower part riding rigidly on the head.
    s = np.linspace(0.0, 1.0, 13)[:, None]
    upper = np.array([0.0, 1.62, -0.105]) + s * np.array([0.0, -0.3, -0.1])
    lower = upper[-1] + s * np.array([0.0, -0.28, -0.02])
    tail = _tube_part(upper, 0.018)
    tail_joints = []
    for k in range(3):
        tail_joints.append(
            ("/".join([SHOT_BODY[-1]] + [f"tail_{m + 1}" for m in range(k + 1)]),
             tuple(map(float, upper[4 * k]))))  # fmt: skip
    first = base + len(extra)
    extra.extend(tail_joints)
    seg = np.clip(((tail[0][:, 1] - upper[0, 1]) / (upper[-1, 1] - upper[0, 1]) * 3).astype(int),
                  0, 2)  # fmt: skip
    parts.append(Part("tail", *tail, joints=(first + seg)[:, None],
                      weights=np.ones((len(seg), 1), np.float32)))  # fmt: skip
    bottom = _tube_part(lower, 0.016)
    parts.append(Part("tail_bottom", *bottom, joints=_one(len(bottom[0]), SHOT_HEAD)[0],
                      weights=_one(len(bottom[0]), SHOT_HEAD)[1]))  # fmt: skip
    # Accessories: a band round the head, an ornament on it.
    ang = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    ring = np.stack([np.cos(ang), np.zeros_like(ang), np.sin(ang)], 1)
    band_pts = np.concatenate([ring * 0.104 + [0, 1.655, 0], ring * 0.104 + [0, 1.675, 0]])
    n = len(ang)
    band_q = np.stack([np.arange(n), (np.arange(n) + 1) % n, n + (np.arange(n) + 1) % n,
                       n + np.arange(n)], 1)  # fmt: skip
    parts.append(Part("hairband", band_pts, np.full(n, 4), band_q.ravel(), rigid=SHOT_HEAD))
    orn = _box((0.06, 1.66, 0.06), (0.09, 1.69, 0.09))
    parts.append(Part("hair_accce", *orn, rigid=SHOT_HEAD))
    hair = {"hair_front": front, "hair_back": back, "tail": None, "tail_bottom": None}
    return parts, extra, hair


def mixed_scene(seed: int = 7, seam: bool = True):
    """Hair faces inside bigger meshes: ``Body`` holds a scalp patch (material ``Skin``) and
    strips hanging from its edge (material ``Hair``), the strips' root rows shared with the
    patch, or with ``seam`` lying on copies of them; ``model`` is an MMD-style single mesh, a
    box of a body and ribbons skinned to joints named ``髪_<i>`` below the head. Returns
    ``(parts, extra_joints)``."""
    parts: list[Part] = []
    # the scalp patch: a grid on the back of the head sphere
    th = np.linspace(0.4, 1.2, 5)
    ph = np.linspace(np.pi - 0.6, np.pi + 0.6, 7)
    c = np.asarray(SHOT_HEAD_CENTER)
    grid = np.array([[c + 0.1 * np.array([np.sin(t) * np.sin(p), np.cos(t), np.sin(t) * np.cos(p)])
                      for p in ph] for t in th]).reshape(-1, 3)  # fmt: skip
    cols = len(ph)
    quads = []
    for r in range(len(th) - 1):
        for k in range(cols - 1):
            a = r * cols + k
            quads.append((a, a + 1, a + 1 + cols, a + cols))
    pts = [grid]
    faces = [np.asarray(quads)]
    n = len(grid)
    edge = np.arange((len(th) - 1) * cols, len(th) * cols)  # the lowest row of the patch
    hair_faces = []
    for k in range(1, cols - 1, 2):  # a strip from every other edge vertex pair
        a, b = edge[k - 1], edge[k]
        top = grid[[a, b]]
        rows = [top + np.array([0.0, -0.03 * (r + 1), -0.004 * (r + 1)]) for r in range(8)]
        strip = np.concatenate(rows)
        base = n + sum(len(p) for p in pts[1:])
        idx_top = np.array([a, b])
        if seam:  # the strip's own copies of its root row
            pts.append(top.copy())
            idx_top = np.array([base, base + 1])
            base += 2
        pts.append(strip)
        prev = idx_top
        f0 = sum(len(f) for f in faces)
        qs = []
        for r in range(8):
            cur = base + 2 * r + np.array([0, 1])
            qs.append((prev[0], prev[1], cur[1], cur[0]))
            prev = cur
        faces.append(np.asarray(qs))
        hair_faces.extend(range(f0, f0 + len(qs)))
    points = np.concatenate(pts)
    fq = np.concatenate(faces)
    skin_faces = np.setdiff1d(np.arange(len(fq)), hair_faces)
    nv = len(points)
    parts.append(Part("Body", points, np.full(len(fq), 4), fq.ravel(),
                      joints=np.full((nv, 1), SHOT_HEAD), weights=np.ones((nv, 1), np.float32),
                      subsets=(("Skin", skin_faces, "Skin"), ("Hair", np.asarray(hair_faces),
                                                              "Hair"))))  # fmt: skip
    # an MMD-style single mesh: a torso box skinned to the chest, ribbons on 髪 joints
    from .synth import make_hair

    hair = make_hair(("ribbon",), n_strands=3, seed=seed, length=(0.15, 0.2))
    box = _box((-0.12, 1.0, -0.08), (0.12, 1.3, 0.08))
    extra = []
    owner = hair.vertex_strand()
    base_j = len(SHOT_BODY)
    hj = np.zeros(len(hair.points), np.int64)
    for i, s in enumerate(hair.strands):
        extra.append((f"{SHOT_BODY[-1]}/髪_{i + 1}", tuple(map(float, s.centerline[0]))))
        hj[owner == i] = base_j + i
    pts2 = np.concatenate([box[0], hair.points])
    counts2 = np.concatenate([box[1], hair.face_counts])
    idx2 = np.concatenate([box[2], hair.face_indices + len(box[0])])
    joints2 = np.concatenate([np.full(len(box[0]), 2), hj])[:, None]
    # its skin in a joint order of its own (skel:joints), as many exporters write it
    order = [SHOT_BODY[2]] + [j for j, _ in reversed(extra)]
    local = {SHOT_BODY.index(SHOT_BODY[2]): 0}
    local.update({base_j + i: len(extra) - i for i in range(len(extra))})
    joints2 = np.vectorize(local.get)(joints2).astype(np.int64)
    w2 = np.ones_like(joints2, np.float32)
    parts.append(Part("model", pts2, counts2, idx2, joints=joints2, weights=w2,
                      joint_order=tuple(order)))  # fmt: skip
    return parts, extra, hair
