"""Belt division (§3.2 (2)): strips, cards, tubes, kinks, the split rule, sheets."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hairrig_usd.errors import GeometryError, UsageError
from hairrig_usd.geometry.quads import face_cores, quad_adjacency
from hairrig_usd.params import BeltParams
from hairrig_usd.stages.belts import find_belts
from hairrig_usd.stages.preprocess import preprocess
from hairrig_usd.testing.data import need
from hairrig_usd.testing.meshgen import hair_mesh, quad_mesh, read_obj_faces
from hairrig_usd.types import Belts, HairMesh, QuadMesh

# --- builders --------------------------------------------------------------------------------


def grid_quads(rows: int, cols: int, closed: bool = False, offset: int = 0) -> np.ndarray:
    """Quads of a (rows + 1) x (cols [+ 1]) vertex grid; quad ``(i, j)`` is row ``i * cols + j``.

    Slots 0 and 2 of every quad are its edges across the rows (at stations i and i + 1).
    """
    w = cols if closed else cols + 1
    i, j = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    i, j = i.ravel(), j.ravel()
    j1 = (j + 1) % w if closed else j + 1
    return offset + np.stack([i * w + j, i * w + j1, (i + 1) * w + j1, (i + 1) * w + j], axis=1)


def bent_sheet(
    rows: int,
    cols: int,
    *,
    width: float = 0.3,
    height: float = 1.0,
    bend_deg: float = 0.0,
    tube: bool = False,
    jitter: float = 0.0,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """A card (``cols`` quads across, each ``width``) or a tube (``cols`` sides), ``rows`` quads
    of ``height`` long, bending by ``bend_deg`` about the x axis at every station."""
    rng = np.random.default_rng(seed)
    phi = np.radians(bend_deg) * np.arange(rows + 1)
    tangent = np.stack([np.zeros_like(phi), np.cos(phi), np.sin(phi)], axis=1)
    normal = np.stack([np.zeros_like(phi), -np.sin(phi), np.cos(phi)], axis=1)
    steps = np.vstack([np.zeros(3), height * 0.5 * (tangent[1:] + tangent[:-1])])
    center = np.cumsum(steps, axis=0)
    if tube:
        radius = width / (2 * math.sin(math.pi / cols))
        theta = 2 * math.pi * np.arange(cols) / cols
        across = radius * (
            np.cos(theta)[None, :, None] * np.array([1.0, 0.0, 0.0])[None, None, :]
            + np.sin(theta)[None, :, None] * normal[:, None, :]
        )
    else:
        x = width * (np.arange(cols + 1) - cols / 2)
        across = x[None, :, None] * np.array([1.0, 0.0, 0.0])[None, None, :]
        across = np.broadcast_to(across, (rows + 1, cols + 1, 3))
    pts = (center[:, None, :] + across).reshape(-1, 3)
    pts = pts + rng.normal(scale=jitter * min(width, height), size=pts.shape)
    return pts, grid_quads(rows, cols, closed=tube)


# --- invariants ------------------------------------------------------------------------------


def check_invariants(mesh: QuadMesh, belts: Belts) -> None:
    """Partition, strip order and rails of every belt."""
    nq = mesh.n_quads
    allf = np.concatenate([b.faces for b in belts.belts]) if belts.belts else np.zeros(0, int)
    assert np.array_equal(np.sort(allf), np.arange(nq)), "belts must partition the quads"
    for i, b in enumerate(belts.belts):
        assert np.all(belts.face_belt[b.faces] == i)
        assert b.node_edges.shape == (b.n_faces + 1, 2)
        for k, f in enumerate(b.faces.tolist()):
            q = mesh.quads[f].tolist()
            slots = [(q[s], q[(s + 1) % 4]) for s in range(4)]
            into = tuple(b.node_edges[k].tolist())
            out = tuple(b.node_edges[k + 1].tolist())
            # (a trapezoid's collapsed slot t-t counts: a belt may start at a tip)
            s_in = [s for s in range(4) if sorted(slots[s]) == sorted(into)]
            assert s_in, f"node edge {k} of belt {i} is not an edge of its quad"
            s_out = [(s + 2) % 4 for s in s_in]
            assert any(sorted(slots[s]) == sorted(out) for s in s_out), "leaves by the opposite"
            # Rails: the first vertices of both node edges are joined by a side of the quad.
            rail = {into[0], out[0]}
            sides = [set(slots[(s + 1) % 4]) for s in s_in] + [
                set(slots[(s + 3) % 4]) for s in s_in
            ]
            assert any(rail == side or rail <= side for side in sides)
        if b.closed:
            assert set(b.node_edges[0].tolist()) == set(b.node_edges[-1].tolist())
    for sheet in belts.sheets:
        assert len(sheet) >= 2 and len(set(sheet)) == len(sheet)


def shared_edge(mesh: QuadMesh, f: int, g: int) -> set[int]:
    return set(mesh.quads[f].tolist()) & set(mesh.quads[g].tolist())


def belt_sets(belts: Belts) -> set[frozenset[int]]:
    return {frozenset(b.faces.tolist()) for b in belts.belts}


P = BeltParams()

# --- examples --------------------------------------------------------------------------------


def test_straight_strip_is_one_belt_in_order():
    pts, quads = bent_sheet(10, 1)
    mesh = quad_mesh(pts, quads)
    res = find_belts(mesh, P)
    check_invariants(mesh, res)
    assert len(res.belts) == 1
    b = res.belts[0]
    assert b.n_faces == 10 and not b.closed
    faces = b.faces.tolist()
    assert faces in (list(range(10)), list(range(9, -1, -1)))
    # Node edges are the rows' cross edges, station after station.
    stations = [{2 * i, 2 * i + 1} for i in range(11)]
    got = [set(e) for e in b.node_edges.tolist()]
    assert got in (stations, stations[::-1])
    for i in range(9):
        assert set(b.node_edges[i + 1].tolist()) <= shared_edge(mesh, faces[i], faces[i + 1])
    assert res.sheets == ()
    assert res.stats["n_belts"] == 1 and res.stats["share_faces_in_belts_ge3"] == 1.0


def test_card_three_wide_is_one_sheet_in_order():
    pts, quads = bent_sheet(10, 3, width=0.3, height=1.0, bend_deg=5)
    mesh = quad_mesh(pts, quads)
    res = find_belts(mesh, P)
    check_invariants(mesh, res)
    assert len(res.belts) == 3
    columns = {frozenset(range(j, 30, 3)) for j in range(3)}
    assert belt_sets(res) == columns
    assert len(res.sheets) == 1 and len(res.sheets[0]) == 3
    middle = res.sheets[0][1]
    assert set(res.belts[middle].faces.tolist()) == set(range(1, 30, 3))
    assert res.stats["n_sheets"] == 1


def test_tube_is_lengthwise_belts_and_no_sheet():
    pts, quads = bent_sheet(10, 8, width=0.3, height=1.0, tube=True, bend_deg=4)
    mesh = quad_mesh(pts, quads)
    res = find_belts(mesh, P)
    check_invariants(mesh, res)
    assert belt_sets(res) == {frozenset(range(j, 80, 8)) for j in range(8)}
    assert not any(b.closed for b in res.belts)
    assert res.sheets == ()


def test_tube_of_short_wide_quads_is_divided_lengthwise():
    # Every quad's longer core runs around the tube: the paper's rule alone gives rings.
    pts, quads = bent_sheet(10, 8, width=1.0, height=0.3, tube=True)
    mesh = quad_mesh(pts, quads)
    _, axis = face_cores(pts, quads)
    assert np.all(axis == 1)  # cores around the tube
    res = find_belts(mesh, P)
    check_invariants(mesh, res)
    assert belt_sets(res) == {frozenset(range(j, 80, 8)) for j in range(8)}
    assert res.stats["seeds_other_core"] >= 1
    assert res.sheets == ()


def test_one_row_band_stays_a_ring():
    pts, quads = bent_sheet(1, 8, width=1.0, height=0.3, tube=True)
    mesh = quad_mesh(pts, quads)
    res = find_belts(mesh, P)
    check_invariants(mesh, res)
    assert len(res.belts) == 1 and res.belts[0].closed and res.belts[0].n_faces == 8
    assert res.stats["n_closed"] == 1


def kinked_strip(turn_deg: float, rows_each: int = 5, half_width: float = 0.15):
    """A flat strip in the xy plane turning by ``turn_deg`` at one station."""
    d0 = np.array([0.0, 1.0, 0.0])
    t = math.radians(turn_deg)
    d1 = np.array([-math.sin(t), math.cos(t), 0.0])
    centers = [i * d0 for i in range(rows_each + 1)]
    centers += [centers[-1] + i * d1 for i in range(1, rows_each + 1)]
    dirs = [d0] * rows_each + [(d0 + d1) / np.linalg.norm(d0 + d1)] + [d1] * rows_each
    pts = []
    for c, d in zip(centers, dirs, strict=True):
        perp = np.array([d[1], -d[0], 0.0])
        scale = half_width / max(float(np.dot(perp, np.array([d0[1], -d0[0], 0.0]))), 0.2)
        if d is dirs[rows_each]:
            pts += [c - scale * perp, c + scale * perp]
        else:
            pts += [c - half_width * perp, c + half_width * perp]
    return np.array(pts), grid_quads(2 * rows_each, 1)


@pytest.mark.parametrize("turn", [120.0, 90.0])
def test_sharp_kink_splits_the_strip(turn):
    pts, quads = kinked_strip(turn)
    mesh = quad_mesh(pts, quads)
    res = find_belts(mesh, P)
    check_invariants(mesh, res)
    assert belt_sets(res) == {frozenset(range(5)), frozenset(range(5, 10))}


def test_gentle_kink_keeps_one_belt():
    pts, quads = kinked_strip(30.0)
    mesh = quad_mesh(pts, quads)
    res = find_belts(mesh, P)
    check_invariants(mesh, res)
    assert len(res.belts) == 1


def test_fold_threshold_alone_stops_growth():
    # Bend the strip out of its plane by 90 degrees at one station: the turn is allowed here
    # (max_turn 180), so only the fold between normals decides.
    pts, quads = bent_sheet(2, 1, height=1.0, bend_deg=90)
    mesh = quad_mesh(pts, quads)
    strict = find_belts(mesh, BeltParams(max_turn_deg=180, max_fold_deg=75))
    loose = find_belts(mesh, BeltParams(max_turn_deg=180, max_fold_deg=100))
    assert len(strict.belts) == 2 and len(loose.belts) == 1


def test_inconsistent_winding_does_not_break_a_strip():
    pts, quads = bent_sheet(10, 1, bend_deg=20)
    quads = quads.copy()
    # Reverse every other quad and rotate its slots, so windings and slot numbers disagree.
    quads[1::2] = quads[1::2, ::-1]
    quads[2::4] = np.roll(quads[2::4], 1, axis=1)
    mesh = quad_mesh(pts, quads)
    res = find_belts(mesh, P)
    check_invariants(mesh, res)
    assert len(res.belts) == 1 and res.belts[0].n_faces == 10


def test_trapezoid_tip_ends_the_belt():
    pts, quads = bent_sheet(4, 1)
    tip = np.array([[0.0, 4.8, 0.0]])
    quads = np.vstack([quads, [[8, 9, 10, 10]]])  # a, b, t, t on the last cross edge
    mesh = quad_mesh(np.vstack([pts, tip]), quads)
    res = find_belts(mesh, P)
    check_invariants(mesh, res)
    assert len(res.belts) == 1
    ne = res.belts[0].node_edges
    tip_end = ne[-1] if res.belts[0].faces[-1] == 4 else ne[0]
    assert tip_end.tolist() == [10, 10]


def t_junction(bar_end_width: float):
    """A bar of 7 quads along x (y in [0, 1]) and a stem of 5 quads below its middle quad.

    Returns the mesh and the quad indices of the bar's left part, middle, right part and stem.
    """
    xs = np.array([0.0, 2, 4, 6, 8, 10, 12, 14])
    xs[0] = xs[1] - bar_end_width
    xs[-1] = xs[-2] + bar_end_width
    bar_pts = np.array([[x, y, 0.0] for y in (0.0, 1.0) for x in xs])
    bar = grid_quads(1, 7)
    # Stem: x in [6, 8], y from -15 up to 0, sharing the bar's vertices 3 and 4 at y = 0.
    stem_pts = np.array([[x, -3.0 * k, 0.0] for k in range(5, 0, -1) for x in (6.0, 8.0)])
    s0 = len(bar_pts)
    rails = [(s0 + 2 * k, s0 + 2 * k + 1) for k in range(5)] + [(3, 4)]
    stem = np.array([[a, b, d, c] for (a, b), (c, d) in zip(rails[:-1], rails[1:], strict=True)])
    mesh = quad_mesh(np.vstack([bar_pts, stem_pts]), np.vstack([bar, stem]))
    return mesh, {0, 1, 2}, 3, {4, 5, 6}, set(range(7, 12))


@pytest.mark.parametrize("bar_end_width", [2.0, 10.0])  # stem seeded first / bar seeded first
def test_t_junction_split_rule(bar_end_width):
    mesh, left, middle, right, stem = t_junction(bar_end_width)
    assert mesh.n_quads == 12
    res = find_belts(mesh, P)
    check_invariants(mesh, res)
    expect = {frozenset(left), frozenset({middle}), frozenset(right), frozenset(stem)}
    assert belt_sets(res) == expect
    assert res.stats["faces_split_out"] == 1
    assert any(d.code == "belts-split" for d in res.diagnostics)


def test_t_junction_without_split_rule_keeps_the_long_belt():
    mesh, left, middle, right, _ = t_junction(10.0)
    res = find_belts(mesh, BeltParams(split_rule=False))
    check_invariants(mesh, res)
    assert frozenset(left | {middle} | right) in belt_sets(res)
    assert res.stats["faces_split_out"] == 0


def test_non_manifold_edge_needs_a_single_free_neighbour():
    pts, quads = bent_sheet(4, 1, width=1.0, height=1.0)
    fins = np.array([[-0.5, 5.0, 1.0], [0.5, 5.0, 1.0], [-0.5, 5.0, -1.0], [0.5, 5.0, -1.0]])
    quads = np.vstack([quads, [[8, 9, 11, 10], [8, 9, 13, 12]]])
    mesh = quad_mesh(np.vstack([pts, fins]), quads)
    assert quad_adjacency(mesh.quads).n_non_manifold == 1
    res = find_belts(mesh, P)
    check_invariants(mesh, res)
    sets = belt_sets(res)
    # Fin 4 seeds first (longest core) and stops: both other quads on the edge are free; fin 5
    # then finds the strip as the only free quad and continues into it.
    assert sets == {frozenset({4}), frozenset({0, 1, 2, 3, 5})}
    assert any(d.code == "non-manifold-edges" for d in res.diagnostics)


def test_empty_mesh():
    mesh = quad_mesh(np.zeros((0, 3)), np.zeros((0, 4), dtype=np.int64))
    res = find_belts(mesh, P)
    assert res.belts == () and res.face_belt.shape == (0,)


def test_input_not_modified_and_result_frozen():
    pts, quads = bent_sheet(6, 2, jitter=0.1)
    mesh = quad_mesh(pts, quads)
    before = mesh.quads.copy(), mesh.points.copy()
    res = find_belts(mesh, P)
    assert np.array_equal(mesh.quads, before[0]) and np.array_equal(mesh.points, before[1])
    assert not res.face_belt.flags.writeable
    assert not res.belts[0].node_edges.flags.writeable


# --- properties ------------------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(
    rows=st.integers(1, 14),
    cols=st.integers(1, 5),
    tube=st.booleans(),
    aspect=st.floats(0.2, 4.0),
    bend=st.floats(0.0, 50.0),
    jitter=st.floats(0.0, 0.3),
    seed=st.integers(0, 2**16),
)
def test_belts_partition_and_strip_order(rows, cols, tube, aspect, bend, jitter, seed):
    cols = max(cols, 3) if tube else cols
    pts, quads = bent_sheet(
        rows, cols, width=1.0, height=aspect, bend_deg=bend, tube=tube, jitter=jitter, seed=seed
    )
    mesh = quad_mesh(pts, quads)
    res = find_belts(mesh, P)
    check_invariants(mesh, res)
    for b in res.belts:
        f = b.faces.tolist()
        for i in range(len(f) - 1):
            assert set(b.node_edges[i + 1].tolist()) <= shared_edge(mesh, f[i], f[i + 1])
    columns = {frozenset(range(j, rows * cols, cols)) for j in range(cols)}
    if tube and rows > 1 and belt_sets(res) == columns:
        assert res.sheets == ()  # lengthwise belts around a tube are no sheet


@settings(max_examples=25, deadline=None)
@given(
    rows=st.integers(2, 12),
    # Six sides turn by exactly max_turn_deg around the tube: arcs break at random there.
    sides=st.sampled_from([3, 4, 5, 7, 8, 9, 10]),
    long_quads=st.booleans(),
    bend=st.floats(0.0, 1.0),
    jitter=st.floats(0.0, 0.05),
    seed=st.integers(0, 2**16),
)
def test_tubes_are_divided_lengthwise(rows, sides, long_quads, bend, jitter, seed):
    # Long quads follow the paper's rule; short wide ones need the ring / lone-seed rules.
    height = 2.0 if long_quads else 0.4
    # Bend at most to a curvature radius of twice the tube's radius (no self-intersection).
    radius = 1.0 / (2 * math.sin(math.pi / sides))
    bend = bend * min(25.0, math.degrees(height / (2 * radius)))
    pts, quads = bent_sheet(
        rows, sides, width=1.0, height=height, bend_deg=bend, tube=True, jitter=jitter, seed=seed
    )
    mesh = quad_mesh(pts, quads)
    res = find_belts(mesh, P)
    check_invariants(mesh, res)
    assert belt_sets(res) == {frozenset(range(j, rows * sides, sides)) for j in range(sides)}
    assert res.sheets == ()


@settings(max_examples=25, deadline=None)
@given(
    rows=st.integers(2, 12),
    cols=st.integers(2, 6),
    jitter=st.floats(0.0, 0.15),
    seed=st.integers(0, 2**16),
)
def test_long_quad_cards_are_one_sheet_of_columns(rows, cols, jitter, seed):
    pts, quads = bent_sheet(rows, cols, width=0.4, height=1.0, jitter=jitter, seed=seed)
    mesh = quad_mesh(pts, quads)
    res = find_belts(mesh, P)
    check_invariants(mesh, res)
    assert belt_sets(res) == {frozenset(range(j, rows * cols, cols)) for j in range(cols)}
    assert len(res.sheets) == 1
    order = [int(res.belts[b].faces[0]) % cols for b in res.sheets[0]]
    assert order in (list(range(cols)), list(range(cols))[::-1])


# --- strips longer across the faces' cores ---------------------------------------------------


def test_dense_ribbon_is_one_belt_along_it():
    # Quads wider than long: every face core runs across the ribbon.
    pts, quads = bent_sheet(30, 1, width=1.0, height=0.3, bend_deg=2)
    mesh = quad_mesh(pts, quads)
    res = find_belts(mesh, P)
    check_invariants(mesh, res)
    assert len(res.belts) == 1 and res.belts[0].n_faces == 30
    assert res.stats["seeds_other_core"] == 1
    # The paper's rule alone cuts it into one-quad belts across, stacked into a sheet.
    paper = find_belts(mesh, BeltParams(other_core_ratio=0.0))
    assert len(paper.belts) == 30 and len(paper.sheets) == 1


def test_one_row_fringe_keeps_its_long_quads():
    # Six long tabs side by side: the strip across (6) is not 3 x longer than a tab (3).
    pts, quads = bent_sheet(1, 6, width=1.0, height=3.0)
    mesh = quad_mesh(pts, quads)
    res = find_belts(mesh, P)
    check_invariants(mesh, res)
    assert len(res.belts) == 6
    assert len(res.sheets) == 1
    assert [int(res.belts[b].faces[0]) for b in res.sheets[0]] in (
        list(range(6)),
        list(range(5, -1, -1)),
    )


def test_dense_card_is_divided_into_columns():
    pts, quads = bent_sheet(30, 4, width=1.0, height=0.5, bend_deg=1)  # 15 long, 4 across
    mesh = quad_mesh(pts, quads)
    res = find_belts(mesh, P)
    check_invariants(mesh, res)
    assert belt_sets(res) == {frozenset(range(j, 120, 4)) for j in range(4)}
    assert len(res.sheets) == 1 and len(res.sheets[0]) == 4


def test_flat_bundle_of_short_quads_is_divided_lengthwise():
    # An elliptical tube: the turn at its narrow ends breaks the arcs around, which are neither
    # rings nor single quads; the strips along the bundle are much longer.
    sides, rows = 8, 20
    t = 2 * np.pi * np.arange(sides) / sides
    ring = np.stack([np.cos(t), np.zeros(sides), 0.2 * np.sin(t)], axis=1)
    pts = np.vstack([ring + [0.0, 0.2 * i, 0.0] for i in range(rows + 1)])
    quads = grid_quads(rows, sides, closed=True)
    mesh = quad_mesh(pts, quads)
    res = find_belts(mesh, P)
    check_invariants(mesh, res)
    assert belt_sets(res) == {frozenset(range(j, rows * sides, sides)) for j in range(sides)}
    assert res.sheets == ()


def uv_ball(n_lon: int = 8, n_bands: int = 4) -> QuadMesh:
    """A low-poly hair ball: latitude bands of quads, each pole capped by quads made of two
    triangles (as pairing leaves them)."""
    lat = np.linspace(0, np.pi, n_bands + 3)[1:-1]  # n_bands + 1 vertex rings
    lon = 2 * np.pi * np.arange(n_lon) / n_lon
    rings = [
        np.stack([np.sin(a) * np.cos(lon), np.cos(a) * np.ones(n_lon), np.sin(a) * np.sin(lon)], 1)
        for a in lat
    ]
    n_ring = len(rings) * n_lon
    pts = np.vstack([*rings, [[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]]])
    bands = grid_quads(n_bands, n_lon, closed=True)
    top = [[2 * i, (2 * i + 1) % n_lon, (2 * i + 2) % n_lon, n_ring] for i in range(n_lon // 2)]
    last = n_ring - n_lon
    bottom = [
        [last + (2 * i + 2) % n_lon, last + (2 * i + 1) % n_lon, last + 2 * i, n_ring + 1]
        for i in range(n_lon // 2)
    ]
    return quad_mesh(pts, np.vstack([bands, top, bottom]))


def test_hair_ball_keeps_its_rings_whole():
    mesh = uv_ball()
    res = find_belts(mesh, P)
    check_invariants(mesh, res)
    rings = [b for b in res.belts if b.closed]
    assert len(rings) == 4 and all(b.n_faces == 8 for b in rings)
    assert res.stats["faces_split_out"] == 0  # the caps end on the rings' sides
    for sheet in res.sheets:
        assert not any(res.belts[b].closed for b in sheet)


# --- through preprocessing (triangulated inputs) ---------------------------------------------


def triangulated(points: np.ndarray, quads: np.ndarray, seed: int = 0) -> HairMesh:
    """Each quad split along a random diagonal, faces shuffled, as exporters leave them."""
    rng = np.random.default_rng(seed)
    a, b, c, d = quads.T
    diag = rng.random(len(quads)) < 0.5
    t1 = np.where(diag[:, None], np.stack([a, b, c], 1), np.stack([a, b, d], 1))
    t2 = np.where(diag[:, None], np.stack([a, c, d], 1), np.stack([b, c, d], 1))
    tris = np.vstack([t1, t2])[rng.permutation(2 * len(quads))]
    return HairMesh("/hair", points, np.full(len(tris), 3), tris.reshape(-1))


def original_quads(mesh: QuadMesh, hair: HairMesh, quads: np.ndarray) -> np.ndarray:
    """For each preprocessed quad, the input quad (row of ``quads``) its triangles came from."""
    tris = hair.face_indices.reshape(-1, 3)
    key = {frozenset(q.tolist()): i for i, q in enumerate(quads)}
    out = np.full(mesh.n_quads, -1)
    for i, (f0, _) in enumerate(mesh.quad_source.tolist()):
        corners = frozenset(tris[f0].tolist())  # input numbers, as ``quads``
        out[i] = next(v for k, v in key.items() if corners <= k)
    return out


@pytest.mark.parametrize(("rows", "cols", "tube"), [(10, 1, False), (10, 3, False), (10, 8, True)])
def test_triangulated_inputs_give_the_same_belts(rows, cols, tube):
    pts, quads = bent_sheet(rows, cols, width=0.3, height=1.0, bend_deg=4, tube=tube)
    hair = triangulated(pts, quads, seed=rows + cols)
    mesh = preprocess(hair)
    assert mesh.n_quads == rows * cols  # every pair of triangles found again
    res = find_belts(mesh, P)
    check_invariants(mesh, res)
    src = original_quads(mesh, hair, quads)
    got = {frozenset(src[b.faces].tolist()) for b in res.belts}
    assert got == {frozenset(range(j, rows * cols, cols)) for j in range(cols)}
    assert len(res.sheets) == (1 if cols > 1 and not tube else 0)


def test_triangle_tip_through_preprocessing_ends_in_a_trapezoid():
    pts, quads = bent_sheet(6, 1, width=0.3, height=1.0)
    tip = len(pts)
    pts = np.vstack([pts, [[0.0, 7.5, 0.0]]])
    hair = triangulated(pts, quads, seed=3)
    tris = np.vstack([hair.face_indices.reshape(-1, 3), [[12, 13, tip]]])
    hair = HairMesh("/hair", pts, np.full(len(tris), 3), tris.reshape(-1))
    mesh = preprocess(hair)
    res = find_belts(mesh, P)
    check_invariants(mesh, res)
    assert len(res.belts) == 1 and res.belts[0].n_faces == 7
    ends = res.belts[0].node_edges[[0, -1]].tolist()
    apex = int(mesh.vertex_map[tip])
    assert [apex, apex] in ends


def read_obj(path: Path) -> HairMesh:
    """Vertices and faces of an OBJ (all groups as one mesh), 0-based."""
    return hair_mesh(*read_obj_faces(str(path)), name=path.name)


@pytest.mark.real
@pytest.mark.parametrize("name", ["godette", "seedsan"])
def test_real_hair_belts_are_a_partition_of_strips(name, real_data):
    path = need(real_data / f"{name}.hair.obj")
    mesh = preprocess(read_obj(path))
    res = find_belts(mesh, P)
    check_invariants(mesh, res)
    s = res.stats
    assert s["belts_len1"] + s["belts_len2"] + s["belts_len3plus"] == s["n_belts"]
    # Most of the hair lies in real strips, not scraps.
    assert s["share_faces_in_belts_ge3"] > 0.75
    for sheet in res.sheets:
        assert not any(res.belts[b].closed for b in sheet)


# --- parameters ------------------------------------------------------------------------------


def test_min_core_ratio_stops_at_a_quad_crossed_along_its_short_core():
    # Five long quads, then one crossed along its short core (0.3 of its 1.0 width).
    pts, quads = bent_sheet(5, 1, width=1.0, height=3.0)
    pts = np.vstack([pts, [[-0.5, 15.3, 0.0], [0.5, 15.3, 0.0]]])
    quads = np.vstack([quads, [[10, 11, 13, 12]]])
    mesh = quad_mesh(pts, quads)
    assert len(find_belts(mesh, P).belts) == 1
    strict = find_belts(mesh, BeltParams(min_core_ratio=0.5))
    check_invariants(mesh, strict)
    assert belt_sets(strict) == {frozenset(range(5)), frozenset({5})}


def test_one_quad_belts_split_others_only_when_asked():
    # A bar of 7 quads (seeded first from its 10 long end quads) and one quad (3 x 4) under
    # its middle, which ends on the middle quad's side.
    xs = np.array([-7.0, 3, 6, 9, 12, 15, 18, 28])
    bar_pts = np.array([[x, y, 0.0] for y in (0.0, 1.0) for x in xs])
    pts = np.vstack([bar_pts, [[9.0, -4.0, 0.0], [12.0, -4.0, 0.0]]])
    quads = np.vstack([grid_quads(1, 7), [[16, 17, 4, 3]]])
    mesh = quad_mesh(pts, quads)
    default = find_belts(mesh, P)
    check_invariants(mesh, default)
    assert belt_sets(default) == {frozenset(range(7)), frozenset({7})}
    paper = find_belts(mesh, BeltParams(split_min_faces=1))
    check_invariants(mesh, paper)
    expect = {frozenset({0, 1, 2}), frozenset({3}), frozenset({4, 5, 6}), frozenset({7})}
    assert belt_sets(paper) == expect


@pytest.mark.parametrize(
    "kw",
    [
        {"max_turn_deg": -1},
        {"max_fold_deg": 200},
        {"min_core_ratio": 2},
        {"other_core_ratio": -1},
        {"split_min_faces": 0},
        {"split_rule": "yes"},
    ],
)
def test_bad_parameters_raise(kw):
    """Refused when made, naming the field: no BeltParams reaches find_belts out of range."""
    with pytest.raises(UsageError, match=f"BeltParams.{next(iter(kw))}"):
        BeltParams(**kw)


def test_bad_quads_raise():
    pts, quads = bent_sheet(2, 1)
    with pytest.raises(GeometryError):
        find_belts(quad_mesh(pts, quads + 100), P)
