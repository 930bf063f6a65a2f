"""Preprocessing (§3.2 (1)): welding, cleaning, triangle pairing, trapezoids, n-gons."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from hairrig_usd.errors import GeometryError
from hairrig_usd.geometry import topology
from hairrig_usd.params import PreprocessParams
from hairrig_usd.stages import preprocess as pre
from hairrig_usd.stages.preprocess import (
    hausdorff,
    match_pairs,
    pair_scores,
    preprocess,
    weld,
)
from hairrig_usd.testing import meshgen as mg
from hairrig_usd.testing.data import need


def quad_set(quads: np.ndarray) -> set[tuple[int, ...]]:
    return {tuple(sorted(q)) for q in np.asarray(quads).tolist()}


def input_quads(result) -> np.ndarray:
    """The quads in the input's vertex numbers (a welded vertex as its first input vertex):
    the quad mesh numbers its vertices in the canonical order of the surface, not the input's."""
    n = len(result.vertex_map)
    first = np.full(len(result.points), n, dtype=np.int64)
    np.minimum.at(first, result.vertex_map, np.arange(n))
    return first[result.quads]


def original_quads_recovered(result, points, quads) -> float:
    """Share of the generator's quads found (as welded vertex sets) among the output quads."""
    # map generator vertices to welded vertices by position
    from scipy.spatial import cKDTree

    _, near = cKDTree(result.points).query(points)
    want = quad_set(near[quads])
    return len(want & quad_set(result.quads)) / len(want)


def face_normals(points, counts, indices) -> np.ndarray:
    tris, face = topology.fan_triangles(counts, indices)
    p = points[tris]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    out = np.zeros((len(counts), 3))
    np.add.at(out, face, n)
    return out


def quad_normals(points, quads) -> np.ndarray:
    p = points[quads]
    return np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1])


# ----------------------------------------------------------------------------------------------
# hand-built cases


def test_two_triangles_make_one_quad():
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 2, 0], [0, 2, 0]], float)
    mesh = mg.hair_mesh(pts, [3, 3], [0, 1, 2, 0, 2, 3])
    r = preprocess(mesh, PreprocessParams())
    assert r.n_quads == 1
    assert quad_set(input_quads(r)) == {(0, 1, 2, 3)}
    assert r.quad_source.tolist() == [[0, 1]]
    assert r.face_quad.tolist() == [0, 0]
    assert r.stats["tri_pair_share"] == 1.0
    # the winding of the input (+z normal) is kept
    assert quad_normals(r.points, r.quads)[0, 2] > 0


def test_triangulated_grid_gives_back_exactly_its_quads():
    rng = np.random.default_rng(3)
    pts, quads = mg.grid_strip(3, 10, width=1.0, length=6.0, bend=1.0)
    counts, idx, tri_quad = mg.triangulate(quads, rng)
    r = preprocess(mg.hair_mesh(pts, counts, idx))
    assert r.n_quads == 30
    assert quad_set(input_quads(r)) == quad_set(quads)
    # each quad's two sources are the two halves of one generator quad
    assert np.all(tri_quad[r.quad_source[:, 0]] == tri_quad[r.quad_source[:, 1]])
    assert r.stats["n_trapezoids"] == 0


def test_winding_follows_the_input_faces():
    rng = np.random.default_rng(5)
    pts, quads = mg.tube(8, 6)
    counts, idx, _ = mg.triangulate(quads, rng)
    r = preprocess(mg.hair_mesh(pts, counts, idx))
    fn = face_normals(pts, counts, idx)
    qn = quad_normals(r.points, r.quads)
    assert np.all(np.einsum("ij,ij->i", qn, fn[r.quad_source[:, 0]]) > 0)


def test_seam_split_vertices_weld_back():
    rng = np.random.default_rng(1)
    pts, quads = mg.grid_strip(4, 8)
    counts, idx = mg.as_polygons(quads)
    spts, scounts, sidx = mg.split_seams(pts, counts, idx, rng, share=0.5, jitter=1e-7)
    assert len(spts) > len(pts)
    r = preprocess(mg.hair_mesh(spts, scounts, sidx))
    assert len(r.points) == len(pts)
    assert r.stats["weld_merged"] == len(spts) - len(pts)
    assert quad_set(input_quads(r)) == quad_set(quads)
    # every copy maps to the vertex it was split from
    _, near = __import__("scipy.spatial", fromlist=["cKDTree"]).cKDTree(pts).query(spts)
    assert len(set(zip(near.tolist(), r.vertex_map.tolist(), strict=True))) == len(pts)
    assert r.stats["hausdorff"] < 1e-6


def test_weld_means_and_keeps_far_points():
    pts = np.array([[0, 0, 0], [0.001, 0, 0], [1, 0, 0], [5, 5, 5]], float)
    welded, vmap = weld(pts, 0.01)
    assert vmap.tolist() == [0, 0, 1, 2]
    np.testing.assert_allclose(welded[0], [0.0005, 0, 0])
    welded, vmap = weld(pts, 0.0)
    assert vmap.tolist() == [0, 1, 2, 3]
    # transitive (the ends of the run are 0.012 apart), numbered by first member, the points in
    # no pair renumbered past the groups before them and kept bit for bit
    run = np.array(
        [[9, 0, 0], [0, 0, 0], [-1.25, -0.0, 3], [0.006, 0, 0], [0.012, 0, 0], [7, 7, 7]]
    )
    welded, vmap = weld(run, 0.01)
    assert vmap.tolist() == [0, 1, 2, 1, 1, 3]
    np.testing.assert_array_equal(welded[[0, 2, 3]], run[[0, 2, 5]])
    assert welded[1].tolist() == [(0.0 + 0.006 + 0.012) / 3, 0.0, 0.0]  # summed in input order


def test_double_sided_card_sets_duplicates_aside():
    rng = np.random.default_rng(2)
    pts, quads = mg.grid_strip(2, 5)
    counts, idx, _ = mg.triangulate(quads, rng)
    dpts, dcounts, didx = mg.double_sided(pts, counts, idx)
    r = preprocess(mg.hair_mesh(dpts, dcounts, didx))
    m = len(counts)
    assert r.stats["duplicates_dropped"] == m
    assert np.all(r.face_quad[m:] == -1)
    assert np.all(r.face_quad[:m] >= 0)
    assert np.all(r.face_twin[:m] == -1)
    # each reversed copy names the face it repeats
    assert np.array_equal(r.face_twin[m:], np.arange(m))
    assert quad_set(input_quads(r)) == quad_set(quads)
    assert any(d.code == "faces-duplicate" for d in r.diagnostics)
    # quads and tris alike: a double-sided quad card
    qc, qi = mg.as_polygons(quads)
    r2 = preprocess(mg.hair_mesh(*mg.double_sided(pts, qc, qi)))
    assert r2.n_quads == len(quads)
    assert np.array_equal(r2.face_twin[len(quads) :], np.arange(len(quads)))


def test_duplicates_kept_when_asked():
    pts, quads = mg.grid_strip(1, 2)
    qc, qi = mg.as_polygons(quads)
    r = preprocess(
        mg.hair_mesh(*mg.double_sided(pts, qc, qi)), PreprocessParams(drop_duplicates=False)
    )
    assert r.n_quads == 2 * len(quads)
    assert np.all(r.face_twin == -1)


def test_degenerate_faces_are_dropped_with_reasons():
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [1e-9, 0, 0], [2, 0, 0]], float)
    # face 1 collapses (0 and 4 weld), face 2 is a segment, face 3 is collinear (zero area)
    counts = [4, 3, 2, 3]
    idx = [0, 1, 2, 3, 0, 4, 1, 0, 1, 0, 1, 5]
    r = preprocess(mg.hair_mesh(pts, counts, idx))
    assert r.n_quads == 1
    assert r.face_quad.tolist() == [0, -1, -1, -1]
    assert r.stats["degenerate_dropped"] == 3
    msgs = " ".join(d.message for d in r.diagnostics if d.code == "faces-dropped")
    assert "distinct" in msgs and "zero area" in msgs and "corners" in msgs


def test_collapsed_faces_count_in_the_hausdorff_estimate_on_or_off_the_result():
    pts = np.array(
        [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [1e-5, 0, 0], [0.5, 0.5, 0.4], [0.5, 0.5, 0.4]]
    )
    # face 1 welds onto the quad's edge 0-1 (skipped: within the weld's displacement), face 2
    # onto the segment 0-5 above the quad (measured)
    for counts, idx, far in (
        ([4, 3], [0, 1, 2, 3, 0, 4, 1], False),
        ([4, 3], [0, 1, 2, 3, 0, 5, 6], True),
    ):
        p = PreprocessParams(weld_tolerance=1e-5)
        r = preprocess(mg.hair_mesh(pts, counts, idx), p)
        assert r.stats["degenerate_dropped"] == 1
        deg = np.array([idx[4:7]])
        on = pre._welded_onto(r.vertex_map[deg], pre._as_triangles(r.quads), len(r.points))
        assert on.tolist() == [not far]
        sampled = pre._one_sided(pts, deg, r.points, pre._as_triangles(r.quads), 4, 8)
        assert sampled / r.stats["diag"] <= r.stats["hausdorff"] + 1e-12
        if far:
            assert r.stats["hausdorff"] * r.stats["diag"] == pytest.approx(sampled)


def test_welding_turns_a_quad_into_a_triangle_that_still_pairs():
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [1, 1 + 1e-9, 0]], float)
    # quad 0,1,4,2 collapses to triangle 0,1,2 (4 welds onto 2); triangle 0,2,3 pairs with it
    r = preprocess(mg.hair_mesh(pts, [4, 3], [0, 1, 4, 2, 0, 2, 3]))
    assert r.n_quads == 1
    assert quad_set(input_quads(r)) == {(0, 1, 2, 3)}


@pytest.mark.parametrize("k", [5, 6, 7, 8, 9])
def test_ngon_split_into_quads_along_its_length(k):
    # an elongated convex polygon along y
    a = np.linspace(0, 2 * np.pi, k, endpoint=False) + 0.1
    pts = np.stack([0.3 * np.cos(a), 3 * np.sin(a), np.zeros(k)], axis=1)
    r = preprocess(mg.hair_mesh(pts, [k], np.arange(k)))
    n_quads = (k - 2) // 2
    real = r.quads[:, 2] != r.quads[:, 3]
    assert real.sum() == n_quads
    assert (~real).sum() == k % 2  # odd: one triangle left, as a trapezoid
    assert np.all(r.quad_source[:, 0] == 0)
    assert r.face_quad.tolist() == [0]
    # the pieces tile the polygon: areas add up and winding (+z) is kept
    p = r.points[r.quads]
    area = 0.5 * np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1])[:, 2]
    poly = 0.5 * np.sum(pts[:, 0] * np.roll(pts[:, 1], -1) - np.roll(pts[:, 0], -1) * pts[:, 1])
    assert np.all(area > 0)
    np.testing.assert_allclose(area.sum(), poly)
    # rungs cut across the long (y) direction: every internal cut is shorter than the width*2
    used = [set(q) for q in r.quads.tolist()]
    for s, t in zip(used, used[1:], strict=False):
        cut = sorted(s & t)
        assert len(cut) == 2
        d = r.points[cut[0]] - r.points[cut[1]]
        assert abs(d[0]) > abs(d[1]) * 0.2


def test_lone_triangle_becomes_trapezoid_with_apex_repeated():
    pts = np.array([[0, 0, 0], [0.2, 0, 0], [0.1, 3, 0]], float)
    r = preprocess(mg.hair_mesh(pts, [3], [1, 2, 0]))
    assert input_quads(r).tolist() == [[0, 1, 2, 2]]  # shortest edge 0-1, apex 2, winding kept
    assert r.quad_source.tolist() == [[0, -1]]
    assert r.stats["n_trapezoids"] == 1
    assert r.stats["tri_pair_share"] == 0.0


def test_vertex_map_covers_every_original_vertex_and_inputs_unchanged():
    rng = np.random.default_rng(4)
    pts, quads = mg.grid_strip(2, 3)
    counts, idx, _ = mg.triangulate(quads, rng)
    pts = np.vstack([pts, [[50, 50, 50], pts[0] + 1e-9]])  # isolated vertex and a near copy
    mesh = mg.hair_mesh(pts, counts, idx)
    before = (mesh.points.copy(), mesh.face_counts.copy(), mesh.face_indices.copy())
    r = preprocess(mesh)
    assert r.vertex_map.shape == (len(pts),)
    assert r.vertex_map.min() >= 0 and r.vertex_map.max() < len(r.points)
    assert r.vertex_map[-1] == r.vertex_map[0]
    np.testing.assert_allclose(r.points[r.vertex_map[-2]], [50, 50, 50])
    for a, b in zip(before, (mesh.points, mesh.face_counts, mesh.face_indices), strict=True):
        assert np.array_equal(a, b)
    assert r.face_quad.shape == (len(counts),) and r.face_twin.shape == (len(counts),)


def test_every_kept_face_is_accounted_for():
    rng = np.random.default_rng(7)
    pts, quads = mg.grid_strip(3, 6)
    counts, idx, _ = mg.triangulate(quads[:-1], rng)
    counts = np.r_[counts, 4]
    idx = np.r_[idx, quads[-1]]
    r = preprocess(mg.hair_mesh(pts, counts, idx))
    assert np.all(r.face_quad >= 0)
    srcs = r.quad_source[r.quad_source >= 0]
    assert sorted(srcs.tolist()) == list(range(len(counts)))
    for f in range(len(counts)):
        assert f in r.quad_source[r.face_quad[f]]


def test_bad_input_raises():
    with pytest.raises(GeometryError):
        preprocess(mg.hair_mesh(np.zeros((3, 3)), [3], [0, 1, 5]))
    with pytest.raises(GeometryError):
        preprocess(mg.hair_mesh(np.zeros((3, 3)), [4], [0, 1, 2]))
    with pytest.raises(GeometryError):
        preprocess(mg.hair_mesh(np.full((3, 3), np.nan), [3], [0, 1, 2]))
    with pytest.raises(GeometryError):
        preprocess(mg.hair_mesh(np.zeros((3, 3)), [], []))


# ----------------------------------------------------------------------------------------------
# fine bumps


def sliver_strip(rng):
    """A 3 x 10 strip whose row 5 is squeezed to a sliver 1/300 of a row long, triangulated."""
    pts, quads = mg.grid_strip(3, 10, width=1.0, length=10.0, bend=1.0)
    pts = pts.copy()
    row = 4  # vertices per row
    pts[6 * row : 7 * row] = pts[5 * row : 6 * row] + 0.003 * (
        pts[6 * row : 7 * row] - pts[5 * row : 6 * row]
    )
    counts, idx, _ = mg.triangulate(quads, rng)
    return pts, quads, counts, idx


def test_bumps_off_by_default_keep_every_face():
    pts, _, counts, idx = sliver_strip(np.random.default_rng(0))
    r = preprocess(mg.hair_mesh(pts, counts, idx))
    assert r.n_quads == 30 and r.stats["bump_faces_removed"] == 0


def test_sliver_row_is_collapsed_within_the_hausdorff_budget():
    pts, _, counts, idx = sliver_strip(np.random.default_rng(0))
    p = PreprocessParams(bump_tolerance=0.002, max_hausdorff=0.005)
    r = preprocess(mg.hair_mesh(pts, counts, idx), p)
    assert r.n_quads == 27  # the sliver row's three quads are gone
    assert r.stats["bump_faces_removed"] == 6
    assert len(r.points) == len(pts) - 4
    assert np.all(r.quads[:, 2] != r.quads[:, 3])  # the rows around it still pair into quads
    sampled = hausdorff(pts, (counts, idx), r.points, r.quads) / r.stats["diag"]
    assert sampled <= r.stats["hausdorff"] + 1e-12 <= p.max_hausdorff
    # a tight budget forbids the collapse
    tight = PreprocessParams(bump_tolerance=0.002, max_hausdorff=1e-6)
    r2 = preprocess(mg.hair_mesh(pts, counts, idx), tight)
    assert r2.n_quads == 30 and r2.stats["hausdorff"] <= 1e-6


def test_bump_removal_never_exceeds_max_hausdorff():
    rng = np.random.default_rng(8)
    pts, quads = mg.tube(10, 12, radius=0.3, length=4.0)
    pts = pts + rng.normal(0, 0.004, pts.shape)  # fine noise
    counts, idx, _ = mg.triangulate(quads, rng)
    # edges around (0.19) are short, collapsing one moves 0.095: the budget allows one round
    p = PreprocessParams(bump_tolerance=0.05, max_hausdorff=0.03)
    r = preprocess(mg.hair_mesh(pts, counts, idx), p)
    assert r.stats["bump_collapsed"] > 0
    sampled = hausdorff(pts, (counts, idx), r.points, r.quads) / r.stats["diag"]
    assert sampled <= r.stats["hausdorff"] + 1e-12 <= p.max_hausdorff


def test_small_loose_part_on_the_surface_is_removed_a_far_one_kept():
    pts, quads = mg.grid_strip(4, 10, width=2.0, length=10.0)
    counts, idx = mg.as_polygons(quads)
    speck = np.array([[0.2, -5.3, 0.002], [0.21, -5.3, 0.002], [0.2, -5.31, 0.002]])
    far = speck + [0.0, 0.0, 3.0]
    allp = np.vstack([pts, speck, far])
    n = len(pts)
    counts2 = np.r_[counts, 3, 3]
    idx2 = np.r_[idx, n, n + 1, n + 2, n + 3, n + 4, n + 5]
    p = PreprocessParams(bump_tolerance=0.005, max_hausdorff=0.005)
    r = preprocess(mg.hair_mesh(allp, counts2, idx2), p)
    m = len(counts)
    assert r.face_quad[m] == -1  # the speck lying on the card
    assert r.face_quad[m + 1] >= 0  # the far one is real shape
    assert r.stats["bump_loose_faces"] == 1
    assert r.stats["hausdorff"] <= p.max_hausdorff
    assert r.vertex_map.shape == (len(allp),)


# ----------------------------------------------------------------------------------------------
# matching and Hausdorff kernels


def test_matching_is_near_optimal_against_networkx():
    # the matching maximises the pair count first: its weight is held against the heaviest
    # maximum-cardinality matching (random weights, unrelated to the shapes, are the hard case)
    nx = pytest.importorskip("networkx")
    rng = np.random.default_rng(11)
    ratios = []
    for _ in range(15):
        pts, quads = mg.grid_strip(4, 8, bend=1.5, twist=1.0)
        pts = pts + rng.normal(0, 0.08, pts.shape)  # noisy: many competing candidates
        counts, idx, _ = mg.triangulate(quads, rng)
        tris = idx.reshape(-1, 3)
        u = tris.ravel()
        v = tris[:, [1, 2, 0]].ravel()
        pairs, edges = topology.face_adjacency(counts, idx)
        # candidate scores from the library's own scoring, weights any positive numbers
        w = rng.uniform(0.1, 1.0, len(pairs))
        mate, _ = match_pairs(len(tris), pairs[:, 0], pairs[:, 1], w)
        ours = sum(w[i] for i, (a, b) in enumerate(pairs) if mate[a] == b)
        g = nx.Graph()
        for (a, b), wi in zip(pairs.tolist(), w, strict=True):
            g.add_edge(a, b, weight=wi)
        best = nx.max_weight_matching(g, maxcardinality=True)
        opt = sum(g[a][b]["weight"] for a, b in best)
        ratios.append(ours / opt)
        # a matching: symmetric, no node twice, as many pairs as the optimum
        m = mate >= 0
        assert np.all(mate[mate[m]] == np.flatnonzero(m))
        assert m.sum() == 2 * len(best)
        del u, v, edges
    assert min(ratios) > 0.85
    assert np.mean(ratios) > 0.95


def test_matching_beats_first_come_greedy():
    # path a-b-c-d: weights 0.6, 1.0, 0.6. Sorted greedy takes b-c (1.0); augmenting finds a-b, c-d
    a, b = np.array([0, 1, 2]), np.array([1, 2, 3])
    mate, info = match_pairs(4, a, b, np.array([0.6, 1.0, 0.6]))
    assert mate.tolist() == [1, 0, 3, 2]
    assert info["augmented"] == 1 and info["augmented_search"] == 0
    # 0.4, 1.0, 0.4: two pairs still beat one (the pair count comes first) ...
    mate, info = match_pairs(4, a, b, np.array([0.4, 1.0, 0.4]))
    assert mate.tolist() == [1, 0, 3, 2]
    assert info["augmented"] == 1
    # ... unless only augmentations that gain weight are asked for
    mate, _ = match_pairs(4, a, b, np.array([0.4, 1.0, 0.4]), max_cardinality=False)
    assert mate.tolist() == [-1, 2, 1, -1]


def test_matching_finds_an_augmenting_path_through_an_odd_cycle():
    # 0=1 and 3=4 are taken first; 2 and 5 are left. The only augmenting path, 2-1=0-4=3-5,
    # runs through the triangle 0-3-4 the other way round from the edge 5-3: a search that labels
    # each node once (no blossoms) misses it from both ends
    e = np.array([[0, 1], [3, 4], [0, 3], [0, 4], [1, 2], [1, 5], [3, 5]])
    w = np.array([1.0, 0.9, 0.5, 0.3, 0.2, 0.2, 0.2])
    mate, info = match_pairs(6, e[:, 0], e[:, 1], w)
    assert mate.tolist() == [4, 2, 1, 5, 0, 3]
    assert info["augmented_search"] == 1
    mate, _ = match_pairs(6, e[:, 0], e[:, 1], w, max_cardinality=False)
    assert mate.tolist() == [1, 0, -1, 4, 3, -1]


def _is_matching(mate, e0, e1) -> bool:
    m = np.flatnonzero(mate >= 0)
    edges = set(zip(np.minimum(e0, e1).tolist(), np.maximum(e0, e1).tolist()))
    return bool(np.all(mate[mate[m]] == m)) and all(
        (min(a, b), max(a, b)) in edges for a, b in zip(m.tolist(), mate[m].tolist())
    )


def _random_triangle_mesh(kind: str, rng):
    """(face_counts, face_indices) of a triangulated strip, card or tube, or of a Delaunay mesh."""
    if kind == "irregular":
        from scipy.spatial import Delaunay

        t = Delaunay(rng.uniform(0, 1, (int(rng.integers(5, 120)), 2))).simplices
        return np.full(len(t), 3), t.ravel()
    if kind == "tube":
        _, quads = mg.tube(int(rng.integers(3, 12)), int(rng.integers(2, 12)))
    else:
        lo, hi = ((1, 6), (2, 20)) if kind == "strip" else ((4, 12), (4, 12))
        _, quads = mg.grid_strip(int(rng.integers(*lo)), int(rng.integers(*hi)))
    counts, idx, _ = mg.triangulate(quads, rng)
    return counts, idx


@pytest.mark.parametrize("kind", ["strip", "card", "tube", "irregular"])
def test_matching_has_as_many_pairs_as_networkx_on_random_meshes(kind):
    # exact maximum matchings of triangle adjacency graphs, some candidates removed (pairing
    # rules reject them), random weights with and without ties
    nx = pytest.importorskip("networkx")
    rng = np.random.default_rng(["strip", "card", "tube", "irregular"].index(kind))
    searched = 0
    for _ in range(40):
        counts, idx = _random_triangle_mesh(kind, rng)
        pairs, _ = topology.face_adjacency(counts, idx)
        pairs = pairs[rng.random(len(pairs)) >= rng.choice([0.0, 0.1, 0.3, 0.5])]
        if rng.random() < 0.7:
            w = rng.uniform(0.1, 1.0, len(pairs))
        else:
            w = rng.integers(1, 3, len(pairs)).astype(float)
        mate, info = match_pairs(len(counts), pairs[:, 0], pairs[:, 1], w)
        assert _is_matching(mate, pairs[:, 0], pairs[:, 1])
        g = nx.Graph()
        g.add_edges_from(pairs.tolist())
        assert np.sum(mate >= 0) == 2 * len(nx.max_weight_matching(g, maxcardinality=True))
        assert info["search_exhausted"] == 0
        searched += info["searched"]
    assert searched > 0  # the long augmenting paths were needed


def test_blossom_search_gives_maximum_matchings_of_general_graphs():
    # the search alone, from empty or greedy matchings, on random graphs full of odd cycles
    nx = pytest.importorskip("networkx")
    rng = np.random.default_rng(5)
    for i in range(150):
        n = int(rng.integers(2, 40))
        s = int(rng.integers(1 << 30))
        if i % 3 == 0:
            g = nx.random_regular_graph(3, 2 * (n // 2 + 2), seed=s)
        else:
            g = nx.gnp_random_graph(n, rng.choice([0.05, 0.1, 0.2]), seed=s)
        n = g.number_of_nodes()
        e = np.array(g.edges(), dtype=np.int64).reshape(-1, 2)
        ends, other = np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]]
        o = np.argsort(ends, kind="stable")
        start = np.searchsorted(ends[o], np.arange(n + 1)).tolist()
        mate = [-1] * n
        if i % 2:
            for a, b in e[rng.permutation(len(e))].tolist():
                if mate[a] < 0 and mate[b] < 0:
                    mate[a], mate[b] = b, a
        pre._blossom_searches(mate, start, other[o].tolist(), list(range(n)), 10**9)
        mate = np.array(mate)
        assert _is_matching(mate, e[:, 0], e[:, 1])
        assert np.sum(mate >= 0) == 2 * len(nx.max_weight_matching(g, maxcardinality=True))


def test_matching_stays_valid_when_the_search_budget_runs_out():
    rng = np.random.default_rng(3)
    counts, idx = _random_triangle_mesh("card", rng)
    pairs, _ = topology.face_adjacency(counts, idx)
    pairs = pairs[rng.random(len(pairs)) >= 0.3]
    w = rng.uniform(0.1, 1.0, len(pairs))
    full, info = match_pairs(len(counts), pairs[:, 0], pairs[:, 1], w)
    assert info["searched"] > 1 and not info["search_exhausted"]
    for budget in (0, 5, 50):
        mate, info = match_pairs(len(counts), pairs[:, 0], pairs[:, 1], w, search_budget=budget)
        assert info["search_exhausted"] == 1
        assert _is_matching(mate, pairs[:, 0], pairs[:, 1])
        assert np.sum(mate >= 0) <= np.sum(full >= 0)


def test_pair_scores_of_known_shapes():
    c60, s60 = np.cos(np.pi / 3), np.sin(np.pi / 3)
    pts = np.array(
        [
            [0, 0, 0],
            [2, 0, 0],
            [2, 1, 0],
            [0, 1, 0],  # rectangle 0-3
            [1 + c60, s60, 0],
            [c60, s60, 0],  # rhombus 0, 1, 4, 5 (60°/120°)
            [0, 1, 1],  # lifts the rectangle's second half out of the plane
            [1.0, 0.2, 0],  # a dart: 0, 1, 7, 3 is not convex
        ],
        float,
    )
    # (u, b, v, a): shared diagonal u-v
    quads = np.array([[0, 1, 2, 3], [0, 1, 4, 5], [0, 1, 2, 6], [0, 1, 7, 3]])
    score, quality, fold, convex = pair_scores(pts, quads, 40.0)
    np.testing.assert_allclose(quality[:2], [1.0, 2 / 3], atol=1e-12)
    np.testing.assert_allclose(fold[:2], [0.0, 0.0], atol=1e-6)
    # normals (1, -2, 2) and (0, 0, 1): cos = 2/3
    assert fold[2] == pytest.approx(np.degrees(np.arccos(2 / 3)), abs=1e-9)
    assert convex.tolist()[:2] == [True, True] and not convex[3]
    assert score[0] == pytest.approx(1.0) and score[2] < quality[2]


def test_hausdorff_of_shifted_and_partial_surfaces():
    pts, quads = mg.grid_strip(3, 4, width=1.0, length=2.0)
    assert hausdorff(pts, quads, pts, quads) < 1e-12
    shifted = pts + [0.0, 0.0, 0.05]
    assert hausdorff(pts, quads, shifted, quads) == pytest.approx(0.05, abs=1e-9)
    # dropping the last row leaves its far edge 0.5 away from the rest
    assert hausdorff(pts, quads, pts, quads[:-3]) == pytest.approx(0.5, abs=1e-9)
    counts, idx = mg.as_polygons(quads)
    assert hausdorff(pts, (counts, idx), shifted, quads) == pytest.approx(0.05, abs=1e-9)


def test_reported_hausdorff_bounds_the_sampled_one():
    rng = np.random.default_rng(9)
    pts, quads = mg.grid_strip(3, 6, bend=1.0)
    counts, idx, _ = mg.triangulate(quads, rng)
    spts, scounts, sidx = mg.split_seams(pts, counts, idx, rng, share=0.5, jitter=2e-4)
    p = PreprocessParams(weld_tolerance=1e-3)
    r = preprocess(mg.hair_mesh(spts, scounts, sidx), p)
    diag = r.stats["diag"]
    sampled = hausdorff(spts, (scounts, sidx), r.points, r.quads) / diag
    assert 0 < r.stats["hausdorff"] < p.weld_tolerance
    assert sampled <= r.stats["hausdorff"] + 1e-12


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_few_faces_against_a_big_surface_match_the_whole_surface_lookup(seed):
    # few query faces take the local look-up (only triangles near them); it must give the
    # distances the look-up over the whole surface gives, near the surface and far from it
    rng = np.random.default_rng(seed)
    parts, base = [], 0
    pts_all = []
    sizes = [(4, 60), (2, 15), (8, 200), (6, 150), (3, 40), (8, 200)]  # mixed triangle sizes
    for s, (na, nl) in enumerate(sizes):
        pts, quads = mg.grid_strip(na, nl, width=0.6, length=8.0, bend=1.0, twist=0.7)
        pts_all.append(pts + [1.5 * s, 0.0, 0.0])
        parts.append(quads + base)
        base += len(pts)
    # long triangles no small cell holds: one across everything, one with a corner in among
    # the strips (its samples there are nearest to a query) and one off to the side
    inside = pts_all[2][300] + [0.0, 0.0, 0.01]
    pts_all.append(np.array([[-1.0, 0.5, -1.0], [5.0, 0.5, -1.0], [2.0, -9.0, 3.0]]))
    pts_all.append(np.array([inside, inside + [0.0, 0.0, 1.0], inside + [1.0, 0.0, 1.0]]))
    pts_all.append(np.array([[9.0, 0.0, 0.0], [10.0, 0.0, 0.0], [9.5, -0.8, 0.3]]))
    pb = np.vstack(pts_all)
    counts, idx, _ = mg.triangulate(np.vstack(parts), rng)
    tb = np.vstack([topology.fan_triangles(counts, idx)[0], base + np.arange(9).reshape(3, 3)])
    # query triangles: small ones on the surface, slightly off it, far away, and next to the
    # long triangles' samples (corner, edge midpoints), where those are the nearest
    centres = (
        pb[rng.choice(base, 12)]
        + rng.normal(size=(12, 3)) * np.repeat([1e-3, 0.05, 3.0], 4)[:, None]
    )
    lp = pb[base:].reshape(3, 3, 3)
    centres = np.vstack([centres, lp[:, 0], 0.5 * (lp[:, 0] + lp[:, 1])])
    pa = (centres[:, None, :] + rng.normal(scale=0.005, size=(len(centres), 3, 3))).reshape(-1, 3)
    ta = np.arange(len(pa)).reshape(-1, 3)
    assert 16 * len(ta) < len(tb)  # the local path
    got = pre._one_sided_per_triangle(pa, ta, pb, tb, 4, 8)
    sa, owner = pre._surface_samples(pa, ta, 4)
    d, _ = pre._sample_distances(sa, pb, tb, 4, 8)
    want = np.zeros(len(ta))
    np.maximum.at(want, owner, d)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert want.max() > 1.0 and want.min() < 0.1  # both near and far queries


# ----------------------------------------------------------------------------------------------
# properties on random strips, cards and tubes


def damaged(kind: str, seed: int, double: bool):
    """(points, quads, damaged mesh, pairable): ``pairable`` marks the generator quads whose two
    triangles the pairing rules accept as a pair (bent or twisted strips fold some too far)."""
    rng = np.random.default_rng(seed)
    if kind == "strip":
        pts, quads = mg.grid_strip(
            int(rng.integers(1, 5)),
            int(rng.integers(3, 15)),
            width=rng.uniform(0.3, 2),
            length=rng.uniform(3, 12),
            bend=rng.uniform(0, 2.5),
            twist=rng.uniform(0, 1.5),
        )
    elif kind == "card":
        pts, quads = mg.grid_strip(
            int(rng.integers(4, 9)),
            int(rng.integers(4, 12)),
            width=rng.uniform(1, 4),
            length=rng.uniform(3, 8),
            bend=rng.uniform(0, 1.0),
        )
    else:
        pts, quads = mg.tube(
            int(rng.integers(5, 12)),
            int(rng.integers(3, 12)),
            radius=rng.uniform(0.2, 1),
            length=rng.uniform(3, 12),
            taper=rng.uniform(0, 0.8),
        )
    counts, idx, tri_quad = mg.triangulate(quads, rng)
    pairable = _pairable(pts, quads, idx.reshape(-1, 3), tri_quad)
    spts, scounts, sidx = mg.split_seams(
        pts, counts, idx, rng, share=rng.uniform(0, 0.6), jitter=1e-6
    )
    if double:
        spts, scounts, sidx = mg.double_sided(spts, scounts, sidx)
    return pts, quads, mg.hair_mesh(spts, scounts, sidx), pairable


def _pairable(pts, quads, tris, tri_quad) -> np.ndarray:
    """Quads whose triangulation diagonal gives a candidate pair (pair_triangles' rules)."""
    p = PreprocessParams()
    first = np.zeros(len(quads), dtype=np.int64)
    first[tri_quad[::-1]] = np.arange(len(tri_quad))[::-1]  # one triangle of each quad
    on_02 = np.array([{q[0], q[2]} <= set(tris[f]) for q, f in zip(quads, first)])
    diag = np.where(on_02[:, None], quads, np.roll(quads, 1, axis=1))  # diagonal = corners 0-2
    score, quality, fold, convex = pair_scores(pts, diag, p.pair_max_fold_deg)
    return convex & (quality >= p.pair_min_quality) & (fold <= p.pair_max_fold_deg) & (score > 0)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    kind=st.sampled_from(["strip", "card", "tube"]),
    seed=st.integers(0, 2**31),
    double=st.booleans(),
)
# 13 of 14 pairs before augmenting paths of any length (a maximum matching has all 14)
@example(kind="strip", seed=8532, double=False)
@example(kind="strip", seed=8532, double=True)
@example(kind="strip", seed=1837067993, double=False)  # two quads folded 46° and 40.4°
def test_welding_and_pairing_recover_the_quads(kind, seed, double):
    pts, quads, mesh, pairable = damaged(kind, seed, double)
    r = preprocess(mesh)
    # every generator quad is a candidate pair, so a perfect matching exists and the maximum one
    # must find it, as the generator's quads. Strips bent or twisted hard (about one draw in a
    # thousand) fold some quads past pair_max_fold_deg; a maximum matching may then pair their
    # triangles across quads, and only the invariants below hold.
    if pairable.all():
        assert r.stats["tri_pair_share"] == 1.0
        assert original_quads_recovered(r, pts, quads) == 1.0
    assert len(r.points) == len(pts)
    m = mesh.n_faces
    if double:
        # of each face and its reversed copy, one is set aside and names the other
        h = m // 2
        assert r.stats["duplicates_dropped"] == h
        front, back = r.face_twin[:h], r.face_twin[h:]
        assert np.all((front >= 0) != (back >= 0))
        assert np.all(front[front >= 0] == np.flatnonzero(front >= 0) + h)
        assert np.all(back[back >= 0] == np.flatnonzero(back >= 0))
    # structural invariants
    assert r.quads.min() >= 0 and r.quads.max() < len(r.points)
    assert np.all(r.face_quad[r.face_twin >= 0] == -1)
    kept = r.face_quad >= 0
    assert np.all(np.any(r.quad_source[r.face_quad[kept]] == np.flatnonzero(kept)[:, None], 1))
    assert r.stats["hausdorff"] < 1e-4


# ----------------------------------------------------------------------------------------------
# real models


@pytest.mark.real
@pytest.mark.parametrize("name,min_share", [("seedsan", 0.9), ("godette", 0.9)])
def test_real_models(name, min_share, real_data):
    path = need(real_data / f"{name}.hair.obj")
    pts, counts, idx = mg.read_obj_faces(str(path))
    r = preprocess(mg.hair_mesh(pts, counts, idx, name=name))
    s = r.stats
    assert s["n_faces_in"] == len(counts)
    assert s["tri_pair_share"] >= min_share
    assert s["weld_merged"] > 0  # both are split at UV seams
    assert s["hausdorff"] < PreprocessParams().max_hausdorff
    assert np.all((r.face_quad >= 0) | (r.face_twin >= 0) | (s["degenerate_dropped"] > 0))


@pytest.mark.parametrize("span", [5, 10**6, 2**40])
def test_unique_rows_matches_numpy(span):
    """Packed keys while the columns' ranges fit in one int64, lexsort beyond; either way the
    rows and counts of ``np.unique(axis=0)``."""
    from hairrig_usd.geometry.topology import unique_rows

    rng = np.random.default_rng(span % 97)
    cols = [rng.integers(-span, span, 400) for _ in range(3)]
    cols[1][::3] = cols[1][0]  # repeated rows
    cols[0][::3] = cols[0][0]
    cols[2][::3] = cols[2][0]
    rows, counts = unique_rows(cols, return_counts=True)
    want, want_counts = np.unique(np.stack(cols, axis=1), axis=0, return_counts=True)
    np.testing.assert_array_equal(np.stack(rows, axis=1), want)
    np.testing.assert_array_equal(counts, want_counts)
    empty = unique_rows([np.zeros(0, np.int64)] * 2)
    assert [len(c) for c in empty] == [0, 0]
