"""A character's skeleton, skins and materials as the stage holds them, and the choice of its
hair with reasons (:mod:`hairrig_usd.choice` judges; this module reads).

The character's skeleton is the Skeleton the chosen hair is bound to (or, for unskinned hair,
one under the SkelRoot holding it); its head joint is, in order: ``--head-joint NAME`` (a leaf
name or joint path), the joint the file names its humanoid head (VRM, recorded by the glTF
adapter as ``hairrig:humanoidHead``), a joint named like a head (``head``, ``Head``,
``J_Bip_C_Head``, ``mixamorig:Head``, ``頭``, ``*_Head``), else the joint the hair is skinned to
most. Skeletons this tool wrote are never a character's.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pxr import Usd, UsdGeom, UsdShade, UsdSkel

from ..choice import HeadInfo, MeshFacts, Verdict, hair_joints, head_from_skin, head_height, judge
from ..errors import InputError
from ..naming import DEFAULT_MATCH, match_pattern
from ..types import CharacterSkeleton, Skin
from .schema import has_hairrig_api, read_settings

SPRING_JOINTS_KEY = "hairrig:springJoints"
HUMANOID_HEAD_KEY = "hairrig:humanoidHead"

# A head joint by its leaf name (after any "namespace:" prefix): "head", "Head", "J_Bip_C_Head",
# "mixamorig:Head", "Bip001 Head", "頭"; not "HeadTop_End", "head_end", "Head_Nub" or hair joints.
HEAD_NAME = re.compile(r"(^|[^a-z])head$|^頭$", re.IGNORECASE)
NOT_HEAD = re.compile(r"hair|end|top|nub|髪", re.IGNORECASE)


def _leaf(token: str) -> str:
    return str(token).rsplit("/", 1)[-1].rsplit(":", 1)[-1].rsplit("|", 1)[-1]


def is_ours(prim: Usd.Prim) -> bool:
    """A Skeleton this tool wrote (its own ``HairSkeleton``)."""
    return bool(prim.GetCustomDataByKey("hairrig:generator"))


@dataclass(frozen=True)
class SkelFacts:
    """A Skeleton prim as read: joints, parents, bind (skeleton space), rest (or None)."""

    prim: Usd.Prim
    joints: tuple[str, ...]
    parents: np.ndarray
    bind: np.ndarray
    rest: np.ndarray | None
    names: tuple[str, ...] | None
    springs: tuple[int, ...]
    humanoid_head: int | None

    @property
    def leaves(self) -> tuple[str, ...]:
        return tuple(_leaf(j) for j in self.joints)

    @property
    def path(self) -> str:
        return str(self.prim.GetPath())


def read_skeleton(prim: Usd.Prim) -> SkelFacts | None:
    """A Skeleton's joints and transforms, or None when UsdSkel could not use it (no joints,
    no bind transform per joint, joints not a tree, non-finite binds)."""
    skel = UsdSkel.Skeleton(prim)
    joints = tuple(str(j) for j in (skel.GetJointsAttr().Get() or ()))
    bind_v = skel.GetBindTransformsAttr().Get()
    if not joints or bind_v is None or len(bind_v) != len(joints):
        return None
    topo = UsdSkel.Topology(list(joints))
    if not topo.Validate()[0]:
        return None
    bind = np.asarray(bind_v, dtype=np.float64)
    if not np.isfinite(bind).all():
        return None
    rest_v = skel.GetRestTransformsAttr().Get() if skel.GetRestTransformsAttr().HasAuthoredValue() \
        else None  # fmt: skip
    rest = np.asarray(rest_v, dtype=np.float64) if rest_v is not None else None
    if rest is not None and rest.shape != bind.shape:
        rest = None
    names_v = skel.GetJointNamesAttr().Get() if skel.GetJointNamesAttr().HasAuthoredValue() \
        else None  # fmt: skip
    names = tuple(str(n) for n in names_v) if names_v is not None and len(names_v) == len(joints) \
        else None  # fmt: skip
    index = {j: k for k, j in enumerate(joints)}
    springs = tuple(sorted(index[str(t)] for t in (prim.GetCustomDataByKey(SPRING_JOINTS_KEY)
                                                   or ()) if str(t) in index))  # fmt: skip
    head_token = prim.GetCustomDataByKey(HUMANOID_HEAD_KEY)
    humanoid = index.get(str(head_token)) if head_token else None
    parents = np.asarray(topo.GetParentIndices(), dtype=np.int64)
    return SkelFacts(prim, joints, parents, bind, rest, names, springs, humanoid)


def named_head(skel: SkelFacts) -> int | None:
    """The first joint named like a head (module notes), or None."""
    labels = skel.names or skel.leaves
    for k, name in enumerate(labels):
        leaf = _leaf(name)
        if HEAD_NAME.search(leaf) and not NOT_HEAD.search(leaf):
            return k
    return None


def find_joint(skel: SkelFacts, name: str) -> int | None:
    """A joint by its path token, leaf name or jointName (exact, else case-insensitive)."""
    for exact in (True, False):
        for k, (token, leaf) in enumerate(zip(skel.joints, skel.leaves)):
            label = skel.names[k] if skel.names else leaf
            cands = (token, leaf, label)
            if (name in cands) if exact else name.lower() in (c.lower() for c in cands):
                return k
    return None


def rest_from_bind(bind: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """Parent-local rest transforms that put every joint at its bind."""
    from ..character import affine_inverse

    rest = bind.copy()
    has = parents >= 0
    rest[has] = np.einsum("kij,kjl->kil", bind[has], affine_inverse(bind[parents[has]]))
    return rest


def skel_root_of(prim: Usd.Prim) -> Usd.Prim | None:
    root = UsdSkel.Root.Find(prim)
    return root.GetPrim() if root else None


# --------------------------------------------------------------------------- meshes


def _names(prim: Usd.Prim) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(what --match reads: path, display name, source object and materials; the prim's own
    names: leaf, display name, source object)."""
    names = [str(prim.GetPath())]
    own = [prim.GetName()]
    display = prim.GetMetadata("displayName")
    if display:
        names.append(str(display))
        own.append(str(display))
    src = prim.GetCustomDataByKey("hairrig:source")
    if isinstance(src, dict) and src.get("object"):
        names.append(str(src["object"]))
        own.append(str(src["object"]))
    return tuple(names), tuple(dict.fromkeys(own))


def _hidden(prim: Usd.Prim, time: Usd.TimeCode) -> bool:
    img = UsdGeom.Imageable(prim)
    if img.ComputeVisibility(time) == UsdGeom.Tokens.invisible:
        return True
    return img.ComputePurpose() == UsdGeom.Tokens.guide


def _material_name(mat: UsdShade.Material) -> str:
    prim = mat.GetPrim()
    src = prim.GetCustomDataByKey("hairrig:source")
    if isinstance(src, dict) and src.get("object"):
        return str(src["object"])
    return str(prim.GetMetadata("displayName") or prim.GetName())


def face_materials(prim: Usd.Prim, n_faces: int) -> tuple[tuple[str, ...], np.ndarray | None]:
    """Material names and (m,) int index of each face's (-1: none), or ``((), None)``: the
    adapters' ``primvars:hairrig:material``, else materialBind GeomSubsets, else the mesh's
    own binding (every face)."""
    pv = UsdGeom.PrimvarsAPI(prim).GetPrimvar("hairrig:material")
    if pv and pv.HasAuthoredValue():
        names = [str(v) for v in (pv.Get() or [])]
        idx = pv.GetIndices()
        per = np.asarray(idx if idx else range(len(names)), dtype=np.int64)
        if len(per) == n_faces and (len(per) == 0 or per.max() < len(names)):
            lut = np.array([k if names[k] else -1 for k in range(len(names))] or [-1], np.int64)
            return tuple(names), lut[per] if len(per) else per
    binding = UsdShade.MaterialBindingAPI(prim)
    subsets = binding.GetMaterialBindSubsets()
    names: list[str] = []
    per = np.full(n_faces, -1, dtype=np.int64)
    for sub in subsets:
        mat, _ = UsdShade.MaterialBindingAPI(sub.GetPrim()).ComputeBoundMaterial()
        faces = np.asarray(sub.GetIndicesAttr().Get() or [], dtype=np.int64)
        if not mat or not len(faces):
            continue
        name = _material_name(mat)
        if name not in names:
            names.append(name)
        ok = faces[(faces >= 0) & (faces < n_faces)]
        per[ok] = names.index(name)
    if names:
        rest = per < 0
        if rest.any():
            whole, _ = binding.ComputeBoundMaterial()
            if whole:
                name = _material_name(whole)
                if name not in names:
                    names.append(name)
                per[rest] = names.index(name)
        return tuple(names), per
    whole, _ = binding.ComputeBoundMaterial()
    if whole:
        return (_material_name(whole),), np.zeros(n_faces, dtype=np.int64)
    src = prim.GetCustomDataByKey("hairrig:source")
    mats = tuple(str(m) for m in (src.get("materials") or ())) if isinstance(src, dict) else ()
    if len(mats) == 1:
        return mats, np.zeros(n_faces, dtype=np.int64)
    return (), None


@dataclass(frozen=True)
class SkinFacts:
    """A mesh's binding to a skeleton: its skin, as read, and its geomBindTransform."""

    skeleton: str
    skin: Skin
    geom_bind: np.ndarray  # (4, 4) mesh -> skeleton space at bind
    authored: bool  # the mesh authors its own jointIndices (not inherited, not rigid)


def read_skin(
    cache: UsdSkel.Cache, prim: Usd.Prim, skel: SkelFacts, n_points: int, time: Usd.TimeCode
) -> SkinFacts | None:
    """The mesh's skin on ``skel`` per point (its ``skel:joints`` order mapped to the
    skeleton's), or None when it is not skinned by it."""
    query = cache.GetSkinningQuery(prim)
    if not query or not query.HasJointInfluences():
        return None
    bound = UsdSkel.BindingAPI(prim).GetInheritedSkeleton()
    if not bound or bound.GetPrim() != skel.prim:
        return None
    try:
        got = query.ComputeVaryingJointInfluences(n_points, time)  # (indices, weights)
    except Exception:  # a broken primvar: not a skin to keep
        return None
    if not isinstance(got, tuple) or len(got) != 2:
        return None
    idx, w = got
    k = max(int(query.GetNumInfluencesPerComponent()), 1)
    idx = np.asarray(idx, dtype=np.int64)
    w = np.asarray(w, dtype=np.float32)
    if len(idx) != n_points * k or len(w) != len(idx):
        return None
    idx, w = idx.reshape(-1, k), w.reshape(-1, k)
    order = query.GetJointOrder()
    if order:
        index = {j: n for n, j in enumerate(skel.joints)}
        lut = np.array([index.get(str(t), -1) for t in order], dtype=np.int64)
        good = (idx >= 0) & (idx < len(lut))
        mapped = np.where(good, lut[np.where(good, idx, 0)], -1)
        if (mapped[w > 0] < 0).any():
            return None  # names joints the skeleton lacks: UsdSkel would not skin it either
        idx = np.where(mapped < 0, 0, mapped)
    geom = np.asarray(query.GetGeomBindTransform(time), dtype=np.float64)
    jip = UsdSkel.BindingAPI(prim).GetJointIndicesPrimvar()
    authored = bool(jip and jip.HasAuthoredValue() and not query.IsRigidlyDeformed())
    return SkinFacts(skel.path, Skin(idx, w), geom, authored)


@dataclass(frozen=True)
class MeshRead:
    """One mesh prim, read for choosing: its facts and, when skinned by the character's
    skeleton, its skin."""

    prim: Usd.Prim
    facts: MeshFacts
    to_world: np.ndarray  # (4, 4) its points to world: geomBind x skeleton's for a skin
    skin: SkinFacts | None
    broken: bool = False  # points or faces unreadable: judged by name, read_mesh says why


def mesh_facts(
    prim: Usd.Prim,
    time: Usd.TimeCode,
    points: np.ndarray,
    counts: np.ndarray,
    indices: np.ndarray,
    world: np.ndarray,
    skin: SkinFacts | None,
) -> MeshFacts:
    names, own = _names(prim)
    mats, per_face = face_materials(prim, len(counts))
    settings = read_settings(prim)
    return MeshFacts(
        path=str(prim.GetPath()),
        names=names,
        own_names=own,
        points=world,
        face_counts=counts,
        face_indices=indices,
        materials=mats,
        face_material=per_face,
        skin_indices=None if skin is None else skin.skin.indices,
        skin_weights=None if skin is None else skin.skin.weights,
        api=has_hairrig_api(prim),
        enabled=settings.enabled,
        hidden=_hidden(prim, time),
    )


@dataclass(frozen=True)
class Choice:
    """What the choice found: verdicts for every mesh looked at (``--report``), the chosen
    meshes' reads, and the character skeleton with its head (None: the rig has its own)."""

    verdicts: tuple[Verdict, ...]
    chosen: tuple[tuple[MeshRead, Verdict], ...]
    character: CharacterSkeleton | None
    head_position: np.ndarray | None  # world position of the character's head joint
    notes: tuple[str, ...] = ()


def character_skeleton(
    skel: SkelFacts, head: int, method: str, time: Usd.TimeCode
) -> CharacterSkeleton:
    s2w = np.asarray(UsdGeom.Xformable(skel.prim).ComputeLocalToWorldTransform(time), float)
    rest = skel.rest if skel.rest is not None else rest_from_bind(skel.bind, skel.parents)
    return CharacterSkeleton(
        path=skel.path,
        joints=skel.joints,
        parents=skel.parents,
        bind=skel.bind,
        rest=rest,
        skel_to_world=s2w,
        head=head,
        head_method=method,
        rest_authored=skel.rest is not None,
        springs=skel.springs,
        joint_names=skel.names,
    )


def pick_head(
    skel: SkelFacts, head_joint: str | None, hair_skins: Sequence[tuple[np.ndarray, np.ndarray]],
    source: str,
) -> tuple[int, str] | None:  # fmt: skip
    """The head joint of ``skel`` by the rules of the module notes: (index, how found)."""
    if head_joint is not None:
        k = find_joint(skel, head_joint)
        if k is None:
            like = [
                skel.leaves[j]
                for j in range(len(skel.joints))
                if HEAD_NAME.search(skel.leaves[j]) or "head" in skel.leaves[j].lower()
            ]
            hint = f" (head-like joints: {', '.join(like[:5])})" if like else ""
            raise InputError(f"--head-joint {head_joint!r}: no such joint in the skeleton{hint}",
                             file=source, prim=skel.path)  # fmt: skip
        return k, "--head-joint"
    if skel.humanoid_head is not None:
        return skel.humanoid_head, "the file's humanoid head"
    k = named_head(skel)
    if k is not None:
        return k, "by name"
    k = head_from_skin(hair_skins, skel.leaves, skel.parents)
    if k is not None:
        return k, "the joint the hair is skinned to most"
    return None


def head_info(
    skel: SkelFacts, head: int, char: CharacterSkeleton, reads: Sequence[MeshRead], up: np.ndarray
) -> HeadInfo:
    hair, under = hair_joints(skel.leaves, skel.parents, head, skel.springs)
    position = char.bind_world[head, 3, :3]
    facts = [r.facts for r in reads if r.skin is not None]
    height = head_height(facts, under, position, up)
    return HeadInfo(hair, under, skel.leaves, position, up, height)


def _read_geometry(prim: Usd.Prim, time: Usd.TimeCode):
    """(points, counts, indices, local_to_world) as authored, or None when they are not arrays
    of the right shape (a mesh only judged, not rigged, must not stop the run)."""
    mesh = UsdGeom.Mesh(prim)
    try:
        pts = np.asarray(mesh.GetPointsAttr().Get(time), dtype=np.float64).reshape(-1, 3)
        counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get(time) or [], dtype=np.int64)
        idx = np.asarray(mesh.GetFaceVertexIndicesAttr().Get(time) or [], dtype=np.int64)
    except (TypeError, ValueError):
        return None
    if counts.ndim != 1 or idx.ndim != 1:
        return None
    # Faces that do not add up are judged by name alone (the pipeline says what is wrong).
    ok = counts.sum() == len(idx) and not (counts < 0).any()
    ok = ok and not (len(idx) and (idx.min() < 0 or idx.max() >= len(pts)))
    xf = np.asarray(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(time), dtype=np.float64)
    return pts, counts, idx, xf, ok


def choose(
    stage: Usd.Stage,
    meshes: Sequence[Usd.Prim],
    *,
    explicit: bool,
    all_meshes: bool,
    match: str,
    head_joint: str | None,
    up: np.ndarray,
    time: Usd.TimeCode,
    source: str,
) -> Choice:
    """Judge ``meshes`` (every mesh of the stage, or the ``--prim`` ones with ``explicit``)
    and find the character's skeleton and head (module notes)."""
    pattern = match_pattern(match)
    default = match == DEFAULT_MATCH  # accessories are left out under the default rules only
    skels: dict[str, SkelFacts] = {}
    for prim in Usd.PrimRange.Stage(stage, Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)):
        if prim.IsA(UsdSkel.Skeleton) and not is_ours(prim):
            sf = read_skeleton(prim)
            if sf is not None:
                skels[sf.path] = sf
    caches: dict[str, UsdSkel.Cache] = {}

    def cache_for(prim: Usd.Prim) -> UsdSkel.Cache | None:
        root = skel_root_of(prim)
        if root is None:
            return None
        key = str(root.GetPath())
        if key not in caches:
            cache = UsdSkel.Cache()
            cache.Populate(UsdSkel.Root(root), Usd.TraverseInstanceProxies(
                Usd.PrimDefaultPredicate))  # fmt: skip
            caches[key] = cache
        return caches[key]

    reads: list[MeshRead] = []
    empty = np.zeros(0, dtype=np.int64)
    for prim in meshes:
        geo = _read_geometry(prim, time)
        if geo is None:  # judged by its names; if chosen, read_mesh says what is wrong
            facts = mesh_facts(prim, time, np.zeros((0, 3)), empty, empty,
                               np.zeros((0, 3)), None)  # fmt: skip
            reads.append(MeshRead(prim, facts, np.eye(4), None, broken=True))
            continue
        pts, counts, idx, xf, ok = geo
        if not ok:
            with np.errstate(all="ignore"):
                world = pts @ xf[:3, :3] + xf[3, :3]
            facts = mesh_facts(prim, time, pts, counts, idx, world, None)
            reads.append(MeshRead(prim, _replace(facts, materials=(), face_material=None),
                                  xf, None))  # fmt: skip
            continue
        skin = None
        bound = UsdSkel.BindingAPI(prim).GetInheritedSkeleton()
        sf = skels.get(str(bound.GetPath())) if bound else None
        cache = cache_for(prim) if sf is not None else None
        if sf is not None and cache is not None:
            skin = read_skin(cache, prim, sf, len(pts), time)
        if skin is not None:
            s2w = np.asarray(UsdGeom.Xformable(sf.prim).ComputeLocalToWorldTransform(time), float)
            m = skin.geom_bind @ s2w
        else:
            m = xf
        with np.errstate(all="ignore"):  # non-finite points are reported by the pipeline
            world = pts @ m[:3, :3] + m[3, :3]
        reads.append(MeshRead(prim, mesh_facts(prim, time, pts, counts, idx, world, skin),
                              m, skin))  # fmt: skip

    def verdicts(head: HeadInfo | None, skel: str | None) -> list[Verdict]:
        out = []
        for r in reads:
            if r.broken and not explicit:
                f = r.facts
                named = next((x for x in f.names if pattern.search(x)), None)
                if f.enabled and not f.hidden and (f.api or named or all_meshes):
                    why = f"{named or 'HairRigAPI'!r} (points or faces unreadable)"
                    out.append(Verdict(f.path, True, (why,), rule="name"))
                else:
                    out.append(Verdict(f.path, False, ("points or faces unreadable",)))
                continue
            if explicit:
                out.append(Verdict(r.facts.path, True, ("named by --prim",),
                                   n_faces=r.facts.n_faces, rule="prim"))  # fmt: skip
                continue
            facts = r.facts
            if skel is None or r.skin is None or r.skin.skeleton != skel:
                if facts.skin_indices is not None:  # skinned by another skeleton: not judged so
                    facts = _without_skin(facts)
            if all_meshes:
                if not facts.enabled or facts.hidden:
                    out.append(judge(facts, pattern, default, None))
                else:
                    out.append(
                        Verdict(facts.path, True, ("--all",), n_faces=facts.n_faces, rule="all")
                    )
                continue
            out.append(judge(facts, pattern, default, head))
        return out

    first = verdicts(None, None)
    # The character's skeleton: the one the chosen hair is bound to (most hair faces), else,
    # for hair chosen by nothing yet, the one most meshes are bound to (the skin may say).
    weight: dict[str, float] = {}
    for r, v in zip(reads, first):
        if r.skin is not None and v.chosen:
            weight[r.skin.skeleton] = weight.get(r.skin.skeleton, 0.0) + max(v.n_hair, 1)
    if not weight:
        for r, v in zip(reads, first):
            if v.chosen:
                root = skel_root_of(r.prim)
                for path in skels:
                    if root is not None and skel_root_of(skels[path].prim) == root:
                        weight[path] = weight.get(path, 0.0) + 1.0
    if not weight and not explicit:
        for r in reads:
            if r.skin is not None:
                weight[r.skin.skeleton] = weight.get(r.skin.skeleton, 0.0) + 1.0
    notes: list[str] = []
    if head_joint is not None and not weight:
        if not skels:
            raise InputError(f"--head-joint {head_joint!r}: the stage has no Skeleton",
                             file=source)  # fmt: skip
        weight = {p: 1.0 for p in skels}
    character = None
    head_pos = None
    final = first
    for path in sorted(weight, key=lambda p: -weight[p]):
        sf = skels[path]
        hair_skins = [_hair_skin(r, v) for r, v in zip(reads, first)
                      if v.chosen and r.skin is not None and r.skin.skeleton == path]  # fmt: skip
        found = pick_head(sf, head_joint, hair_skins, source)
        if found is None:
            notes.append(f"{path}: no head joint (by name, the file's humanoid head or the "
                         f"hair's skin); the rig gets a skeleton of its own")  # fmt: skip
            continue
        head, method = found
        if sf.prim.GetCustomDataByKey("hairrig:extendedBy"):
            raise InputError(
                "this skeleton already carries hair chains from hairrig_usd (a rig layer is "
                "composed in): rig the shot without it, and the new layer replaces the old",
                file=source, prim=path,
            )  # fmt: skip
        character = character_skeleton(sf, head, method, time)
        head_pos = character.bind_world[head, 3, :3].copy()
        info = head_info(sf, head, character, reads, up)
        final = verdicts(info, path)
        break
    chosen = tuple((r, v) for r, v in zip(reads, final) if v.chosen)
    return Choice(tuple(final), chosen, character, head_pos, tuple(notes))


def _hair_skin(r: MeshRead, v: Verdict) -> tuple[np.ndarray, np.ndarray]:
    """(indices, weights) of the skin of the vertices of a verdict's hair faces."""
    f = r.facts
    corners = f.face_indices
    if v.faces is not None:
        corners = corners[v.faces[np.repeat(np.arange(f.n_faces), f.face_counts)]]
    used = np.unique(corners)
    return r.skin.skin.indices[used], r.skin.skin.weights[used]


def _replace(f: MeshFacts, **kw) -> MeshFacts:
    from dataclasses import replace

    return replace(f, **kw)


def _without_skin(f: MeshFacts) -> MeshFacts:
    return _replace(f, skin_indices=None, skin_weights=None)
