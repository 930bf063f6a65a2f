"""A mesh's UV layout as evidence: its islands and where each face lies in them.

Artists lay each hair card or lock out as its own UV island, the growth direction along one UV
axis. An island is a set of faces joined across edges whose two corners carry the same UV on
both sides; where the UVs jump (an island's border, a seam) the faces part, even where the
surface runs on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .topology import components, fan_triangles
from .vectors import cross, group_sum, norms


def corner_uvs(uv: np.ndarray | None, n_corners: int) -> np.ndarray | None:
    """``uv`` as (n_corners, 2) float64 per face corner, or None when it is missing, the wrong
    shape or not finite (a mesh without usable UVs)."""
    if uv is None:
        return None
    a = np.asarray(uv, dtype=np.float64)
    if a.shape != (n_corners, 2) or n_corners == 0 or not np.isfinite(a).all():
        return None
    return a


@dataclass(frozen=True)
class Sides:
    """The sides of polygons (side ``i`` runs from corner ``i`` to corner ``nxt[i]`` of face
    ``face[i]``) and the pairs of sides on one edge: ``s1[k]``, ``s2[k]`` (consecutive sides
    of an edge in a sort by its two vertices; an edge of j faces makes j - 1 pairs)."""

    face: np.ndarray  # (sum,) int
    nxt: np.ndarray  # (sum,) int
    s1: np.ndarray  # (e,) int
    s2: np.ndarray  # (e,) int

    @classmethod
    def of(cls, counts: np.ndarray, corners: np.ndarray) -> Sides:
        counts = np.asarray(counts, dtype=np.int64)
        corners = np.asarray(corners, dtype=np.int64)
        n = len(corners)
        face = np.repeat(np.arange(len(counts)), counts)
        start = np.cumsum(counts) - counts
        nxt = np.arange(n) + 1
        has = counts > 0
        nxt[(start + counts - 1)[has]] = start[has]
        a, b = corners, corners[nxt]
        real = np.flatnonzero(a != b)
        nv = int(corners.max(initial=0)) + 1
        key = np.minimum(a[real], b[real]) * nv + np.maximum(a[real], b[real])
        order = np.argsort(key, kind="stable")
        same = np.flatnonzero(key[order][1:] == key[order][:-1])
        return cls(face, nxt, real[order[same]], real[order[same + 1]])

    def at(self, corners: np.ndarray, side: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The corner of vertex ``v`` on ``side`` (one of its two ends)."""
        return np.where(corners[side] == v, side, self.nxt[side])


def face_islands(
    counts: np.ndarray,
    corners: np.ndarray,
    uv: np.ndarray,
    tol: float = 1e-6,
    sides: Sides | None = None,
) -> np.ndarray:
    """(m,) int64 UV island of each face.

    ``counts`` (m,) corners per face, ``corners`` (sum,) the (welded) vertex of each corner,
    ``uv`` (sum, 2) its texture coordinates. Two faces are in one island when they share an
    edge whose two ends have the same UV (within ``tol``) in both faces. Islands are numbered
    by their first face. ``sides``: :meth:`Sides.of` these faces, when made already.
    """
    counts = np.asarray(counts, dtype=np.int64)
    m = len(counts)
    if m == 0:
        return np.zeros(0, dtype=np.int64)
    corners = np.asarray(corners, dtype=np.int64)
    uv = np.asarray(uv, dtype=np.float64)
    sd = sides if sides is not None else Sides.of(counts, corners)
    s1, s2 = sd.s1, sd.s2
    match = np.ones(len(s1), dtype=bool)
    for end in (corners[s1], corners[sd.nxt[s1]]):  # both ends of the edge
        d = np.abs(uv[sd.at(corners, s1, end)] - uv[sd.at(corners, s2, end)])
        match &= (d[:, 0] <= tol) & (d[:, 1] <= tol)
    f1, f2 = sd.face[s1[match]], sd.face[s2[match]]
    _, lab = components(f1, f2, m)
    # number the islands by their first face
    first = np.full(int(lab.max()) + 1, m, dtype=np.int64)
    np.minimum.at(first, lab, np.arange(m))
    rank = np.empty(len(first), dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    return rank[lab]


def face_mean_uv(counts: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """(m, 2) float64 mean UV of each face's corners (0 for a face with none)."""
    counts = np.asarray(counts, dtype=np.int64)
    face = np.repeat(np.arange(len(counts)), counts)
    out = group_sum(uv, face, len(counts))
    return out / np.maximum(counts, 1)[:, None]


def _group_range(group: np.ndarray, values: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Least and greatest of ``values`` ((k,) or (k, d) float) per group ((k,) int in [0, n);
    inf and -inf for a group with none), by one sort and reduceat (``np.minimum.at`` is far
    slower)."""
    order = np.argsort(group, kind="stable")
    count = np.bincount(group, minlength=n)
    some = count > 0
    start = (np.cumsum(count) - count)[some]
    v = values[order]
    lo = np.full((n, *values.shape[1:]), np.inf)
    hi = np.full((n, *values.shape[1:]), -np.inf)
    if len(v):
        lo[some] = np.minimum.reduceat(v, start, axis=0)
        hi[some] = np.maximum.reduceat(v, start, axis=0)
    return lo, hi


def seams_apart(
    points: np.ndarray,
    counts: np.ndarray,
    corners: np.ndarray,
    uv: np.ndarray,
    min_length: float,
    along: float = 0.5,
    apart: float = 0.35,
) -> tuple[np.ndarray, np.ndarray]:
    """The vertex of each face corner once the seams between cards side by side are parted
    ((sum,) int64: ``corners`` itself when none is), and each face's UV island ((m,) int64,
    :func:`face_islands`; parting does not change them).

    ``points`` (p, 3) welded vertices, ``counts`` (m,) and ``corners`` (sum,) the faces over
    them, ``uv`` (sum, 2) per corner. Artists lay each card or lock out as its own island,
    growing along v; where a weld fused two cards along their length, two islands meet there.
    Their border is parted when all of these hold:

    * each is as long as a lock: its extent (bounding box diagonal) at least ``min_length``,
      and its faces' mean v varies (a layout of small islands, one per face, parts nothing);
    * the border runs along both, as their growth does: it is at least ``along`` x the longer
      one's extent, and the faces beside it on either side span ``along`` x that island's
      range of v (an island at a lock's root or tip, bangs on the cap's island, meet their
      neighbour across a lock's width, at one end of its v);
    * they lie side by side, not over each other (the outer and inner island of one lock):
      their centroids ``apart`` x the narrower one's width (area over extent) apart. Side by
      side that is about 1 (0.5 for double-sided cards, whose area counts twice); nearer than
      0.35 widths the lock phase would merge them again as layers of one lock.

    A vertex on a parted border gets one copy per side (numbered from ``len(points)`` up):
    the corners joined round it across edges not parted make one vertex.
    """
    points = np.asarray(points, dtype=np.float64)
    corners = np.asarray(corners, dtype=np.int64)
    counts = np.asarray(counts, dtype=np.int64)
    sd = Sides.of(counts, corners)
    island = face_islands(counts, corners, uv, sides=sd)
    n_isl = int(island.max(initial=-1)) + 1
    f1, f2 = sd.face[sd.s1], sd.face[sd.s2]
    seam = island[f1] != island[f2]
    if not seam.any():
        return corners, island
    # each meeting pair's border length against the islands' extents (bounding box diagonals)
    lo, hi = _group_range(island[sd.face], points[corners], n_isl)
    extent = norms(hi - lo)
    s1 = sd.s1[seam]
    ia, ib = island[f1[seam]], island[f2[seam]]
    pairs, inv = np.unique(np.minimum(ia, ib) * n_isl + np.maximum(ia, ib), return_inverse=True)
    inv = inv.reshape(-1)
    border = np.bincount(inv, norms(points[corners[s1]] - points[corners[sd.nxt[s1]]]))
    pa, pb = np.divmod(pairs, n_isl)
    cut_pair = (np.minimum(extent[pa], extent[pb]) >= min_length) & (
        border >= along * np.maximum(extent[pa], extent[pb])
    )
    if not cut_pair.any():  # most layouts: no island runs along another
        return corners, island
    # the v each island spans, and its faces beside the border on either side
    fv = face_mean_uv(counts, uv)[:, 1]
    v_lo, v_hi = _group_range(island, fv, n_isl)
    v_range = v_hi - v_lo
    swap = ia > ib
    for f, p in (
        (np.where(swap, f2[seam], f1[seam]), pa),
        (np.where(swap, f1[seam], f2[seam]), pb),
    ):
        lo_, hi_ = _group_range(inv, fv[f], len(pairs))
        cut_pair &= (v_range[p] > 0) & (hi_ - lo_ >= along * v_range[p])
    # side by side: centroids a width apart (area over extent)
    tri_c, tri_f = fan_triangles(counts, np.arange(len(corners)))  # as corner numbers
    cp = points[corners[tri_c]]
    area = 0.5 * norms(cross(cp[:, 1] - cp[:, 0], cp[:, 2] - cp[:, 0]))
    ti = island[tri_f]
    tot = np.maximum(np.bincount(ti, area, n_isl), 1e-300)
    mid = cp.mean(axis=1)
    cen = group_sum(area[:, None] * mid, ti, n_isl) / tot[:, None]
    width = tot / np.maximum(extent, 1e-300)
    cut_pair &= norms(cen[pa] - cen[pb]) >= apart * np.minimum(width[pa], width[pb])
    if not cut_pair.any():
        return corners, island
    # Corners of one vertex stay one vertex unless it lies on a parted edge; then the corners
    # joined round it across edges not parted make one each.
    cut = np.zeros(len(sd.s1), dtype=bool)
    cut[np.flatnonzero(seam)[cut_pair[inv]]] = True
    n, nc = len(points), len(corners)
    on_cut = np.zeros(n, dtype=bool)
    on_cut[corners[sd.s1[cut]]] = True
    on_cut[corners[sd.nxt[sd.s1[cut]]]] = True
    k1, k2 = sd.s1[~cut], sd.s2[~cut]
    links = [
        np.stack([sd.at(corners, k1, v), sd.at(corners, k2, v)], 1)
        for v in (corners[k1], corners[sd.nxt[k1]])
    ]
    plain = np.flatnonzero(~on_cut[corners])  # corners of vertices on no cut: one vertex
    first = np.full(n, -1, dtype=np.int64)
    first[corners[plain][::-1]] = plain[::-1]
    links.append(np.stack([plain, first[corners[plain]]], 1))
    e = np.concatenate(links)
    _, lab = components(e[:, 0], e[:, 1], nc)
    # one vertex per (vertex, group): the group with the first corner keeps its index
    g_first = np.full(int(lab.max()) + 1, nc, dtype=np.int64)
    np.minimum.at(g_first, lab, np.arange(nc))
    g_vert = corners[g_first]
    o = np.lexsort((g_first, g_vert))
    again = np.r_[False, g_vert[o][1:] == g_vert[o][:-1]]
    new_id = np.empty(len(g_first), dtype=np.int64)
    new_id[o] = np.where(again, n + np.cumsum(again) - 1, g_vert[o])
    return new_id[lab], island
