"""The lock phase's layer merging: cards stacked into one lock are one, neighbours are not;
wide sheets get evenly spaced chains by their width along the surface, a cap's rim no more."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from hairrig_usd.geometry import polyline
from hairrig_usd.params import ChainParams, LockParams, RigParams
from hairrig_usd.pipeline import run
from hairrig_usd.stages.locks import merge_layers
from hairrig_usd.testing import realistic as R
from hairrig_usd.types import HairMesh, Lock, QuadMesh

WIDTH = 0.2


def _cards(
    offsets: list[tuple[float, float]], lengths: list[float], widths: list[float] | None = None
):
    """Flat cards hanging down -y, ``widths`` (default WIDTH) across x, each ``(x, z)`` off the
    first, as a QuadMesh and one Lock per card along its middle."""
    points, quads, locks = [], [], []
    for (x, z), length, width in zip(offsets, lengths, widths or [WIDTH] * len(offsets)):
        ys = -np.linspace(0.0, length, 21)
        xs = x + np.array([-0.5, 0.0, 0.5]) * width
        grid = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
        base = sum(len(p) for p in points)
        points.append(np.c_[grid[:, 0], grid[:, 1], np.full(len(grid), z)])
        i, j = np.meshgrid(np.arange(2), np.arange(20), indexing="ij")
        v = base + 21 * i.ravel() + j.ravel()
        own = np.stack([v, v + 21, v + 22, v + 1], axis=1)
        first = sum(len(q) for q in quads)
        quads.append(own)
        line = np.c_[np.full(21, x), ys, np.full(21, z)]
        locks.append(Lock("lock", 0, line, np.full(21, width), first + np.arange(len(own)), "test"))
    pts, qs = np.concatenate(points), np.concatenate(quads)
    qm = QuadMesh(
        pts,
        qs,
        np.arange(len(pts)),
        np.c_[np.arange(len(qs)), np.full(len(qs), -1)],
        np.arange(len(qs)),
        np.full(len(qs), -1),
    )
    return qm, locks


def test_stacked_cards_are_one_lock():
    # each card half a width off the one below and a fifth across it: too far for the line
    # distance alone (0.35 x width), but lying over it; lengths differ so samples stagger
    qm, locks = _cards([(0.0, 0.0), (0.04, 0.09), (0.0, 0.18)], [1.0, 0.86, 0.93])
    merged = merge_layers(locks, qm, 0.35, 0.5)
    assert len(merged) == 1
    assert len(merged[0].quads) == qm.n_quads


def test_cards_side_by_side_stay_apart():
    qm, locks = _cards([(0.0, 0.0), (WIDTH, 0.0), (2 * WIDTH, 0.01)], [1.0, 0.9, 0.95])
    assert len(merge_layers(locks, qm, 0.35, 0.5)) == 3


def test_cards_far_off_each_others_face_stay_apart():
    qm, locks = _cards([(0.0, 0.0), (0.0, 0.8 * WIDTH)], [1.0, 0.95])
    assert len(merge_layers(locks, qm, 0.35, 0.5)) == 2


def test_narrow_strip_on_a_wide_card_is_its_own_lock():
    # a strip a sixth of the card's width, lying on its face a strip's width from its middle:
    # within 0.35 of the two widths' mean of the card's line, but a lock an artist bones apart
    qm, locks = _cards([(0.0, 0.0), (WIDTH / 6, 0.01)], [1.0, 0.9], [WIDTH, WIDTH / 6])
    assert len(merge_layers(locks, qm, 0.35, 0.5)) == 2
    # the same strip on its own line's middle is a layer of the card
    qm, locks = _cards([(0.0, 0.0), (0.0, 0.005)], [1.0, 0.9], [WIDTH, WIDTH / 6])
    assert len(merge_layers(locks, qm, 0.35, 0.5)) == 1


@pytest.mark.parametrize("style", ["layered", "bob"])
def test_realistic_layered_locks_get_one_chain(style):
    hair = R.make_head(style, 0)
    rig = run(hair.meshes(), RigParams(chains=ChainParams(up=tuple(float(u) for u in hair.up))))
    face_lock = hair.face_lock()
    chains = {i: 0 for i, lk in enumerate(hair.locks) if lk.kind == "layered"}
    assert chains
    for p, mr in zip(hair.prims, rig.meshes):
        qlock = face_lock[p.faces[0] : p.faces[1]][mr.quads.quad_source[:, 0]]
        qc = mr.chains.quad_chain
        for c in np.unique(qc[qc >= 0]):  # a chain counts on the lock owning most of its quads
            owner = np.bincount(qlock[qc == c]).argmax()
            if owner in chains:
                chains[owner] += 1
    assert all(n == 1 for n in chains.values()), chains


def _truth_chains(hair, rig) -> dict[int, list[np.ndarray]]:
    """Each truth lock's chains (joints), a chain counting on the lock owning most of its quads."""
    face_lock = hair.face_lock()
    out: dict[int, list[np.ndarray]] = {}
    for p, mr in zip(hair.prims, rig.meshes):
        qlock = face_lock[p.faces[0] : p.faces[1]][mr.quads.quad_source[:, 0]]
        qc = mr.chains.quad_chain
        for c in np.unique(qc[qc >= 0]):
            owner = int(np.bincount(qlock[qc == c]).argmax())
            out.setdefault(owner, []).append(mr.chains.chains[c].joints)
    return out


SUITE_VARIANTS = [  # the realistic suite's seeds, spaces and damage
    (0, "vrm", R.EXPORT),
    (1, "zup_cm", R.HEAVY),
    (2, "mmd", replace(R.EXPORT, uv="none")),
    (3, "part", R.EXPORT),
]


@pytest.mark.parametrize("seed,space,defects", SUITE_VARIANTS)
def test_realistic_cape_gets_a_chain_per_band(seed, space, defects):
    # a cape curving round the back of the head is wider along its surface than its chord, and
    # its level sets may start on part of its top edge (its centre line then runs long): it
    # still gets one chain per band, each along its band
    hair = R.make_head("cape", seed, space=space, defects=defects)
    rig = run(hair.meshes(), RigParams(chains=ChainParams(up=tuple(float(u) for u in hair.up))))
    (cape,) = [i for i, lk in enumerate(hair.locks) if lk.kind == "cape"]
    joints = _truth_chains(hair, rig).get(cape, [])
    truth = hair.locks[cape].chains
    assert len(joints) == len(truth) >= 2
    for band in truth:  # some chain runs along each band, root to tip
        off = [polyline.point_segment_distance(band, j)[0].mean() for j in joints]
        assert min(off) < 0.05 * hair.diag


@pytest.mark.parametrize("paper", [True, False])
def test_curved_wide_sheet_gets_evenly_spaced_chains(paper):
    # a sheet round the back of the head, 2.6 rad of a cylinder (radius 0.12) about the up axis
    # through the head centre, hanging 0.55 x its surface width: its chord is under half its
    # length, its width along the surface over it: two chains, one down each half, by its
    # locks' own lines as by the paper's strands of its belts
    r, span = 0.12, 2.6
    length = span * r / 0.55
    phi = np.pi + np.linspace(-0.5, 0.5, 27) * span
    y = -np.linspace(0.0, length, 21)
    grid = np.stack(np.meshgrid(phi, y, indexing="ij"), axis=-1).reshape(-1, 2)
    pts = np.c_[r * np.sin(grid[:, 0]), grid[:, 1], r * np.cos(grid[:, 0])]
    i, j = np.meshgrid(np.arange(26), np.arange(20), indexing="ij")
    v = 21 * i.ravel() + j.ravel()
    quads = np.stack([v, v + 21, v + 22, v + 1], axis=1)
    mesh = HairMesh("/Hair/cape", pts, np.full(len(quads), 4), quads.ravel())
    params = RigParams(
        locks=LockParams(strand_lines=paper),
        chains=ChainParams(up=(0.0, 1.0, 0.0), head_center=(0.0, 0.0, 0.0)),
    )
    rig = run([mesh], params)
    assert len(rig.chains) == 2
    az = sorted(
        float(np.arctan2(-ch.joints[:, 0].mean(), -ch.joints[:, 2].mean())) for ch in rig.chains
    )  # from the back of the head, round the up axis
    assert np.allclose(az, [-0.25 * span, 0.25 * span], atol=0.1)  # the middles of the halves


@pytest.mark.parametrize("seed,space,defects", SUITE_VARIANTS)
def test_realistic_cap_rim_gets_no_more_bands(seed, space, defects):
    # a bare scalp cap reaching lower at the back (the ahoge heads), told a head centre a third
    # of its radius too high (as the hull-bound estimate was before the bare-bowl refit), has a
    # wide rim below where it wraps the head, its rows rings round the head near the crown:
    # those keep their chord, and the surface measure adds no bands to the rim (the iso-curve
    # length as the width gave two of these caps a third chain, the run square to the line one
    # of them); the tufts keep one chain each
    hair = R.make_head("ahoge", seed, space=space, defects=defects)
    up = np.asarray(hair.up, dtype=float) / np.linalg.norm(hair.up)
    high = tuple(float(v) for v in hair.head_center + hair.head_radius / 3 * up)
    params = ChainParams(up=tuple(float(u) for u in up), head_center=high)
    rig = run(hair.meshes(), RigParams(chains=params))
    chains = _truth_chains(hair, rig)
    kinds = [lk.kind for lk in hair.locks]
    assert len(chains.get(kinds.index("cap"), [])) <= 2
    assert all(len(chains.get(i, [])) == 1 for i, k in enumerate(kinds) if k == "ahoge")


@pytest.mark.parametrize("seed,space,defects", SUITE_VARIANTS)
def test_realistic_bare_cap_is_the_head(seed, space, defects):
    # the ahoge heads: a bare scalp cap only two tufts grow from (no cap by its growers) and no
    # hanging hair; the hair's hull ends at the cap's rim, above the head centre, so the
    # estimate sits high under the crown. The cap's own sphere is the head: refitted on it,
    # the whole cap rides rigidly (no chain on its rim) and each tuft keeps its chain.
    hair = R.make_head("ahoge", seed, space=space, defects=defects)
    rig = run(hair.meshes(), RigParams(chains=ChainParams(up=tuple(float(u) for u in hair.up))))
    assert rig.root_method == "estimated from the scalp cap"
    assert np.linalg.norm(rig.head_center - hair.head_center) < 0.1 * hair.head_radius
    chains = _truth_chains(hair, rig)
    kinds = [lk.kind for lk in hair.locks]
    assert not chains.get(kinds.index("cap"))
    assert all(len(chains.get(i, [])) == 1 for i, k in enumerate(kinds) if k == "ahoge")


def test_triangle_areas_by_columns_are_the_row_formula_bit_for_bit():
    from types import SimpleNamespace

    from hairrig_usd.geometry.vectors import cross, norms
    from hairrig_usd.stages.locks import _tri_areas, surface

    rng = np.random.default_rng(3)
    pts = rng.normal(size=(60, 3)) * [1.0, 1e-3, 1e3]
    quads = rng.integers(0, 60, size=(40, 4))
    s = surface(SimpleNamespace(points=pts, quads=quads))  # surface reads these two only
    t = np.array([0, 5, 5, len(s.tris) - 1, 2])
    p = s.points[s.tris[t]]
    want = 0.5 * norms(cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]))
    assert np.array_equal(_tri_areas(s, t), want)


def test_slab_links_are_every_distinct_pair_of_consecutive_slab_nodes_of_a_triangle():
    from types import SimpleNamespace

    from hairrig_usd.stages.locks import level_slabs, surface

    rng = np.random.default_rng(4)
    pts = rng.normal(size=(80, 3))
    s = surface(SimpleNamespace(points=pts, quads=rng.integers(0, 80, size=(120, 4))))
    sl = level_slabs(s, 3.0 * (pts[:, 1] - pts[:, 1].min()))
    nxt = np.flatnonzero(sl.pair_slab < sl.tri_hi[sl.pair_tri])
    want = np.unique(np.stack([sl.pair_node[nxt], sl.pair_node[nxt + 1]], axis=1), axis=0)
    assert len(want) > 10 and np.array_equal(sl.links, want)


def test_dijkstra_links_join_the_corners_facing_each_shared_edge():
    from types import SimpleNamespace

    from hairrig_usd.stages.locks import _edge_graph, surface

    # a strip of two quads: four triangles, three interior edges
    pts = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [1, 1, 0], [2, 1, 0]], float)
    s = surface(SimpleNamespace(points=pts, quads=np.array([[0, 1, 4, 3], [1, 2, 5, 4]])))
    plain, linked = _edge_graph(s), _edge_graph(s, across=True)
    extra = (linked - plain).tocoo()
    got = {tuple(sorted(p)) for p in zip(extra.row.tolist(), extra.col.tolist())}
    want = set()
    for a, b in s.twins // 3:
        ta, tb = set(s.tris[a].tolist()), set(s.tris[b].tolist())
        want.add(tuple(sorted((ta - tb) | (tb - ta))))
    assert len(want) == 3 and got == want
    assert np.allclose(
        extra.data, [np.linalg.norm(pts[i] - pts[j]) for i, j in zip(extra.row, extra.col)]
    )


@pytest.mark.parametrize("with_keep", [False, True])
def test_surface_keeps_the_quads_triangles_with_no_repeated_corner_in_order(with_keep):
    from types import SimpleNamespace

    from hairrig_usd.geometry.proximity import quad_triangles
    from hairrig_usd.stages.locks import surface

    rng = np.random.default_rng(6)
    quads = rng.integers(0, 50, size=(200, 4))
    quads[::3, 3] = quads[::3, 2]  # trapezoids: the apex repeated
    quads[::7, 1] = quads[::7, 0]
    keep = rng.random(200) < 0.7 if with_keep else None
    s = surface(SimpleNamespace(points=rng.normal(size=(50, 3)), quads=quads), keep)
    tris, src = quad_triangles(quads)
    ok = (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])
    if keep is not None:
        ok &= keep[src]
    assert np.array_equal(s.tris, tris[ok]) and np.array_equal(s.tri_quad, src[ok])
