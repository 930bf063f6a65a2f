"""Point-to-surface proximity: exact point-triangle distances and contacts with quad surfaces."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.spatial import cKDTree

from .vectors import norms


def point_triangle_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray):
    """Distance from points ``p`` to triangles ``(a, b, c)``, row by row: (k,) float (all
    inputs (k, 3) float; see :func:`closest_points_on_triangles`)."""
    return norms(p - closest_points_on_triangles(p, a, b, c))


def nearest_candidate(
    q: np.ndarray, cand: np.ndarray, points: np.ndarray, tris: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Of the candidate triangles ``cand`` ((n, k) int rows of ``tris``) of each point ``q``
    ((n, 3) float), the nearest by exact distance: its distance and its column in ``cand``
    ((n,) each; the first of equals). A k-d tree's neighbours give the candidates."""
    n, k = cand.shape
    corners = tris[cand.ravel()]  # (n k, 3)
    d = point_triangle_distance(
        np.repeat(q, k, axis=0), *(np.take(points, corners[:, m], axis=0) for m in range(3))
    ).reshape(n, k)
    best = np.argmin(d, axis=1)
    return d[np.arange(n), best], best


def closest_points_on_triangles(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray):
    """The point of each triangle ``(a, b, c)`` nearest ``p``, row by row: (k, 3) float.

    All inputs (k, 3) float. Closest-point regions after Ericson, *Real-Time Collision
    Detection* §5.1.5, evaluated for every row at once. A degenerate triangle (a trapezoid's
    repeated apex, collinear corners) is its longest edge: an edge region needs an edge of
    some length, and a face of no area gives the nearest of its edges.
    """
    p, a, b, c = (np.asarray(x, dtype=float) for x in (p, a, b, c))
    ab, ac, ap = b - a, c - a, p - a
    d1 = np.einsum("ij,ij->i", ab, ap)
    d2 = np.einsum("ij,ij->i", ac, ap)
    bp = p - b
    d3 = np.einsum("ij,ij->i", ab, bp)
    d4 = np.einsum("ij,ij->i", ac, bp)
    cp = p - c
    d5 = np.einsum("ij,ij->i", ab, cp)
    d6 = np.einsum("ij,ij->i", ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    conds = [
        (d1 <= 0) & (d2 <= 0),
        (d3 >= 0) & (d4 <= d3),
        (d6 >= 0) & (d5 <= d6),
        (vc <= 0) & (d1 >= 0) & (d3 <= 0) & (d1 > d3),  # d1 - d3 = |ab|^2
        (vb <= 0) & (d2 >= 0) & (d6 <= 0) & (d2 > d6),  # d2 - d6 = |ac|^2
        (va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0) & ((d4 - d3) + (d5 - d6) > 0),
    ]
    region = np.full(len(p), 6)  # corners a, b, c, edges ab, ac, bc, else the face
    for k in range(5, -1, -1):  # earlier regions win
        region[conds[k]] = k
    out = np.empty_like(np.asarray(p, dtype=float))
    with np.errstate(divide="ignore", invalid="ignore"):
        for k in range(7):  # each row's closest point by its own region's formula only
            i = np.flatnonzero(region == k)
            if len(i) == 0:
                continue
            if k < 3:
                out[i] = (a, b, c)[k][i]
            elif k == 3:
                den = d1[i] - d3[i]
                t = np.where(den != 0, d1[i] / den, 0.0)
                out[i] = a[i] + t[:, None] * ab[i]
            elif k == 4:
                den = d2[i] - d6[i]
                t = np.where(den != 0, d2[i] / den, 0.0)
                out[i] = a[i] + t[:, None] * ac[i]
            elif k == 5:
                num = d4[i] - d3[i]
                den = num + (d5[i] - d6[i])
                t = np.where(den != 0, num / den, 0.0)
                out[i] = b[i] + t[:, None] * (c[i] - b[i])
            else:
                den = va[i] + vb[i] + vc[i]
                v = np.where(den != 0, vb[i] / den, 0.0)
                w = np.where(den != 0, vc[i] / den, 0.0)
                out[i] = a[i] + v[:, None] * ab[i] + w[:, None] * ac[i]
                flat = i[den == 0]  # no area: the nearest point of its three edges
                if len(flat):
                    out[flat] = _nearest_on_edges(p[flat], a[flat], b[flat], c[flat])
    return out


def _nearest_on_edges(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The nearest point to ``p`` of the segments ab, bc, ca, row by row: (k, 3) float."""
    best, out = np.full(len(p), np.inf), np.empty_like(p)
    for s, t in ((a, b), (b, c), (c, a)):
        d = t - s
        den = np.einsum("ij,ij->i", d, d)
        lam = np.einsum("ij,ij->i", p - s, d) / np.where(den > 0, den, 1.0)
        q = s + np.clip(lam, 0.0, 1.0)[:, None] * d
        dist = norms(p - q)
        nearer = dist < best
        best[nearer], out[nearer] = dist[nearer], q[nearer]
    return out


def quad_triangles(quads: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two triangles per quad ((2q, 3) int) and the quad of each ((2q,) int)."""
    q = np.asarray(quads, dtype=np.int64)
    tris = np.empty((2 * len(q), 3), dtype=np.int64)
    tris[: len(q)] = q[:, :3]  # 012
    tris[len(q) :, 0] = q[:, 0]  # 023
    tris[len(q) :, 1:] = q[:, 2:4]
    return tris, np.tile(np.arange(len(q)), 2)


def contacts(
    probes: np.ndarray,
    radius: np.ndarray,
    points: np.ndarray,
    tris: np.ndarray,
    skip: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs (probe, triangle) closer than the probe's ``radius``.

    probes (k, 3) float, radius (k,) float, points (n, 3) float, tris (t, 3) int. Returns
    probe indices, triangle indices and distances, each (pairs,). Candidates come from a k-d
    tree of triangle centroids searched to ``radius`` plus the largest centroid-to-corner
    distance, then are tested exactly. ``skip(probe indices, triangle indices)``, when given,
    marks candidates the caller needs no answer for ((pairs,) bool): they are left out before
    the exact tests, which cost the most.
    """
    empty = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
    if len(probes) == 0 or len(tris) == 0:
        return empty
    corners = points[tris]
    # by coordinates, bit for bit as mean(axis=1) and norm(axis=2) sum them, several times
    # quicker than their reductions along axes of 3
    cen = (corners[:, 0] + corners[:, 1] + corners[:, 2]) / 3.0
    rel = corners - cen[:, None]
    x, y, z = rel[..., 0], rel[..., 1], rel[..., 2]
    far = np.sqrt(x * x + y * y + z * z)
    own = np.maximum(np.maximum(far[:, 0], far[:, 1]), far[:, 2])  # each triangle's reach
    radius = np.broadcast_to(np.asarray(radius, float), (len(probes),))
    # One large triangle would widen every query: the triangles are searched in groups of
    # about equal reach (doublings of the median's), each to the largest radius plus the
    # group's largest reach (a hair more, for rounding: the exact tests below decide), tree
    # against tree.
    typical = max(float(np.median(own)), 1e-300)
    group = np.ceil(np.log2(np.maximum(own / typical, 1.0))).astype(np.int64)
    probe_tree = cKDTree(probes)
    pis, tis = [], []
    for g in np.unique(group):  # groups: a handful
        mine = np.flatnonzero(group == g)
        reach = (float(radius.max()) + float(own[mine].max())) * (1.0 + 1e-9)
        m = probe_tree.sparse_distance_matrix(cKDTree(cen[mine]), reach, output_type="ndarray")
        pis.append(m["i"].astype(np.int64))
        tis.append(mine[m["j"]])
    pi, ti = np.concatenate(pis), np.concatenate(tis)
    if len(pi) == 0:
        return empty
    # keep the pairs within each triangle's own reach (about half), then sort them by probe,
    # then triangle: one int key (pairs are distinct: any sort gives one order)
    near = norms(probes[pi] - cen[ti]) <= radius[pi] + own[ti]
    if skip is not None:
        near &= ~skip(pi, ti)
    pi, ti = pi[near], ti[near]
    order = np.argsort(pi * len(tris) + ti)
    pi, ti = pi[order], ti[order]
    c = corners[ti]
    d = point_triangle_distance(probes[pi], c[:, 0], c[:, 1], c[:, 2])
    ok = d <= radius[pi]
    return pi[ok], ti[ok], d[ok]


def touching_cells(ukey: np.ndarray, dims) -> tuple[np.ndarray, np.ndarray]:
    """Pairs ``(u, v)`` of occupied grid cells that touch (faces, edges or corners), each pair
    once: indices into ``ukey``, the sorted distinct keys ``(i * dims[1] + j) * dims[2] + k``
    of cells with a free cell round every occupied one (no key wraps). ``v`` is one of the
    13 neighbours of ``u`` with a larger key; those of one ``(di, dj)`` are runs of up to three
    consecutive keys, found with one search."""
    cu = []
    cv = []
    nxt = np.flatnonzero(ukey[1:] == ukey[:-1] + 1)  # (0, 0, 1)
    cu.append(nxt)
    cv.append(nxt + 1)
    m = len(ukey)
    for dx, dy in ((0, 1), (1, -1), (1, 0), (1, 1)):
        want = ukey + (dx * dims[1] + dy) * dims[2]
        at = np.searchsorted(ukey, want - 1)
        # the keys are sorted: a cell whose first candidate is past want + 1 has none (most
        # cells, when the cells are far smaller than the points' spacing)
        cand = np.flatnonzero(ukey[np.minimum(at, m - 1)] <= want + 1)
        cand = cand[at[cand] < m]
        for j in range(3):
            t = np.minimum(at[cand] + j, m - 1)
            ok = (ukey[t] <= want[cand] + 1) & (at[cand] + j < m)
            cu.append(cand[ok])
            cv.append(t[ok])
    return np.concatenate(cu), np.concatenate(cv)


def spatial_groups(points: np.ndarray, cell: float) -> tuple[int, np.ndarray]:
    """Groups of points that a chain of cells ``cell`` wide (each touching the next, corners
    included) joins: ``(n_groups, (n,) int group of each point)``, numbered by their first
    point. Points farther apart than a cell in every chain of occupied cells are in different
    groups, so hair of two characters a step apart is two groups, one character's hair one.
    Linear in the points: the cells are marked in a dense table (sorted only when that table
    would be far larger than the points).
    """
    from .topology import components

    n = len(points)
    if n == 0:
        return 0, np.zeros(0, dtype=np.int64)
    if not cell > 0:
        return 1, np.zeros(n, dtype=np.int64)
    cols = np.ascontiguousarray(np.asarray(points, dtype=float).T)  # row reductions are quick
    ijk = [np.floor((c - c.min()) / cell).astype(np.int64) + 1 for c in cols]  # a margin round
    dims = [int(c.max()) + 2 for c in ijk]
    key = (ijk[0] * dims[1] + ijk[1]) * dims[2] + ijk[2]
    size = dims[0] * dims[1] * dims[2]
    if size <= 4 * n + (1 << 20):  # a dense table of the cells: no sort
        occupied = np.zeros(size, dtype=bool)
        occupied[key] = True
        cells = np.flatnonzero(occupied)
        of_point = (np.cumsum(occupied) - 1)[key]
    else:
        cells, of_point = np.unique(key, return_inverse=True)
        of_point = of_point.reshape(-1)
    n_groups, label = components(*touching_cells(cells, dims), len(cells))
    if n_groups == 1:
        return 1, np.zeros(n, dtype=np.int64)
    group = label[of_point]
    # numbered by their first point, whatever the cell keys
    first = np.full(n_groups, n, dtype=np.int64)
    np.minimum.at(first, group, np.arange(n))
    rank = np.empty(n_groups, dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(n_groups)
    return n_groups, rank[group]
