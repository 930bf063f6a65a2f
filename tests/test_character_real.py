"""Into real characters' shots: Seed-san (``../shared/data/characters/seedsan.fbx``) imported
into Blender 5, given a 24-frame head turn of 35 degrees and exported as UsdSkel; Godette
(``godette.vrm``) read by our glTF adapter with its skin, the same head turn layered over it.
The rig layered on, through ``UsdSkel`` and through Blender's importer: the hair's root rows
ride with the head at every frame, the body moves exactly as without the layer, and posing a
hair chain moves only its own strand.

Each shot is built once per module (Blender runs in a subprocess). Seed-san's shot needs
Blender (``bpy``): without it those tests skip, and the hand-built shots of
``test_character.py`` cover the same ground.
"""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from pxr import Usd, UsdSkel

from hairrig_usd.testing import data
from hairrig_usd.testing.pose import follow_error, open_rig, pose, skinned_over_time
from hairrig_usd.testing.shots import CharacterShot as Shot
from hairrig_usd.testing.shots import (
    blender_import,
    body_vertices,
    godette_shot,
    root_rows,
    seedsan_shot,
)

HAS_BPY = importlib.util.find_spec("bpy") is not None
FRAMES = range(1, 25)


@pytest.fixture(scope="module")
def seedsan(tmp_path_factory) -> Shot:
    if not HAS_BPY:
        pytest.skip("bpy (Blender as a module) builds Seed-san's shot; not installed")
    model = data.need(data.CHARACTERS / "seedsan.fbx")
    # --validate would fail on the textures Blender could not copy: the rig is checked below
    return seedsan_shot(model, tmp_path_factory.mktemp("seedsan"))


@pytest.fixture(scope="module")
def godette(tmp_path_factory) -> Shot:
    vrm = data.need(data.CHARACTERS / "godette.vrm")
    shot = godette_shot(vrm, tmp_path_factory.mktemp("godette"), validate=True)
    assert not shot.result.validation_errors, shot.result.validation_errors
    return shot


@pytest.fixture(params=["seedsan", "godette"])
def character(request) -> Shot:
    return request.getfixturevalue(request.param)


@pytest.mark.real
def test_the_hair_chosen_and_why(character):
    v = {x["prim"]: x for x in character.result.report["selection"]}
    chosen = {p for p, x in v.items() if x["chosen"]}
    if character.name == "seedsan":
        assert chosen == {"/root/Armature/hair/hair", "/root/Armature/hair_tail/hair_tail"}
        # the hair tie modelled into the hair mesh in the clothes' material is not a strand
        assert "'huku_bake' left out" in v["/root/Armature/hair/hair"]["reasons"][1]
        assert v["/root/Armature/hair/hair"]["hair_faces"] == 4059
    else:
        assert chosen == {"/godette/Face", "/godette/Body"}
        assert v["/godette/Face"]["hair_faces"] == 240  # the three hair balls, as cut in real/
        assert "HairBall" in v["/godette/Face"]["reasons"][0]
        assert "FrontHair" in v["/godette/Body"]["reasons"][0]
    sk = character.result.report["skeleton"]
    assert sk["mode"] == "character" and sk["joints"] > sk["joints_before"]
    assert sk["head_joint"].rsplit("/", 1)[-1] in ("head", "head_Armature")


@pytest.mark.real
def test_hair_rides_with_the_head_and_the_body_is_untouched(character):
    a, b = character.stages()
    pa, _ = skinned_over_time(a, FRAMES)
    pb, jb = skinned_over_time(b, FRAMES)
    assert set(pa) == set(pb)
    head = jb[character.skeleton][1][:, character.head]
    for mesh in pa:
        hp = character.result.hair_prims.get(mesh)
        if hp is None:
            assert np.array_equal(pa[mesh], pb[mesh]), mesh  # identical, every frame
        elif hp.vertices is not None:
            other = np.setdiff1d(np.arange(pa[mesh].shape[1]), hp.vertices)
            assert np.array_equal(pa[mesh][:, other], pb[mesh][:, other]), mesh
    for mesh, rows in root_rows(character, pb).items():
        err, disp = follow_error(pb[mesh][:, rows], head)
        assert disp[-1] > 0, mesh
        assert (err <= 0.01 * disp + 1e-6 * disp.max()).all(), (mesh, (err / np.maximum(
            disp, 1e-12)).max())  # fmt: skip
        moved = np.linalg.norm(pb[mesh][-1] - pb[mesh][0], axis=1).mean()
        assert moved > 0.2 * np.linalg.norm(pa[mesh][-1] - pa[mesh][0], axis=1).mean()


def _chain_vertices(shot: Shot, stage: Usd.Stage, mesh: str, first: int, n: int) -> np.ndarray:
    b = UsdSkel.BindingAPI(stage.GetPrimAtPath(mesh))
    k = b.GetJointIndicesPrimvar().GetElementSize()
    idx = np.asarray(b.GetJointIndicesPrimvar().Get()).reshape(-1, k)
    w = np.asarray(b.GetJointWeightsPrimvar().Get()).reshape(-1, k)
    return ((idx >= first) & (idx < first + n) & (w > 0)).any(axis=1)


def _a_chain(shot: Shot) -> tuple[str, str, int, int]:
    """The longest chain of the hair prim with most chains (strands beside it to stay still):
    (mesh, first joint token, its index, joints)."""
    stage = Usd.Stage.Open(str(shot.rigged))
    joints = list(UsdSkel.Skeleton(stage.GetPrimAtPath(shot.skeleton)).GetJointsAttr().Get())
    path, mr = max(zip(shot.result.prims, shot.result.rig.meshes),
                   key=lambda pm: len(pm[1].chains.chains))  # fmt: skip
    chain = max(mr.chains.chains, key=lambda c: c.n_joints)
    token = next(j for j in joints if j.endswith(f"/{chain.label}_0"))
    return path, token, joints.index(token), chain.n_joints


@pytest.mark.real
def test_posing_a_hair_chain_moves_only_its_strand(character):
    mesh, _, first, n = _a_chain(character)
    view = open_rig(str(character.rigged))
    assert str(view.skeleton.GetPath()) == character.skeleton
    rest = pose(view, {})
    posed = pose(view, {first: ((1.0, 0.0, 0.0), 40.0)})
    mine = _chain_vertices(character, view.stage, mesh, first, n)
    for m, p in posed.items():
        moved = np.linalg.norm(p - rest[m], axis=1)
        size = np.linalg.norm(np.ptp(rest[m], axis=0))
        if m == mesh:
            assert moved[mine].max() > 0.01 * size
            assert moved[~mine].max() < 1e-6 * size, moved[~mine].max()
        else:
            assert moved.max() < 1e-6 * size, m


# --------------------------------------------------------------------------- Blender


@pytest.fixture(scope="module")
def blender_runs(tmp_path_factory):
    """Blender's importer on each shot, with and without the rig (built once)."""
    runs: dict[str, tuple] = {}

    def get(shot: Shot):
        if shot.name not in runs:
            tmp = tmp_path_factory.mktemp(f"blender_{shot.name}")
            _, token, _, _ = _a_chain(shot)
            bone = token.rsplit("/", 1)[-1]
            plain = blender_import(shot.shot, tmp / "plain.npz")
            rigged = blender_import(shot.rigged, tmp / "rigged.npz", bone)
            runs[shot.name] = (plain, rigged)
        return runs[shot.name]

    return get


@pytest.mark.real
@pytest.mark.blender
@pytest.mark.skipif(not HAS_BPY, reason="bpy (Blender as a module) is not installed")
def test_blender_one_armature_hair_bones_below_the_head(character, blender_runs):
    (pinfo, _), (info, _) = blender_runs(character)
    assert len(info["armatures"]) == 1
    parents = info["parents"]
    new = [b for b in parents if b not in pinfo["parents"]]
    assert len(new) == len(character.result.rig.skeleton.joints) - 1
    for bone in new:
        chain = []
        while bone is not None:
            chain.append(bone)
            bone = parents[bone]
        assert info["head"] in chain
    assert all(info["modifiers"][o] for o in info["modifiers"])  # every mesh on the armature


def _objects(shot: Shot) -> dict[str, str]:
    """Blender object name of each USD mesh (the prim's name)."""
    return {p: p.rsplit("/", 1)[-1] for p in shot.result.prims}


@pytest.mark.real
@pytest.mark.blender
@pytest.mark.skipif(not HAS_BPY, reason="bpy (Blender as a module) is not installed")
def test_blender_plays_the_hair_with_the_head(character, blender_runs):
    (_, plain), (_, rigged) = blender_runs(character)
    # every vertex that is not hair moves as in the shot without the rig, to float32 rounding
    # (its weights are its own, bit for bit; Blender sums its bones in an order the skeleton's
    # joints set, which moves a few by one unit in the last place)
    hair_of = {o: character.result.hair_prims[p] for p, o in _objects(character).items()}
    compared = 0
    for key, keep in body_vertices(plain, hair_of):
        size = float(np.ptp(plain[key][0], axis=0).max())
        np.testing.assert_allclose(
            rigged[key][:, keep], plain[key][:, keep], rtol=0, atol=1e-6 * size, err_msg=key
        )
        compared += len(keep)
    assert compared > 1000
    _, b = character.stages()
    pb, _ = skinned_over_time(b, [1])
    rows = root_rows(character, pb)
    heads = rigged["head"]
    rel = np.einsum("fij,jk->fik", heads, np.linalg.inv(heads[0]))  # column vectors
    for mesh, obj in _objects(character).items():
        pts = rigged[f"points:{obj}"].astype(np.float64)
        p0 = pts[0][rows[mesh]]
        carried = np.einsum("fij,nj->fni", rel[:, :3, :3], p0) + rel[:, None, :3, 3]
        err = np.linalg.norm(pts[:, rows[mesh]] - carried, axis=2).max(axis=1)
        disp = np.linalg.norm(carried - p0[None], axis=2).max(axis=1)
        assert disp[-1] > 0
        assert (err <= 0.01 * disp + 1e-5 * disp.max()).all(), (mesh, err.max(), disp.max())
        # and the hair did not stay in the air
        moved = np.linalg.norm(pts[-1] - pts[0], axis=1).mean()
        shot_moved = np.linalg.norm(plain[f"points:{obj}"][-1] - plain[f"points:{obj}"][0],
                                    axis=1).mean()  # fmt: skip
        assert moved > 0.2 * shot_moved


@pytest.mark.real
@pytest.mark.blender
@pytest.mark.skipif(not HAS_BPY, reason="bpy (Blender as a module) is not installed")
def test_blender_posing_a_hair_bone_moves_only_its_strand(character, blender_runs):
    _, (_, rigged) = blender_runs(character)
    mesh, _, first, n = _a_chain(character)
    stage = Usd.Stage.Open(str(character.rigged))
    mine = _chain_vertices(character, stage, mesh, first, n)
    obj = _objects(character)[mesh]
    for key in rigged:
        if not key.startswith("posed:"):
            continue
        moved = np.linalg.norm(rigged[key] - rigged["points:" + key[6:]][0], axis=1)
        size = float(np.linalg.norm(np.ptp(rigged[key], axis=0)))
        if key[6:] == obj:
            assert moved[mine].max() > 0.01 * size
            assert moved[~mine].max() < 1e-5 * size, moved[~mine].max()
        else:
            assert moved.max() < 1e-5 * size, key
