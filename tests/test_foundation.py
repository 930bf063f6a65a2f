"""End to end through USD: selection, the override layer, posing through UsdSkel, validity."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel

import hairrig_usd
from hairrig_usd.testing.pose import open_rig, pose, rigid_turn
from hairrig_usd.testing.synth import make_hair
from hairrig_usd.testing.usdstage import write_stage
from hairrig_usd.usd.validate import skel_errors, validate


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture
def ribbons(tmp_path: Path):
    hair = make_hair(("ribbon",), n_strands=5, seed=3, segments=8)
    path = write_stage(tmp_path / "ribbons.usda", hair, with_head=True)
    return hair, path


def _strand_of_chain(view, hair) -> dict[int, int]:
    """First joint index of each chain -> the synthetic strand its first joint lies in."""
    parents = view.parents
    firsts = [j for j in range(len(parents)) if parents[j] == 0]
    out = {}
    for j in firsts:
        p = view.bind_world[j, 3, :3]
        d = [np.linalg.norm(s.centerline - p, axis=1).min() for s in hair.strands]
        out[j] = int(np.argmin(d))
    return out


def test_one_chain_per_strand_and_posing_moves_only_its_strand(ribbons):
    hair, path = ribbons
    result = hairrig_usd.rig(path)
    assert result.output == path.with_name("ribbons.hairrig.usda")
    view = open_rig(result.output)
    mapping = _strand_of_chain(view, hair)
    assert sorted(mapping.values()) == list(range(len(hair.strands)))  # one chain each
    rest = view.rest_world["/Hair/hair"]
    owner = hair.vertex_strand()
    for joint, strand in mapping.items():
        s = hair.strands[strand]
        posed = pose(view, {joint: ((1.0, 0.0, 0.0), 40.0)})["/Hair/hair"]
        moved = np.linalg.norm(posed - rest, axis=1)
        others = owner != strand
        assert moved[others].max() < 1e-6 * s.length
        tip = np.argmax(np.linalg.norm(rest - s.centerline[0], axis=1) * (owner == strand))
        rigid = rigid_turn(rest[tip : tip + 1], view.bind_world[joint], (1, 0, 0), 40.0)[0]
        assert moved[tip] >= 0.9 * np.linalg.norm(rigid - rest[tip])


def test_output_is_valid_and_skins(ribbons):
    _, path = ribbons
    out = hairrig_usd.rig(path).output
    stage = Usd.Stage.Open(str(out))
    assert validate(stage) == []
    # The body mesh outside the hair is left alone and the SkelRoot is the hair's Xform.
    assert stage.GetPrimAtPath("/Hair").IsA(UsdSkel.Root)
    assert not stage.GetPrimAtPath("/Body/head").HasAPI(UsdSkel.BindingAPI)
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y


def test_input_unchanged_and_reruns_identical(ribbons):
    _, path = ribbons
    before = _sha(path)
    out = hairrig_usd.rig(path).output
    first = out.read_bytes()
    hairrig_usd.rig(path)
    assert out.read_bytes() == first
    assert _sha(path) == before
    assert sorted(p.name for p in path.parent.iterdir()) == ["ribbons.hairrig.usda", "ribbons.usda"]


def test_layer_sublayers_input_relatively_or_not_at_all(ribbons, tmp_path):
    _, path = ribbons
    sub = tmp_path / "shot"
    sub.mkdir()
    out = hairrig_usd.rig(path, sub / "rig.usda").output
    layer = Sdf.Layer.FindOrOpen(str(out))
    assert list(layer.subLayerPaths) == ["../ribbons.usda"]
    pure = hairrig_usd.rig(path, sub / "pure.usda", sublayer=False).output
    player = Sdf.Layer.FindOrOpen(str(pure))
    assert list(player.subLayerPaths) == []
    assert player.GetPrimAtPath("/Hair").specifier == Sdf.SpecifierOver
    assert player.GetPrimAtPath("/Hair/hair").specifier == Sdf.SpecifierOver
    # Stacked above the asset in a shot, the pure layer rigs it the same way.
    shot = Usd.Stage.CreateInMemory()
    shot.GetRootLayer().subLayerPaths = [str(pure), str(path)]
    assert shot.GetPrimAtPath("/Hair").IsA(UsdSkel.Root)
    assert skel_errors(shot) == []


def test_weights_sorted_normalised_bounded(ribbons):
    _, path = ribbons
    result = hairrig_usd.rig(path, params=hairrig_usd.RigParams())
    stage = Usd.Stage.Open(str(result.output))
    binding = UsdSkel.BindingAPI(stage.GetPrimAtPath("/Hair/hair"))
    k = binding.GetJointWeightsPrimvar().GetElementSize()
    assert 1 <= k <= 4
    assert binding.GetJointWeightsPrimvar().GetInterpolation() == UsdGeom.Tokens.vertex
    w = np.asarray(binding.GetJointWeightsPrimvar().Get()).reshape(-1, k)
    assert np.allclose(w.sum(axis=1), 1.0, atol=1e-6)
    assert (np.diff(w, axis=1) <= 1e-7).all()  # heaviest first


def test_rig_an_open_stage_without_writing(ribbons):
    _, path = ribbons
    stage = Usd.Stage.Open(str(path))
    result = hairrig_usd.rig(stage)
    assert result.output is None
    assert not path.with_name("ribbons.hairrig.usda").exists()
    stage.GetSessionLayer().subLayerPaths.append(result.layer.identifier)
    assert stage.GetPrimAtPath("/Hair").IsA(UsdSkel.Root)
    assert validate(stage) == []


def test_hairrig_api_selects_and_disables(tmp_path):
    hair = make_hair(("ribbon",), n_strands=3, seed=1)
    path = write_stage(tmp_path / "a.usda", hair, split=True, root="/Char/Geo",
                       strand_name="piece_{:d}")  # fmt: skip
    stage = Usd.Stage.Open(str(path))
    stage.GetPrimAtPath("/Char/Geo/piece_0").AddAppliedSchema("HairRigAPI")
    p1 = stage.GetPrimAtPath("/Char/Geo/piece_1")
    p1.AddAppliedSchema("HairRigAPI")
    p1.CreateAttribute("hairRig:enabled", Sdf.ValueTypeNames.Bool).Set(False)
    stage.GetRootLayer().Save()
    result = hairrig_usd.rig(path)
    assert result.prims == ("/Char/Geo/piece_0",)
    assert Usd.SchemaRegistry().FindAppliedAPIPrimDefinition("HairRigAPI") is not None


def test_schema_root_hint_is_used(tmp_path):
    hair = make_hair(("ribbon",), n_strands=2, seed=2)
    path = write_stage(tmp_path / "h.usda", hair)
    stage = Usd.Stage.Open(str(path))
    prim = stage.GetPrimAtPath("/Hair/hair")
    prim.AddAppliedSchema("HairRigAPI")
    prim.CreateAttribute("hairRig:rootHint", Sdf.ValueTypeNames.Point3f).Set(
        Gf.Vec3f(*map(float, hair.head_center))
    )
    stage.GetRootLayer().Save()
    result = hairrig_usd.rig(path)
    assert result.rig.root_method == "HairRigAPI rootHint"
    for chain, strand in zip(result.rig.chains, hair.strands, strict=False):
        del strand
        d0 = np.linalg.norm(chain.joints[0] - hair.head_center)
        d1 = np.linalg.norm(chain.joints[-1] - hair.head_center)
        assert d0 < d1


def test_referenced_and_instanced_hair(tmp_path):
    hair = make_hair(("ribbon",), n_strands=3, seed=4)
    asset = write_stage(tmp_path / "asset.usda", hair)
    shot = Usd.Stage.CreateNew(str(tmp_path / "shot.usda"))
    UsdGeom.Xform.Define(shot, "/World")
    for name in ("charA", "charB"):
        p = shot.DefinePrim(f"/World/{name}")
        p.GetReferences().AddReference("./asset.usda")
        p.SetInstanceable(True)
    shot.SetDefaultPrim(shot.GetPrimAtPath("/World"))
    shot.GetRootLayer().Save()
    result = hairrig_usd.rig(tmp_path / "shot.usda")
    assert set(result.prims) == {"/World/charA/hair", "/World/charB/hair"}
    stage = Usd.Stage.Open(str(result.output))
    assert not stage.GetPrimAtPath("/World/charA").IsInstance()
    assert validate(stage) == []
    del asset


def test_points_read_in_world_space(tmp_path):
    hair = make_hair(("ribbon",), n_strands=2, seed=5)
    path = write_stage(tmp_path / "m.usda", hair)
    stage = Usd.Stage.Open(str(path))
    UsdGeom.Xformable(stage.GetPrimAtPath("/Hair")).AddTranslateOp().Set(Gf.Vec3d(1, 2, 3))
    stage.GetRootLayer().Save()
    result = hairrig_usd.rig(path)
    joints = np.concatenate([c.joints for c in result.rig.chains])
    assert joints[:, 0].min() > 0.5  # moved with the Xform
    view = open_rig(result.output)
    posed = pose(view, {})["/Hair/hair"]
    assert np.allclose(posed, view.rest_world["/Hair/hair"], atol=1e-5)


def test_payload_hair_is_rigged_at_the_composed_path(tmp_path):
    hair = make_hair(("ribbon",), n_strands=2, seed=6)
    write_stage(tmp_path / "asset.usda", hair)
    shot = Usd.Stage.CreateNew(str(tmp_path / "shot.usda"))
    root = UsdGeom.Xform.Define(shot, "/World").GetPrim()
    shot.SetDefaultPrim(root)
    shot.DefinePrim("/World/char").GetPayloads().AddPayload("./asset.usda")
    shot.GetRootLayer().Save()
    result = hairrig_usd.rig(tmp_path / "shot.usda")
    assert result.prims == ("/World/char/hair",)
    stage = Usd.Stage.Open(str(result.output))
    assert stage.GetPrimAtPath("/World/char").IsA(UsdSkel.Root)
    assert validate(stage) == []


def test_invisible_and_guide_prims_skipped_unless_named(tmp_path):
    hair = make_hair(("ribbon",), n_strands=3, seed=8)
    path = write_stage(tmp_path / "v.usda", hair, split=True, strand_name="hair_{:d}")
    stage = Usd.Stage.Open(str(path))
    UsdGeom.Imageable(stage.GetPrimAtPath("/Hair/hair_0")).MakeInvisible()
    UsdGeom.Imageable(stage.GetPrimAtPath("/Hair/hair_1")).CreatePurposeAttr("guide")
    stage.GetRootLayer().Save()
    assert hairrig_usd.rig(path).prims == ("/Hair/hair_2",)
    named = hairrig_usd.rig(path, prims=["/Hair/hair_0", "/Hair/hair_1"]).prims
    assert named == ("/Hair/hair_0", "/Hair/hair_1")


def test_prim_option_takes_the_meshes_below_an_xform(tmp_path):
    hair = make_hair(("ribbon",), n_strands=2, seed=9)
    path = write_stage(tmp_path / "x.usda", hair, split=True, root="/Char/Geo",
                       strand_name="piece_{:d}")  # fmt: skip
    result = hairrig_usd.rig(path, prims=["/Char/Geo"])
    assert result.prims == ("/Char/Geo/piece_0", "/Char/Geo/piece_1")


def test_head_bone_and_notes_an_adapter_kept_are_used(tmp_path):
    hair = make_hair(("ribbon",), n_strands=3, seed=12)
    path = write_stage(tmp_path / "vrm_like.usda", hair)
    stage = Usd.Stage.Open(str(path))
    root = stage.GetDefaultPrim()
    neck = hair.head_center - np.array([0.0, 0.08, 0.0])
    root.SetCustomDataByKey("hairrig:headBone", {"name": "Head", "position": Gf.Vec3d(*neck)})
    root.SetCustomDataByKey("hairrig:diagnostics", {"uv-partial": "some faces have no st"})
    result = hairrig_usd.rig(stage)
    assert "Head (from the file)" in result.rig.root_method
    assert any(d.code == "uv-partial" for d in result.diagnostics)
    assert result.report["warnings"][0]["code"] == "uv-partial"
