"""Shots of real characters for tests and benchmarks: a character animated the way an artist
does it, through Blender 5 (``bpy``, run in a subprocess: it bundles its own USD) or by a head
turn layered over a stage, and the rig read back through Blender's importer.

The Blender scripts live in the repository's ``tests/blender/``.
"""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt

from .data import REPO

SCRIPTS = REPO / "tests" / "blender"


def _blender(script: str, *args: str, timeout: float = 600) -> None:
    r = subprocess.run([sys.executable, str(SCRIPTS / script), *args], capture_output=True,
                       text=True, timeout=timeout, check=False)  # fmt: skip
    if r.returncode != 0:
        raise RuntimeError(f"{script} failed: {r.stderr[-2000:]}")


def blender_shot(
    model: Path, out: Path, head: str = "head", frames: int = 24, degrees: float = 35.0
) -> Path:
    """Import ``model`` into Blender, key a ``degrees`` head turn over ``frames`` frames and
    export the shot with ``bpy.ops.wm.usd_export(export_animation=True,
    export_armatures=True)``; returns ``out``."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    _blender("make_shot.py", str(model), str(out), head, str(frames), str(degrees))
    return out


def blender_import(layer: Path, out: Path, bone: str = "") -> tuple[dict, dict]:
    """Blender's importer on ``layer``, played (``tests/blender/import_shot.py``): ``(info,
    arrays)`` with ``arrays["points:<object>"]`` (frames, n, 3) world points, ``arrays["head"]``
    the head bone's deform matrices and, with ``bone`` turned 40 degrees,
    ``arrays["posed:<object>"]``."""
    _blender("import_shot.py", str(layer), str(out), bone)
    with np.load(out) as data:
        arrays = {k: data[k] for k in data.files}
    return json.loads(str(arrays.pop("info"))), arrays


def head_turn(
    stage: Usd.Stage, skeleton: str, head: int, frames: int = 24, degrees: float = 35.0
) -> Sdf.Layer:
    """A layer (anonymous) holding a SkelAnimation of the skeleton's joints as ``stage`` has
    them: rest everywhere, the joint ``head`` turning ``degrees`` about the stage's up axis
    over frames 1..``frames`` at 24 fps, bound to the skeleton."""
    skel = UsdSkel.Skeleton(stage.GetPrimAtPath(skeleton))
    joints = list(skel.GetJointsAttr().Get())
    rest = np.asarray(skel.GetRestTransformsAttr().Get(), dtype=float)
    up = Gf.Vec3d(0, 0, 1) if UsdGeom.GetStageUpAxis(stage) == "Z" else Gf.Vec3d(0, 1, 0)
    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.timeCodesPerSecond = layer.framesPerSecond = 24.0
    layer.startTimeCode, layer.endTimeCode = 1, frames
    work = Usd.Stage.Open(layer)
    UsdGeom.SetStageUpAxis(work, UsdGeom.GetStageUpAxis(stage))
    UsdGeom.SetStageMetersPerUnit(work, UsdGeom.GetStageMetersPerUnit(stage))
    anim_path = Sdf.Path(skeleton).AppendChild("HeadTurn")
    anim = UsdSkel.Animation.Define(work, anim_path)
    anim.CreateJointsAttr(Vt.TokenArray(joints))
    topo = UsdSkel.Topology(joints)
    parents = np.asarray(topo.GetParentIndices())
    world = np.asarray(UsdSkel.ConcatJointTransforms(topo, Vt.Matrix4dArray.FromNumpy(rest)))
    for f in range(1, frames + 1):
        deg = degrees * (f - 1) / max(frames - 1, 1)
        turn = np.asarray(Gf.Matrix4d().SetRotate(Gf.Rotation(up, deg)))
        local = rest.copy()
        # turn about the up axis through the head joint, in skeleton space
        pivot = np.eye(4)
        pivot[3, :3] = world[head, 3, :3]
        about = np.linalg.inv(pivot) @ turn @ pivot
        head_world = world[head] @ about
        p = parents[head]
        local[head] = head_world if p < 0 else head_world @ np.linalg.inv(world[p])
        tr, rot, sc = UsdSkel.DecomposeTransforms(Vt.Matrix4dArray.FromNumpy(local))
        anim.CreateTranslationsAttr().Set(tr, f)
        anim.CreateRotationsAttr().Set(rot, f)
        anim.CreateScalesAttr().Set(sc, f)
    over = work.OverridePrim(skeleton)
    UsdSkel.BindingAPI.Apply(over).CreateAnimationSourceRel().SetTargets([anim_path])
    del work
    return layer


def shot_over(anim: Sdf.Layer, base: Path, out: Path) -> Path:
    """Write ``anim`` (see :func:`head_turn`) at ``out``, sublayering ``base``."""
    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.TransferContent(anim)
    layer.subLayerPaths = [str(Path(base).resolve())]
    layer.Export(str(out))
    return Path(out)


@dataclass(frozen=True)
class CharacterShot:
    """A real character's shot and the same shot with the rig layered on."""

    name: str
    shot: Path  # the shot as the artist made it
    rigged: Path  # the same shot with the rig layered on
    result: object  # the hairrig_usd.RigResult
    skeleton: str  # the character's Skeleton
    head: int  # its head joint

    def stages(self) -> tuple[Usd.Stage, Usd.Stage]:
        return Usd.Stage.Open(str(self.shot)), Usd.Stage.Open(str(self.rigged))


def _head_index(stage: Usd.Stage, report: dict) -> int:
    skel = report["skeleton"]
    joints = list(UsdSkel.Skeleton(stage.GetPrimAtPath(skel["path"])).GetJointsAttr().Get())
    return joints.index(skel["head_joint"])


def seedsan_shot(model: Path, tmp: Path, **rig_options) -> CharacterShot:
    """Seed-san through Blender (:func:`blender_shot`), rigged with ``rig_options``."""
    import hairrig_usd

    shot = blender_shot(model, Path(tmp) / "seedsan.usda")
    result = hairrig_usd.rig(shot, **rig_options)
    skel = result.report["skeleton"]
    head = _head_index(Usd.Stage.Open(str(shot)), result.report) if skel["mode"] == "character" \
        else -1  # fmt: skip
    path = skel.get("path", skel.get("character", ""))
    return CharacterShot("seedsan", shot, result.output, result, path, head)


def godette_shot(model: Path, tmp: Path, **rig_options) -> CharacterShot:
    """Godette through our glTF adapter, a head turn (:func:`head_turn`) over the file's stage
    and over the rig layer (which carries the adapter's stage inside)."""
    import hairrig_adapters as ha

    import hairrig_usd

    tmp = Path(tmp)
    base = tmp / "godette.usda"
    ha.load(model).GetRootLayer().Export(str(base))
    result = hairrig_usd.rig(model, tmp / "godette.hairrig.usda", **rig_options)
    stage = Usd.Stage.Open(str(base))
    skel = result.report["skeleton"]
    path = skel.get("path", skel.get("character", ""))
    joints = list(UsdSkel.Skeleton(stage.GetPrimAtPath(path)).GetJointsAttr().Get())
    head_token = stage.GetPrimAtPath(path).GetCustomDataByKey("hairrig:humanoidHead")
    head = joints.index(str(head_token))
    anim = head_turn(stage, path, head)
    shot = shot_over(anim, base, tmp / "shot.usda")
    rigged = shot_over(anim, result.output, tmp / "shot_rigged.usda")
    return CharacterShot("godette", shot, rigged, result, path, head)


def root_rows(shot: CharacterShot, points: dict[str, np.ndarray], k: int = 4) -> dict:
    """Per hair mesh, the ``k`` vertices nearest each of its chains' root joints (skeleton
    space; ``points``: skinned points per mesh, frame 0 first)."""
    stage = Usd.Stage.Open(str(shot.rigged))
    skel = next(p for p in stage.Traverse() if p.IsA(UsdSkel.Skeleton)
                and p.GetCustomDataByKey("hairrig:hairJointsStart"))  # fmt: skip
    sk = UsdSkel.Skeleton(skel)
    joints = list(sk.GetJointsAttr().Get())
    bind = np.asarray(sk.GetBindTransformsAttr().Get())
    firsts = set(map(str, skel.GetAttribute("hairRig:springs:chains").Get()))
    out = {}
    for path, mr in zip(shot.result.prims, shot.result.rig.meshes):
        labels = {f"{c.label}_0" for c in mr.chains.chains}
        ids = [joints.index(j) for j in joints if j in firsts and j.rsplit("/", 1)[-1] in labels]
        hp = shot.result.hair_prims[path]
        mine = np.arange(points[path].shape[1]) if hp.vertices is None else hp.vertices
        d = np.linalg.norm(points[path][0][mine][:, None] - bind[ids, 3, :3][None], axis=2)
        out[path] = mine[np.unique(np.argsort(d, axis=0)[:k].ravel())]
    return out


def body_vertices(points: dict[str, np.ndarray], hair_of: dict):
    """``(key, vertex indices)`` of the vertices that are not hair in each of Blender's
    ``points:<object>`` arrays: all of a mesh without hair, the rest of a mesh with hair inside
    (``hair_of``: object name -> its hair prim's result, whose ``vertices`` None means the whole
    mesh is hair, which is left out)."""
    for key, pts in points.items():
        if not key.startswith("points:"):
            continue
        hp = hair_of.get(key[7:])
        keep = np.arange(pts.shape[1])
        if hp is not None:
            if hp.vertices is None:
                continue
            keep = np.setdiff1d(keep, hp.vertices)
        yield key, keep
