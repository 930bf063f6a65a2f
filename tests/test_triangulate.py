"""Constrained Delaunay of a polygon loop: both engines cover the polygon and keep its edges."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hairrig_usd.geometry.triangulate import cdt, has_triangle, loop_cdt, loop_order

ENGINES = ["triangle", "earclip"] if has_triangle() else ["earclip"]


def _area(P: np.ndarray) -> float:
    x, y = P[:, 0], P[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _check_cover(P: np.ndarray, seg: np.ndarray, tri: np.ndarray) -> None:
    n = len(P)
    assert tri.shape == (n - 2, 3)  # a simple polygon without interior points
    A = P[tri]
    signed = 0.5 * (
        (A[:, 1, 0] - A[:, 0, 0]) * (A[:, 2, 1] - A[:, 0, 1])
        - (A[:, 1, 1] - A[:, 0, 1]) * (A[:, 2, 0] - A[:, 0, 0])
    )
    assert np.all(signed > 0)  # counter-clockwise, none flat
    assert np.isclose(signed.sum(), abs(_area(P[loop_order(seg)])), rtol=1e-9, atol=1e-12)
    edges = {
        tuple(sorted(e)) for t in tri.tolist() for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))
    }
    for a, b in seg.tolist():
        assert tuple(sorted((a, b))) in edges
    # Triangle edges: constraint edges used once, every other edge twice (a manifold cover).
    all_e = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    uniq, cnt = np.unique(all_e, axis=0, return_counts=True)
    seg_set = {tuple(sorted(e)) for e in seg.tolist()}
    for e, c in zip(map(tuple, uniq.tolist()), cnt.tolist(), strict=True):
        assert c == (1 if e in seg_set else 2)


@st.composite
def simple_polygons(draw):
    """Star-shaped polygons (concave in general) with shuffled vertex numbering."""
    n = draw(st.integers(3, 24))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    # Gaps under pi around the origin keep the polygon star-shaped, hence simple.
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False) + rng.uniform(-0.4, 0.4, n) * (2 * np.pi / n)
    r = rng.uniform(0.2, 1.0, n)
    P = np.c_[r * np.cos(ang), r * np.sin(ang)] * rng.uniform(0.1, 100.0) + rng.uniform(-5, 5, 2)
    perm = rng.permutation(n)
    inv = np.argsort(perm)
    seg = inv[np.c_[np.arange(n), (np.arange(n) + 1) % n]]
    if draw(st.booleans()):
        seg = seg[::-1, ::-1]  # clockwise loop
    return P[perm], seg


@pytest.mark.parametrize("engine", ENGINES)
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(poly=simple_polygons())
def test_random_simple_polygons_are_covered(engine, poly):
    P, seg = poly
    _check_cover(P, seg, cdt(P, seg, engine=engine))


@pytest.mark.skipif(not has_triangle(), reason="needs the triangle package")
def test_engines_agree_on_points_in_general_position():
    rng = np.random.default_rng(7)
    for _ in range(40):
        n = int(rng.integers(4, 30))
        ang = (
            np.linspace(0, 2 * np.pi, n, endpoint=False) + rng.uniform(-0.3, 0.3, n) * 2 * np.pi / n
        )
        r = rng.uniform(0.3, 1.0, n)
        P = np.c_[r * np.cos(ang), r * np.sin(ang)]
        seg = np.c_[np.arange(n), (np.arange(n) + 1) % n]
        a = {tuple(sorted(t)) for t in cdt(P, seg, "triangle").tolist()}
        b = {tuple(sorted(t)) for t in cdt(P, seg, "earclip").tolist()}
        assert a == b


def test_earclip_result_is_constrained_delaunay():
    """No triangle's circumcircle holds a vertex visible across an unconstrained edge."""
    th = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    r = 1 + 0.5 * np.sin(5 * th)  # a five-armed star: strongly concave
    P = np.c_[r * np.cos(th), r * np.sin(th)]
    seg = np.c_[np.arange(40), (np.arange(40) + 1) % 40]
    tri = cdt(P, seg, "earclip")
    _check_cover(P, seg, tri)
    owner = {}
    for ti, t in enumerate(tri.tolist()):
        for k in range(3):
            owner[(t[k], t[(k + 1) % 3])] = ti
    for (u, v), ti in owner.items():
        tj = owner.get((v, u))
        if tj is None:
            continue
        w = next(x for x in tri[ti] if x not in (u, v))
        z = next(x for x in tri[tj] if x not in (u, v))
        a, b, c, d = P[u], P[v], P[w], P[z]
        m = np.array(
            [
                [*(a - d), np.sum((a - d) ** 2)],
                [*(b - d), np.sum((b - d) ** 2)],
                [*(c - d), np.sum((c - d) ** 2)],
            ]
        )
        assert np.linalg.det(m) <= 1e-9


@pytest.mark.parametrize("engine", ENGINES)
def test_bad_input_raises(engine):
    P = np.array([[0, 0], [1, 1], [1, 0], [0, 1]], dtype=float)  # a bow tie
    seg = np.c_[np.arange(4), (np.arange(4) + 1) % 4]
    with pytest.raises(ValueError):
        cdt(P, seg, engine=engine)
    with pytest.raises(ValueError):
        cdt(P[:, :1], seg, engine=engine)
    with pytest.raises(ValueError):
        cdt(P, seg, engine="nope")


@pytest.mark.parametrize("engine", ENGINES)
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(simple_polygons(), st.booleans())
def test_loop_cdt_is_cdt_of_the_loop(engine, poly, flip):
    P, seg = poly
    P = P[loop_order(seg)]  # vertices in boundary order
    if flip:
        P = P[::-1]
    n = len(P)
    ring = np.c_[np.arange(n), (np.arange(n) + 1) % n]
    assert np.array_equal(loop_cdt(P, engine), cdt(P, ring, engine))


@pytest.mark.parametrize("engine", ENGINES)
def test_loop_cdt_bad_input_raises(engine):
    P = np.array([[0, 0], [1, 1], [1, 0], [0, 1]], dtype=float)  # a bow tie
    for bad in (P, P[:, :1], np.r_[P[:3], P[:1]], np.r_[P[:3], [[np.nan, 0.0]]]):
        with pytest.raises(ValueError):
            loop_cdt(bad, engine)
    with pytest.raises(ValueError):
        loop_cdt(P, "nope")


def test_loop_order_rejects_two_loops():
    seg = np.array([[0, 1], [1, 2], [2, 0], [3, 4], [4, 5], [5, 3]])
    with pytest.raises(ValueError):
        loop_order(seg)
