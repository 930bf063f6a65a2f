"""Chains: level of detail, cards, the chain budget, joint frames and names."""

from __future__ import annotations

import re
from collections import Counter

import numpy as np
import pytest

from hairrig_usd import pipeline
from hairrig_usd.geometry import polyline
from hairrig_usd.geometry.frames import chain_frames
from hairrig_usd.params import ChainParams, RigParams
from hairrig_usd.stages.chains import chain_joints
from hairrig_usd.stages.strands import sheet_chain_count
from hairrig_usd.testing.shapes import HEAD_CENTER, card, tube
from hairrig_usd.testing.synth import make_hair
from hairrig_usd.types import HairMesh

HEAD = tuple(float(v) for v in HEAD_CENTER)


def _mesh(points, quads, name="/Hair/hair") -> HairMesh:
    return HairMesh(name, points, np.full(len(quads), 4), np.asarray(quads).ravel())


def _run(meshes, **chain_kw):
    kw = dict(up=(0.0, 1.0, 0.0))
    kw.update(chain_kw)
    return pipeline.run(meshes, RigParams(chains=ChainParams(**kw)))


def _synth_mesh(hair) -> HairMesh:
    return HairMesh("/Hair/hair", hair.points, hair.face_counts, hair.face_indices)


def _chain_strands(rig, hair) -> list[int]:
    """The synthetic strand each chain's quads belong to (by majority)."""
    mr = rig.meshes[0]
    fs = hair.face_strand()[mr.quads.quad_source[:, 0]]
    return [Counter(fs[c.quads].tolist()).most_common(1)[0][0] for c in mr.chains.chains]


# ----------------------------------------------------------------------------- level of detail


def test_tolerance_trades_joints_for_accuracy_monotonically():
    hair = make_hair(("curly", "tube", "card"), n_strands=9, seed=2)
    mesh = _synth_mesh(hair)
    diag = float(np.linalg.norm(np.ptp(hair.points, axis=0)))
    joints, worst = [], []
    for tol in (None, 0.001, 0.003, 0.01, 0.03):
        rig = _run([mesh], tolerance=tol)
        joints.append(sum(c.n_joints for c in rig.chains))
        dev = [polyline.deviation(c.line, c.joints).max() for c in rig.chains]
        worst.append(max(dev))
        if tol is not None:  # the chain stays within the tolerance of the strand's centre line
            assert max(dev) <= tol * 1.05 + 1e-9
    assert all(a >= b for a, b in zip(joints, joints[1:]))  # never more joints
    assert joints[0] > joints[-1] >= 2 * len(hair.hair_strands)
    assert worst[0] < 1e-9 * diag  # no tolerance: joints on every node edge centre


def test_straight_strands_lose_joints_first():
    straight = np.stack([np.zeros(11), -np.linspace(0, 0.3, 11), np.zeros(11)], 1) + HEAD_CENTER
    straight += [0.0, -0.1, 0.0]
    curved = straight.copy()
    curved[:, 2] += 0.2 * (np.linspace(0, 1, 11) ** 2)
    curved[:, 0] += 0.05
    params = ChainParams(tolerance=0.002, max_bone_length=None)
    j_straight, _ = chain_joints(straight, params, 1.0)
    j_curved, _ = chain_joints(curved, params, 1.0)
    assert len(j_straight) == 2  # root and end joint
    assert len(j_curved) > 3


def test_auto_tolerance_does_not_chase_the_wander_of_a_coarse_lock():
    # a centre line traced over coarse triangles zigzags by a fraction of an edge
    s = np.linspace(0.0, 0.4, 9)
    zig = 0.02 * (-1.0) ** np.arange(9)
    line = np.stack([zig, -s, np.zeros(9)], 1) + HEAD_CENTER
    auto = ChainParams(max_bone_length=None)
    assert len(chain_joints(line, auto, 1.0, edge=0.0)[0]) == 9  # 1% of the size: every kink
    assert len(chain_joints(line, auto, 1.0, edge=0.1)[0]) == 2  # half an edge: none
    # a tolerance the user sets is kept whatever the edges
    given = ChainParams(tolerance=0.01, max_bone_length=None)
    assert len(chain_joints(line, given, 1.0, edge=0.1)[0]) == 9


def test_auto_tolerance_keeps_a_thick_lock_s_bends_not_its_sway():
    # a line swaying 1.5% of the size either way, bending once by 10% half way down
    s = np.linspace(0.0, 0.4, 17)
    sway = 0.015 * (-1.0) ** np.arange(17) + 0.1 * np.minimum(s, 0.4 - s) / 0.2
    line = np.stack([sway, -s, np.zeros(17)], 1) + HEAD_CENTER
    auto = ChainParams(max_bone_length=None)
    assert len(chain_joints(line, auto, 1.0, width=0.01)[0]) == 17  # a thin lock: every kink
    thick = chain_joints(line, auto, 1.0, width=0.2)[0]  # a fifth of the width is 4%
    assert len(thick) == 3 and abs(thick[1, 0] - HEAD_CENTER[0] - 0.1) < 0.02  # root, bend, tip
    given = ChainParams(tolerance=0.01, max_bone_length=None)
    assert len(chain_joints(line, given, 1.0, width=0.2)[0]) == 17


def test_median_edges_of_locks_skip_a_triangle_s_repeated_corner():
    from hairrig_usd.stages.chains import median_edges

    def median_edge(quads, which, most=128):
        return float(median_edges(quads, [which], most)[0])

    from hairrig_usd.types import QuadMesh

    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 2, 0], [0, 2, 0], [2, 0, 0]], float)
    q = np.array([[0, 1, 2, 3], [1, 4, 2, 2]])
    quads = QuadMesh(pts, q, np.arange(5), np.array([[0, -1], [1, -1]]), np.arange(2), -np.ones(2))
    assert median_edge(quads, np.array([0])) == 1.5  # sides 1, 2, 1, 2
    assert median_edge(quads, np.array([1])) == 2.0  # sides 1, sqrt 5, 2 (and 2-2: none)
    assert median_edge(quads, np.array([], dtype=np.int64)) == 0.0
    # a long lock is read from an even spread of its quads: a strip of 2,000 rows 1 apart,
    # widening from 1 to 3, has the median of all its sides to a percent
    k = np.arange(2001)
    side = np.c_[1.0 + 2.0 * k / 2000, k, np.zeros(2001)]
    pts = np.concatenate([np.c_[np.zeros(2001), k, np.zeros(2001)], side])
    q = np.stack([k[:-1], k[1:], 2001 + k[1:], 2001 + k[:-1]], axis=1)
    strip = QuadMesh(pts, q, np.arange(4002), np.c_[k[:-1], -np.ones(2000, int)], k, -np.ones(2))
    p = strip.points[q]
    exact = float(np.median(np.linalg.norm(p - np.roll(p, -1, axis=1), axis=2)))
    assert median_edge(strip, np.arange(2000)) == pytest.approx(exact, rel=0.01)
    assert median_edge(strip, np.arange(2000), most=5000) == exact
    # groups at once, as one at a time
    groups = [np.arange(0, 700), np.array([], dtype=np.int64), np.arange(650, 2000), np.arange(3)]
    want = [median_edge(strip, g) for g in groups]
    assert median_edges(strip, groups).tolist() == want


def test_no_bone_is_longer_than_the_longest_allowed():
    """A long straight lock still bends: its run is split evenly, and a looser tolerance never
    adds joints (the split count per run never grows when runs merge)."""
    straight = np.stack([np.zeros(11), -np.linspace(0, 0.3, 11), np.zeros(11)], 1) + HEAD_CENTER
    j, at = chain_joints(straight, ChainParams(tolerance=0.002, max_bone_length=0.12), 1.0)
    assert len(j) == 4 and np.allclose(np.diff(at), 0.1)
    counts = [
        len(chain_joints(straight + [0.0, 0.0, 0.0], ChainParams(tolerance=t), 1.0)[0])
        for t in (0.001, 0.01, 0.05)
    ]
    assert counts == sorted(counts, reverse=True) and counts[-1] == 3  # 0.3 in bones of <= 15%


def test_bone_length_max_joints_and_smoothing():
    line = np.stack(
        [np.linspace(0, 0.3, 31), np.sin(np.linspace(0, 3, 31)) * 0.05, 0 * np.ones(31)], 1
    )
    j, at = chain_joints(line, ChainParams(bone_length=0.05), 1.0)
    seg = np.linalg.norm(np.diff(j, axis=0), axis=1)
    assert 0.03 < seg.min() and seg.max() < 0.07
    assert np.allclose(at, polyline.point_segment_distance(j, line)[1], atol=1e-9)
    j4, _ = chain_joints(line, ChainParams(max_joints=4), 1.0)
    assert len(j4) == 4 and np.allclose(j4[[0, -1]], line[[0, -1]])
    every = ChainParams(smooth=3, tolerance=None, max_bone_length=None)
    js, _ = chain_joints(line, every, 1.0)
    assert len(js) == len(line) and np.allclose(js[[0, -1]], line[[0, -1]])
    assert not np.allclose(js, line)


def test_percent_lengths_scale_with_the_hair():
    hair = make_hair(("tube",), n_strands=4, seed=1)
    small = _run([_synth_mesh(hair)], tolerance="1%")
    pts = hair.points * 100.0
    big = pipeline.run(
        [HairMesh("/Hair/hair", pts, hair.face_counts, hair.face_indices)],
        RigParams(chains=ChainParams(tolerance="1%", up=(0.0, 1.0, 0.0))),
    )
    assert [c.n_joints for c in small.chains] == [c.n_joints for c in big.chains]


# ----------------------------------------------------------------------------- cards


def test_narrow_card_gets_one_chain_along_its_middle():
    hair = make_hair(("card",), n_strands=6, seed=4, card_quads=(3, 5))
    rig = _run([_synth_mesh(hair)])
    assert sorted(_chain_strands(rig, hair)) == list(range(len(hair.strands)))
    for c, s in zip(rig.chains, (hair.strands[i] for i in _chain_strands(rig, hair))):
        d, _ = polyline.point_segment_distance(c.joints, s.centerline)
        assert d.mean() < 0.1 * s.radius  # on the middle line, not on an edge belt


def test_wide_card_gets_evenly_spaced_chains():
    # 6 quads across (0.05 each), 3 along (0.067 each): belts run along the card
    n = 4
    c = HEAD_CENTER + np.stack([np.zeros(n), -0.12 - np.linspace(0, 0.2, n), 0.12 + np.zeros(n)], 1)
    pts, quads = card(c, 0.15, 6, np.array([1.0, 0.0, 0.0]))  # 0.3 wide, 0.2 long
    rig = _run([_mesh(pts, quads)], head_center=HEAD)
    assert sheet_chain_count(0.3, 0.2, 0.5, 6) == 3
    xs = sorted(float(ch.joints[:, 0].mean()) for ch in rig.chains)
    assert len(xs) == 3
    assert np.allclose(np.diff(xs), 0.1, atol=0.01)  # bands of equal width: centres 0.1 apart
    assert (rig.meshes[0].chains.quad_chain >= 0).all()
    # narrower than half its length: one chain
    pts, quads = card(c, 0.04, 4, np.array([1.0, 0.0, 0.0]))
    assert len(_run([_mesh(pts, quads)], head_center=HEAD).chains) == 1


# ----------------------------------------------------------------------------- the budget


def test_max_chains_merges_neighbours_and_keeps_every_face():
    hair = make_hair(("ribbon", "tube", "card"), n_strands=16, seed=5)
    mesh = _synth_mesh(hair)
    free = _run([mesh])
    assert len(free.chains) == 16
    for n in (12, 8, 3):
        rig = _run([mesh], max_chains=n)
        chains = rig.meshes[0].chains
        assert len(chains.chains) == n
        # every strand still moves (merged into or dropped onto a kept chain), none rigid
        assert (chains.quad_chain >= 0).all()
        owned = np.concatenate([c.quads for c in chains.chains])
        assert len(owned) == len(np.unique(owned)) == rig.meshes[0].quads.n_quads
        assert all(re.fullmatch(r"hair_\d+", c.label) for c in chains.chains)
        assert any(d.code == "chain-budget" for d in rig.diagnostics)


def test_merged_chain_runs_along_the_mean_line():
    """Two neighbouring parallel tubes and one far away: a budget of two merges the pair."""
    lines = []
    for x in (-0.01, 0.01, 0.2):
        lines.append(
            HEAD_CENTER
            + np.stack(
                [x + 0 * np.ones(10), -0.11 - np.linspace(0, 0.25, 10), 0.1 + 0 * np.ones(10)], 1
            )
        )
    parts = [tube(c, 0.004, 6) for c in lines]
    pts = np.concatenate([p for p, _ in parts])
    quads = np.concatenate([q + 60 * k for k, (_, q) in enumerate(parts)])
    rig = _run([_mesh(pts, quads)], head_center=HEAD, max_chains=2)
    chains = sorted(rig.chains, key=lambda c: c.joints[:, 0].mean())
    assert len(chains) == 2
    mean_line = 0.5 * (lines[0] + lines[1])
    d, _ = polyline.point_segment_distance(chains[0].joints, mean_line)
    assert d.max() < 0.002
    assert len(chains[0].quads) == 2 * len(parts[0][1])  # owns both tubes' faces
    assert len(chains[1].quads) == len(parts[2][1])


def test_prim_budget_and_global_budget():
    from dataclasses import replace

    from hairrig_usd.types import PrimSettings

    a = make_hair(("tube",), n_strands=6, seed=6)
    b = make_hair(("ribbon",), n_strands=6, seed=7)
    ma = replace(_synth_mesh(a), name="/Hair/a", settings=PrimSettings(max_chains=2))
    mb = replace(_synth_mesh(b), name="/Hair/b")
    rig = _run([ma, mb])
    assert [len(m.chains.chains) for m in rig.meshes] == [2, 6]
    rig = _run([ma, mb], max_chains=5)
    assert sum(len(m.chains.chains) for m in rig.meshes) == 5
    assert len(rig.meshes[0].chains.chains) <= 2


# ----------------------------------------------------------------------------- pieces


def test_bits_follow_their_strand_and_loose_bits_ride_rigidly():
    c = HEAD_CENTER + np.stack(
        [np.zeros(10), -0.11 - np.linspace(0, 0.25, 10), 0.1 + 0 * np.ones(10)], 1
    )
    pts, quads = tube(c, 0.005, 6)
    # a one-quad flap welded to the tube's tip ring, and a loose scrap far away
    tip = quads.max() + 1
    ring = np.arange(54, 60)
    flap_pts = pts[ring[:2]] + [0.0, -0.004, 0.0]
    scrap = np.array([[0.3, 1.0, 0.0], [0.301, 1.0, 0.0], [0.301, 1.001, 0.0], [0.3, 1.001, 0.0]])
    pts2 = np.concatenate([pts, flap_pts, scrap])
    quads2 = np.concatenate(
        [quads, [[ring[0], ring[1], tip + 1, tip]], [[tip + 2, tip + 3, tip + 4, tip + 5]]]
    )
    rig = _run([_mesh(pts2, quads2)], head_center=HEAD)
    qc = rig.meshes[0].chains.quad_chain
    fq = rig.meshes[0].quads.face_quad  # the quad each input face became
    assert len(rig.chains) == 1
    assert qc[fq[len(quads)]] == 0  # the welded flap follows the tube's chain
    assert qc[fq[len(quads) + 1]] == -1  # the scrap rides on the hair root joint


def test_a_lock_over_the_crown_hangs_from_where_it_leaves_the_scalp():
    """A tube lying over the crown and hanging down both sides: one chain each side, split at
    the top of the piece, each starting where its side leaves the scalp (a couple of widths up
    on it), the part lying on the scalp riding with the head as a band does."""
    th = np.linspace(-1.2, 1.2, 25)
    r = 0.11
    arch = HEAD_CENTER + np.stack([r * np.sin(th), r * np.cos(th), 0 * th], 1)
    drop = np.linspace(0.0, 0.15, 16)[1:, None] * np.array([0.0, -1.0, 0.0])
    path = np.concatenate([(arch[0] + drop)[::-1], arch, arch[-1] + drop])
    pts, quads = tube(path, 0.004, 6)
    rig = _run([_mesh(pts, quads)], head_center=HEAD)
    assert len(rig.chains) == 2
    leave = abs(arch[0, 0] - HEAD_CENTER[0])  # where each side leaves the scalp, across
    for c in rig.chains:
        assert c.root_method == "split at the scalp"
        assert c.joints[0][1] > c.joints[-1][1]  # rooted up, hanging down its side
        assert 0.5 * leave < abs(c.joints[0][0] - HEAD_CENTER[0]) <= leave + 1e-6
        assert c.joints[-1][1] < arch[0, 1] - 0.1  # down to the free end
    top = np.flatnonzero(np.abs(pts[:, 0] - HEAD_CENTER[0]) < 0.03)
    w = rig.meshes[0].weights
    assert np.all(w.indices[top, 0] == 0) and np.allclose(w.weights[top, 0], 1.0)


# ----------------------------------------------------------------------------- frames, names


def test_frames_point_to_the_child_with_a_stable_roll():
    hair = make_hair(("curly", "tube", "ribbon"), n_strands=9, seed=8)
    rig = _run([_synth_mesh(hair)])
    bind, parents = rig.skeleton.bind, rig.skeleton.parents
    rot = bind[:, :3, :3]
    assert np.allclose(np.einsum("jab,jcb->jac", rot, rot), np.eye(3), atol=1e-9)
    assert np.allclose(np.linalg.det(rot), 1.0)
    for j in range(1, len(parents)):
        p = parents[j]
        if p <= 0:
            continue
        bone = bind[j, 3, :3] - bind[p, 3, :3]
        if np.linalg.norm(bone) > 0:
            assert np.dot(rot[p, 1], bone / np.linalg.norm(bone)) > 1 - 1e-9  # +Y to the child
        # parallel transport: X turns no more than the bone does
        turn = np.arccos(np.clip(np.dot(rot[p, 1], rot[j, 1]), -1, 1))
        roll = np.arccos(np.clip(np.dot(rot[p, 0], rot[j, 0]), -1, 1))
        assert roll <= turn + 1e-7
    # the first joint's +Z faces away from the head
    firsts = np.flatnonzero(parents == 0)
    out = bind[firsts, 3, :3] - rig.head_center
    assert (np.einsum("ij,ij->i", rot[firsts, 2], out) > 0).all()


def test_chain_frames_handle_repeats_and_a_single_joint():
    j = np.array([[0, 0, 0], [0, 1, 0], [0, 1, 0], [1, 1, 0.0]])
    m = chain_frames(j)
    assert np.isfinite(m).all() and np.allclose(np.linalg.det(m[:, :3, :3]), 1.0)
    assert np.allclose(m[1, 1, :3], m[2, 1, :3]) or np.allclose(m[2, 1, :3], [1, 0, 0])
    one = chain_frames(np.zeros((1, 3)))
    assert np.allclose(one[0, :3, :3] @ one[0, :3, :3].T, np.eye(3))


@pytest.mark.parametrize("hint", [None, (0.0, 0.0, -2.0), (1.0, 0.0, 0.0)])
def test_chain_frames_of_a_first_bone_along_the_up_hint(hint):
    # the hint gives no +X then: another axis does (a random soup's chain ran down +Z)
    axis = np.array([0.0, 0.0, 1.0]) if hint is None else np.asarray(hint) / np.linalg.norm(hint)
    j = np.array([[0.0, 0.0, 0.0], 0.5 * axis, 0.5 * axis + [0.0, 0.3, 0.0]])
    m = chain_frames(j, None if hint is None else np.asarray(hint))
    assert np.isfinite(m).all() and np.allclose(np.linalg.det(m[:, :3, :3]), 1.0)
    assert np.allclose(m[0, 1, :3], axis) and abs(m[0, 0, :3] @ axis) < 1e-9


def test_joint_names_unique_and_readable():
    hair = make_hair(("ribbon", "tube"), n_strands=6, seed=9)
    m1 = _synth_mesh(hair)
    from dataclasses import replace

    m2 = replace(m1, name="/Char/前髪")
    rig = _run([m1, m2])
    names = rig.skeleton.names
    assert len(set(names)) == len(names) and names[0] == "hair_root"
    assert all(re.fullmatch(r"(hair|前髪)_\d+_\d+", n) for n in names[1:])
    # chain labels: prim stem + chain index; joint: label + joint index, root first
    for c in rig.chains:
        leaf = [n for n in names if n.startswith(c.label + "_")]
        assert [int(n.rsplit("_", 1)[1]) for n in leaf] == list(range(c.n_joints))


@pytest.mark.parametrize("kinds", [("ribbon",), ("tube_tip",), ("flat_bundle",)])
def test_one_chain_per_synthetic_strand(kinds):
    hair = make_hair(kinds, n_strands=8, seed=10, triangulate=True, split_seams=True)
    rig = _run([_synth_mesh(hair)])
    assert sorted(_chain_strands(rig, hair)) == list(range(len(hair.strands)))


def test_cli_chain_options(tmp_path):
    import json

    from hairrig_usd.cli import main
    from hairrig_usd.testing.usdstage import write_stage

    hair = make_hair(("card", "tube"), n_strands=6, seed=15, card_quads=(4, 5))
    src = write_stage(tmp_path / "h.usda", hair)
    report = tmp_path / "r.json"
    args = [str(src), "-q", "--report", str(report), "--max-chains", "3", "--smooth", "2"]
    assert main([*args, "--sheet-aspect", "0.01", "--tolerance", "0.5%"]) == 0
    rep = json.loads(report.read_text())
    assert rep["chains"] == 3
    assert rep["root_method"] == "estimated from the hair"
    # a very low aspect threshold splits every card into a chain per belt before the budget
    free = tmp_path / "free.json"
    assert main([str(src), "-q", "--report", str(free), "--sheet-aspect", "0.01"]) == 0
    assert json.loads(free.read_text())["chains"] > len(hair.strands)
    for bad in (["--smooth", "-1"], ["--sheet-aspect", "0"]):
        with pytest.raises(SystemExit):
            main([str(src), "-q", *bad])


# ----------------------------------------------------------------------------- round or flat


def _quad_mesh(points, quads):
    from hairrig_usd.types import QuadMesh

    n, q = len(points), len(quads)
    return QuadMesh(
        np.asarray(points, float), np.asarray(quads, np.int64), np.arange(n),
        np.stack([np.arange(q), np.full(q, -1)], axis=1), np.arange(q), np.full(q, -1),
    )  # fmt: skip


def _svd_round(quads, q, line) -> bool:
    """``is_round``'s definition spelt out: per run, the two largest singular values."""
    verts = np.unique(quads.quads[q])
    pts = quads.points[verts]
    _, at = polyline.point_segment_distance(pts, line)
    cum = polyline.arc_length(line)
    foot = np.stack([np.interp(at, cum, line[:, k]) for k in range(3)], axis=1)
    run = np.minimum((at / cum[-1] * 8).astype(int), 7)
    ratios = []
    for k in range(8):
        o = (pts - foot)[run == k]
        if len(o) >= 6:
            sv = np.linalg.svd(o - o.mean(axis=0), compute_uv=False)
            ratios.append(sv[1] / sv[0])
    return float(np.median(ratios)) > 0.35


def test_is_round_tells_tubes_and_folds_from_cards():
    from hairrig_usd.stages.chains import is_round

    s = np.linspace(0.0, 1.0, 40)
    line = np.stack([0.05 * np.sin(3 * s), -s, 0.02 * s], axis=1)
    rng = np.random.default_rng(3)
    shapes = {
        "tube": (tube(line, 0.04, sides=8), True),
        "card": (card(line, 0.05, 3, np.array([1.0, 0.0, 0.0])), False),
    }
    pts, quads = card(line, 0.05, 6, np.array([1.0, 0.0, 0.0]))
    u = np.tile(np.linspace(-1.0, 1.0, 7), len(line))  # the card folded into a U
    shapes["fold"] = ((pts + np.outer(0.05 * (1.0 - u**2), [0.0, 0.0, 1.0]), quads), True)
    for name, ((pts, quads), want) in shapes.items():
        qm = _quad_mesh(pts + rng.normal(scale=1e-4, size=pts.shape), quads)
        q = np.arange(len(quads))
        assert is_round(qm, q, line) is want, name
        assert _svd_round(qm, q, line) is want, name


def test_pillar_vertices_are_each_pillars_distinct_vertices():
    from types import SimpleNamespace as NS

    from hairrig_usd.stages.strands import _pillar_vertices

    rng = np.random.default_rng(5)
    quads = NS(points=np.zeros((30, 3)), quads=rng.integers(0, 30, size=(24, 4)))
    belts = NS(belts=[NS(faces=np.arange(k, k + 4)) for k in range(0, 24, 4)])
    # pillars sharing vertices (random corners), one with a repeated belt, one vertex unused
    ps = [NS(belts=(0, 1)), NS(belts=(2,)), NS(belts=(3, 4, 3)), NS(belts=(5, 1))]
    r, c = _pillar_vertices(quads, belts, ps)
    want = {
        (i, int(v))
        for i, p in enumerate(ps)
        for v in np.unique(quads.quads[np.concatenate([belts.belts[b].faces for b in p.belts])])
    }
    got = list(zip(r.tolist(), c.tolist()))
    assert len(got) == len(set(got)) and set(got) == want


@pytest.mark.parametrize("n", [1, 2, 3, 8, 71])
def test_short_median_is_numpys_median_bit_for_bit(n):
    from hairrig_usd.stages.strands import short_median

    x = np.random.default_rng(n).normal(size=n) * 1e3
    want = float(np.median(x))
    for given in (x, x.tolist(), x.astype(np.float32), tuple(x)):
        assert short_median(given) == float(np.median(np.asarray(given, dtype=float)))
    assert short_median(x) == want
    assert short_median(np.arange(n)[::-1]) == float(np.median(np.arange(n)))  # ints: floats
    assert np.isnan(short_median(np.r_[x, np.nan]))
    assert short_median(np.r_[x, np.inf, -np.inf]) == float(np.median(np.r_[x, np.inf, -np.inf]))
