"""The baked preview, judged through UsdSkel: every check reads the written preview layer back,
composes the animation with UsdSkel and looks at the joints and the skinned points."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd, UsdSkel

import hairrig_usd
from hairrig_usd.cli import main
from hairrig_usd.preview.motions import head_motion
from hairrig_usd.preview.solver import simulate, substeps_for
from hairrig_usd.testing.character import HEAD_CENTER, HEAD_RADIUS, write_character
from hairrig_usd.testing.pose import animated, open_rig
from hairrig_usd.testing.synth import make_hair
from hairrig_usd.testing.usdstage import write_stage
from hairrig_usd.usd.preview import hair_skeletons


@pytest.fixture(scope="module")
def rigged(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("preview")
    hair = make_hair(("ribbon", "card", "tube"), n_strands=6, seed=11)
    src = write_stage(tmp / "char.usda", hair)
    result = hairrig_usd.rig(src)
    return tmp, hair, result


def _preview(rigged, motion: str, frames: int = 48, name: str | None = None, **kw) -> Path:
    tmp, _, result = rigged
    out = tmp / (name or f"{motion}.preview.usda")
    return hairrig_usd.api.preview(result.output, out, motion=motion, frames=frames, **kw)


def _joints(path: Path, frames: int) -> tuple[np.ndarray, np.ndarray, Usd.Stage]:
    stage = Usd.Stage.Open(str(path))
    joints, _ = animated(stage, range(1, frames + 1))
    (xyz,) = joints.values()
    skel = next(p for p in stage.Traverse() if p.IsA(UsdSkel.Skeleton))
    topo = UsdSkel.Topology(list(UsdSkel.Skeleton(skel).GetJointsAttr().Get()))
    return xyz, np.asarray(topo.GetParentIndices()), stage


def _carried(stage: Usd.Stage, xyz: np.ndarray, motion: str, frames: int) -> np.ndarray:
    """Where each joint would be if the hair were rigid on the head: the rest pose moved by the
    built-in motion (what the preview's head joint does)."""
    (hs,) = hair_skeletons(stage)
    t = np.arange(frames) / 24.0
    m = head_motion(motion, t, hs.bind[hs.head, 3, :3], np.array([0.0, 1.0, 0.0]))
    rest = hs.bind[:, 3, :3]
    return np.einsum("nj,fjk->fnk", rest, m[:, :3, :3]) + m[:, None, 3, :3]


def test_head_still_stays_at_rest(rigged):
    _, _, result = rigged
    path = _preview(rigged, "still", frames=24)
    stage = Usd.Stage.Open(str(path))
    rest = open_rig(result.output).rest_world
    _, points = animated(stage, range(1, 25))
    assert points
    for mesh, p in points.items():
        assert np.abs(p - rest[mesh]).max() < 1e-6, mesh


def test_preview_is_bound_and_timed(rigged):
    path = _preview(rigged, "nod", frames=30, fps=30.0)
    stage = Usd.Stage.Open(str(path))
    layer = stage.GetRootLayer()
    assert layer.subLayerPaths[0] == "./char.hairrig.usda"
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (1, 30)
    assert stage.GetFramesPerSecond() == 30
    skel = next(p for p in stage.Traverse() if p.IsA(UsdSkel.Skeleton))
    src = UsdSkel.BindingAPI(skel).GetAnimationSourceRel().GetTargets()
    anim = UsdSkel.Animation(stage.GetPrimAtPath(src[0]))
    assert list(anim.GetJointsAttr().Get()) == list(UsdSkel.Skeleton(skel).GetJointsAttr().Get())
    assert anim.GetRotationsAttr().GetNumTimeSamples() == 30


def test_swing_decays_after_the_turn_stops(rigged):
    frames = 96
    xyz, _, stage = _joints(_preview(rigged, "turn", frames=frames), frames)
    dev = np.linalg.norm(xyz - _carried(stage, xyz, "turn", frames), axis=2).max(axis=1)
    # the turn ends at 0.6 s (frame 15): swing just after, and two and a half seconds later
    early, late = dev[15:40].max(), dev[-24:].max()
    assert early > 0.01  # it did swing (metres)
    assert late < 0.25 * early, (early, late)


def test_bone_lengths_kept(rigged):
    frames = 48
    xyz, parents, stage = _joints(_preview(rigged, "shake", frames=frames), frames)
    (hs,) = hair_skeletons(stage)
    hair = np.arange(hs.start, len(parents))
    rest = np.linalg.norm(hs.bind[hair, 3, :3] - hs.bind[parents[hair], 3, :3], axis=1)
    now = np.linalg.norm(xyz[:, hair] - xyz[:, parents[hair]], axis=2)
    assert np.abs(now - rest).max() < 1e-4 * rest.max()
    # and the joints did move relative to the head
    dev = np.linalg.norm(xyz - _carried(stage, xyz, "shake", frames), axis=2)
    assert dev.max() > 0.02


def test_no_joint_enters_the_head_collider(rigged, tmp_path):
    _, hair, _ = rigged
    # Soft, heavy hair on a nodding head: without the collider the strands swing into the head.
    src = write_stage(tmp_path / "soft.usda", hair)
    params = hairrig_usd.RigParams()
    params = replace(params, springs=replace(params.springs, overrides=hairrig_usd.types.
                     SpringOverrides(stiffness=4.0, damping=0.5, gravity=3.0)))  # fmt: skip
    result = hairrig_usd.rig(src, params=params)
    frames = 48
    out = hairrig_usd.api.preview(result.output, tmp_path / "p.usda", motion="nod", frames=frames)
    xyz, _, stage = _joints(out, frames)
    (hs,) = hair_skeletons(stage)
    ch = hs.chains
    assert ch.collider_radius > 0.05
    t = np.arange(frames) / 24.0
    m = head_motion("nod", t, hs.bind[hs.head, 3, :3], np.array([0.0, 1.0, 0.0]))
    center = ch.collider_center @ m[:, :3, :3] + m[:, 3, :3]
    hair_xyz = xyz[:, hs.start :]
    dist = np.linalg.norm(hair_xyz - center[:, None], axis=2)
    allowed = np.minimum(ch.collider_radius, np.linalg.norm(ch.rest - ch.collider_center, axis=1))
    assert (dist >= allowed - 1e-5).all(), (allowed - dist).max()
    # the same run without the collider goes inside: the check above can fail
    s = substeps_for(ch, 24.0)
    fine = np.arange(s * (frames - 1) + 1) / (24.0 * s)
    head = head_motion("nod", fine, hs.bind[hs.head, 3, :3], np.array([0.0, 1.0, 0.0]))
    free = simulate(replace(ch, collider_radius=0.0), head, 24.0, s)
    free_dist = np.linalg.norm(free.positions - center[:, None], axis=2)
    assert (free_dist < allowed - 1e-3).any()


def test_two_runs_are_identical(rigged):
    a = _preview(rigged, "walk", frames=24, name="a.preview.usda").read_bytes()
    b = _preview(rigged, "walk", frames=24, name="b.preview.usda").read_bytes()
    assert a == b


def _hanging(x: float, n: int = 5, bone: float = 0.06) -> np.ndarray:
    top = np.array(HEAD_CENTER) + np.array([x, 0.0, HEAD_RADIUS * 1.05])
    return top + np.arange(n)[:, None] * np.array([0.0, -bone, 0.0])


def test_horizontal_chain_droops_and_settles(tmp_path):
    # The shot pitches the head 90 degrees and holds it: the hanging chain starts horizontal.
    keys = {1.0: ((1.0, 0.0, 0.0), 90.0), 96.0: ((1.0, 0.0, 0.0), 90.0)}
    src = write_character(tmp_path / "char.usda", [_hanging(0.03)], keys, stiffness=60.0)
    out = hairrig_usd.api.preview(src, tmp_path / "p.usda", motion="shot")
    stage = Usd.Stage.Open(str(out))
    joints, _ = animated(stage, range(1, 97))
    (xyz,) = joints.values()
    tip = xyz[:, -1]
    root = xyz[:, 4]
    assert abs(tip[0, 1] - root[0, 1]) < 1e-4  # horizontal at the start
    drop = root[:, 1] - tip[:, 1]
    assert drop[-1] > 0.05  # drooped (metres, of a 0.24 m chain)
    # and settled: the last half second hardly moves, where the first half second did
    step = np.linalg.norm(np.diff(xyz[:, 4:], axis=0), axis=2).max(axis=1)
    assert step[-12:].max() < 0.02 * step[:12].max()
    # gravity over stiffness: the settled sag is the spring balance, not a free fall
    assert drop[-1] < 0.24


def test_character_preview_follows_the_shot(tmp_path):
    # A body skeleton whose head turns 60 degrees over a second, hair appended under the head.
    yaw = (0.0, 1.0, 0.0)
    keys = {1.0: (yaw, 0.0), 25.0: (yaw, 60.0), 72.0: (yaw, 60.0)}
    chains = [_hanging(-0.04), _hanging(0.04)]
    src = write_character(tmp_path / "char.usda", chains, keys, springs=False)
    out = hairrig_usd.api.preview(src, tmp_path / "char.hairrig.preview.usda")
    stage = Usd.Stage.Open(str(out))
    (hs,) = hair_skeletons(stage)
    anim_path = UsdSkel.BindingAPI(hs.prim).GetAnimationSourceRel().GetTargets()[0]
    assert anim_path.name == "HairPreview"
    anim = UsdSkel.Animation(stage.GetPrimAtPath(anim_path))
    assert len(anim.GetJointsAttr().Get()) == len(hs.joints)  # body and hair in one animation
    joints, points = animated(stage, range(1, 73))
    (xyz,) = joints.values()
    shot = Usd.Stage.Open(str(src))
    shot_joints, _ = animated(shot, range(1, 73))
    (body,) = shot_joints.values()
    # the body (head included) moves exactly as in the shot
    assert np.abs(xyz[:, :4] - body[:, :4]).max() < 1e-5
    # the chain roots ride on the head; the tips lag behind during the turn
    rigid = body[:, 4:]
    assert np.abs(xyz[:, [4, 9]] - rigid[:, [0, 5]]).max() < 1e-5
    lag = np.linalg.norm(xyz[:, 4:] - rigid, axis=2).max(axis=1)
    assert lag[:25].max() > 0.01
    assert points  # the ribbons skin through the preview animation


def test_cli_preview_and_spring_options(rigged, tmp_path, capsys):
    _, hair, _ = rigged
    src = write_stage(tmp_path / "cli.usda", hair)
    code = main([str(src), "--preview", "nod", "--frames", "12", "--stiffness", "50",
                 "--gravity", "0.5", "-q"])  # fmt: skip
    assert code == 0
    out = tmp_path / "cli.hairrig.preview.usda"
    assert out.is_file()
    stage = Usd.Stage.Open(str(out))
    (hs,) = hair_skeletons(stage)
    assert np.allclose(hs.chains.stiffness, 50.0)
    assert np.allclose(hs.chains.gravity, 0.5)
    assert stage.GetEndTimeCode() == 12
    for bad in (["--frames", "12"], ["--preview", "bounce"], ["--preview", "nod", "--frames", "1"]):
        with pytest.raises(SystemExit) as e:
            main([str(src), *bad])
        assert e.value.code == 1  # usage
    assert main([str(src), "--preview", "shot", "-q"]) == 2  # no shot animation to follow
    assert "no animation" in capsys.readouterr().err


@pytest.mark.parametrize("mode", [[], ["--no-sublayer"]])
def test_cli_preview_is_made_before_writing_and_equals_the_api_preview(rigged, tmp_path, mode):
    """``usdrig --preview`` makes the preview from the rig layer over its asset in memory, with
    the rig, before either is written: byte for byte what ``api.preview`` makes from the rig
    file once it is written."""
    _, hair, _ = rigged
    src = write_stage(tmp_path / "cli.usda", hair)
    args = [str(src), "--preview", "nod", "--frames", "12", "--stiffness", "80", *mode, "-q"]
    assert main(args) == 0
    made = (tmp_path / "cli.hairrig.preview.usda").read_bytes()
    again = hairrig_usd.api.preview(
        tmp_path / "cli.hairrig.usda", tmp_path / "again.usda", motion="nod", frames=12,
        extra_sublayers=[src] if mode else [], input_path=src,
    )  # fmt: skip
    assert again.read_bytes() == made


def test_a_failed_preview_writes_nothing(rigged, tmp_path, capsys):
    _, hair, _ = rigged
    src = write_stage(tmp_path / "cli.usda", hair)
    rig = tmp_path / "cli.hairrig.usda"
    assert main([str(src), "--preview", "shot", "-q"]) == 2  # no shot animation to follow
    assert main([str(src), "--preview", "--preview-output", str(rig), "-q"]) == 5
    assert main([str(src), "--preview", "--preview-output", str(tmp_path / "p.txt"), "-q"]) == 5
    err = capsys.readouterr().err
    assert "no animation" in err and "over the rig layer" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cli.usda"]
