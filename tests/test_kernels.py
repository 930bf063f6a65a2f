"""The geometry kernels the phases share: the 3-vector ones give numpy's answers bit for bit,
and contacts finds exactly the probe-triangle pairs within reach."""

from __future__ import annotations

import numpy as np
import pytest

from hairrig_usd.geometry.vectors import cross, norms


@pytest.mark.parametrize("shape", [(3,), (7, 3), (2, 5, 3), (10_000, 3)])
def test_norms_and_cross_are_numpys(shape):
    rng = np.random.default_rng(len(shape))
    a = rng.normal(size=shape) * 10.0 ** rng.integers(-6, 6, size=shape)
    b = rng.normal(size=shape)
    assert np.array_equal(norms(a), np.linalg.norm(a, axis=-1))
    assert np.array_equal(cross(a, b), np.cross(a, b))


def test_cross_broadcasts_one_vector_against_rows():
    rows = np.random.default_rng(0).normal(size=(6, 3))
    up = np.array([0.0, 0.0, 1.0])
    assert np.array_equal(cross(rows, up), np.cross(rows, up))
    assert np.array_equal(cross(up, rows), np.cross(up, rows))


def test_closest_point_on_triangle_regions():
    from hairrig_usd.geometry.proximity import closest_points_on_triangles

    a, b, c = np.array([0.0, 0, 0]), np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
    p = np.array([[0.2, 0.2, 1.0], [-1, -1, 0], [2, -1, 0], [0.5, -2, 3], [1, 1, 0]])
    want = np.array([[0.2, 0.2, 0], [0, 0, 0], [1, 0, 0], [0.5, 0, 0], [0.5, 0.5, 0]])
    rows = [np.tile(x, (len(p), 1)) for x in (a, b, c)]
    np.testing.assert_allclose(closest_points_on_triangles(p, *rows), want, atol=1e-12)
    # a degenerate triangle behaves like its longest edge
    m = 0.5 * (a + b)
    for tri in ((a, b, b), (b, a, b), (a, a, b), (b, a, a), (a, m, b), (m, a, b), (a, b, m)):
        got = closest_points_on_triangles(np.array([[0.5, 1, 0]]), *(x[None] for x in tri))
        np.testing.assert_allclose(got, [[0.5, 0, 0]], atol=1e-12)
    got = closest_points_on_triangles(np.array([[3.0, 1, 0]]), a[None], m[None], b[None])
    np.testing.assert_allclose(got, [[1.0, 0, 0]], atol=1e-12)  # past the collinear end


def test_nearest_candidate_is_the_exact_nearest_of_each_points_own_candidates():
    from hairrig_usd.geometry.proximity import nearest_candidate, point_triangle_distance

    rng = np.random.default_rng(3)
    points = rng.normal(size=(60, 3))
    tris = rng.integers(0, 60, size=(40, 3))
    q = rng.normal(size=(25, 3))
    cand = np.stack([rng.choice(40, size=6, replace=False) for _ in q])
    d, col = nearest_candidate(q, cand, points, tris)
    for i in range(len(q)):
        corners = points[tris[cand[i]]]  # (6, 3, 3)
        each = point_triangle_distance(np.repeat(q[i : i + 1], 6, axis=0), *corners.swapaxes(0, 1))
        assert col[i] == np.argmin(each) and d[i] == each.min()
    # the same triangle twice in a row of candidates: the first of equals
    twice = np.c_[cand[:, :1], cand[:, :1]]
    assert (nearest_candidate(q, twice, points, tris)[1] == 0).all()


def test_contacts_are_the_pairs_within_reach_and_skip_leaves_some_out():
    from hairrig_usd.geometry.proximity import contacts, point_triangle_distance

    rng = np.random.default_rng(5)
    points = rng.uniform(size=(60, 3))
    tris = rng.integers(0, 60, size=(40, 3))
    probes = rng.uniform(size=(30, 3))
    radius = rng.uniform(0.05, 0.3, size=30)
    c = points[tris]
    d = point_triangle_distance(
        np.repeat(probes, len(tris), axis=0), *(np.tile(c[:, k], (30, 1)) for k in range(3))
    ).reshape(30, len(tris))
    want = {(int(p), int(t)) for p, t in zip(*np.nonzero(d <= radius[:, None]), strict=True)}
    assert len(want) > 10 and any(sum(pt) % 2 for pt in want)
    pi, ti, dist = contacts(probes, radius, points, tris)
    assert set(zip(pi.tolist(), ti.tolist(), strict=True)) == want
    assert np.allclose(dist, d[pi, ti])
    odd = lambda p, t: (p + t) % 2 == 1  # noqa: E731
    pi, ti, _ = contacts(probes, radius, points, tris, skip=odd)
    assert set(zip(pi.tolist(), ti.tolist(), strict=True)) == {
        pt for pt in want if sum(pt) % 2 == 0
    }


def test_group_scatter_sums_each_groups_outer_products():
    from hairrig_usd.geometry.vectors import group_scatter

    rng = np.random.default_rng(2)
    x = rng.normal(size=(500, 3))
    group = rng.integers(0, 7, size=500)
    got = group_scatter(x, group, 9)  # two groups empty
    for g in range(9):
        mine = x[group == g]
        assert np.allclose(got[g], mine.T @ mine)
    assert np.array_equal(got, np.swapaxes(got, 1, 2))
    assert not got[7:].any()


def test_components_are_scipys_labels_with_repeats_and_any_order():
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from hairrig_usd.geometry.topology import components

    rng = np.random.default_rng(2)
    n = 300
    a, b = rng.integers(0, n, 250), rng.integers(0, n, 250)
    a, b = np.r_[a, a[:40], b[:7]], np.r_[b, b[:40], a[:7]]  # repeats, both ways round
    want = connected_components(coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n)), False)
    count, labels = components(a, b, n)
    assert count == want[0] and np.array_equal(labels, want[1])
    assert components(a[:0], b[:0], 4)[0] == 4


def test_group_sum_adds_each_groups_rows():
    from hairrig_usd.geometry.vectors import group_sum

    rng = np.random.default_rng(2)
    x, g = rng.normal(size=(50, 4)), rng.integers(0, 6, 50)
    want = np.stack([x[g == k].sum(axis=0) for k in range(7)])  # group 6 is empty
    assert np.allclose(group_sum(x, g, 7), want, rtol=1e-12, atol=1e-12)


def test_direction_spread_tells_a_cap_from_a_strip():
    from hairrig_usd.stages.roots import direction_spread

    rng = np.random.default_rng(4)
    th = np.r_[rng.uniform(0.0, 1.2, 300), rng.uniform(0.2, 1.2, 300)]  # from +Y
    ph = np.r_[rng.uniform(0.0, 2 * np.pi, 300), rng.uniform(0.0, 0.1, 300)]
    d = np.stack([np.sin(th) * np.sin(ph), np.cos(th), np.sin(th) * np.cos(ph)], axis=1)
    group = np.repeat([0, 1], 300)  # a cap round the crown, a strip running down from it
    m, spread = direction_spread(d, group, 2)
    assert np.allclose(norms(m), 1.0)
    assert m[0] @ [0.0, 1.0, 0.0] > 0.95  # the cap's mean direction is up
    assert spread[0] > 0.3 > 0.05 > spread[1]


def test_spatial_groups_join_points_a_chain_of_cells_apart():
    from hairrig_usd.geometry.proximity import spatial_groups

    rng = np.random.default_rng(0)
    a = rng.random((200, 3)) * 0.5  # a blob
    bridge = np.stack([np.linspace(0.5, 2.0, 16), np.full(16, 0.25), np.full(16, 0.25)], 1)
    b = rng.random((100, 3)) * 0.5 + [2.0, 0, 0]  # another, reached by the bridge's steps
    far = rng.random((50, 3)) * 0.2 + [5.0, 5.0, 5.0]
    n, g = spatial_groups(np.concatenate([far, a, bridge, b]), 0.11)
    assert n == 2 and (g[:50] == 0).all() and (g[50:] == 1).all()  # numbered by first point
    n, g = spatial_groups(np.concatenate([a, b, far]), 0.11)  # no bridge: three
    assert n == 3 and list(np.unique(g[[0, 200, 300]])) == [0, 1, 2]
    assert spatial_groups(np.zeros((0, 3)), 1.0)[0] == 0
    # groups a kilometre apart: too many cells for a dense table, the sort gives the same
    near = np.concatenate([a, bridge, b])
    n, g = spatial_groups(np.concatenate([near, near + 1000.0]), 0.11)
    assert n == 2 and (g[: len(near)] == 0).all() and (g[len(near) :] == 1).all()
