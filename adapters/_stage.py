"""Shared builder: plain numpy parts -> an in-memory USD stage, the same way for every format.

Layout of the stage every adapter returns::

    /<stem>                 Xform, defaultPrim, customData hairrig:source {file, kind, format}
        <object>            Mesh (or Xform when the object has children; its own faces are then
                            a child Mesh named "<object>_mesh")
        Materials/<name>    Material per material name, bound to faces by GeomSubsets

Every Mesh and Xform made from a file object carries
``customData["hairrig:source"] = {"file", "object", "kind", "index", ...}`` where ``object`` is
the exact original name (Japanese included) and ``materials`` the original names of the materials
its faces use (also per face as the indexed uniform primvar ``primvars:hairrig:material``).
Prim names are ASCII-safe (see :func:`ascii_name`); the original name is also the
prim's ``displayName``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, Vt

from hairrig_usd.errors import InputError
from hairrig_usd.naming import identifier
from hairrig_usd.usd.schema import register

SOURCE_KEY = "hairrig:source"
DIAGNOSTICS_KEY = "hairrig:diagnostics"
HEAD_CENTER_KEY = "hairrig:headCenter"
MATERIALS_SCOPE = "Materials"


def ascii_name(name: str, fallback: str = "obj") -> str:
    """A valid, ASCII-only prim name that stays readable and is stable under reordering.

    The project's one naming rule (:func:`hairrig_usd.naming.identifier`) with ``ascii_only``:
    letters, digits and ``_`` are kept, other ASCII characters become ``_`` and each run of
    non-ASCII characters becomes ``u`` followed by their code points in hex joined by ``_``
    (``前髪_L`` -> ``u524d_9aea_L``); a digit first gets a leading ``_``. The name depends only on
    the original name, so an override layer written against it survives objects being added or
    reordered in the source file. The original name is kept as ``displayName`` (joint names are
    made from it, in UTF-8).
    """
    return identifier(name, fallback=fallback, ascii_only=True)


def unique_name(base: str, taken: set[str]) -> str:
    """``base`` or ``base_1``, ``base_2``... whichever is not in ``taken``; adds it to ``taken``."""
    name, k = base, 1
    while name in taken:
        name = f"{base}_{k}"
        k += 1
    taken.add(name)
    return name


def unique_rows_f32(uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct (k, 2) rows at float32 precision and the index of each input row.

    One 64-bit key a row (the two float32 bit patterns) keeps it a 1-D sort: fast at 100k+.
    """
    with np.errstate(over="ignore"):  # out-of-range values become inf: _check_range reports
        f = np.ascontiguousarray(uv, dtype=np.float32) + np.float32(0.0)  # -0.0 -> 0.0
    bits = f.view(np.uint32).astype(np.uint64)
    key = (bits[:, 0] << np.uint64(32)) | bits[:, 1]
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    return f[first].astype(np.float64), inverse.reshape(-1)


@dataclass
class MeshData:
    """Polygons of one object, already in USD conventions (right-handed winding, st v up).

    ``points`` (n, 3) float, ``counts`` (m,) int, ``indices`` (sum(counts),) int, ``uv`` (k, 2)
    float with ``uv_indices`` (sum(counts),) int per face corner (or both None), ``face_material``
    (m,) int into ``materials`` (-1 = none) or None.
    """

    points: np.ndarray
    counts: np.ndarray
    indices: np.ndarray
    uv: np.ndarray | None = None
    uv_indices: np.ndarray | None = None
    face_material: np.ndarray | None = None
    materials: Sequence[str] = ()


@dataclass
class Node:
    """One object of the file: a mesh, a group of children, or both."""

    name: str  # original name, exactly as in the file
    kind: str  # "obj-group", "obj-object", "mqo-object", "gltf-mesh", ...
    mesh: MeshData | None = None
    children: list[Node] = field(default_factory=list)
    extra: dict[str, object] = field(default_factory=dict)  # more hairrig:source entries
    display_name: str | None = None  # None = name
    prim_name: str | None = None  # None = ascii_name(name)


@dataclass
class MaterialInfo:
    name: str
    color: tuple[float, float, float] | None = None
    opacity: float | None = None


def new_stage(
    path: Path,
    *,
    fmt: str,
    up_axis: str,
    meters_per_unit: float,
) -> tuple[Usd.Stage, Usd.Prim]:
    """An in-memory stage with the root Xform (defaultPrim) named after the file stem."""
    register()  # before the first stage of the process, or USD never learns HairRigAPI
    stage = Usd.Stage.CreateInMemory(f"{ascii_name(path.stem, 'model')}.usda")
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z if up_axis == "Z" else UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, float(meters_per_unit))
    root = UsdGeom.Xform.Define(stage, "/" + ascii_name(path.stem, "model")).GetPrim()
    stage.SetDefaultPrim(root)
    if root.GetName() != path.stem:
        root.SetDisplayName(path.stem)
    root.SetCustomDataByKey(SOURCE_KEY, {"file": str(path), "kind": "file", "format": fmt})
    return stage, root


def set_diagnostics(root: Usd.Prim, diagnostics: dict[str, str]) -> None:
    """Non-fatal findings of the reader as ``customData["hairrig:diagnostics"]`` code -> text."""
    if diagnostics:
        root.SetCustomDataByKey(DIAGNOSTICS_KEY, dict(diagnostics))


def _define_materials(
    stage: Usd.Stage, root: Usd.Prim, materials: Iterable[MaterialInfo]
) -> dict[str, UsdShade.Material]:
    out: dict[str, UsdShade.Material] = {}
    taken: set[str] = set()
    scope_path = root.GetPath().AppendChild(MATERIALS_SCOPE)
    for info in materials:
        if info.name in out:
            continue
        if not out:
            UsdGeom.Scope.Define(stage, scope_path)
        pname = unique_name(ascii_name(info.name, "material"), taken)
        mat = UsdShade.Material.Define(stage, scope_path.AppendChild(pname))
        prim = mat.GetPrim()
        prim.SetDisplayName(info.name)
        prim.SetCustomDataByKey(SOURCE_KEY, {"object": info.name, "kind": "material"})
        if info.color is not None:
            shader = UsdShade.Shader.Define(stage, mat.GetPath().AppendChild("Preview"))
            shader.CreateIdAttr("UsdPreviewSurface")
            shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(
                Gf.Vec3f(*(float(c) for c in info.color))
            )
            if info.opacity is not None and info.opacity < 1.0:
                shader.CreateInput("opacity", Sdf.ValueTypeNames.Float).Set(float(info.opacity))
            mat.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
        out[info.name] = mat
    return out


def _author_mesh(
    stage: Usd.Stage,
    path: Sdf.Path,
    data: MeshData,
    materials: dict[str, UsdShade.Material],
) -> tuple[Usd.Prim, list[str]]:
    mesh = UsdGeom.Mesh.Define(stage, path)
    pts = np.ascontiguousarray(data.points, dtype=np.float32).reshape(-1, 3)
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(pts))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.asarray(data.counts, np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(np.asarray(data.indices, np.int32)))
    mesh.CreateOrientationAttr(UsdGeom.Tokens.rightHanded)
    # Hair cards are polygons, not subdivision cages.
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    if len(pts):
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*lo.tolist()), Gf.Vec3f(*hi.tolist())]))
    if data.uv is not None and data.uv_indices is not None:
        pv = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
            "st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying
        )
        pv.Set(Vt.Vec2fArray.FromNumpy(np.ascontiguousarray(data.uv, dtype=np.float32)))
        pv.SetIndices(Vt.IntArray.FromNumpy(np.asarray(data.uv_indices, np.int32)))
    used: list[str] = []
    fm = data.face_material
    if fm is not None and len(fm) and len(data.materials):
        fm = np.asarray(fm, np.int64)
        present = [int(k) for k in np.unique(fm) if k >= 0]
        used = [data.materials[k] for k in present]
        # per-face material names as a string primvar: what name-based hair matching reads
        names = [*used, ""] if np.any(fm < 0) else used
        remap = np.full(len(data.materials) + 1, len(names) - 1, np.int32)
        remap[present] = np.arange(len(present), dtype=np.int32)
        pv = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
            "hairrig:material", Sdf.ValueTypeNames.StringArray, UsdGeom.Tokens.uniform
        )
        pv.Set(Vt.StringArray(names))
        pv.SetIndices(Vt.IntArray.FromNumpy(remap[fm]))
        binding = UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim())
        if len(present) == 1 and np.all(fm == present[0]):
            binding.Bind(materials[used[0]])
        else:
            taken: set[str] = set()
            for k, name in zip(present, used, strict=True):
                faces = np.flatnonzero(fm == k).astype(np.int32)
                sub = binding.CreateMaterialBindSubset(
                    unique_name(ascii_name(name, "material"), taken), Vt.IntArray.FromNumpy(faces)
                )
                UsdShade.MaterialBindingAPI.Apply(sub.GetPrim()).Bind(materials[name])
    return mesh.GetPrim(), used


_F32_MAX = float(np.finfo(np.float32).max)


def _check_range(nodes: Sequence[Node], file: Path) -> None:
    """Points and uvs must fit float32 (USD's point3f / texCoord2f): an InputError otherwise."""
    for n in nodes:
        if n.mesh is not None:
            for what, a in (("coordinates", n.mesh.points), ("texture coordinates", n.mesh.uv)):
                if a is not None and len(a) and not np.abs(a).max() <= _F32_MAX:
                    raise InputError(
                        f"object {n.name!r}: {what} beyond the float32 range", file=str(file)
                    )
        _check_range(n.children, file)


def build(
    stage: Usd.Stage,
    root: Usd.Prim,
    nodes: Sequence[Node],
    *,
    file: Path,
    materials: Sequence[MaterialInfo] = (),
) -> dict[int, str]:
    """Author ``nodes`` (a forest) under ``root``; see the module docstring for the layout.

    Returns the path of the Mesh prim authored for each node with a mesh, keyed by ``id(node)``.
    """
    paths: dict[int, str] = {}
    infos = {m.name: m for m in materials}

    def collect(ns: Sequence[Node]) -> None:
        for n in ns:
            for m in n.mesh.materials if n.mesh else ():
                infos.setdefault(m, MaterialInfo(m))
            collect(n.children)

    collect(nodes)
    _check_range(nodes, file)
    mats = _define_materials(stage, root, infos.values())
    taken_root: set[str] = {MATERIALS_SCOPE} if mats else set()

    def source(node: Node, used: list[str]) -> dict[str, object]:
        d: dict[str, object] = {"file": str(file), "object": node.name, "kind": node.kind}
        d.update(node.extra)
        if used:
            d["materials"] = Vt.StringArray(used)
        return d

    def walk(node: Node, parent: Sdf.Path, taken: set[str]) -> None:
        pname = unique_name(node.prim_name or ascii_name(node.name), taken)
        path = parent.AppendChild(pname)
        if node.children:
            prim = UsdGeom.Xform.Define(stage, path).GetPrim()
            child_taken: set[str] = set()
            if node.mesh is not None:
                mpath = path.AppendChild(unique_name(pname + "_mesh", child_taken))
                mprim, used = _author_mesh(stage, mpath, node.mesh, mats)
                paths[id(node)] = str(mpath)
                mprim.SetDisplayName(node.display_name or node.name)
                mprim.SetCustomDataByKey(SOURCE_KEY, source(node, used))
            prim.SetDisplayName(node.display_name or node.name)
            prim.SetCustomDataByKey(SOURCE_KEY, source(node, []))
            for c in node.children:
                walk(c, path, child_taken)
        else:
            if node.mesh is not None:
                prim, used = _author_mesh(stage, path, node.mesh, mats)
                paths[id(node)] = str(path)
            else:
                prim, used = UsdGeom.Xform.Define(stage, path).GetPrim(), []
            prim.SetDisplayName(node.display_name or node.name)
            prim.SetCustomDataByKey(SOURCE_KEY, source(node, used))

    for n in nodes:
        walk(n, root.GetPath(), taken_root)
    return paths


SKELETON_NAME = "Skeleton"
# customData of an adapter's Skeleton: what the file says about its joints.
SPRING_JOINTS_KEY = "hairrig:springJoints"  # token[]: joints of the file's spring bones (VRM)
HUMANOID_HEAD_KEY = "hairrig:humanoidHead"  # token: the joint the file names its head (VRM)


@dataclass
class SkinData:
    """A mesh's skinning on the file's skeleton, per point of its ``MeshData``: ``indices``
    (n, k) int into ``SkeletonData.names`` and ``weights`` (n, k) float, rows summing to 1;
    or, with ``rigid`` set (a joint index), the whole mesh riding on that joint."""

    indices: np.ndarray | None = None
    weights: np.ndarray | None = None
    rigid: int | None = None


@dataclass
class SkeletonData:
    """The file's joints, parents before children: leaf ``names`` (identifiers, unique),
    ``parents`` (j,) int (-1 for a root), ``bind`` (j, 4, 4) row-vector world transforms at the
    pose the mesh points were read in (so the rest pose skins every point where it is),
    ``rest`` (j, 4, 4) parent-local transforms; ``springs`` (joints of spring bones) and
    ``head`` (the humanoid head joint, or None)."""

    names: list[str]
    parents: np.ndarray
    bind: np.ndarray
    rest: np.ndarray
    springs: list[int] = field(default_factory=list)
    head: int | None = None
    nodes: list[int] = field(default_factory=list)  # the file's node of each joint, if any


def joint_paths(names: Sequence[str], parents: np.ndarray) -> list[str]:
    """``joints`` tokens (``hips/spine/head``) from leaf names and parent indices."""
    out: list[str] = []
    for name, p in zip(names, parents):
        out.append(name if p < 0 else f"{out[int(p)]}/{name}")
    return out


def build_skeleton(
    stage: Usd.Stage,
    root: Usd.Prim,
    skel: SkeletonData,
    skins: dict[str, SkinData],
) -> Usd.Prim:
    """Author the file's skeleton under ``root`` (retyped a SkelRoot) and bind each mesh of
    ``skins`` (prim path -> its skinning) to it; the Skeleton sits at identity, so skeleton
    space is world space and every ``geomBindTransform`` is identity (points are world)."""
    from pxr import UsdSkel

    root.SetTypeName("SkelRoot")
    name, k = SKELETON_NAME, 1
    while stage.GetPrimAtPath(root.GetPath().AppendChild(name)):
        k += 1
        name = f"{SKELETON_NAME}{k}"
    sk = UsdSkel.Skeleton.Define(stage, root.GetPath().AppendChild(name))
    paths = joint_paths(skel.names, skel.parents)
    sk.CreateJointsAttr(Vt.TokenArray(paths))
    sk.CreateBindTransformsAttr(Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(skel.bind)))
    sk.CreateRestTransformsAttr(Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(skel.rest)))
    prim = sk.GetPrim()
    if skel.springs:
        prim.SetCustomDataByKey(SPRING_JOINTS_KEY, Vt.TokenArray([paths[j] for j in skel.springs]))
    if skel.head is not None:
        prim.SetCustomDataByKey(HUMANOID_HEAD_KEY, Vt.Token(paths[skel.head]))
    if skel.nodes:
        prim.SetCustomDataByKey("hairrig:jointNodes", Vt.IntArray(list(map(int, skel.nodes))))
    for path, skin in skins.items():
        binding = UsdSkel.BindingAPI.Apply(stage.GetPrimAtPath(path))
        binding.CreateSkeletonRel().SetTargets([sk.GetPath()])
        binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1.0))
        if skin.rigid is not None:
            binding.CreateJointIndicesPrimvar(True, 1).Set(Vt.IntArray([int(skin.rigid)]))
            binding.CreateJointWeightsPrimvar(True, 1).Set(Vt.FloatArray([1.0]))
            continue
        idx = np.ascontiguousarray(skin.indices, dtype=np.int32)
        w = np.ascontiguousarray(skin.weights, dtype=np.float32)
        binding.CreateJointIndicesPrimvar(False, idx.shape[1]).Set(
            Vt.IntArray.FromNumpy(idx.ravel())
        )
        binding.CreateJointWeightsPrimvar(False, w.shape[1]).Set(Vt.FloatArray.FromNumpy(w.ravel()))
    return prim
