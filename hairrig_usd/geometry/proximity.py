"""Point-to-surface proximity: exact point-triangle distances and contacts with quad surfaces."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.spatial import cKDTree

from .vectors import norms


def point_triangle_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray):
    """Distance from points ``p`` to triangles ``(a, b, c)``, row by row: (k,) float.

    All inputs (k, 3) float. Closest-point regions after Ericson, *Real-Time Collision
    Detection* §5.1.5, evaluated for every row at once; degenerate triangles fall back to their
    edges through the same region tests.
    """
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
        (vc <= 0) & (d1 >= 0) & (d3 <= 0),
        (vb <= 0) & (d2 >= 0) & (d6 <= 0),
        (va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0),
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
    return norms(p - out)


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
