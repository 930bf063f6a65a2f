"""Point-to-surface proximity: exact point-triangle distances and contacts with quad surfaces."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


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
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        v = np.where(denom != 0, vb / denom, 0.0)
        w = np.where(denom != 0, vc / denom, 0.0)
        q = a + v[:, None] * ab + w[:, None] * ac  # inside the face
        # edge regions
        t_ab = np.where(d1 - d3 != 0, d1 / (d1 - d3), 0.0)
        t_ac = np.where(d2 - d6 != 0, d2 / (d2 - d6), 0.0)
        t_bc = np.where((d4 - d3) + (d5 - d6) != 0, (d4 - d3) / ((d4 - d3) + (d5 - d6)), 0.0)
    conds = [
        (d1 <= 0) & (d2 <= 0),
        (d3 >= 0) & (d4 <= d3),
        (d6 >= 0) & (d5 <= d6),
        (vc <= 0) & (d1 >= 0) & (d3 <= 0),
        (vb <= 0) & (d2 >= 0) & (d6 <= 0),
        (va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0),
    ]
    choices = [
        a,
        b,
        c,
        a + t_ab[:, None] * ab,
        a + t_ac[:, None] * ac,
        b + t_bc[:, None] * (c - b),
    ]
    out = q
    for cond, ch in zip(conds[::-1], choices[::-1]):  # earlier regions win
        out = np.where(cond[:, None], ch, out)
    return np.linalg.norm(p - out, axis=1)


def quad_triangles(quads: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two triangles per quad ((2q, 3) int) and the quad of each ((2q,) int)."""
    q = np.asarray(quads, dtype=np.int64)
    tris = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    src = np.concatenate([np.arange(len(q)), np.arange(len(q))])
    return tris, src


def contacts(
    probes: np.ndarray,
    radius: np.ndarray,
    points: np.ndarray,
    tris: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs (probe, triangle) closer than the probe's ``radius``.

    probes (k, 3) float, radius (k,) float, points (n, 3) float, tris (t, 3) int. Returns
    probe indices, triangle indices and distances, each (pairs,). Candidates come from a k-d
    tree of triangle centroids searched to ``radius`` plus the largest centroid-to-corner
    distance, then are tested exactly.
    """
    empty = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
    if len(probes) == 0 or len(tris) == 0:
        return empty
    corners = points[tris]
    cen = corners.mean(axis=1)
    own = np.linalg.norm(corners - cen[:, None], axis=2).max(axis=1)  # each triangle's reach
    tree = cKDTree(cen)
    radius = np.broadcast_to(np.asarray(radius, float), (len(probes),))
    hits = tree.query_ball_point(probes, radius + float(own.max()))
    counts = np.fromiter((len(h) for h in hits), dtype=np.int64, count=len(hits))
    if counts.sum() == 0:
        return empty
    pi = np.repeat(np.arange(len(probes)), counts)
    ti = np.concatenate([np.asarray(h, dtype=np.int64) for h in hits])  # loop over probes
    # one large triangle widens every query: keep the pairs within each one's own reach
    near = np.linalg.norm(probes[pi] - cen[ti], axis=1) <= radius[pi] + own[ti]
    pi, ti = pi[near], ti[near]
    c = corners[ti]
    d = point_triangle_distance(probes[pi], c[:, 0], c[:, 1], c[:, 2])
    ok = d <= radius[pi]
    return pi[ok], ti[ok], d[ok]
