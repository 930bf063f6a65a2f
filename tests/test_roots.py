"""Roots at the scalp: hints in order, the head estimated from the hair, the scalp cap."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd

import hairrig_usd
from hairrig_usd import pipeline
from hairrig_usd.errors import GeometryError, UsageError
from hairrig_usd.params import ChainParams, RigParams
from hairrig_usd.stages.roots import (
    Head,
    bowls_over,
    check_one_head,
    estimate_head_center,
    fit_sphere,
)
from hairrig_usd.testing.shapes import head_of_hair, write_usd
from hairrig_usd.testing.synth import make_hair
from hairrig_usd.types import HairMesh
from hairrig_usd.usd.read import find_head_joint


def _pieces_of_chains(rig, hair):
    """For every chain: (piece index, chain) by the vertices its quads own."""
    mr = rig.meshes[0]
    q = mr.quads
    vp = np.full(len(hair.points), -1)
    for i, p in enumerate(hair.pieces):
        vp[p.vertices[0] : p.vertices[1]] = i
    welded = np.full(len(q.points), -1)
    welded[q.vertex_map] = vp
    out = []
    for c in mr.chains.chains:
        owners = welded[np.unique(q.quads[c.quads])]
        out.append((Counter(owners.tolist()).most_common(1)[0][0], c))
    return out


def _assert_roots_right(rig, hair):
    seen = Counter()
    for i, c in _pieces_of_chains(rig, hair):
        root = hair.pieces[i].centerline[0]
        seen[i] += 1
        # the first joint is at the scalp end, the last at the free end
        assert np.linalg.norm(c.joints[0] - root) < np.linalg.norm(c.joints[-1] - root), (
            hair.pieces[i].name,
            c.root_method,
        )
    assert sorted(seen) == list(range(len(hair.pieces)))  # every piece has a chain
    assert all(v == 1 for v in seen.values())


@pytest.mark.parametrize("up", ["Y", "Z"])
def test_roots_for_bangs_twin_tails_ahoge_estimated(tmp_path: Path, up: str):
    """Bangs hugging the forehead, tails leaving sideways, an ahoge pointing up, back hair:
    every chain starts at the scalp, with the head estimated from the hair, either up axis."""
    hair = head_of_hair(up_axis=up)
    path = write_usd(tmp_path / "h.usda", hair)
    result = hairrig_usd.rig(path)
    assert result.rig.root_method == "estimated from the hair"
    assert np.linalg.norm(result.rig.head_center - hair.head_center) < 0.03  # head radius 0.1
    _assert_roots_right(result.rig, hair)
    # the written skeleton records how the root was chosen
    stage = Usd.Stage.Open(str(result.output))
    skel = stage.GetPrimAtPath("/Hair/HairSkeleton")
    assert skel.GetCustomDataByKey("hairrig:rootMethod") == "estimated from the hair"


@pytest.mark.parametrize(
    "kw",
    [
        dict(twin_tails=False, ahoge=False, back=0),  # bangs alone
        dict(bangs=0, ahoge=False, back=0),  # two sideways tails alone
        dict(bangs=0, twin_tails=False, back=3),  # an ahoge over back hair
    ],
)
def test_roots_for_each_kind_alone(tmp_path: Path, kw):
    hair = head_of_hair(**kw)
    result = hairrig_usd.rig(write_usd(tmp_path / "h.usda", hair))
    _assert_roots_right(result.rig, hair)


def test_head_center_option_wins(tmp_path: Path):
    hair = head_of_hair(up_axis="Z")
    path = write_usd(tmp_path / "h.usda", hair, skeleton_head=hair.head_center + 0.5)
    params = RigParams(chains=ChainParams(head_center=tuple(hair.head_center)))
    result = hairrig_usd.rig(path, params=params)
    assert result.rig.root_method == "head-center option"
    assert np.allclose(result.rig.head_center, hair.head_center)
    _assert_roots_right(result.rig, hair)


def test_head_near_is_searched_round_not_taken(tmp_path: Path):
    """``--head-near`` at a head bone (low in the head): the centre is estimated within a
    quarter of the hair's diagonal of it, nearer the true centre than the bone, and wins over
    a skeleton's head joint in the stage."""
    hair = head_of_hair()
    bone = hair.head_center - [0.0, 0.09, 0.03]
    path = write_usd(tmp_path / "h.usda", hair, skeleton_head=hair.head_center + 0.5)
    result = hairrig_usd.rig(path, params=RigParams(chains=ChainParams(head_near=tuple(bone))))
    got = np.asarray(result.rig.head_center)
    assert result.rig.root_method.startswith("estimated")
    diag = float(np.linalg.norm(np.ptp(hair.points, axis=0)))
    assert np.abs(got - bone).max() <= 0.25 * diag + 1e-9
    assert np.linalg.norm(got - hair.head_center) < 0.5 * np.linalg.norm(bone - hair.head_center)
    _assert_roots_right(result.rig, hair)
    with pytest.raises(UsageError, match="head_near"):
        ChainParams(head_center=(0.0, 0.0, 0.0), head_near=(0.0, 0.0, 0.0))


def test_head_joint_of_a_skeleton_in_the_stage(tmp_path: Path):
    """A body skeleton's head joint (at the top of the neck) is the hint when no option or
    rootHint is given; the centre goes up from it into the hair."""
    hair = head_of_hair()
    joint = hair.head_center - [0.0, 0.09, 0.0]
    path = write_usd(tmp_path / "h.usda", hair, skeleton_head=joint)
    assert np.allclose(find_head_joint(Usd.Stage.Open(path)), joint, atol=1e-6)
    result = hairrig_usd.rig(path)
    assert result.rig.root_method.startswith("head joint")
    assert "Head" in result.rig.root_method
    centre = result.rig.head_center
    assert centre[1] > joint[1] + 0.02  # moved up from the neck into the head
    assert np.linalg.norm(centre - hair.head_center) < 0.08
    _assert_roots_right(result.rig, hair)
    # our own skeleton is never taken for a body's: rigging the rigged stage finds the body one
    again = Usd.Stage.Open(str(result.output))
    assert np.allclose(find_head_joint(again), joint, atol=1e-6)


def test_no_head_joint_without_a_skeleton(tmp_path: Path):
    path = write_usd(tmp_path / "h.usda", head_of_hair(back=0))
    assert find_head_joint(Usd.Stage.Open(path)) is None


def test_estimate_is_inside_the_head_for_synthetic_hair():
    for seed, kinds, n in [(0, ("ribbon", "card", "tube"), 24), (1, ("tube",), 40)]:
        hair = make_hair(kinds, n_strands=n, seed=seed)
        ends = np.array([(s.centerline[0], s.centerline[-1]) for s in hair.hair_strands])
        c = estimate_head_center(ends, hair.points)
        assert np.linalg.norm(c - hair.head_center) < 0.2 * hair.head_radius


def test_potential_prefers_near_and_high():
    head = Head(np.zeros(3), np.array([0.0, 1.0, 0.0]), "test")
    near_high, near_low, far_high = [0, 1.0, 0], [0, -1.0, 0], [0, 1.5, 0]
    phi = head.potential(np.array([near_high, near_low, far_high], float))
    assert phi[0] < phi[1] and phi[0] < phi[2]
    # distance still outweighs height: an ahoge's tip (far, up) is not its root
    assert phi[2] > phi[0]


def _cap_and_bangs():
    """Synthetic hair growing from a scalp cap, plus bangs hugging the forehead over it."""
    synth = make_hair(("ribbon", "card", "tube"), n_strands=12, seed=0, scalp_cap=True)
    bangs = head_of_hair(twin_tails=False, ahoge=False, back=0)
    meshes = [
        HairMesh("/Hair/hair", synth.points, synth.face_counts, synth.face_indices),
        HairMesh("/Hair/bangs", bangs.points, bangs.face_counts, bangs.face_indices),
    ]
    return synth, bangs, meshes


def test_scalp_cap_rides_rigidly_and_bangs_stay_hair():
    synth, bangs, meshes = _cap_and_bangs()
    rig = pipeline.run(meshes, RigParams(chains=ChainParams(up=(0.0, 1.0, 0.0))))
    hair_rig, bangs_rig = rig.meshes
    q = hair_rig.quads
    face_strand = synth.face_strand()[q.quad_source[:, 0]]
    cap = next(i for i, s in enumerate(synth.strands) if s.kind == "cap")
    # every quad of the cap is rigid on the hair root joint; every hair strand has its chain
    assert (hair_rig.chains.quad_chain[face_strand == cap] == -1).all()
    assert (hair_rig.chains.quad_chain[face_strand != cap] >= 0).all()
    assert len(hair_rig.chains.chains) == len(synth.hair_strands)
    assert hair_rig.chains.stats["cap_pieces"] >= 1
    # roots touch the cap, so the cap decides them; the head is refitted on the cap
    assert all(c.root_method == "cap contact" for c in hair_rig.chains.chains)
    assert rig.root_method == "estimated from the scalp cap"
    assert np.linalg.norm(rig.head_center - synth.head_center) < 0.05 * synth.head_radius
    # bangs over the cap keep one chain each, none rigid
    assert len(bangs_rig.chains.chains) == len(bangs.pieces)
    assert (bangs_rig.chains.quad_chain >= 0).all()


def test_bangs_alone_are_not_a_cap():
    """Bangs hugging the forehead lie along the scalp too, but nothing grows from them."""
    hair = head_of_hair(twin_tails=False, ahoge=False, back=0)
    mesh = HairMesh("/Hair/bangs", hair.points, hair.face_counts, hair.face_indices)
    rig = pipeline.run([mesh], RigParams(chains=ChainParams(up=(0.0, 1.0, 0.0))))
    assert rig.meshes[0].chains.stats["cap_pieces"] == 0
    assert len(rig.chains) == len(hair.pieces)


def _sphere_patch(center, radius, polar, azimuth, n=24):
    """Points and quads of a patch of a sphere (Y up): polar angles from +Y, azimuths."""
    th, ph = np.meshgrid(np.linspace(*polar, n), np.linspace(*azimuth, n), indexing="ij")
    d = np.stack([np.sin(th) * np.sin(ph), np.cos(th), np.sin(th) * np.cos(ph)], axis=-1)
    pts = np.asarray(center, float) + radius * d.reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
    v = (n * i + j).ravel()
    return pts, np.stack([v, v + n, v + n + 1, v + 1], 1)


def test_bare_cap_sphere_is_the_head():
    """A bare cap over the head (unit sphere at the origin) is a bowl round an estimate high
    under its crown, and its sphere is the head; a cape hanging round the back (a wider sphere
    the cap lies inside: hair within its sphere) and a strip along the scalp are not."""
    up = np.array([0.0, 1.0, 0.0])
    parts = [
        _sphere_patch((0, 0, 0), 1.0, (0.0, 1.5), (0.0, 2 * np.pi)),  # the cap
        _sphere_patch((0, -0.8, 0), 1.8, (0.7, 1.6), (2.0, 4.3)),  # a cape round the back
        _sphere_patch((0, 0, 0), 1.02, (0.3, 1.4), (0.0, 0.15)),  # a strip along the scalp
    ]
    pts = np.concatenate([p for p, _ in parts])
    start = np.cumsum([0] + [len(p) for p, _ in parts])
    quads = np.concatenate([q + o for (_, q), o in zip(parts, start)])
    quad_piece = np.repeat(np.arange(3), [len(t) for _, t in parts])
    found = bowls_over(np.array([0.0, 0.35, 0.0]), up, pts, quads, quad_piece, pts)
    assert len(found) == 1
    assert np.array_equal(found[0], np.arange(start[0], start[1]))
    center, radius = fit_sphere(pts[found[0]])
    assert np.allclose(center, 0.0, atol=1e-6) and abs(radius - 1.0) < 1e-6
    # alone, the cape passes for a bowl: the cap's hair inside its sphere is what tells it apart
    p, q = parts[1]
    assert len(bowls_over(np.array([0.0, 0.35, 0.0]), up, p, q, np.zeros(len(q), int), p)) == 1


# ----------------------------------------------------------------------------- one head


def _check(meshes):
    pts = np.concatenate([m.points for m in meshes])
    check_one_head(meshes, pts, float(np.linalg.norm(np.ptp(pts, axis=0))))


def test_hair_far_apart_is_refused_whether_one_mesh_or_several():
    hair = make_hair(("ribbon", "card", "tube"), n_strands=12, seed=2)
    meshes = [
        HairMesh(f"/Pack/s{k}", hair.points + [2.0 * k, 0, 0], hair.face_counts,
                 hair.face_indices)
        for k in range(3)
    ]  # fmt: skip
    with pytest.raises(GeometryError, match=r"3 groups far apart .*/Pack/s0, /Pack/s1, /Pack/s2"):
        _check(meshes)
    n = len(hair.points)
    one = HairMesh(
        "/Pack/all", np.concatenate([m.points for m in meshes]),
        np.concatenate([hair.face_counts] * 3),
        np.concatenate([hair.face_indices + k * n for k in range(3)]),
    )  # fmt: skip
    with pytest.raises(GeometryError, match="3 groups far apart"):
        pipeline.run([one], RigParams(chains=ChainParams(up=(0.0, 1.0, 0.0))))
    # a head given says the hair is one character's: rigged as asked
    near = tuple(hair.head_center)
    pipeline.run([one], RigParams(chains=ChainParams(up=(0.0, 1.0, 0.0), head_near=near)))
    # loose vertices far off are no hair; one hairstyle, or two groups, pass
    loose = HairMesh("/Loose", np.vstack([hair.points, [[9.0, 9, 9]] * 3]), hair.face_counts,
                     hair.face_indices)  # fmt: skip
    for ok in (meshes[:1], meshes[:2], [loose]):
        _check(ok)


def test_one_characters_hair_in_pieces_or_coarse_is_one_head():
    from hairrig_usd.testing import realistic as R

    # twin tails without the head between them, and a head of separate strands
    for style in ("tails_only", "clean"):
        hair = R.make_head(style, 0)
        _check(hair.meshes())
    # a coarse strip whose corners lie farther apart than the grouping's cells: its faces join
    x = np.array([0.0, 1.0, 2.0, 3.0])
    pts = np.concatenate([np.stack([x, 0 * x, 0 * x], 1), np.stack([x, 0 * x + 0.1, 0 * x], 1)])
    strip = HairMesh("/Coarse", pts, [4, 4, 4], [0, 1, 5, 4, 1, 2, 6, 5, 2, 3, 7, 6])
    _check([strip])
