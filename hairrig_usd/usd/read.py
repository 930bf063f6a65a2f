"""Opening a stage and choosing its hair prims; the only reader of USD geometry."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pxr import Sdf, Usd, UsdGeom

from ..choice import MeshFacts
from ..errors import InputError, NoHairError
from ..limits import DEFAULT_MAX_INPUT_BYTES
from ..naming import DEFAULT_MATCH, USD_SUFFIXES
from ..types import Diagnostic, HairMesh
from . import guard
from .character import HEAD_NAME, NOT_HEAD, Choice, SkinFacts, choose
from .schema import read_settings, register


@dataclass(frozen=True)
class Selection:
    prims: tuple[str, ...] = ()  # --prim PATH: exactly these (invisible or guide allowed)
    match: str = DEFAULT_MATCH
    all_meshes: bool = False
    head_joint: str | None = None  # --head-joint NAME


@dataclass(frozen=True)
class HairPrim:
    """A chosen hair prim: the composed path to override and its geometry in world space.

    When only some of its faces are hair, ``mesh`` holds those faces alone (its vertices the
    ones they use, ``vertices`` the original index of each) and ``faces`` marks them; ``whole``
    is then the prim as read (its other vertices keep their weights). ``skin`` is its binding
    to the character's skeleton, if it had one.
    """

    path: str
    mesh: HairMesh
    local_to_world: np.ndarray  # (4, 4) row-vector: its points to world (as ``mesh`` has them)
    instance_root: str | None  # the instanceable ancestor to make editable, if any
    faces: np.ndarray | None = None  # (m,) bool: the hair faces; None = every face
    vertices: np.ndarray | None = None  # (p,) int: original vertex of each mesh vertex
    whole: MeshFacts | None = None
    skin: SkinFacts | None = None

    @property
    def n_points(self) -> int:
        """Points of the prim itself (the mesh's, unless it holds only some faces)."""
        return self.mesh.n_points if self.whole is None else len(self.whole.points)


def open_stage(path: str | Path, max_input_bytes: int = DEFAULT_MAX_INPUT_BYTES) -> Usd.Stage:
    """Open a USD file, turning every failure into one clear line.

    Its declared sizes are checked first (:mod:`.guard`): a ``LimitError`` names the limit.
    """
    register()
    p = Path(path)
    if not p.exists():
        raise InputError("no such file", file=str(path))
    if p.is_dir():
        raise InputError("is a folder, not a USD file", file=str(path))
    if p.suffix.lower() not in USD_SUFFIXES:
        raise InputError(
            f"not a USD file (expected one of {', '.join(USD_SUFFIXES)})", file=str(path)
        )
    try:
        guard.check_usd_file(p, max_input_bytes)
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", file=str(path)) from None
    try:
        stage = Usd.Stage.Open(str(p), Usd.Stage.LoadAll)
    except Exception as exc:  # pxr raises Tf.ErrorException carrying Tf.Error records
        reason = _pxr_reason(exc, p)
        raise InputError(
            "cannot be opened as a USD stage" + (f": {reason}" if reason else ""), file=str(path)
        ) from None
    if stage is None:
        raise InputError("cannot be opened as a USD stage", file=str(path))
    return stage


_PXR_NS = re.compile(r"pxrInternal_v\w+?__pxrReserved__::")


def _pxr_reason(exc: Exception, path: Path) -> str:
    """The first parser message of a USD error, on one line and without C++ namespaces."""
    try:
        first = exc.args[0]
        text = str(getattr(first, "commentary", first))
    except Exception:  # undecodable bytes from a corrupt file end up in the message
        return ""
    text = _PXR_NS.sub("", " ".join(text.split()))
    for prefix in (str(path.resolve()) + ":", str(path) + ":"):
        text = text.removeprefix(prefix)
    return text[:200]


def _instance_root(prim: Usd.Prim) -> str | None:
    if not prim.IsInstanceProxy():
        return None
    p = prim.GetParent()
    while p and not p.IsInstance():
        p = p.GetParent()
    return str(p.GetPath()) if p else None


def mesh_prims(stage: Usd.Stage) -> list[Usd.Prim]:
    pred = Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)
    return [p for p in Usd.PrimRange.Stage(stage, pred) if p.IsA(UsdGeom.Mesh)]


def select_hair(
    stage: Usd.Stage, selection: Selection, time: Usd.TimeCode, source: str
) -> list[Usd.Prim]:
    """The meshes ``--prim`` names (a prim that is not a Mesh stands for the meshes below it),
    invisible and guide ones included; InputError for a path with no prim or no mesh."""
    del time  # named prims are taken whatever their visibility
    out = []
    for path in selection.prims:
        prim = stage.GetPrimAtPath(path) if Sdf.Path.IsValidPathString(path) else None
        if not prim:
            raise InputError("no prim at this path", file=source, prim=path)
        found = (
            [prim]
            if prim.IsA(UsdGeom.Mesh)
            else [
                p
                for p in Usd.PrimRange(prim, Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate))
                if p.IsA(UsdGeom.Mesh)
            ]
        )
        if not found:
            raise InputError("is neither a Mesh nor above one", file=source, prim=path)
        out.extend(found)
    return list(dict.fromkeys(out))


def no_hair_message(stage: Usd.Stage, selection: Selection) -> str:
    meshes = [str(p.GetPath()) for p in mesh_prims(stage)]
    seen = ", ".join(meshes[:12]) + (f", ... ({len(meshes)} in all)" if len(meshes) > 12 else "")
    return (
        "no hair prims found (rules: --prim PATH; prims with HairRigAPI; visible, non-guide "
        f"meshes whose path or name matches --match {selection.match!r}; or --all). "
        f"Mesh prims seen: {seen or 'none'}"
    )


def _array(value, dtype, name: str, source: str, prim: str) -> np.ndarray:
    """An attribute value as a numpy array, or a clear error when its type is wrong."""
    try:
        arr = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{name} has values of the wrong type", file=source, prim=prim) from None
    if name == "points" and (arr.ndim != 2 or arr.shape[1] != 3):
        raise InputError("points is not an array of 3-vectors", file=source, prim=prim)
    if name != "points" and arr.ndim != 1:
        raise InputError(f"{name} is not a flat array of integers", file=source, prim=prim)
    return arr


def read_mesh(prim: Usd.Prim, time: Usd.TimeCode, source: str) -> HairPrim:
    """Geometry of one mesh prim in world space (points through its local-to-world matrix)."""
    mesh = UsdGeom.Mesh(prim)
    path = str(prim.GetPath())
    pts = mesh.GetPointsAttr().Get(time)
    counts = mesh.GetFaceVertexCountsAttr().Get(time)
    indices = mesh.GetFaceVertexIndicesAttr().Get(time)
    if pts is None:
        raise InputError("mesh has no points", file=source, prim=path)
    pts = _array(pts, np.float64, "points", source, path).reshape(-1, 3)
    counts = _array(
        counts if counts is not None else [], np.int64, "faceVertexCounts", source, path
    )
    indices = _array(indices if indices is not None else [], np.int64, "faceVertexIndices",
                     source, path)  # fmt: skip
    xf = np.asarray(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(time), dtype=np.float64)
    with np.errstate(all="ignore"):  # non-finite points are reported by the pipeline's check
        world = pts @ xf[:3, :3] + xf[3, :3]
    display = prim.GetMetadata("displayName")
    uv = corner_st(prim, time, indices)
    return HairPrim(
        path=path,
        mesh=HairMesh(
            path, world, counts, indices, read_settings(prim), str(display) if display else None, uv
        ),
        local_to_world=xf,
        instance_root=_instance_root(prim),
    )


def read_hair(
    stage: Usd.Stage, selection: Selection, time: Usd.TimeCode, source: str
) -> list[HairPrim]:
    """The hair prims by the rules (see :func:`choose_hair`), read."""
    return choose_hair(stage, selection, time, source)[0]


def choose_hair(
    stage: Usd.Stage, selection: Selection, time: Usd.TimeCode, source: str
) -> tuple[list[HairPrim], Choice]:
    """The hair prims, in order: named prims (every face); else prims with HairRigAPI, meshes
    matching the regex (or every mesh with ``all_meshes``) and the hair the asset's materials,
    skin and shape say (:mod:`hairrig_usd.choice`), leaving out invisible and guide prims,
    prims whose ``hairRig:enabled`` is false and accessories; with the character's skeleton
    and head (:mod:`.character`). NoHairError when nothing is chosen."""
    explicit = bool(selection.prims)
    meshes = select_hair(stage, selection, time, source) if explicit else mesh_prims(stage)
    up = np.asarray(up_vector(stage), dtype=float)
    choice = choose(
        stage, meshes, explicit=explicit, all_meshes=selection.all_meshes,
        match=selection.match, head_joint=selection.head_joint, up=up, time=time,
        source=source,
    )  # fmt: skip
    if not choice.chosen:
        raise NoHairError(no_hair_message(stage, selection), file=source)
    out = []
    for r, v in choice.chosen:
        if r.broken:  # points or faces unreadable: read_mesh says why
            out.append(read_mesh(r.prim, time, source))
            continue
        out.append(_hair_prim(r, v, time))
    return out, choice


def whole_prim(hp: HairPrim) -> HairPrim:
    """``hp`` with every face of its prim (for a prim of which only some faces were hair)."""
    if hp.whole is None:
        return hp
    f = hp.whole
    mesh = HairMesh(f.path, f.points, f.face_counts, f.face_indices, hp.mesh.settings,
                    hp.mesh.display_name)  # fmt: skip
    return HairPrim(hp.path, mesh, hp.local_to_world, hp.instance_root, skin=hp.skin)


def corner_st(prim: Usd.Prim, time: Usd.TimeCode, indices: np.ndarray) -> np.ndarray | None:
    """The prim's texture coordinates per face corner ((len(indices), 2) float64): its ``st``
    primvar (else its first texCoord2f primvar), faceVarying or per vertex, indexed or not.
    None when it has none, or none that fits (another interpolation, the wrong size, values
    that are not finite): UVs are optional evidence, never a reason to fail."""
    api = UsdGeom.PrimvarsAPI(prim)
    pv = api.GetPrimvar("st")
    if not (pv and pv.HasValue()):
        tex2 = Sdf.ValueTypeNames.TexCoord2fArray
        pv = next((p for p in api.GetPrimvars() if p.GetTypeName() == tex2 and p.HasValue()), None)
    if pv is None:
        return None
    try:
        vals = np.asarray(pv.ComputeFlattened(time), dtype=np.float64)
    except Exception:  # a broken primvar (bad indices, another type) is no evidence
        return None
    if vals.ndim != 2 or vals.shape[1] != 2:
        return None
    n = len(indices)
    interp = pv.GetInterpolation()
    if interp in (UsdGeom.Tokens.vertex, UsdGeom.Tokens.varying):
        idx = np.asarray(indices, dtype=np.int64)
        if n and (idx.min() < 0 or idx.max() >= len(vals)):
            return None
        vals = vals[idx]
    elif interp != UsdGeom.Tokens.faceVarying:
        return None
    if len(vals) != n or not np.isfinite(vals).all():
        return None
    return vals


def _hair_prim(r, v, time: Usd.TimeCode) -> HairPrim:
    f = r.facts
    prim = r.prim
    display = prim.GetMetadata("displayName")
    display = str(display) if display else None
    settings = read_settings(prim)
    uv = corner_st(prim, time, f.face_indices)
    if v.faces is None:
        mesh = HairMesh(f.path, f.points, f.face_counts, f.face_indices, settings, display, uv)
        return HairPrim(f.path, mesh, r.to_world, _instance_root(prim), skin=r.skin)
    counts = np.asarray(f.face_counts, dtype=np.int64)
    corner_face = np.repeat(np.arange(len(counts)), counts)
    mine = v.faces[corner_face]
    corners = f.face_indices[mine]
    used, local = np.unique(corners, return_inverse=True)
    mesh = HairMesh(f.path, f.points[used], counts[v.faces], local.reshape(-1), settings, display,
                    None if uv is None else uv[mine])  # fmt: skip
    return HairPrim(f.path, mesh, r.to_world, _instance_root(prim), v.faces, used, f, r.skin)


def head_joint(stage: Usd.Stage) -> tuple[str, np.ndarray] | None:
    """The first head-like joint of any ``UsdSkel.Skeleton`` in ``stage`` (skipping skeletons
    this tool wrote) and its world bind position: ``(joint path, (3,) float)`` or None."""
    from pxr import UsdSkel

    time = Usd.TimeCode.Default()
    for prim in Usd.PrimRange.Stage(stage, Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)):
        if not prim.IsA(UsdSkel.Skeleton) or prim.GetCustomDataByKey("hairrig:generator"):
            continue
        skel = UsdSkel.Skeleton(prim)
        joints = [str(j) for j in (skel.GetJointsAttr().Get() or [])]
        names = list(skel.GetJointNamesAttr().Get() or []) or [j.rsplit("/", 1)[-1] for j in joints]
        bind = skel.GetBindTransformsAttr().Get()
        if not joints or bind is None or len(bind) != len(joints):
            continue
        s2w = np.asarray(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(time), dtype=float)
        for k, name in enumerate(names):
            leaf = str(name).rsplit(":", 1)[-1].rsplit("|", 1)[-1]
            if HEAD_NAME.search(leaf) and not NOT_HEAD.search(leaf):
                m = np.asarray(bind[k], dtype=float) @ s2w
                if np.isfinite(m[3, :3]).all():  # a broken bind matrix is no head to use
                    return f"{prim.GetPath()}:{joints[k]}", m[3, :3].copy()
    return None


def find_head_joint(stage: Usd.Stage) -> np.ndarray | None:
    """World bind position ((3,) float) of a head joint found by :func:`head_joint`, or None."""
    found = head_joint(stage)
    return None if found is None else found[1]


def up_vector(stage: Usd.Stage) -> tuple[float, float, float]:
    """The stage's up axis as a world vector."""
    return (0.0, 0.0, 1.0) if UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z else (0.0, 1.0, 0.0)


def meters_per_unit(stage: Usd.Stage) -> float:
    """The stage's metres per unit (USD's fallback, 0.01, when unauthored)."""
    return float(UsdGeom.GetStageMetersPerUnit(stage))


def _default_prim_data(stage: Usd.Stage, key: str):
    prim = stage.GetDefaultPrim()
    return prim.GetCustomDataByKey(key) if prim else None


def file_head_bone(stage: Usd.Stage) -> tuple[str, np.ndarray] | None:
    """The head bone an adapter found in the source file (a VRM humanoid's ``head``):
    ``(name, (3,) world position)`` from the default prim's ``hairrig:headBone``, or None."""
    bone = _default_prim_data(stage, "hairrig:headBone")
    if not isinstance(bone, dict) or bone.get("position") is None:
        return None
    pos = np.asarray(bone["position"], dtype=float).reshape(-1)
    if pos.shape != (3,) or not np.isfinite(pos).all():
        return None
    return f"{bone.get('name') or 'head'} (from the file)", pos


def source_diagnostics(stage: Usd.Stage) -> tuple[Diagnostic, ...]:
    """What an adapter noticed while reading the file (``hairrig:diagnostics``), as Diagnostics."""
    data = _default_prim_data(stage, "hairrig:diagnostics")
    if not isinstance(data, dict):
        return ()
    return tuple(Diagnostic(str(k), str(v), "warning") for k, v in sorted(data.items()))
