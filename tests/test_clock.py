"""Layering a rig never changes what the rest of the shot does: the shot's clock stays its own.

The rig layer becomes the stage's root layer when it sublayers the asset, and a stage reads
``timeCodesPerSecond`` (and the frame range) from its root layer only: a layer that authored
none would run the asset's 30 fps animation at the fallback 24 (frame 12 showing the input's
frame 15) unless it carries the asset's time metadata.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt

import hairrig_usd
from hairrig_usd.testing.synth import make_hair
from hairrig_usd.testing.usdstage import _mesh

FRAMES = (1.0, 6.0, 12.0, 12.5, 18.0, 24.0)


def _animated_asset(path: Path) -> Path:
    """A 30 fps shot: a skinned body whose spine turns over frames 1-24, an animated prop, and
    hair under the same SkelRoot."""
    stage = Usd.Stage.CreateNew(str(path))
    stage.SetTimeCodesPerSecond(30)
    stage.SetFramesPerSecond(30)
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(24)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    root = UsdSkel.Root.Define(stage, "/Char")
    stage.SetDefaultPrim(root.GetPrim())

    joints = ["root", "root/spine"]
    skel = UsdSkel.Skeleton.Define(stage, "/Char/Rig")
    skel.CreateJointsAttr(joints)
    bind = [Gf.Matrix4d(1), Gf.Matrix4d(1).SetTranslate(Gf.Vec3d(0, 1, 0))]
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray(bind))
    skel.CreateRestTransformsAttr(Vt.Matrix4dArray([bind[0], bind[1]]))
    anim = UsdSkel.Animation.Define(stage, "/Char/Rig/Walk")
    anim.CreateJointsAttr(joints)
    tr, rot, sc = anim.CreateTranslationsAttr(), anim.CreateRotationsAttr(), anim.CreateScalesAttr()
    for f in range(1, 25):
        tr.Set(Vt.Vec3fArray([Gf.Vec3f(0, 0, 0), Gf.Vec3f(0, 1, 0)]), f)
        q = Gf.Rotation(Gf.Vec3d(0, 0, 1), 4.0 * f).GetQuat()
        rot.Set(Vt.QuatfArray([Gf.Quatf(1), Gf.Quatf(q)]), f)
        sc.Set(Vt.Vec3hArray([Gf.Vec3h(1, 1, 1)] * 2), f)
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])

    # A body column from y = 0 to 2: its top half follows the spine.
    ys = np.linspace(0.0, 2.0, 9)
    pts = np.array([[x, y, z] for y in ys for x, z in ((-0.1, -0.1), (0.1, -0.1), (0.1, 0.1),
                                                       (-0.1, 0.1))])  # fmt: skip
    quads = [[4 * r + k, 4 * r + (k + 1) % 4, 4 * r + 4 + (k + 1) % 4, 4 * r + 4 + k]
             for r in range(len(ys) - 1) for k in range(4)]  # fmt: skip
    body = _mesh(stage, "/Char/Body", pts, [4] * len(quads), np.ravel(quads))
    binding = UsdSkel.BindingAPI.Apply(body.GetPrim())
    binding.CreateSkeletonRel().SetTargets([skel.GetPath()])
    binding.CreateJointIndicesPrimvar(False, 1).Set(Vt.IntArray([int(y > 1.0) for y in pts[:, 1]]))
    binding.CreateJointWeightsPrimvar(False, 1).Set(Vt.FloatArray([1.0] * len(pts)))
    binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1))

    prop = UsdGeom.Xform.Define(stage, "/Char/Prop")
    op = prop.AddTranslateOp()
    for f in range(1, 25):
        op.Set(Gf.Vec3d(0.1 * f, 0, 0), f)

    hair = make_hair(("ribbon", "tube"), n_strands=4, seed=2)
    UsdGeom.Xform.Define(stage, "/Char/Hair")
    _mesh(stage, "/Char/Hair/hair", hair.points, hair.face_counts, hair.face_indices)
    stage.GetRootLayer().Save()
    return path


def _body(stage: Usd.Stage, t: float) -> np.ndarray:
    cache = UsdSkel.Cache()
    cache.Populate(UsdSkel.Root(stage.GetPrimAtPath("/Char")), Usd.PrimDefaultPredicate)
    skel = cache.GetSkelQuery(UsdSkel.Skeleton(stage.GetPrimAtPath("/Char/Rig")))
    body = stage.GetPrimAtPath("/Char/Body")
    query = cache.GetSkinningQuery(body)
    pts = Vt.Vec3fArray(UsdGeom.Mesh(body).GetPointsAttr().Get(t))
    assert query.ComputeSkinnedPoints(skel.ComputeSkinningTransforms(t), pts, t)
    return np.asarray(pts, dtype=float)


def _prop(stage: Usd.Stage, t: float) -> np.ndarray:
    xf = UsdGeom.Xformable(stage.GetPrimAtPath("/Char/Prop")).ComputeLocalToWorldTransform(t)
    return np.asarray(xf)


@pytest.fixture
def asset(tmp_path):
    return _animated_asset(tmp_path / "shot_char.usda")


def test_the_body_moves_between_frames(asset):
    """The check below can fail: the animation really moves the body."""
    stage = Usd.Stage.Open(str(asset))
    assert np.abs(_body(stage, 12.0) - _body(stage, 15.0)).max() > 0.05


def test_layer_carries_the_asset_clock(asset):
    result = hairrig_usd.rig(asset)
    layer = Sdf.Layer.FindOrOpen(str(result.output))
    assert layer.timeCodesPerSecond == 30 and layer.framesPerSecond == 30
    assert (layer.startTimeCode, layer.endTimeCode) == (1, 24)
    rigged = Usd.Stage.Open(str(result.output))
    alone = Usd.Stage.Open(str(asset))
    assert rigged.GetTimeCodesPerSecond() == alone.GetTimeCodesPerSecond() == 30
    assert (rigged.GetStartTimeCode(), rigged.GetEndTimeCode()) == (1, 24)
    for t in FRAMES:
        assert np.array_equal(_body(rigged, t), _body(alone, t)), t
        assert np.array_equal(_prop(rigged, t), _prop(alone, t)), t


def test_unauthored_clock_stays_unauthored(tmp_path):
    hair = make_hair(("ribbon",), n_strands=2, seed=1)
    stage = Usd.Stage.CreateNew(str(tmp_path / "a.usda"))
    UsdGeom.Xform.Define(stage, "/Hair")
    _mesh(stage, "/Hair/hair", hair.points, hair.face_counts, hair.face_indices)
    stage.GetRootLayer().Save()
    result = hairrig_usd.rig(tmp_path / "a.usda")
    layer = Sdf.Layer.FindOrOpen(str(result.output))
    assert not layer.HasTimeCodesPerSecond() and not layer.HasStartTimeCode()


def test_no_sublayer_leaves_the_shot_clock_to_the_shot(asset, tmp_path):
    """A shot at 24 fps composing the 30 fps asset: with the pure override layer stacked above
    the asset, every animated prim evaluates as without it, on the shot's own clock."""
    rig = tmp_path / "rigs" / "char.hairrig.usda"
    rig.parent.mkdir()
    hairrig_usd.rig(asset, rig, sublayer=False)

    def shot(name: str, layers: list[str]) -> Usd.Stage:
        layer = Sdf.Layer.CreateNew(str(tmp_path / name))
        layer.timeCodesPerSecond = 24
        layer.framesPerSecond = 24
        layer.startTimeCode, layer.endTimeCode = 101, 148
        layer.subLayerPaths = layers
        layer.Save()
        return Usd.Stage.Open(str(tmp_path / name))

    with_rig = shot("shot.usda", ["./rigs/char.hairrig.usda", "./shot_char.usda"])
    without = shot("shot_plain.usda", ["./shot_char.usda"])
    assert with_rig.GetTimeCodesPerSecond() == without.GetTimeCodesPerSecond() == 24
    assert (with_rig.GetStartTimeCode(), with_rig.GetEndTimeCode()) == (101, 148)
    assert with_rig.GetPrimAtPath("/Char/HairSkeleton").IsA(UsdSkel.Skeleton)
    for t in (1.0, 9.6, 14.4, 19.2, 30.0):  # the asset's frames 1-24 on a 24 fps clock
        assert np.array_equal(_body(with_rig, t), _body(without, t)), t
        assert np.array_equal(_prop(with_rig, t), _prop(without, t)), t
