"""Opening a stage and choosing its hair prims; the only reader of USD geometry."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pxr import Sdf, Usd, UsdGeom

from ..errors import InputError, NoHairError
from ..limits import DEFAULT_MAX_INPUT_BYTES
from ..naming import DEFAULT_MATCH, USD_SUFFIXES, match_pattern
from ..types import Diagnostic, HairMesh
from . import guard
from .schema import has_hairrig_api, read_settings, register


@dataclass(frozen=True)
class Selection:
    prims: tuple[str, ...] = ()  # --prim PATH: exactly these (invisible or guide allowed)
    match: str = DEFAULT_MATCH
    all_meshes: bool = False


@dataclass(frozen=True)
class HairPrim:
    """A chosen hair prim: the composed path to override and its geometry in world space."""

    path: str
    mesh: HairMesh
    local_to_world: np.ndarray  # (4, 4) row-vector
    instance_root: str | None  # the instanceable ancestor to make editable, if any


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


def _names(prim: Usd.Prim) -> list[str]:
    names = [str(prim.GetPath())]
    display = prim.GetMetadata("displayName")
    if display:
        names.append(str(display))
    src = prim.GetCustomDataByKey("hairrig:source")
    if isinstance(src, dict):
        # Adapters keep the exact object name and its material names (hair is often found
        # by material: "Hair", "髪").
        if src.get("object"):
            names.append(str(src["object"]))
        names.extend(str(m) for m in src.get("materials") or ())
    return names


def _hidden(prim: Usd.Prim, time: Usd.TimeCode) -> bool:
    img = UsdGeom.Imageable(prim)
    if img.ComputeVisibility(time) == UsdGeom.Tokens.invisible:
        return True
    return img.ComputePurpose() == UsdGeom.Tokens.guide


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
    """The hair prims by the rules, in order: named prims; else HairRigAPI prims and meshes
    matching the regex (or every mesh with ``all_meshes``), leaving out invisible and guide
    prims and prims whose ``hairRig:enabled`` is false."""
    if selection.prims:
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
                    for p in Usd.PrimRange(
                        prim, Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)
                    )
                    if p.IsA(UsdGeom.Mesh)
                ]
            )
            if not found:
                raise InputError("is neither a Mesh nor above one", file=source, prim=path)
            out.extend(found)
        return list(dict.fromkeys(out))
    pattern = match_pattern(selection.match)
    chosen = []
    for prim in mesh_prims(stage):
        settings = read_settings(prim)
        if not settings.enabled or _hidden(prim, time):
            continue
        if (
            has_hairrig_api(prim)
            or selection.all_meshes
            or any(pattern.search(n) for n in _names(prim))
        ):
            chosen.append(prim)
    return chosen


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
    return HairPrim(
        path=path,
        mesh=HairMesh(
            path, world, counts, indices, read_settings(prim), str(display) if display else None
        ),
        local_to_world=xf,
        instance_root=_instance_root(prim),
    )


def read_hair(
    stage: Usd.Stage, selection: Selection, time: Usd.TimeCode, source: str
) -> list[HairPrim]:
    prims = select_hair(stage, selection, time, source)
    if not prims:
        raise NoHairError(no_hair_message(stage, selection), file=source)
    return [read_mesh(p, time, source) for p in prims]


# A head joint by its leaf name (after any "namespace:" prefix): "head", "Head", "J_Bip_C_Head",
# "mixamorig:Head", "Bip001 Head", "頭"; not "HeadTop_End", "head_end", "Head_Nub" or hair joints.
_HEAD_NAME = re.compile(r"(^|[^a-z])head$|^頭$", re.IGNORECASE)
_NOT_HEAD = re.compile(r"hair|end|top|nub|髪", re.IGNORECASE)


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
            if _HEAD_NAME.search(leaf) and not _NOT_HEAD.search(leaf):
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
