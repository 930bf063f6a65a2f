"""A mesh's UV layout as evidence: its islands and where each face lies in them.

Artists lay each hair card or lock out as its own UV island, the growth direction along one UV
axis. An island is a set of faces joined across edges whose two corners carry the same UV on
both sides; where the UVs jump (an island's border, a seam) the faces part, even where the
surface runs on.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import connected_components


def corner_uvs(uv: np.ndarray | None, n_corners: int) -> np.ndarray | None:
    """``uv`` as (n_corners, 2) float64 per face corner, or None when it is missing, the wrong
    shape or not finite (a mesh without usable UVs)."""
    if uv is None:
        return None
    a = np.asarray(uv, dtype=np.float64)
    if a.shape != (n_corners, 2) or n_corners == 0 or not np.isfinite(a).all():
        return None
    return a


def face_islands(
    counts: np.ndarray, corners: np.ndarray, uv: np.ndarray, tol: float = 1e-6
) -> np.ndarray:
    """(m,) int64 UV island of each face.

    ``counts`` (m,) corners per face, ``corners`` (sum,) the (welded) vertex of each corner,
    ``uv`` (sum, 2) its texture coordinates. Two faces are in one island when they share an
    edge whose two ends have the same vertex and the same UV (within ``tol``, on a grid) in
    both faces. Islands are numbered by their first face.
    """
    counts = np.asarray(counts, dtype=np.int64)
    m = len(counts)
    if m == 0:
        return np.zeros(0, dtype=np.int64)
    n = int(counts.sum())
    face = np.repeat(np.arange(m), counts)
    start = np.cumsum(counts) - counts
    nxt = np.arange(n) + 1
    last = start + counts - 1
    nxt[last[counts > 0]] = start[counts > 0]
    q = np.round(np.asarray(uv, dtype=np.float64) / tol).astype(np.int64)
    key = np.stack([np.asarray(corners, dtype=np.int64), q[:, 0], q[:, 1]], axis=1)
    _, cid = np.unique(key, axis=0, return_inverse=True)
    cid = cid.reshape(-1)
    a, b = cid, cid[nxt]
    edge = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1)
    _, eid = np.unique(edge, axis=0, return_inverse=True)
    eid = eid.reshape(-1)
    # each face linked to the first face holding each of its edges
    order = np.argsort(eid, kind="stable")
    first = np.r_[True, eid[order][1:] != eid[order][:-1]]
    head = order[np.maximum.accumulate(np.where(first, np.arange(n), 0))]
    g = sparse.coo_matrix((np.ones(n), (face[order], face[head])), shape=(m, m)).tocsr()
    _, lab = connected_components(g, directed=False)
    # number the islands by their first face
    _, first_face, inv = np.unique(lab, return_index=True, return_inverse=True)
    rank = np.empty(len(first_face), dtype=np.int64)
    rank[np.argsort(first_face, kind="stable")] = np.arange(len(first_face))
    return rank[inv.reshape(-1)]


def face_mean_uv(counts: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """(m, 2) float64 mean UV of each face's corners (0 for a face with none)."""
    counts = np.asarray(counts, dtype=np.int64)
    face = np.repeat(np.arange(len(counts)), counts)
    out = np.stack([np.bincount(face, uv[:, k], len(counts)) for k in range(2)], axis=1)
    return out / np.maximum(counts, 1)[:, None]


def _norms(v: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("ij,ij->i", v, v))


def _fan(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fan triangles of polygons as flat corner indices ((t, 3) int) and their face ((t,))."""
    counts = np.asarray(counts, dtype=np.int64)
    start = np.cumsum(counts) - counts
    n_tri = np.maximum(counts - 2, 0)
    face = np.repeat(np.arange(len(counts)), n_tri)
    k = np.arange(len(face)) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri)
    s = start[face]
    return np.stack([s, s + k + 1, s + k + 2], axis=1), face


def seams_apart(
    points: np.ndarray,
    counts: np.ndarray,
    corners: np.ndarray,
    uv: np.ndarray,
    min_length: float,
    along: float = 0.5,
    apart: float = 0.35,
) -> np.ndarray:
    """(sum,) int64: the vertex of each face corner once the seams between cards side by side
    are parted (``corners`` itself when none is).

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

    A vertex on a parted border gets one copy per side (numbered from ``len(points)`` up);
    corners on either side keep one vertex where the faces round it join across edges not
    parted.
    """
    points = np.asarray(points, dtype=np.float64)
    corners = np.asarray(corners, dtype=np.int64)
    out = corners
    island = face_islands(counts, corners, uv)
    if len(island) == 0 or island.max() == 0:
        return out
    tri_c, tri_f = _fan(counts)
    tv = corners[tri_c]
    ok = (tv[:, 0] != tv[:, 1]) & (tv[:, 1] != tv[:, 2]) & (tv[:, 0] != tv[:, 2])
    tri_c, tri_f, tv = tri_c[ok], tri_f[ok], tv[ok]
    if len(tv) == 0:
        return out
    # sides of triangles on one edge, as pairs (3 t + k: the side from corner k to k + 1)
    a, b = tv.ravel(), tv[:, [1, 2, 0]].ravel()
    n = len(points)
    key = np.minimum(a, b) * n + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    same = np.flatnonzero(key[order][1:] == key[order][:-1])
    s1, s2 = order[same], order[same + 1]
    f1, f2 = tri_f[s1 // 3], tri_f[s2 // 3]
    seam = island[f1] != island[f2]
    if not seam.any():
        return out
    # each island's extent, area, centroid and range of v
    _, isl = np.unique(island, return_inverse=True)
    isl = isl.reshape(-1)
    n_isl = int(isl.max()) + 1
    ti = isl[tri_f]
    cp = points[tv]
    area = 0.5 * _norms(np.cross(cp[:, 1] - cp[:, 0], cp[:, 2] - cp[:, 0]))
    lo = np.full((n_isl, 3), np.inf)
    hi = np.full((n_isl, 3), -np.inf)
    np.minimum.at(lo, ti, cp.min(axis=1))
    np.maximum.at(hi, ti, cp.max(axis=1))
    extent = _norms(hi - lo)
    tot = np.maximum(np.bincount(ti, area, n_isl), 1e-300)
    mid = cp.mean(axis=1)
    cen = np.stack([np.bincount(ti, area * mid[:, k], n_isl) for k in range(3)], 1) / tot[:, None]
    width = tot / np.maximum(extent, 1e-300)
    fv = face_mean_uv(counts, uv)[:, 1]
    v_lo = np.full(n_isl, np.inf)
    v_hi = np.full(n_isl, -np.inf)
    np.minimum.at(v_lo, isl, fv)
    np.maximum.at(v_hi, isl, fv)
    v_range = v_hi - v_lo
    # each meeting pair's border length, and the v its faces span on either side
    ia, ib = isl[f1[seam]], isl[f2[seam]]
    swap = ia > ib
    fa = np.where(swap, f2[seam], f1[seam])  # the face on the lower island's side
    fb = np.where(swap, f1[seam], f2[seam])
    pairs, inv = np.unique(np.minimum(ia, ib) * n_isl + np.maximum(ia, ib), return_inverse=True)
    inv = inv.reshape(-1)
    ea, eb = a[s1[seam]], b[s1[seam]]
    border = np.bincount(inv, _norms(points[ea] - points[eb]), len(pairs))
    pa, pb = np.divmod(pairs, n_isl)

    def v_span(f: np.ndarray) -> np.ndarray:
        lo_, hi_ = np.full(len(pairs), np.inf), np.full(len(pairs), -np.inf)
        np.minimum.at(lo_, inv, fv[f])
        np.maximum.at(hi_, inv, fv[f])
        return hi_ - lo_

    cut_pair = (
        (np.minimum(extent[pa], extent[pb]) >= min_length)
        & (np.minimum(v_range[pa], v_range[pb]) > 0)
        & (border >= along * np.maximum(extent[pa], extent[pb]))
        & (v_span(fa) >= along * v_range[pa])
        & (v_span(fb) >= along * v_range[pb])
        & (_norms(cen[pa] - cen[pb]) >= apart * np.minimum(width[pa], width[pb]))
    )
    if not cut_pair.any():
        return out
    # Corners of one vertex stay one vertex unless it lies on a parted edge; then the corners
    # joined round it across edges not parted (and the corners of one face) make one each.
    cut_edge = np.zeros(len(s1), dtype=bool)
    cut_edge[np.flatnonzero(seam)[cut_pair[inv]]] = True
    on_cut = np.zeros(n, dtype=bool)
    on_cut[a[s1[cut_edge]]] = True
    on_cut[b[s1[cut_edge]]] = True
    flat_c = tri_c.ravel()  # the face corner of each triangle corner
    keep = ~cut_edge
    k1, k2 = s1[keep], s2[keep]
    links = []
    for v in (a[k1], b[k1]):
        links.append(np.stack([_corner_at(tv, k1, v), _corner_at(tv, k2, v)], 1))
    plain = np.flatnonzero(~on_cut[tv.ravel()])  # corners of vertices not on a cut: one
    first = np.full(n, -1, dtype=np.int64)
    first[tv.ravel()[plain][::-1]] = plain[::-1]
    links.append(np.stack([plain, first[tv.ravel()[plain]]], 1))
    # triangle corners of one face corner (a fan shares corners) are one
    first_c = np.full(len(corners), -1, dtype=np.int64)
    first_c[flat_c[::-1]] = np.arange(len(flat_c))[::-1]
    links.append(np.stack([np.arange(len(flat_c)), first_c[flat_c]], 1))
    e = np.concatenate(links)
    nc = len(flat_c)
    g = sparse.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(nc, nc)).tocsr()
    _, lab = connected_components(g, directed=False)
    # one vertex per (vertex, group): the group with the first corner keeps its index
    groups, g_first, g_inv = np.unique(lab, return_index=True, return_inverse=True)
    g_vert = tv.ravel()[g_first]
    o = np.lexsort((g_first, g_vert))
    again = np.r_[False, g_vert[o][1:] == g_vert[o][:-1]]
    new_id = np.empty(len(groups), dtype=np.int64)
    new_id[o] = np.where(again, n + np.cumsum(again) - 1, g_vert[o])
    out = corners.copy()
    out[flat_c] = new_id[g_inv.reshape(-1)]
    return out


def _corner_at(tv: np.ndarray, side: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The triangle corner (3 t + j) holding vertex ``v`` on side ``side`` (3 t + k: corners
    k and k + 1)."""
    t3 = side - side % 3
    c = side
    nxt = t3 + (side % 3 + 1) % 3
    return np.where(tv.ravel()[c] == v, c, nxt)
