"""Mesh topology helpers shared by the phases: flat polygon lists, edge keys, adjacency, splitting.

Polygons are kept in the USD layout: ``face_counts`` ``(m,) int`` and ``face_indices``
``(sum(face_counts),) int``. Everything here is vectorised over faces and never modifies its
inputs.
"""

from __future__ import annotations

import math

import numpy as np


def face_offsets(face_counts: np.ndarray) -> np.ndarray:
    """Start of each face in the flat index list.

    Parameters
    ----------
    face_counts : (m,) int

    Returns
    -------
    (m + 1,) int64, ``offsets[f]:offsets[f + 1]`` slices face ``f``.
    """
    offsets = np.zeros(len(face_counts) + 1, dtype=np.int64)
    np.cumsum(face_counts, out=offsets[1:])
    return offsets


def corner_faces(face_counts: np.ndarray) -> np.ndarray:
    """Face of each corner of the flat index list, ``(sum(face_counts),) int64``."""
    return np.repeat(np.arange(len(face_counts), dtype=np.int64), face_counts)


def face_corners(
    face_counts: np.ndarray, order: np.ndarray, turn: np.ndarray, reverse: bool = False
) -> np.ndarray:
    """The corners of faces ``order`` ((k,) int), in that order, each face starting ``turn``
    ((m,) int, per face) corners on: (sum(face_counts[order]),) int64 indices into the flat
    corner list. The cyclic order, so the winding, is kept; with ``reverse`` it is run the
    other way round from the same first corner."""
    counts = np.asarray(face_counts, dtype=np.int64)
    order = np.asarray(order, dtype=np.int64)
    new_counts = counts[order]
    face = np.repeat(order, new_counts)
    j = np.arange(int(new_counts.sum()), dtype=np.int64)
    j -= np.repeat(face_offsets(new_counts)[:-1], new_counts)
    step = -j if reverse else j
    return face_offsets(counts)[face] + (step + np.asarray(turn)[face]) % np.maximum(
        counts[face], 1
    )


def next_corners(face_counts: np.ndarray) -> np.ndarray:
    """Index of the next corner around the same face (cyclic), ``(sum(face_counts),) int64``."""
    offsets = face_offsets(face_counts)
    nxt = np.arange(1, offsets[-1] + 1, dtype=np.int64)
    nonempty = face_counts > 0
    nxt[offsets[1:][nonempty] - 1] = offsets[:-1][nonempty]
    return nxt


def edge_keys(a: np.ndarray, b: np.ndarray, n_vertices: int) -> np.ndarray:
    """Undirected edge keys ``min * n + max`` (int64) for vertex pairs ``a``, ``b`` of any shape."""
    a = np.asarray(a, dtype=np.int64)
    b = np.asarray(b, dtype=np.int64)
    return np.minimum(a, b) * np.int64(n_vertices) + np.maximum(a, b)


def decode_edge_keys(keys: np.ndarray, n_vertices: int) -> np.ndarray:
    """Inverse of :func:`edge_keys`: ``(k, 2) int64`` vertex pairs, smaller index first."""
    keys = np.asarray(keys, dtype=np.int64)
    return np.stack([keys // n_vertices, keys % n_vertices], axis=-1)


def polygon_edges(
    face_counts: np.ndarray, face_indices: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Directed boundary edges of every polygon, in winding order.

    Returns
    -------
    edges : (c, 2) int64, corner ``i`` to the next corner of the same face
    face : (c,) int64, face of each edge
    corner : (c,) int64, position of the edge's first vertex in its face (0-based)
    """
    face_counts = np.asarray(face_counts, dtype=np.int64)
    face_indices = np.asarray(face_indices, dtype=np.int64)
    face = corner_faces(face_counts)
    corner = np.arange(len(face_indices), dtype=np.int64) - face_offsets(face_counts)[face]
    edges = np.stack([face_indices, face_indices[next_corners(face_counts)]], axis=1)
    return edges, face, corner


def edge_face_incidence(
    keys: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Group equal edge keys.

    Parameters
    ----------
    keys : (c,) int64 edge key of each face side

    Returns
    -------
    order : (c,) int64, sides sorted by key (stable)
    group_start : (g + 1,) int64, ``order[group_start[i]:group_start[i + 1]]`` share one edge
    group_key : (g,) int64, the key of each group
    """
    keys = np.asarray(keys, dtype=np.int64)
    order = np.argsort(keys, kind="stable")
    sk = keys[order]
    if len(sk) == 0:
        return order, np.zeros(1, dtype=np.int64), sk
    starts = np.flatnonzero(np.r_[True, sk[1:] != sk[:-1]])
    group_start = np.r_[starts, len(sk)].astype(np.int64)
    return order, group_start, sk[starts]


def face_adjacency(
    face_counts: np.ndarray, face_indices: np.ndarray, n_vertices: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Pairs of faces sharing a manifold edge (an edge used by exactly two faces).

    Returns
    -------
    pairs : (k, 2) int64 face pairs, smaller face first, sorted by edge key
    edges : (k, 2) int64 the shared edge as a vertex pair, smaller vertex first
    """
    face_indices = np.asarray(face_indices, dtype=np.int64)
    if n_vertices is None:
        n_vertices = int(face_indices.max()) + 1 if len(face_indices) else 0
    sides, face, _ = polygon_edges(face_counts, face_indices)
    keys = edge_keys(sides[:, 0], sides[:, 1], n_vertices)
    order, start, gkey = edge_face_incidence(keys)
    two = np.flatnonzero(np.diff(start) == 2)
    f0 = face[order[start[two]]]
    f1 = face[order[start[two] + 1]]
    pairs = np.stack([np.minimum(f0, f1), np.maximum(f0, f1)], axis=1)
    return pairs, decode_edge_keys(gkey[two], n_vertices)


def fan_triangles(
    face_counts: np.ndarray, face_indices: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Split every polygon into a triangle fan from its first corner.

    Returns
    -------
    tris : (sum(max(count - 2, 0)),) x 3 int64 vertex triples, winding kept
    face : (t,) int64 polygon each triangle comes from
    """
    face_counts = np.asarray(face_counts, dtype=np.int64)
    face_indices = np.asarray(face_indices, dtype=np.int64)
    n_tri = np.maximum(face_counts - 2, 0)
    face = np.repeat(np.arange(len(face_counts), dtype=np.int64), n_tri)
    first = face_offsets(face_counts)[face]
    # k-th triangle of a face uses corners 0, k + 1, k + 2
    k = np.arange(len(face), dtype=np.int64) - face_offsets(n_tri)[face]
    tris = np.stack(
        [face_indices[first], face_indices[first + k + 1], face_indices[first + k + 2]], axis=1
    )
    return tris.reshape(-1, 3), face


def split_polygon_strips(
    points: np.ndarray, polys: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Split polygons of one size ``k >= 5`` into a ladder of quads along their longest direction.

    The ladder starts at one boundary edge and runs to the opposite edge (even ``k``) or to the
    opposite vertex (odd ``k``, where the last piece is a triangle); the start edge is the one
    whose ladder axis is longest, so the rungs cut across the polygon's long direction, as a
    strand wants. Pieces keep the polygon's winding. Non-convex polygons may give non-convex
    pieces.

    Parameters
    ----------
    points : (p, 3) float
    polys : (m, k) int vertex indices, in winding order

    Returns
    -------
    quads : (m * ((k - 2) // 2), 4) int64
    quad_poly : (len(quads),) int64 row of ``polys`` of each quad
    tris : (m, 3) int64 when ``k`` is odd, else (0, 3)
    tri_poly : (len(tris),) int64
    """
    polys = np.asarray(polys, dtype=np.int64)
    m, k = polys.shape
    if k < 5:
        raise ValueError(f"split_polygon_strips needs k >= 5, got {k}")
    h = k // 2
    p = np.asarray(points, dtype=np.float64)[polys]  # (m, k, 3)
    r = np.arange(k)
    start_mid = 0.5 * (p[:, (r - 1) % k] + p[:, r])
    if k % 2 == 0:
        end = 0.5 * (p[:, (r + h - 1) % k] + p[:, (r + h) % k])
    else:
        end = p[:, (r + h) % k]
    rot = np.argmax(np.linalg.norm(end - start_mid, axis=2), axis=1)  # (m,)
    rolled = polys[np.arange(m)[:, None], (rot[:, None] + r[None, :]) % k]
    s = np.arange(h - 1)
    # piece s: corners s, s+1, k-2-s, k-1-s (increasing cyclic order keeps the winding)
    quads = np.stack(
        [rolled[:, s], rolled[:, s + 1], rolled[:, k - 2 - s], rolled[:, k - 1 - s]], axis=2
    ).reshape(-1, 4)
    quad_poly = np.repeat(np.arange(m, dtype=np.int64), h - 1)
    if k % 2 == 1:
        tris = rolled[:, [h - 1, h, h + 1]]
        tri_poly = np.arange(m, dtype=np.int64)
    else:
        tris = np.zeros((0, 3), dtype=np.int64)
        tri_poly = np.zeros(0, dtype=np.int64)
    return quads, quad_poly, tris, tri_poly


def unique_rows(cols, return_counts: bool = False):
    """Sorted unique rows of the integer columns ``cols`` (equal-length 1-D arrays), far faster
    than ``np.unique(axis=0)``: a tuple of columns (and the count of each row).

    Rows are packed into one int64 key (mixed radix over the columns' ranges) when it fits,
    else sorted with ``lexsort``.
    """
    cols = [np.asarray(c, dtype=np.int64) for c in cols]
    if len(cols[0]) == 0:
        out = tuple(np.zeros(0, dtype=np.int64) for _ in cols)
        return (out, np.zeros(0, dtype=np.int64)) if return_counts else out
    lo = [int(c.min()) for c in cols]
    span = [int(c.max()) - low + 1 for c, low in zip(cols, lo, strict=True)]
    if math.prod(span) < 2**62:
        radix = [1] * len(cols)
        for k in range(len(cols) - 2, -1, -1):
            radix[k] = radix[k + 1] * span[k + 1]
        key = (cols[0] - lo[0]) * radix[0]
        for c, low, r in zip(cols[1:], lo[1:], radix[1:], strict=True):
            key += (c - low) * r
        uk, counts = np.unique(key, return_counts=True)
        out = tuple((uk // r) % sp + low for r, sp, low in zip(radix, span, lo, strict=True))
        return (out, counts) if return_counts else out
    order = np.lexsort(cols[::-1])
    b = [c[order] for c in cols]
    first = np.ones(len(order), dtype=bool)
    first[1:] = np.any([c[1:] != c[:-1] for c in b], axis=0)
    out = tuple(c[first] for c in b)
    if return_counts:
        return out, np.diff(np.r_[np.nonzero(first)[0], len(order)])
    return out


def components(a: np.ndarray, b: np.ndarray, n: int) -> tuple[int, np.ndarray]:
    """``connected_components`` of the undirected graph of edges ``a[i] - b[i]`` over ``n``
    nodes (count, (n,) int labels), numbered as it numbers them (by each one's least node).

    The edges go to it as COO marked canonical: its conversion to CSR then skips sorting each
    row and summing repeats, most of the cost on long edge lists, and neither the order of a
    row nor a repeated edge changes which nodes are joined.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    g = coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n))
    g.has_canonical_format = True  # not so: see above
    count, labels = connected_components(g, directed=False)
    return int(count), labels


def canonical_points(points: np.ndarray) -> np.ndarray:
    """An order of points that depends on where they are alone: (n,) int, new point ``i`` is
    point ``order[i]``.

    Points are sorted along a Z-order curve through their bounding box (so neighbours keep
    nearby numbers, as the phases' sorts and gathers like), points in one cell of it by x, y, z;
    points at one position keep their input order among themselves. With
    :func:`canonical_faces` after it, two exports that number one surface differently get the
    same numbering, so every tie the phases break by index is broken the same way.
    """
    points = np.asarray(points, dtype=np.float64)
    cols = points.T
    return _sorted_by(_z_order(points), lambda sub: (cols[2][sub], cols[1][sub], cols[0][sub]))


def canonical_faces(
    face_counts: np.ndarray, face_indices: np.ndarray, points: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """An order of faces and their corners that depends on their (canonically numbered,
    :func:`canonical_points`) indices alone: each face turned to start at its least index (its
    winding kept), faces sorted by that index, its neighbours in the face (the lesser first)
    and the corner count.

    A face and its reverse (the two sides of a double-sided card) share that key. With
    ``points`` (those the indices number), the one facing away from the points' centroid comes
    first, so a curved card keeps one side throughout; faces that still tie (edge-on to the
    centroid, as on a flat card through it) keep their input order.

    Returns ``face_order`` (m,) (new face ``i`` is face ``face_order[i]``) and
    ``corner_order`` (sum(face_counts),) (the input corner of each new corner): the new faces
    are ``face_counts[face_order]`` with indices ``face_indices[corner_order]``.
    """
    counts = np.asarray(face_counts, dtype=np.int64)
    r = np.asarray(face_indices, dtype=np.int64)
    m = len(counts)
    offsets = face_offsets(counts)
    corner_face = corner_faces(counts)
    # the first corner of each face holding its least index
    least = np.full(m, np.iinfo(np.int64).max)
    np.minimum.at(least, corner_face, r)
    at = np.arange(len(r), dtype=np.int64)
    first = np.full(m, len(r), dtype=np.int64)
    np.minimum.at(first, corner_face, np.where(r == least[corner_face], at, len(r)))
    turn = first - offsets[:-1]  # (m,) corners to turn each face by
    c = np.maximum(counts, 1)

    def key(j: int) -> np.ndarray:  # the index at corner j of each turned face, -1 past its end
        if len(r) == 0:  # faces with no corners at all
            return np.full(m, -1, dtype=np.int64)
        got = r[np.minimum(offsets[:-1] + (turn + j) % c, len(r) - 1)]
        return np.where(counts > j % c, got, -1)

    # keyed by the least corner and its two neighbours, whichever way round: a face and its
    # reverse tie, and are told apart (only those that tie) by the way they face
    after, before = key(1), np.where(counts > 2, key(-1), -1)
    lo, hi = np.minimum(after, before), np.maximum(after, before)
    top = int(r.max(initial=0)) + 2

    def then(sub: np.ndarray) -> tuple:
        if points is None:
            return counts[sub], hi[sub]
        return _facing(points, r, offsets, sub), counts[sub], hi[sub]

    face_order = _sorted_by(key(0) * top + (lo + 1), then)
    return face_order, face_corners(counts, face_order, turn)


def _facing(points: np.ndarray, r: np.ndarray, offsets: np.ndarray, faces: np.ndarray):
    """(k,) int 0 for each of ``faces`` facing away from ``points``' centroid, 2 towards it,
    1 edge-on (by its first three corners; a face of fewer is edge-on)."""
    p = np.asarray(points, dtype=np.float64)
    if len(r) == 0 or len(p) == 0:
        return np.ones(len(faces), dtype=np.int64)
    tri = r[np.minimum(offsets[faces][:, None] + np.arange(3), len(r) - 1)]
    a, b, c = p[tri[:, 0]], p[tri[:, 1]], p[tri[:, 2]]
    n = np.cross(b - a, c - a)
    out = (a + b + c) / 3.0 - p.mean(axis=0)
    dot = np.einsum("ij,ij->i", n, out)
    edge_on = np.abs(dot) <= 1e-6 * np.linalg.norm(n, axis=1) * np.linalg.norm(out, axis=1)
    edge_on |= (offsets[faces + 1] - offsets[faces]) < 3
    return np.where(edge_on, 1, np.where(dot > 0, 0, 2))


def _z_order(points: np.ndarray) -> np.ndarray:
    """(n,) uint64 position of each point along a Z-order (Morton) curve through its bounding
    box, 21 bits an axis."""
    code = np.zeros(len(points), dtype=np.uint64)
    if len(points) == 0:
        return code
    for axis, col in enumerate(np.ascontiguousarray(points.T)):  # reductions along rows: quick
        lo, ext = col.min(), col.max() - col.min()
        v = ((col - lo) * ((2**21 - 1) / (ext if ext > 0 else 1.0))).astype(np.uint64)
        # spread the axis's bits two apart, then interleave
        for shift, mask in (
            (32, 0x1F00000000FFFF), (16, 0x1F0000FF0000FF), (8, 0x100F00F00F00F00F),
            (4, 0x10C30C30C30C30C3), (2, 0x1249249249249249),
        ):  # fmt: skip
            v = (v | (v << np.uint64(shift))) & np.uint64(mask)
        code |= v << np.uint64(axis)
    return code


def _sorted_by(key: np.ndarray, then) -> np.ndarray:
    """Stable argsort of (n,) ``key``; runs of equal keys (few) sorted on by the keys
    ``then(rows)`` gives for those rows (a tuple for ``np.lexsort``, most significant last)."""
    order = np.argsort(key, kind="stable")
    k = key[order]
    tie = np.flatnonzero(k[1:] == k[:-1])
    if len(tie) == 0:
        return order
    in_run = np.zeros(len(order), dtype=bool)
    in_run[tie] = True
    in_run[tie + 1] = True
    pos = np.flatnonzero(in_run)
    run = np.cumsum(np.r_[True, k[pos[1:]] != k[pos[:-1]]])  # a run's rows stay together
    rows = order[pos]
    order[pos] = rows[np.lexsort((*then(rows), run))]
    return order
