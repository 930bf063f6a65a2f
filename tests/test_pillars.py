"""Pillar synthesis: belts ringing a bundle become one tube with its centres on the axis."""

from __future__ import annotations

import numpy as np
import pytest

from hairrig_usd.geometry.triangulate import has_triangle
from hairrig_usd.params import PillarParams
from hairrig_usd.stages.pillars import find_pillars, partition_loop, polygon_centroids, roundness
from hairrig_usd.types import Belt, Belts, QuadMesh

# --------------------------------------------------------------------------- hand-built inputs


def _quadmesh(points: np.ndarray, quads: np.ndarray) -> QuadMesh:
    q = np.asarray(quads, dtype=np.int64)
    n = len(points)
    return QuadMesh(
        points=np.asarray(points, dtype=np.float64),
        quads=q,
        vertex_map=np.arange(n),
        quad_source=np.c_[np.arange(len(q)), -np.ones(len(q), dtype=np.int64)],
        face_quad=np.arange(len(q)),
        face_twin=-np.ones(len(q), dtype=np.int64),
    )


def _axis(rows: int, length: float, bend: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A centre line bent in the x-z plane, with unit frame vectors (u, v) across it."""
    s = np.linspace(0.0, length, rows + 1)
    if bend == 0:
        c = np.c_[np.zeros_like(s), np.zeros_like(s), s]
        t = np.tile([0.0, 0.0, 1.0], (len(s), 1))
    else:
        rad = length / bend
        ang = s / rad
        c = np.c_[rad * (1 - np.cos(ang)), np.zeros_like(s), rad * np.sin(ang)]
        t = np.c_[np.sin(ang), np.zeros_like(s), np.cos(ang)]
    v = np.tile([0.0, 1.0, 0.0], (len(s), 1))
    u = np.cross(v, t)
    return c, u, v


def tube_part(n, rows, radius=1.0, ratio=1.0, length=10.0, bend=0.6, phase=0.3, tip=False):
    """An ``n``-sided tube of ``rows`` quad rows; one belt per column along the tube.

    Returns points, quads, belts as (faces, node_edges) and the true centre line; ``ratio`` is
    the cross-section's major/minor axis ratio (minor = ``radius``). With ``tip`` the last row
    is a fan into one vertex stored as trapezoids ``a, b, t, t``.
    """
    c, u, v = _axis(rows, length, bend)
    th = phase + 2 * np.pi * np.arange(n) / n
    ring = radius * (
        ratio * np.cos(th)[None, :, None] * u[:, None] + np.sin(th)[None, :, None] * v[:, None]
    )
    P = c[:, None, :] + ring
    nring = rows if tip else rows + 1
    idx = np.arange(nring * n).reshape(nring, n)
    pts = P[:nring].reshape(-1, 3)
    q = np.stack([idx[:-1], np.roll(idx[:-1], -1, 1), np.roll(idx[1:], -1, 1), idx[1:]], -1)
    quads = q.reshape(-1, 4)
    belts = []
    if tip:
        t = len(pts)
        pts = np.vstack([pts, c[-1:]])
        last = idx[-1]
        fan = np.stack([last, np.roll(last, -1), np.full(n, t), np.full(n, t)], -1)
        base = len(quads)
        quads = np.vstack([quads, fan])
    for j in range(n):
        faces = np.arange(nring - 1) * n + j
        ne = np.c_[idx[:, j], idx[:, (j + 1) % n]]
        if tip:
            faces = np.r_[faces, base + j]
            ne = np.vstack([ne, [t, t]])
        belts.append((faces, ne))
    return pts, quads, belts, c


def card_part(across, rows, width=2.0, length=10.0, x0=30.0):
    """An open card ``across`` quads wide: one belt per column, side by side."""
    x = x0 + np.linspace(0, width, across + 1)
    z = np.linspace(0, length, rows + 1)
    P = np.stack(np.broadcast_arrays(x[None, :], 0.0 * z[:, None], z[:, None]), -1)
    idx = np.arange((rows + 1) * (across + 1)).reshape(rows + 1, across + 1)
    quads = np.stack([idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]], -1).reshape(-1, 4)
    belts = [(np.arange(rows) * across + j, np.c_[idx[:, j], idx[:, j + 1]]) for j in range(across)]
    return P.reshape(-1, 3), quads, belts, None


def assemble(parts, shift=None):
    """Merge parts into one QuadMesh and Belts (belt order: part by part)."""
    pts, quads, belts = [], [], []
    v0 = f0 = 0
    for k, (P, Q, B, _) in enumerate(parts):
        off = np.zeros(3) if shift is None else np.asarray(shift) * k
        pts.append(P + off)
        quads.append(Q + v0)
        for faces, ne in B:
            belts.append(Belt(faces=np.asarray(faces) + f0, node_edges=np.asarray(ne) + v0))
        v0 += len(P)
        f0 += len(Q)
    qm = _quadmesh(np.vstack(pts), np.vstack(quads))
    fb = np.full(qm.n_quads, -1, dtype=np.int64)
    for i, b in enumerate(belts):
        fb[b.faces] = i
    return qm, Belts(belts=tuple(belts), face_belt=fb)


def axis_distance(centers: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Distance of each centre to the polyline ``line``."""
    a, b = line[:-1], line[1:]
    d = b - a
    t = np.einsum("pij,ij->pi", centers[:, None, :] - a[None], d) / np.einsum("ij,ij->i", d, d)
    t = np.clip(t, 0, 1)
    foot = a[None] + t[..., None] * d[None]
    return np.linalg.norm(centers[:, None, :] - foot, axis=2).min(axis=1)


# --------------------------------------------------------------------------- round tubes


@pytest.mark.parametrize("n", [4, 6, 8, 12])
def test_round_tube_is_one_pillar_on_the_axis(n):
    part = tube_part(n, rows=12)
    qm, belts = assemble([part])
    res = find_pillars(qm, belts, PillarParams())
    assert len(res.pillars) == 1
    p = res.pillars[0]
    assert sorted(p.belts) == list(range(n))
    assert (res.belt_pillar == 0).all()
    assert len(p.centers) == 13
    err = axis_distance(p.centers, part[3])
    assert err.mean() <= 0.1 * 1.0
    # Radius: mean boundary distance of a regular n-gon of circumradius 1 lies in (cos(pi/n), 1].
    assert np.all(p.radii > np.cos(np.pi / n) - 1e-9) and np.all(p.radii <= 1 + 1e-9)


def test_centres_follow_the_first_belts_strip_order():
    P, Q, B, line = tube_part(8, rows=10)
    B = [(f[::-1], ne[::-1]) if j % 2 else (f, ne) for j, (f, ne) in enumerate(B)]
    qm, belts = assemble([(P, Q, B, line)])
    res = find_pillars(qm, belts, PillarParams())
    assert len(res.pillars) == 1
    p = res.pillars[0]
    first = belts.belts[p.belts[0]]
    start = qm.points[first.node_edges[0]].mean(axis=0)
    end = qm.points[first.node_edges[-1]].mean(axis=0)
    assert np.linalg.norm(p.centers[0] - start) < np.linalg.norm(p.centers[0] - end)
    assert axis_distance(p.centers, line).mean() < 0.1


def test_belts_split_along_the_tube_still_make_one_pillar():
    P, Q, B, line = tube_part(6, rows=12)
    split = []
    for j, (f, ne) in enumerate(B):
        k = 4 + j % 3  # seams at different stations
        split += [(f[:k], ne[: k + 1]), (f[k:], ne[k:])]
    qm, belts = assemble([(P, Q, split, line)])
    res = find_pillars(qm, belts, PillarParams())
    assert len(res.pillars) == 1
    assert (res.belt_pillar == 0).all()
    assert len(res.pillars[0].centers) == 13
    assert axis_distance(res.pillars[0].centers, line).mean() < 0.1


def test_missing_station_is_interpolated():
    """Two faces of a column taken as crosswise belts: the loop between them is open."""
    P, Q, B, line = tube_part(8, rows=12)
    f0, ne0 = B[0]
    k = 6
    lones = []
    for f in f0[k : k + 2]:  # one-face belts whose node edges run along the tube
        q = Q[f]
        lones.append((np.array([f]), np.array([[q[0], q[3]], [q[1], q[2]]])))
    B = [(f0[:k], ne0[: k + 1]), *lones, (f0[k + 2 :], ne0[k + 2 :]), *B[1:]]
    qm, belts = assemble([(P, Q, B, line)])
    res = find_pillars(qm, belts, PillarParams())
    assert len(res.pillars) == 1
    p = res.pillars[0]
    assert len(p.centers) == 13
    assert res.stats["interpolated_stations"] == 1
    assert axis_distance(p.centers, line).mean() < 0.1
    assert (res.belt_pillar[1:3] == -1).all()  # the crosswise faces belong to no loop
    assert (np.delete(res.belt_pillar, [1, 2]) == 0).all()


def test_shorter_belt_limits_the_pillar_to_closed_stations():
    P, Q, B, line = tube_part(6, rows=12)
    f0, ne0 = B[0]
    B[0] = (f0[3:], ne0[3:])  # the first three faces of column 0 belong to no belt of this set
    qm, belts = assemble([(P, Q, B, line)])
    res = find_pillars(qm, belts, PillarParams())
    assert len(res.pillars) == 1
    assert len(res.pillars[0].centers) == 10
    assert axis_distance(res.pillars[0].centers, line).mean() < 0.1


def test_pointed_tip_ends_at_the_tip_vertex():
    part = tube_part(8, rows=12, tip=True)
    qm, belts = assemble([part])
    res = find_pillars(qm, belts, PillarParams())
    assert len(res.pillars) == 1
    p = res.pillars[0]
    assert len(p.centers) == 13
    assert np.allclose(p.centers[-1], part[3][-1])
    assert p.radii[-1] == 0.0
    assert axis_distance(p.centers, part[3]).mean() < 0.1


# --------------------------------------------------------------------------- flattened bundles


def _skin_clearance(p, qm, belts):
    """Per station: distance from the centre to the nearest node-edge segment of the bundle."""
    segs = np.concatenate([b.node_edges for b in belts.belts])
    a, b = qm.points[segs[:, 0]], qm.points[segs[:, 1]]
    d = b - a
    c = p.centers
    t = np.clip(
        np.einsum("pij,ij->pi", c[:, None] - a[None], d) / np.einsum("ij,ij->i", d, d), 0, 1
    )
    return np.linalg.norm(c[:, None] - (a[None] + t[..., None] * d[None]), axis=2).min(axis=1)


@pytest.mark.parametrize(("ratio", "n"), [(3.0, 12), (3.0, 24), (4.0, 16), (4.0, 24)])
def test_flattened_bundle_gives_two_to_four_pillars_inside(ratio, n):
    part = tube_part(n, rows=8, radius=1.0, ratio=ratio)
    qm, belts = assemble([part])
    res = find_pillars(qm, belts, PillarParams())
    assert 2 <= len(res.pillars) <= 4
    assert (res.belt_pillar >= 0).all()
    c, u, v = _axis(8, 10.0, 0.6)
    for p in res.pillars:
        assert len(p.centers) == 9
        rel = p.centers - c
        x, y = np.einsum("ij,ij->i", rel, u), np.einsum("ij,ij->i", rel, v)
        assert np.all((x / ratio) ** 2 + y**2 < 1)  # inside the ellipse
        # Clear of the skin: at least ~30% of the half-thickness (the minor semi-axis, 1.0).
        assert np.all(_skin_clearance(p, qm, belts) >= 0.3)
    # Every pillar is a continuous tube of adjacent belts (one run around the loop or two).
    for p in res.pillars:
        assert len(p.belts) >= 2


# --------------------------------------------------------------------------- cards and mixes


def test_open_card_never_becomes_a_pillar():
    qm, belts = assemble([card_part(5, 10)])
    res = find_pillars(qm, belts, PillarParams())
    assert res.pillars == ()
    assert (res.belt_pillar == -1).all()


def test_mixed_asset_keeps_cards_as_belts_and_tubes_as_pillars():
    parts = [tube_part(8, 10), card_part(4, 10, x0=20), tube_part(6, 9, tip=True), card_part(1, 6)]
    qm, belts = assemble(parts, shift=(0.0, 10.0, 0.0))
    res = find_pillars(qm, belts, PillarParams())
    assert len(res.pillars) == 2
    kinds = np.repeat(["tube", "card", "tube", "card"], [8, 4, 6, 1])
    assert (res.belt_pillar[kinds == "card"] == -1).all()
    assert (res.belt_pillar[:8] == res.belt_pillar[0]).all()
    assert (res.belt_pillar[12:18] == res.belt_pillar[12]).all()
    assert res.belt_pillar[0] != res.belt_pillar[12] and res.belt_pillar[12] >= 0


def test_disabled_gives_no_pillars():
    qm, belts = assemble([tube_part(8, 10)])
    res = find_pillars(qm, belts, PillarParams(enabled=False))
    assert res.pillars == () and (res.belt_pillar == -1).all()


@pytest.mark.parametrize("engine", ["triangle", "earclip"])
def test_both_engines_give_the_same_pillars(engine):
    if not has_triangle():
        pytest.skip("compares with Triangle, which is not installed (the earclip-only CI run)")
    qm, belts = assemble([tube_part(20, 6, ratio=3.5)])
    ref = find_pillars(qm, belts, PillarParams(engine="triangle"))
    res = find_pillars(qm, belts, PillarParams(engine=engine))
    assert np.array_equal(res.belt_pillar, ref.belt_pillar)


# --------------------------------------------------------------------------- kernels


def test_polygon_centroid_is_the_area_centroid():
    # An L: unit squares at (0,0), (1,0), (0,1) -> area 3, centroid (5/6, 5/6); vertex mean differs.
    L = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=float)
    X = np.c_[L, np.full(len(L), 4.0)][None]
    c, a, r = polygon_centroids(X)
    assert np.allclose(c[0], [5 / 6, 5 / 6, 4.0])
    assert np.isclose(a[0], 3.0)
    assert not np.allclose(c[0, :2], L.mean(axis=0))
    assert r[0] > 0


@pytest.mark.parametrize("n", [4, 5, 6, 8, 12, 16, 32])
def test_round_loop_is_one_region(n):
    th = np.linspace(0, 2 * np.pi, n, endpoint=False)
    regions = partition_loop(np.c_[np.cos(th), np.sin(th)])
    assert len(regions) == 1 and np.array_equal(regions[0], np.arange(n))


def test_wide_loop_regions_are_round_and_cover_it():
    th = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    P = np.c_[4 * np.cos(th), np.sin(th)]
    regions = partition_loop(P, min_roundness=0.45)
    assert 2 <= len(regions) <= 4
    assert np.array_equal(np.unique(np.concatenate(regions)), np.arange(24))
    whole = roundness(4 * np.pi, 2 * np.pi * np.sqrt((16 + 1) / 2))  # ~ the ellipse's quotient
    for r in regions:
        Q = P[r]
        area = 0.5 * abs(
            np.dot(Q[:, 0], np.roll(Q[:, 1], -1)) - np.dot(np.roll(Q[:, 0], -1), Q[:, 1])
        )
        per = np.linalg.norm(np.roll(Q, -1, axis=0) - Q, axis=1).sum()
        assert roundness(area, per) >= max(0.45, float(whole))


# --------------------------------------------------------------------------- through the pipeline


def _through_pipeline(hair):
    from hairrig_usd.params import BeltParams, PreprocessParams
    from hairrig_usd.stages.belts import find_belts
    from hairrig_usd.stages.preprocess import preprocess
    from hairrig_usd.types import HairMesh

    mesh = HairMesh(
        name="/hair",
        points=hair.points,
        face_counts=hair.face_counts,
        face_indices=hair.face_indices,
    )
    qm = preprocess(mesh, PreprocessParams())
    belts = find_belts(qm, BeltParams())
    res = find_pillars(qm, belts, PillarParams())
    # Strand of every belt (by the original faces of its quads).
    fs = hair.face_strand()
    belt_strand = np.array(
        [np.bincount(fs[qm.quad_source[b.faces, 0]]).argmax() for b in belts.belts]
    )
    return qm, belts, res, belt_strand


@pytest.mark.parametrize("sides", [4, 6, 8, 12])
@pytest.mark.parametrize("variant", ["plain", "triangulate", "split_seams", "tip"])
def test_synthetic_tubes_one_pillar_each_on_the_axis(sides, variant):
    from hairrig_usd.testing.synth import make_hair

    kinds = ("tube_tip",) if variant == "tip" else ("tube",)
    opts = {v: True for v in ("triangulate", "split_seams") if v == variant}
    hair = make_hair(kinds=kinds, n_strands=3, seed=sides, sides=(sides, sides), **opts)
    _, _, res, belt_strand = _through_pipeline(hair)
    assert len(res.pillars) == 3
    assert (res.belt_pillar >= 0).all()
    for p in res.pillars:
        strands = set(belt_strand[list(p.belts)].tolist())
        assert len(strands) == 1
        s = hair.strands[strands.pop()]
        assert axis_distance(p.centers, s.centerline).mean() <= 0.1 * s.radius
        assert len(p.centers) >= len(s.centerline) - 1
        if variant == "tip":
            assert np.isclose(p.centers[[0, -1]], s.centerline[-1]).all(axis=1).any()
            assert p.radii[0] == 0.0 or p.radii[-1] == 0.0


def test_synthetic_flat_bundles_split_into_pillars_inside():
    from hairrig_usd.testing.synth import make_hair

    hair = make_hair(
        kinds=("flat_bundle",), n_strands=4, seed=3, sides=(14, 18), flat_ratio=(3.0, 4.5)
    )
    qm, belts, res, belt_strand = _through_pipeline(hair)
    assert (res.belt_pillar >= 0).all()
    per = np.bincount([belt_strand[p.belts[0]] for p in res.pillars], minlength=4)
    assert np.all((per >= 2) & (per <= 4))
    for p in res.pillars:
        sid = belt_strand[p.belts[0]]
        s = hair.strands[sid]
        own = Belts(
            belts=tuple(b for b, k in zip(belts.belts, belt_strand, strict=True) if k == sid),
            face_belt=belts.face_belt,
        )
        clear = _skin_clearance(p, qm, own)
        assert np.all(clear >= 0.3 * s.thickness)
        # Inside: nearer the centre line than the major semi-axis.
        assert np.all(axis_distance(p.centers, s.centerline) < s.radius)


def test_synthetic_mixed_asset_cards_stay_belts():
    from hairrig_usd.testing.synth import make_hair

    kinds = ("card", "tube", "ribbon", "tube_tip", "card", "flat_bundle")
    hair = make_hair(kinds=kinds, n_strands=12, seed=5, sides=(8, 12))
    _, _, res, belt_strand = _through_pipeline(hair)
    kind = np.array([hair.strands[k].kind for k in belt_strand])
    sheet = np.isin(kind, ["card", "ribbon"])
    assert (res.belt_pillar[sheet] == -1).all()
    assert (res.belt_pillar[~sheet] >= 0).all()
    tubes = {k for k in belt_strand[~sheet].tolist() if hair.strands[k].kind != "flat_bundle"}
    owners = {belt_strand[p.belts[0]] for p in res.pillars}
    assert tubes <= owners


@pytest.mark.parametrize("sides", [8, 12])
def test_tube_with_end_cap_takes_its_cap_belts(sides):
    from hairrig_usd.params import BeltParams, PreprocessParams
    from hairrig_usd.stages.belts import find_belts
    from hairrig_usd.stages.preprocess import preprocess
    from hairrig_usd.types import HairMesh

    P, Q, _, line = tube_part(sides, 10)
    ring = np.arange(sides) + 10 * sides
    faces = [*map(list, Q), list(ring[::-1])]  # an n-gon closing the far end
    mesh = HairMesh(
        name="/capped",
        points=P,
        face_counts=np.array([len(f) for f in faces]),
        face_indices=np.concatenate(faces),
    )
    qm = preprocess(mesh, PreprocessParams())
    belts = find_belts(qm, BeltParams())
    assert len(belts.belts) > sides  # the cap makes belts of its own
    res = find_pillars(qm, belts, PillarParams())
    assert len(res.pillars) == 1
    assert (res.belt_pillar == 0).all()
    assert res.stats["cap_belts"] >= 1
    assert axis_distance(res.pillars[0].centers, line).mean() < 0.1


def test_fan_tip_paired_into_quads_still_closes_the_pillar():
    """Fan triangles paired two by two into quads (a, b, c, t), each a belt of its own."""
    n = 8
    P, Q, B, line = tube_part(n, rows=10)
    last = np.arange(n) + 10 * n
    t = len(P)
    P = np.vstack([P, line[-1] + (line[-1] - line[-2])])  # the apex one station further on
    fan = np.array([[last[j], last[(j + 1) % n], last[(j + 2) % n], t] for j in range(0, n, 2)])
    base = len(Q)
    Q = np.vstack([Q, fan])
    B = [*B, *[(np.array([base + i]), np.array([f[:2], [t, f[2]]])) for i, f in enumerate(fan)]]
    qm, belts = assemble([(P, Q, B, line)])
    res = find_pillars(qm, belts, PillarParams())
    assert len(res.pillars) == 1
    assert (res.belt_pillar == 0).all()
    p = res.pillars[0]
    assert len(p.centers) == 12
    assert np.allclose(p.centers[-1], P[t]) and p.radii[-1] == 0.0


def test_scalp_dome_is_flagged_stubby():
    from hairrig_usd.testing.synth import make_hair

    hair = make_hair(kinds=("tube",), n_strands=2, seed=1, sides=(8, 8), scalp_cap=True)
    _, _, res, belt_strand = _through_pipeline(hair)
    kinds = [hair.strands[belt_strand[p.belts[0]]].kind for p in res.pillars]
    assert kinds.count("tube") == 2
    stubby = [d for d in res.diagnostics if d.code == "pillar-stubby"]
    assert len(stubby) == kinds.count("cap") == 1


def test_batched_planes_are_each_rings_plane_bit_for_bit():
    from hairrig_usd.stages.pillars import _plane_2d, _planes_2d

    rng = np.random.default_rng(5)
    pts = rng.standard_normal((400, 3)) * 30 + rng.standard_normal(3) * 100
    rings = [rng.choice(400, int(n), replace=False) for n in rng.integers(4, 60, 40)]
    for ring, flat in zip(rings, _planes_2d(rings, pts), strict=True):
        assert np.array_equal(flat, _plane_2d(pts[ring]))
