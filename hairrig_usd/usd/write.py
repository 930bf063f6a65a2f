"""Writing the rig as a UsdSkel override layer over the untouched asset."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt

from ..atomic import atomic_output
from ..character import affine_inverse, extend, merge_weights, to_skeleton_space
from ..errors import InputError, OutputError, ValidationError
from ..naming import default_output as default_output  # re-exported: callers use it here
from ..types import CharacterSkeleton, Rig
from .read import HairPrim
from .schema import SKELETON_SCHEMA_NAME, register
from .validate import joint_errors

SKELETON_NAME = "HairSkeleton"

# The clock of a stage is read from its root layer only: a rig layer that becomes the root layer
# (sublayering the asset) must carry the asset's, or USD rescales the asset's time samples by the
# ratio of the two timeCodesPerSecond and the fallback range replaces the shot's.
_CLOCK = ("timeCodesPerSecond", "framesPerSecond", "startTimeCode", "endTimeCode")


def _common_ancestor(paths: Sequence[str]) -> Sdf.Path:
    common = Sdf.Path(paths[0])
    for p in paths[1:]:
        common = common.GetCommonPrefix(Sdf.Path(p))
    return common


def skel_root_path(stage: Usd.Stage, prims: Sequence[HairPrim], source: str) -> Sdf.Path:
    """The hair prims' nearest common ancestor that can be a SkelRoot.

    An existing SkelRoot at or above it is reused (nested SkelRoots are not supported); else the
    nearest ancestor that is not itself a Mesh (a mesh cannot be retyped) and not the
    pseudo-root is retyped by an ``over``.
    """
    path = _common_ancestor([p.path for p in prims])
    cursor = path
    while cursor != Sdf.Path.absoluteRootPath:
        prim = stage.GetPrimAtPath(cursor)
        if prim and prim.IsA(UsdSkel.Root):
            return cursor
        cursor = cursor.GetParentPath()
    while path != Sdf.Path.absoluteRootPath:
        prim = stage.GetPrimAtPath(path)
        if prim and not prim.IsA(UsdGeom.Gprim):
            return path
        path = path.GetParentPath()
    raise InputError(
        "hair mesh is a root prim: UsdSkel needs it under a SkelRoot; put it under an Xform",
        file=source,
        prim=prims[0].path,
    )


def _free_child(stage: Usd.Stage, parent: Sdf.Path, name: str) -> Sdf.Path:
    path, k = parent.AppendChild(name), 1
    while stage.GetPrimAtPath(path) and not stage.GetPrimAtPath(path).IsA(UsdSkel.Skeleton):
        k += 1
        path = parent.AppendChild(f"{name}{k}")
    return path


def _matrix(m: np.ndarray) -> Gf.Matrix4d:
    return Gf.Matrix4d(*[float(v) for v in np.asarray(m).ravel()])


def _rigid_inverse(m: np.ndarray) -> np.ndarray:
    """Inverse of (k, 4, 4) row-vector rigid transforms: transpose the rotation, no LAPACK
    (its last bits differ between numpy builds, and written layers must not)."""
    out = np.zeros_like(m)
    rot_t = np.swapaxes(m[:, :3, :3], 1, 2)
    out[:, :3, :3] = rot_t
    out[:, 3, :3] = -np.einsum("ki,kij->kj", m[:, 3, :3], rot_t)
    out[:, 3, 3] = 1.0
    return out


def _mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("kij,kjl->kil", a, b)


def _clean(m: np.ndarray) -> np.ndarray:
    """Round away float noise (|x| < 1e-12 becomes 0) so layers are stable across machines."""
    return np.where(np.abs(m) < 1e-12, 0.0, m)


def author_rig(
    stage: Usd.Stage,
    prims: Sequence[HairPrim],
    rig: Rig,
    source: str,
    character: CharacterSkeleton | None = None,
    time: Usd.TimeCode | None = None,
) -> Sdf.Path:
    """Author the SkelRoot, Skeleton and bindings into ``stage``'s current edit target: a
    ``HairSkeleton`` of the rig's own, or, with ``character``, the rig's chains appended to the
    character's Skeleton under its head joint (:func:`author_into_character`). ``time``: when
    the hair was read (transforms are taken then; default: the default time).

    The joint tokens are checked first (:func:`~hairrig_usd.usd.validate.joint_errors`): a rig
    whose joints would not parse as paths is refused before anything is authored.
    """
    time = Usd.TimeCode.Default() if time is None else time
    if character is not None:
        return author_into_character(stage, prims, rig, character, source, time)
    _refuse_bad_joints(rig.skeleton.joints, 0, source)
    _deinstance(stage, prims)
    root_path = skel_root_path(stage, prims, source)
    root_prim = stage.GetPrimAtPath(root_path)
    if not root_prim.IsA(UsdSkel.Root):
        stage.OverridePrim(root_path).SetTypeName("SkelRoot")
    skel_path = _free_child(stage, root_path, SKELETON_NAME)
    skel = UsdSkel.Skeleton.Define(stage, skel_path)
    skel.GetPrim().SetCustomDataByKey("hairrig:generator", "hairrig_usd")
    skel.GetPrim().SetCustomDataByKey("hairrig:rootMethod", rig.root_method)
    skel.GetPrim().SetCustomDataByKey("hairrig:headCenter", Gf.Vec3d(*map(float, rig.head_center)))

    sk = rig.skeleton
    skel_to_world = np.asarray(UsdGeom.Xformable(skel.GetPrim()).ComputeLocalToWorldTransform(time))
    world_to_skel = np.linalg.inv(skel_to_world)
    # Row vectors: world -> skeleton space on the right (frames kept orthonormal when the
    # skeleton sits under a scaled transform).
    if _rigid(world_to_skel):
        bind = _clean(np.einsum("kij,jl->kil", sk.bind, world_to_skel))
    else:
        bind = _clean(to_skeleton_space(sk.bind, skel_to_world))
    parents = sk.parents
    rest = bind.copy()
    has_parent = parents >= 0
    rest[has_parent] = _mul(bind[has_parent], _rigid_inverse(bind[parents[has_parent]]))
    rest = _clean(rest)
    skel.CreateJointsAttr(Vt.TokenArray(list(sk.joints)))
    skel.CreateJointNamesAttr(Vt.TokenArray(list(sk.names)))
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(bind)))
    skel.CreateRestTransformsAttr(Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(rest)))

    _author_contract(skel, rig, world_to_skel, list(sk.joints), sk.joints[0], 1)

    for hp, mr in zip(prims, rig.meshes):
        if hp.skin is not None and hp.faces is not None:
            raise InputError(
                "only some of its faces are hair and the others are skinned to "
                f"{hp.skin.skeleton}: they cannot keep their weights on a skeleton of the "
                "rig's own (rig into the character's skeleton, without --own-skeleton)",
                file=source, prim=hp.path,
            )  # fmt: skip
        idx, w = _mesh_weights(hp, mr.weights.indices, mr.weights.weights, 0)
        _bind(stage, hp, skel_path, idx, w, _matrix(hp.local_to_world @ world_to_skel))
    return skel_path


def _refuse_bad_joints(joints: Sequence[str], first: int, source: str) -> None:
    bad = joint_errors(joints, first)
    if bad:
        raise ValidationError(
            f"refusing to write a skeleton DCCs cannot read: {bad[0]}"
            + (f" (and {len(bad) - 1} more)" if len(bad) > 1 else ""),
            file=source,
        )


def _deinstance(stage: Usd.Stage, prims: Sequence[HairPrim]) -> None:
    for root in sorted({p.instance_root for p in prims if p.instance_root}):
        # Instance proxies cannot take opinions; de-instancing at the composed path can.
        stage.OverridePrim(root).SetInstanceable(False)


def _rigid(m: np.ndarray) -> bool:
    r = np.asarray(m)[:3, :3]
    return bool(np.abs(r @ r.T - np.eye(3)).max() < 1e-9)


def _mesh_weights(
    hp: HairPrim, indices: np.ndarray, weights: np.ndarray, anchor: int
) -> tuple[np.ndarray, np.ndarray]:
    """The prim's weights per original vertex from the rig's (already in the skeleton's joint
    order): all of them, or, when only some faces are hair, merged with the prim's own skin
    (or, unskinned, every other vertex riding on ``anchor``) by
    :func:`~hairrig_usd.character.merge_weights`."""
    if hp.faces is None:
        return indices, weights
    whole = hp.whole
    n = len(whole.points)
    if hp.skin is not None:
        old_i, old_w = hp.skin.skin.indices, hp.skin.skin.weights
    else:
        old_i, old_w = np.full((n, 1), anchor, np.int64), np.ones((n, 1), np.float32)
    return merge_weights(indices, weights, hp.vertices, hp.faces, whole.face_counts,
                         whole.face_indices, whole.points, old_i, old_w)  # fmt: skip


def _bind(
    stage: Usd.Stage,
    hp: HairPrim,
    skel_path: Sdf.Path,
    indices: np.ndarray,
    weights: np.ndarray,
    geom_bind: Gf.Matrix4d | None,
) -> None:
    """Bind one prim: skeleton, per-vertex joint indices and weights, geomBindTransform (None:
    keep the prim's own)."""
    prim = stage.OverridePrim(hp.path)
    binding = UsdSkel.BindingAPI.Apply(prim)
    binding.CreateSkeletonRel().SetTargets([skel_path])
    joints_attr = prim.GetAttribute("skel:joints")
    if joints_attr and joints_attr.HasAuthoredValue():
        joints_attr.Block()  # our indices address the whole skeleton, not a subset
    k = indices.shape[1]
    binding.CreateJointIndicesPrimvar(False, k).Set(
        Vt.IntArray.FromNumpy(np.ascontiguousarray(indices.ravel(), dtype=np.int32))
    )
    binding.CreateJointWeightsPrimvar(False, k).Set(
        Vt.FloatArray.FromNumpy(np.ascontiguousarray(weights.ravel(), dtype=np.float32))
    )
    if geom_bind is not None:
        binding.CreateGeomBindTransformAttr(geom_bind)


def author_into_character(
    stage: Usd.Stage,
    prims: Sequence[HairPrim],
    rig: Rig,
    character: CharacterSkeleton,
    source: str,
    time: Usd.TimeCode,
) -> Sdf.Path:
    """Append the rig's chains to the character's Skeleton under its head joint and bind the
    hair to it (:mod:`hairrig_usd.character`): the character's joints keep their order, tokens,
    bind and rest transforms (``restTransforms`` derived from the binds only where the stage has
    none), ``jointNames`` and Blender's ``primvars:blender:bone_lengths`` are extended, what the
    rig's ``hair_root`` carries rides on the head joint, and every other prim is untouched."""
    ext = extend(character, rig.skeleton)
    _refuse_bad_joints(ext.joints, ext.start, source)
    _deinstance(stage, prims)
    skel_path = Sdf.Path(character.path)
    prim = stage.OverridePrim(skel_path)
    skel = UsdSkel.Skeleton(prim)
    bind = ext.bind.copy()
    bind[ext.start :] = _clean(bind[ext.start :])
    rest = ext.rest.copy()
    rest[ext.start :] = _clean(rest[ext.start :])
    skel.CreateJointsAttr(Vt.TokenArray(list(ext.joints)))
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(bind)))
    skel.CreateRestTransformsAttr(Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(rest)))
    new_leaves = [j.rsplit("/", 1)[-1] for j in ext.joints[ext.start :]]
    if character.joint_names is not None:
        skel.CreateJointNamesAttr(Vt.TokenArray(list(character.joint_names) + new_leaves))
    _extend_bone_lengths(prim, ext, character)
    prim.SetCustomDataByKey("hairrig:extendedBy", "hairrig_usd")
    prim.SetCustomDataByKey("hairrig:rootMethod", rig.root_method)
    prim.SetCustomDataByKey("hairrig:headCenter", Gf.Vec3d(*map(float, rig.head_center)))
    prim.SetCustomDataByKey("hairrig:headJointFoundBy", character.head_method)
    world_to_skel = affine_inverse(character.skel_to_world)
    _author_contract(skel, rig, world_to_skel, list(ext.joints), ext.head_path, ext.start)

    for hp, mr in zip(prims, rig.meshes):
        w = mr.weights
        idx = ext.joint_of[w.indices]
        idx, wts = _mesh_weights(hp, idx, w.weights, ext.head)
        keep = hp.skin is not None  # a skinned prim keeps its geomBindTransform (its points)
        geom = None if keep else _matrix(hp.local_to_world @ world_to_skel)
        _bind(stage, hp, skel_path, idx, wts, geom)
    return skel_path


def _extend_bone_lengths(prim: Usd.Prim, ext, character: CharacterSkeleton) -> None:
    """Blender's USD export writes one bone length per joint (``primvars:blender:bone_lengths``)
    and its importer reads them back: give the appended joints theirs (to the child joint; an
    end joint the length of the bone before it)."""
    attr = prim.GetAttribute("primvars:blender:bone_lengths")
    value = attr.Get() if attr and attr.HasAuthoredValue() else None
    if value is None or len(value) != len(character.joints):
        return
    pos = ext.bind[:, 3, :3]
    joints = ext.joints
    parent_of = {j: "/".join(j.split("/")[:-1]) for j in joints[ext.start :]}
    index = {j: k for k, j in enumerate(joints)}
    lengths = np.zeros(len(joints) - ext.start, dtype=np.float32)
    child = {}
    for j in joints[ext.start :]:
        child.setdefault(parent_of[j], j)
    for k, j in enumerate(joints[ext.start :]):
        c = child.get(j)
        if c is not None:
            lengths[k] = np.linalg.norm(pos[index[c]] - pos[index[j]])
        else:
            lengths[k] = np.linalg.norm(pos[index[j]] - pos[index[parent_of[j]]])
    attr.Set(Vt.FloatArray(list(map(float, value)) + [float(x) for x in lengths]))


def _author_contract(
    skel: UsdSkel.Skeleton,
    rig: Rig,
    world_to_skel: np.ndarray,
    joints: Sequence[str],
    head: str,
    start: int,
) -> None:
    """Which joints are the rig's (customData ``hairrig:headJoint``: ``head``, the joint the
    chains hang from; ``hairrig:hairJointsStart``: ``start``, the first of the rig's
    ``joints``) and the spring settings per chain with the head collider
    (``HairRigSkeletonAPI``), so a preview or an exporter finds the hair by this contract, not
    by joint names."""
    prim = skel.GetPrim()
    prim.SetCustomDataByKey("hairrig:headJoint", Vt.Token(head))
    prim.SetCustomDataByKey("hairrig:hairJointsStart", int(start))
    springs = rig.springs
    if springs is None:
        return
    prim.AddAppliedSchema(SKELETON_SCHEMA_NAME)
    firsts, k = [], start
    for c in rig.chains:
        firsts.append(joints[k])
        k += c.n_joints
    rot = world_to_skel[:3, :3]
    settings = springs.chains
    gdir = np.array([s.gravity_dir for s in settings], float).reshape(-1, 3) @ rot
    gdir /= np.maximum(np.linalg.norm(gdir, axis=1, keepdims=True), 1e-12)
    uniform = Sdf.VariabilityUniform
    names = Sdf.ValueTypeNames

    def attr(name: str, type_name, value) -> None:
        prim.CreateAttribute(name, type_name, False, uniform).Set(value)

    def floats(values) -> Vt.FloatArray:
        return Vt.FloatArray.FromNumpy(np.asarray(values, dtype=np.float32))

    attr("hairRig:springs:chains", names.TokenArray, Vt.TokenArray(firsts))
    attr("hairRig:springs:stiffness", names.FloatArray, floats([s.stiffness for s in settings]))
    attr("hairRig:springs:damping", names.FloatArray, floats([s.damping for s in settings]))
    attr("hairRig:springs:gravity", names.FloatArray, floats([s.gravity for s in settings]))
    attr(
        "hairRig:springs:gravityDir",
        names.Vector3fArray,
        Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(_clean(gdir), dtype=np.float32)),
    )
    # Lengths in skeleton units (a character's skeleton may sit under a scaled SkelRoot).
    unit = 1.0 if _rigid(world_to_skel) else float(abs(np.linalg.det(rot)) ** (1.0 / 3.0))
    attr("hairRig:springs:radius", names.FloatArray, floats([s.radius * unit for s in settings]))
    center = _clean(springs.collider_center @ rot + world_to_skel[3, :3])
    attr("hairRig:collider:center", names.Point3f, Gf.Vec3f(*map(float, center)))
    attr("hairRig:collider:radius", names.Float, float(springs.collider_radius * unit))


def _relative(target: Path, start_dir: Path) -> str:
    rel = os.path.relpath(target.resolve(), start_dir.resolve())
    return rel.replace(os.sep, "/") if rel.startswith("..") else "./" + rel.replace(os.sep, "/")


def build_layer(
    source_stage: Usd.Stage,
    prims: Sequence[HairPrim],
    rig: Rig,
    *,
    output: Path | None,
    sublayer: bool = True,
    source: str = "",
    custom: dict | None = None,
    character: CharacterSkeleton | None = None,
    time: Usd.TimeCode | None = None,
) -> Sdf.Layer:
    """The override layer, in memory: sublayers the input (relative to ``output``) unless
    ``sublayer`` is false; an input with no file (an adapter's stage) is carried inside.
    ``custom`` goes into the layer's customLayerData (what the rig was made from)."""
    src_layer = source_stage.GetRootLayer()
    layer = Sdf.Layer.CreateAnonymous(".usda")
    in_file = not src_layer.anonymous and bool(src_layer.realPath)
    if in_file:
        layer.subLayerPaths.append(src_layer.identifier)
    else:
        layer.TransferContent(src_layer)
    register()
    work = Usd.Stage.Open(layer)
    work.SetEditTarget(Usd.EditTarget(layer))
    UsdGeom.SetStageUpAxis(work, UsdGeom.GetStageUpAxis(source_stage))
    UsdGeom.SetStageMetersPerUnit(work, UsdGeom.GetStageMetersPerUnit(source_stage))
    copy_clock(src_layer, layer)
    if src_layer.HasDefaultPrim():
        layer.defaultPrim = src_layer.defaultPrim
    author_rig(work, prims, rig, source, character, time)
    del work  # recomposing on the relative sublayer below would warn from an anonymous layer
    layer.documentation = "Hair rig written by hairrig_usd; layer it over the asset it names."
    if custom:
        data = dict(layer.customLayerData)  # an adapter's stage may have carried some in
        data.update(custom)
        layer.customLayerData = data
    if in_file:
        del layer.subLayerPaths[0]
        if sublayer:
            where = output.parent if output is not None else Path(src_layer.realPath).parent
            layer.subLayerPaths.append(_relative(Path(src_layer.realPath), where))
    return layer


def composed(layer: Sdf.Layer, source_stage: Usd.Stage | str | None) -> Usd.Stage:
    """A stage of ``layer`` over the asset it was built on, in memory: what a shot sees once
    the layer is written (also for ``sublayer=False``, whose layer alone holds only overs).
    ``source_stage``: the asset's stage, or :func:`asset_file` of it."""
    if isinstance(source_stage, Usd.Stage):
        source_stage = asset_file(source_stage)
    check = Sdf.Layer.CreateAnonymous(".usda")
    check.TransferContent(layer)
    if source_stage:
        check.subLayerPaths = [source_stage]
    register()
    return Usd.Stage.Open(check)


def asset_file(source_stage: Usd.Stage) -> str | None:
    """The identifier of the asset's root layer when it is a file (what a rig layer sublayers);
    None for a stage made in memory (an adapter's), which the rig layer carries inside."""
    src = source_stage.GetRootLayer()
    return src.identifier if not src.anonymous and src.realPath else None


def copy_clock(src: Sdf.Layer, dst: Sdf.Layer) -> None:
    """Copy the time metadata ``src`` authors (timeCodesPerSecond, framesPerSecond, start and
    end time code) onto ``dst``; what ``src`` leaves to the fallback stays unauthored."""
    for key in _CLOCK:
        if getattr(src, f"Has{key[0].upper()}{key[1:]}")():
            setattr(dst, key, getattr(src, key))


def check_output(output: Path, inputs: Sequence[Path]) -> None:
    out = output.resolve()
    for p in inputs:
        if p.exists() and out == p.resolve():
            raise OutputError("refusing to write over the input", file=str(output))
    if output.suffix.lower() not in (".usda", ".usd", ".usdc"):
        raise OutputError("output must end in .usda, .usdc or .usd", file=str(output))
    parent = out.parent
    if not parent.is_dir():
        raise OutputError("folder does not exist", file=str(parent))
    if not os.access(parent, os.W_OK):
        raise OutputError("folder is not writable", file=str(parent))


def export_atomically(layer: Sdf.Layer, output: Path) -> None:
    """Write the layer so a killed run leaves the old file or none (see ``atomic``)."""
    with atomic_output(output, "the layer") as tmp:
        try:
            ok = layer.Export(str(tmp))
        except Exception as exc:  # Tf.ErrorException: permission denied, disk full, ...
            reason = _first_error(exc)
            raise OutputError(f"cannot write the layer: {reason}", file=str(output)) from None
        if not ok:
            raise OutputError("USD could not write the layer", file=str(output))


def _first_error(exc: Exception) -> str:
    try:
        first = exc.args[0]
        text = str(getattr(first, "commentary", first))
    except Exception:
        return "unknown error"
    return " ".join(text.split())[:200]
