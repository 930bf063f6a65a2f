"""The baked preview: a layer that sublayers the rig and adds a ``SkelAnimation`` of the head
and the springing hair, bound through ``skel:animationSource``.

The hair is found by the skeleton contract, not by joint names: a Skeleton whose customData
holds ``hairrig:hairJointsStart`` (index of the first hair joint; every joint from there on is
the rig's, chains as unbroken root-to-tip runs) and ``hairrig:headJoint`` (the joint the chains
hang from). Spring settings come from that Skeleton's ``HairRigSkeletonAPI`` arrays, matched by
each chain's first joint (defaults from the chain's shape where a chain has none). The head
follows the shot's own animation of the skeleton when it has one (``motion="shot"``, or
``"auto"``), else a built-in motion; a built-in motion named with a shot is added on top of it.
Every joint of the skeleton is in the animation: the body keeps the shot's motion (or its rest
pose), the hair joints the solver's.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pxr import Sdf, Usd, UsdGeom, UsdSkel, Vt

from ..errors import InputError
from ..preview.motions import MOTIONS, head_motion
from ..preview.solver import HairChains, Simulation, simulate, substeps_for
from ..stages.springs import chain_length, default_settings
from .schema import register

ANIMATION_NAME = "HairPreview"
DEFAULT_FPS = 24.0
DEFAULT_FRAMES = 72
CHOICES = (*MOTIONS, "shot", "auto")


@dataclass(frozen=True)
class HairSkeleton:
    """A skeleton that follows the contract, read from a stage (skeleton space, row-vector)."""

    prim: Usd.Prim
    joints: tuple[str, ...]
    parents: np.ndarray  # (j,) int
    bind: np.ndarray  # (j, 4, 4)
    head: int  # index of the head joint
    start: int  # first hair joint
    chains: HairChains
    animation: Usd.Prim | None  # the shot's SkelAnimation bound to it, if any


def _chain_runs(parents: np.ndarray, start: int, head: int, where: str) -> list[tuple[int, int]]:
    runs: list[tuple[int, int]] = []
    for j in range(start, len(parents)):
        if parents[j] == j - 1 and j > start:
            runs[-1] = (runs[-1][0], runs[-1][1] + 1)
            continue
        if parents[j] != head:
            raise InputError(
                f"hair joint {j} neither continues the chain before it nor hangs from the head "
                f"joint (skeleton contract: chains are unbroken runs from hairrig:headJoint)",
                prim=where,
            )
        runs.append((j, 1))
    return runs


def _floats(prim: Usd.Prim, name: str) -> np.ndarray | None:
    attr = prim.GetAttribute(name)
    value = attr.Get() if attr and attr.HasAuthoredValue() else None
    return None if value is None else np.asarray(value, dtype=float)


def read_hair_skeleton(stage: Usd.Stage, prim: Usd.Prim, source: str = "") -> HairSkeleton:
    """The hair of one contract Skeleton, with its spring settings and head collider."""
    where = str(prim.GetPath())
    skel = UsdSkel.Skeleton(prim)
    joints = tuple(str(j) for j in (skel.GetJointsAttr().Get() or ()))
    bind_v = skel.GetBindTransformsAttr().Get()
    if not joints or bind_v is None or len(bind_v) != len(joints):
        raise InputError("skeleton has no joints or no bind transform per joint", file=source,
                         prim=where)  # fmt: skip
    topo = UsdSkel.Topology(list(joints))
    ok, why = topo.Validate()
    if not ok:
        raise InputError(f"skeleton joints are not a valid tree: {why}", file=source, prim=where)
    parents = np.asarray(topo.GetParentIndices(), dtype=np.int64)
    bind = np.asarray(bind_v, dtype=float)
    start = prim.GetCustomDataByKey("hairrig:hairJointsStart")
    head_path = prim.GetCustomDataByKey("hairrig:headJoint")
    if not isinstance(start, int) or not 0 < start < len(joints):
        raise InputError(
            f"customData hairrig:hairJointsStart must be an index 1..{len(joints) - 1}, "
            f"got {start!r}",
            file=source,
            prim=where,
        )
    if str(head_path) not in joints:
        raise InputError(f"customData hairrig:headJoint {head_path!r} is not one of its joints",
                         file=source, prim=where)  # fmt: skip
    head = joints.index(str(head_path))
    runs = _chain_runs(parents, start, head, where)
    starts = np.array([a for a, _ in runs], dtype=np.int64)
    counts = np.array([k for _, k in runs], dtype=np.int64)
    rest = bind[start:, 3, :3]
    # The first sample of a transform (a DCC's shot authors them as samples only); metres per
    # skeleton unit: the stage's, times the scale the Skeleton sits under (a SkelRoot in cm).
    s2w = np.asarray(
        UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.EarliestTime())
    )
    scale = float(abs(np.linalg.det(s2w[:3, :3])) ** (1.0 / 3.0)) or 1.0
    mpu = float(UsdGeom.GetStageMetersPerUnit(stage)) * scale
    up_world = np.array([0.0, 0.0, 1.0] if UsdGeom.GetStageUpAxis(stage) == "Z" else [0, 1.0, 0])
    down = -(up_world @ np.linalg.inv(s2w)[:3, :3])
    down /= np.linalg.norm(down)

    # Spring settings by chain first joint; defaults from its shape where none were authored.
    names = prim.GetAttribute("hairRig:springs:chains")
    authored = list(names.Get() or []) if names and names.HasAuthoredValue() else []
    arrays = {
        key: _floats(prim, f"hairRig:springs:{key}")
        for key in ("stiffness", "damping", "gravity", "gravityDir", "radius")
    }
    row = {str(t): i for i, t in enumerate(authored)}
    values = {k: [] for k in arrays}
    for a, k in runs:
        i = row.get(joints[a])
        pts = bind[a : a + k, 3, :3]
        base = default_settings("belt", chain_length(pts), 0.0, mpu, down)
        fallback = {
            "stiffness": base.stiffness, "damping": base.damping, "gravity": base.gravity,
            "gravityDir": np.asarray(base.gravity_dir), "radius": base.radius,
        }  # fmt: skip
        for key, arr in arrays.items():
            ok = arr is not None and i is not None and i < len(arr)
            values[key].append(arr[i] if ok else fallback[key])
    center = _floats(prim, "hairRig:collider:center")
    radius = _floats(prim, "hairRig:collider:radius")
    if center is None or radius is None:
        center = bind[head, 3, :3]
        dist = np.linalg.norm(bind[starts, 3, :3] - center, axis=1)
        radius = 0.9 * float(np.percentile(dist, 10)) if len(dist) else 0.0
    gdir = np.asarray(values["gravityDir"], float).reshape(-1, 3)
    gdir /= np.maximum(np.linalg.norm(gdir, axis=1, keepdims=True), 1e-12)
    chains = HairChains(
        rest=rest,
        starts=starts - start,
        counts=counts,
        stiffness=np.asarray(values["stiffness"], float),
        damping=np.asarray(values["damping"], float),
        gravity=np.asarray(values["gravity"], float),
        gravity_dir=gdir,
        radius=np.asarray(values["radius"], float),
        collider_center=np.asarray(center, float).reshape(3),
        collider_radius=float(radius),
        meters_per_unit=mpu,
    )
    anim = None
    binding = UsdSkel.BindingAPI(prim)
    rel = binding.GetAnimationSourceRel()
    targets = rel.GetTargets() if rel else []
    if targets:
        target = stage.GetPrimAtPath(targets[0])
        if target and target.IsA(UsdSkel.Animation):
            anim = target
    return HairSkeleton(prim, joints, parents, bind, head, start, chains, anim)


def hair_skeletons(stage: Usd.Stage, source: str = "") -> list[HairSkeleton]:
    """Every Skeleton in ``stage`` that follows the contract."""
    out = []
    for prim in Usd.PrimRange.Stage(stage, Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)):
        if prim.IsA(UsdSkel.Skeleton) and prim.GetCustomDataByKey("hairrig:hairJointsStart"):
            out.append(read_hair_skeleton(stage, prim, source))
    return out


def _has_motion(anim: Usd.Prim | None) -> bool:
    if anim is None:
        return False
    a = UsdSkel.Animation(anim)
    return any(
        attr.GetNumTimeSamples() > 1
        for attr in (a.GetTranslationsAttr(), a.GetRotationsAttr(), a.GetScalesAttr())
    )


@dataclass(frozen=True)
class Timeline:
    fps: float
    frames: int
    start: float  # time code of frame 0
    codes_per_frame: float  # time codes between frames


def _timeline(stage: Usd.Stage, shot: bool, fps: float | None, frames: int | None) -> Timeline:
    tcps = float(stage.GetTimeCodesPerSecond())
    if shot:
        f = float(fps or stage.GetFramesPerSecond() or tcps)
        start, end = stage.GetStartTimeCode(), stage.GetEndTimeCode()
        per = tcps / f
        n = frames or max(int(np.floor((end - start) / per + 1e-9)) + 1, 2)
        return Timeline(f, int(n), float(start), per)
    f = float(fps or DEFAULT_FPS)
    return Timeline(f, int(frames or DEFAULT_FRAMES), 1.0, 1.0)  # one time code a frame


def simulate_skeleton(
    stage: Usd.Stage,
    hs: HairSkeleton,
    motion: str,
    timeline: Timeline,
    substeps: int | None = None,
) -> tuple[np.ndarray, np.ndarray, Simulation]:
    """Run one skeleton's hair: returns the head joint's skeleton-space transform at every frame
    ((f, 4, 4)), every joint's local transform at every frame ((f, j, 4, 4)) and the solver's
    result."""
    shot = _has_motion(hs.animation)
    follow = motion in ("shot", "auto") and shot
    if motion == "shot" and not shot:
        raise InputError("--preview shot: the skeleton has no animation to follow",
                         prim=str(hs.prim.GetPath()))  # fmt: skip
    builtin = motion if motion in MOTIONS else (None if follow else "turn")
    s = substeps_for(hs.chains, timeline.fps, substeps or 4)
    n_sub = s * (timeline.frames - 1) + 1
    sub_codes = timeline.start + np.arange(n_sub) * (timeline.codes_per_frame / s)
    seconds = np.arange(n_sub) / (timeline.fps * s)
    b_head = hs.bind[hs.head]
    cache = UsdSkel.Cache()
    root = UsdSkel.Root.Find(hs.prim)
    if root:
        cache.Populate(root, Usd.PrimDefaultPredicate)
    query = cache.GetSkelQuery(UsdSkel.Skeleton(hs.prim))
    if not query:
        raise InputError("UsdSkel cannot read the skeleton (is it under a SkelRoot?)",
                         prim=str(hs.prim.GetPath()))  # fmt: skip
    rest_local = np.asarray(UsdSkel.Skeleton(hs.prim).GetRestTransformsAttr().Get() or
                            hs.bind, dtype=float)  # fmt: skip
    if rest_local.shape != hs.bind.shape:
        rest_local = hs.bind.copy()

    def local_at(code: float) -> np.ndarray:
        if not follow:
            return rest_local
        return np.array(query.ComputeJointLocalTransforms(Usd.TimeCode(float(code))), float)

    topo = query.GetTopology()

    def skel_space(local: np.ndarray) -> np.ndarray:
        return np.asarray(UsdSkel.ConcatJointTransforms(topo, Vt.Matrix4dArray.FromNumpy(
            np.ascontiguousarray(local))), float).copy()  # fmt: skip

    # The head at every sub-step: the shot's (relative to its bind) then a built-in on top.
    delta = np.repeat(np.eye(4)[None], n_sub, axis=0)
    if follow:
        inv_b = np.linalg.inv(b_head)
        for k, code in enumerate(sub_codes):
            delta[k] = inv_b @ skel_space(local_at(code))[hs.head]
    if builtin is not None:
        up = _skel_up(stage, hs.prim)
        mpu = hs.chains.meters_per_unit
        delta = head_motion(builtin, seconds, b_head[3, :3], up, mpu) @ delta
    sim = simulate(hs.chains, delta, timeline.fps, s)

    # Every joint's local transform per frame: body from the shot (or rest), the head turned
    # by the built-in motion, hair from the solver.
    n_j = len(hs.joints)
    frames = timeline.frames
    locals_out = np.zeros((frames, n_j, 4, 4))
    heads = np.zeros((frames, 4, 4))
    hair = np.arange(hs.start, n_j)
    for f in range(frames):
        code = timeline.start + f * timeline.codes_per_frame
        local = local_at(code).copy()
        world = skel_space(local)
        head_world = b_head @ delta[f * s]
        p = hs.parents[hs.head]
        local[hs.head] = head_world if p < 0 else head_world @ np.linalg.inv(world[p])
        world = skel_space(local)  # the head's descendants follow it
        m = np.zeros((len(hair), 4, 4))
        m[:, :3, :3] = np.einsum("kij,klj->kil", hs.bind[hair, :3, :3], sim.rotations[f])
        m[:, 3, :3] = sim.positions[f]
        m[:, 3, 3] = 1.0
        world[hair] = m
        par = hs.parents[hair]
        local[hair] = np.einsum("kij,kjl->kil", m, np.linalg.inv(world[par]))
        locals_out[f] = local
        heads[f] = world[hs.head]
    return heads, locals_out, sim


def _skel_up(stage: Usd.Stage, prim: Usd.Prim) -> np.ndarray:
    up_world = np.array([0.0, 0.0, 1.0] if UsdGeom.GetStageUpAxis(stage) == "Z" else [0, 1.0, 0])
    s2w = np.asarray(
        UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.EarliestTime())
    )
    up = up_world @ np.linalg.inv(s2w)[:3, :3]
    return up / np.linalg.norm(up)


def _relative(target: str, start_dir: Path) -> str:
    rel = os.path.relpath(Path(target).resolve(), start_dir.resolve()).replace(os.sep, "/")
    return rel if rel.startswith("..") else "./" + rel


def build_preview_layer(
    rig_layer: str | Path | Sdf.Layer,
    output: Path,
    *,
    motion: str = "auto",
    fps: float | None = None,
    frames: int | None = None,
    substeps: int | None = None,
    extra_sublayers: Sequence[str | Path] = (),
    source: str = "",
    rig_path: str | Path | None = None,
) -> Sdf.Layer:
    """The preview layer (in memory) for the rig layer file ``rig_layer``, to be written at
    ``output``: sublayers it (and ``extra_sublayers`` below it, e.g. the asset under a
    ``--no-sublayer`` rig), authors one ``SkelAnimation`` per contract skeleton and binds it.

    ``rig_layer`` may instead be the rig's layer in memory over its asset
    (:func:`hairrig_usd.usd.write.composed`) with ``rig_path`` where it is going to be written:
    the same layer is made before the rig is written.
    """
    if motion not in CHOICES:
        raise InputError(f"unknown preview motion {motion!r}; choose from {', '.join(CHOICES)}")
    register()
    extras = [str(Path(p).resolve()) for p in extra_sublayers]
    if isinstance(rig_layer, Sdf.Layer):
        if rig_path is None:
            raise ValueError("an in-memory rig layer needs rig_path, where it will be written")
        subs = [str(Path(rig_path).resolve()), *extras]  # what the written preview names
        opened = [rig_layer.identifier]  # the asset is below it already
        rig_stage = Usd.Stage.Open(rig_layer)
        source = source or str(rig_path)
    else:
        subs = opened = [str(Path(rig_layer).resolve()), *extras]
        # Stage metadata is read from the root layer only: take the rig's.
        rig_stage = Usd.Stage.Open(subs[0])
        source = source or str(rig_layer)
    layer = Sdf.Layer.CreateAnonymous(".usda")
    for sub in opened:
        layer.subLayerPaths.append(sub)
    layer.timeCodesPerSecond = rig_stage.GetTimeCodesPerSecond()
    layer.framesPerSecond = rig_stage.GetFramesPerSecond()
    if rig_stage.HasAuthoredTimeCodeRange():
        layer.startTimeCode = rig_stage.GetStartTimeCode()
        layer.endTimeCode = rig_stage.GetEndTimeCode()
    if rig_stage.GetRootLayer().HasDefaultPrim():
        layer.defaultPrim = rig_stage.GetRootLayer().defaultPrim
    stage = Usd.Stage.Open(layer)
    stage.SetEditTarget(Usd.EditTarget(layer))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.GetStageUpAxis(rig_stage))
    UsdGeom.SetStageMetersPerUnit(stage, UsdGeom.GetStageMetersPerUnit(rig_stage))
    del rig_stage
    skeletons = hair_skeletons(stage, source)
    if not skeletons:
        raise InputError("no skeleton with hairrig:hairJointsStart: not a hairrig rig layer",
                         file=source)  # fmt: skip
    follow = motion in ("auto", "shot") and any(_has_motion(h.animation) for h in skeletons)
    timeline = _timeline(stage, follow, fps, frames)
    if timeline.frames < 2:
        raise InputError("a preview needs at least 2 frames")
    if not follow:
        layer.timeCodesPerSecond = timeline.fps  # our own clock: one code a frame
    layer.framesPerSecond = timeline.fps
    layer.startTimeCode = timeline.start
    layer.endTimeCode = timeline.start + (timeline.frames - 1) * timeline.codes_per_frame
    for hs in skeletons:
        _, local, _ = simulate_skeleton(stage, hs, motion, timeline, substeps)
        _author_animation(stage, hs, local, timeline)
    del stage
    layer.documentation = (
        f"Secondary-motion preview written by hairrig_usd ({motion}, {timeline.frames} frames at "
        f"{timeline.fps:g} fps); layer it over the rig it names."
    )
    where = Path(output).parent
    layer.subLayerPaths = [_relative(sub, where) for sub in subs]
    return layer


def _author_animation(
    stage: Usd.Stage, hs: HairSkeleton, local: np.ndarray, timeline: Timeline
) -> None:
    parent = hs.prim.GetPath().GetParentPath()
    path, k = parent.AppendChild(ANIMATION_NAME), 1
    while stage.GetPrimAtPath(path) and not stage.GetPrimAtPath(path).IsA(UsdSkel.Animation):
        k += 1
        path = parent.AppendChild(f"{ANIMATION_NAME}{k}")
    anim = UsdSkel.Animation.Define(stage, path)
    anim.CreateJointsAttr(Vt.TokenArray(list(hs.joints)))
    t_attr = anim.CreateTranslationsAttr()
    r_attr = anim.CreateRotationsAttr()
    s_attr = anim.CreateScalesAttr()
    for f in range(timeline.frames):
        code = Usd.TimeCode(timeline.start + f * timeline.codes_per_frame)
        m = np.where(np.abs(local[f]) < 1e-12, 0.0, local[f])
        trans, rots, scales = UsdSkel.DecomposeTransforms(
            Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(m))
        )
        t_attr.Set(trans, code)
        r_attr.Set(rots, code)
        s_attr.Set(scales, code)
    binding = UsdSkel.BindingAPI.Apply(stage.OverridePrim(hs.prim.GetPath()))
    binding.CreateAnimationSourceRel().SetTargets([path])


def default_output(rig_output: Path, input_path: Path | None = None) -> Path:
    """``<stem>.hairrig.preview.usda`` beside the rig layer (``stem`` the input's)."""
    name = (input_path or rig_output).name
    stem = name.split(".", 1)[0] if input_path is None else name[: -len(input_path.suffix)]
    if input_path is None and rig_output.name.endswith(".hairrig.usda"):
        stem = rig_output.name[: -len(".hairrig.usda")]
    return rig_output.with_name(f"{stem}.hairrig.preview.usda")
