"""Preprocessing (paper §3.2 (1)): weld, clean, pair triangles into quads, make every face a quad.

The steps, all vectorised over faces:

1. *Weld* vertices closer than ``weld_tolerance * diag`` (connected components of close pairs;
   the welded position is the members' mean). Cards split at UV seams join up again, except
   where the mesh's UVs show two cards side by side, each its own island, meeting along
   their length (``uv_seams``, :func:`~hairrig_usd.geometry.uv.seams_apart`): a weld would
   fuse them into one wide card, so they stay apart.
2. *Clean*: faces with fewer than three distinct corners after welding, non-simple ones (a corner
   repeated around the face) and zero-area ones are dropped; faces repeating another face's
   vertex set (either winding, as double-sided cards have) are set aside with ``face_twin``.
3. *Bumps* (optional, ``bump_tolerance > 0``): edges shorter than ``bump_tolerance * diag`` are
   collapsed in rounds of independent edges, while the surface stays within
   ``max_hausdorff * diag`` of the input.
4. *Quads*: input quads stay; n-gons are cut into a ladder of quads along their long direction;
   triangles are paired across shared edges by a maximum-cardinality matching that takes the
   best pairs first (a score of rectangularity and planarity); each leftover triangle becomes a
   trapezoid ``(a, b, t, t)``.
   Pairing and trapezoids never move a point.

The Hausdorff deviation of the result from the input is always reported in ``stats``.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..errors import GeometryError
from ..geometry import topology
from ..geometry.proximity import nearest_candidate, touching_cells
from ..geometry.uv import corner_uvs, seams_apart
from ..geometry.vectors import cross, group_sum
from ..params import PreprocessParams
from ..types import Diagnostic, HairMesh, QuadMesh

__all__ = [
    "bbox_diagonal",
    "collapse_short_edges",
    "hausdorff",
    "match_pairs",
    "pair_scores",
    "pair_triangles",
    "preprocess",
    "weld",
]

# face status codes (internal)
_KEPT, _DUPLICATE, _COLLAPSED, _NONSIMPLE, _ZERO_AREA, _TOO_FEW, _BUMP = range(7)
_REASONS = {
    _COLLAPSED: "fewer than 3 distinct vertices after welding",
    _NONSIMPLE: "a vertex repeated around the face after welding",
    _ZERO_AREA: "zero area",
    _TOO_FEW: "fewer than 3 corners in the input",
    _BUMP: "removed with a fine bump",
}


# ----------------------------------------------------------------------------------------------
# welding


def bbox_diagonal(points: np.ndarray) -> float:
    """Length of the axis-aligned bounding-box diagonal of ``(n, 3) float`` points (0 if empty)."""
    points = np.asarray(points, dtype=np.float64)
    if len(points) == 0:
        return 0.0
    return float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))


def weld(points: np.ndarray, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
    """Merge points closer than ``tolerance`` (transitively), deterministically.

    Parameters
    ----------
    points : (n, 3) float
    tolerance : float, absolute distance; 0 merges exact duplicates only

    Returns
    -------
    welded : (p, 3) float64, mean position of each group
    vertex_map : (n,) int64, group of each input point; groups are numbered in the order of
        their first member, so a mesh without close points keeps its numbering
    """
    points = np.asarray(points, dtype=np.float64)
    n = len(points)
    if n == 0:
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    pairs = _close_pairs(points, float(tolerance))
    if pairs is None:
        # an unbalanced tree builds faster and answers this short-range query as fast
        tree = cKDTree(points, balanced_tree=False)
        pairs = tree.query_pairs(float(tolerance), output_type="ndarray")
    if len(pairs) == 0:
        return points.copy(), np.arange(n, dtype=np.int64)
    # the groups among the points in a pair only (a few, most often): each is numbered by its
    # first point, and the points in none keep theirs, shifted past the groups before them
    ids = np.unique(pairs)
    local = np.searchsorted(ids, pairs)
    m, lab = topology.components(local[:, 0], local[:, 1], len(ids))
    first = np.full(m, n, dtype=np.int64)
    np.minimum.at(first, lab, ids)
    root = np.arange(n, dtype=np.int64)
    root[ids] = first[lab]
    is_root = root == np.arange(n)
    number = np.cumsum(is_root) - 1
    vertex_map = number[root]
    welded = points[is_root] + 0.0  # as a group's sum: -0.0 becomes 0.0
    size = np.bincount(lab, minlength=m).astype(np.float64)
    welded[number[first]] = group_sum(points[ids], lab, m) / size[:, None]
    return welded, vertex_map


# cells a little wider than the tolerance, so that rounding in the cell index never puts two
# points within the tolerance two cells apart (the cell index stays below 2**40, see below)
_CELL_MARGIN = 1.001


def _close_pairs(points: np.ndarray, tol: float) -> np.ndarray | None:
    """Pairs ``(k, 2)`` of points at most ``tol`` apart, each once, found on a grid of cells
    about ``tol`` wide (linear in the points, where a k-d tree's pair query is not); ``None``
    when the grid does not fit (``tol`` not positive, or tiny against the extent).

    The distance test is the k-d tree's (``(dx² + dy²) + dz² <= tol²``), so the pairs are
    exactly those of ``cKDTree.query_pairs``.
    """
    if not tol > 0 or not np.isfinite(tol):
        return None
    cols = np.ascontiguousarray(points.T)  # column reductions: 20x faster than axis=0 ones
    lo = [float(x.min()) for x in cols]
    cell = tol * _CELL_MARGIN
    span = [(float(x.max()) - o) / cell for x, o in zip(cols, lo, strict=True)]
    if not all(s < 2.0**40 for s in span):
        return None
    dims = [int(s) + 3 for s in span]  # cells shifted by one: neighbours stay >= 0
    if float(dims[0]) * dims[1] * dims[2] >= 2.0**62:
        return None
    c = [np.floor((x - o) / cell).astype(np.int64) + 1 for x, o in zip(cols, lo, strict=True)]
    key = (c[0] * dims[1] + c[1]) * dims[2] + c[2]
    n = len(points)
    order = np.argsort(key)
    sk = key[order]
    head = np.flatnonzero(np.r_[True, sk[1:] != sk[:-1]])
    ukey = sk[head]
    count = np.diff(np.r_[head, n])
    # occupied cell pairs (u, v), each once: the same cell (of two points or more), and the
    # cells touching it
    shared = np.flatnonzero(count > 1)
    tu, tv = touching_cells(ukey, dims)
    u, v = np.concatenate([shared, tu]), np.concatenate([shared, tv])
    # every point pair of every cell pair (in one cell: the later point second)
    size = count[u] * count[v]
    pair = np.repeat(np.arange(len(u)), size)
    k = np.arange(len(pair)) - np.repeat(np.cumsum(size) - size, size)
    i = head[u][pair] + k // count[v][pair]
    j = head[v][pair] + k % count[v][pair]
    same = u[pair] == v[pair]
    keep = ~same | (i < j)
    a, b = order[i[keep]], order[j[keep]]
    d = np.take(points, a, axis=0) - np.take(points, b, axis=0)
    close = (d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]) + d[:, 2] * d[:, 2] <= tol * tol
    return np.stack([a[close], b[close]], axis=1)


# ----------------------------------------------------------------------------------------------
# cleaning


def _row_keys(cols: list[np.ndarray], n: int) -> list[np.ndarray]:
    """Sort keys for integer rows held as ``k`` columns with values < ``n``: packed two by two."""
    k = len(cols)
    if n < 2**21 and k == 3:
        return [(cols[0] << 42) | (cols[1] << 21) | cols[2]]
    if n < 2**31:
        keys = [cols[j] * np.int64(n) + cols[j + 1] for j in range(0, k - 1, 2)]
        return keys + ([cols[-1]] if k % 2 else [])
    return list(cols)


def _first_of_equal_rows(cols: list[np.ndarray], n: int) -> np.ndarray:
    """For each row (rows held as columns), the index of the first row equal to it (itself when
    it is the first)."""
    keys = _row_keys(cols, n)
    order = np.lexsort(keys[::-1]) if len(keys) > 1 else np.argsort(keys[0], kind="stable")
    sk = [key[order] for key in keys]
    new = np.ones(len(order), dtype=bool)
    if len(order):
        same = np.ones(len(order) - 1, dtype=bool)
        for key in sk:
            same &= key[1:] == key[:-1]
        new[1:] = ~same
    head = order[new][np.cumsum(new) - 1]  # stable sort: the first of a run is the lowest row
    first = np.empty(len(order), dtype=np.int64)
    first[order] = head
    return first


def _sorted_columns(cols: list[np.ndarray]) -> list[np.ndarray]:
    """The values of each row (rows held as ``k`` columns) in ascending order, as columns."""
    k = len(cols)
    if k > 4:
        return list(np.sort(np.stack(cols, axis=1), axis=1).T)
    c = list(cols)
    # sorting networks over whole columns, far faster than np.sort(axis=1) on short rows
    pairs = ((0, 1), (1, 2), (0, 1)) if k == 3 else ((0, 1), (2, 3), (0, 2), (1, 3), (1, 2))
    for i, j in pairs:
        c[i], c[j] = np.minimum(c[i], c[j]), np.maximum(c[i], c[j])
    return c


def _gather(pts: np.ndarray, idx: np.ndarray) -> _Vec:
    """Coordinates of points ``idx`` from points held as ``(3, p)`` coordinate rows."""
    return (np.take(pts[0], idx), np.take(pts[1], idx), np.take(pts[2], idx))


def _polygon_area(pts: np.ndarray, cols: list[np.ndarray]) -> np.ndarray:
    """Area (norm of the area vector) of polygons held as ``k`` corner columns, over points held
    as ``(3, p)`` coordinate rows, relative to corner 0 for accuracy."""
    out = np.empty(len(cols[0]))
    for lo in range(0, len(out), _SCORE_BLOCK):  # blocks: the temporaries stay in cache
        c = [x[lo : lo + _SCORE_BLOCK] for x in cols]
        p0 = _gather(pts, c[0])
        prev = _sub(_gather(pts, c[1]), p0)
        vec = None
        for j in range(2, len(c)):  # fan from corner 0
            cur = _sub(_gather(pts, c[j]), p0)
            cr = _cross3(prev, cur)
            vec = cr if vec is None else _add(vec, cr)
            prev = cur
        x, y, z = vec  # type: ignore[misc]
        out[lo : lo + _SCORE_BLOCK] = 0.5 * np.sqrt((x * x + z * z) + y * y)  # _dot's order
    return out


def _face_rows(
    indices: np.ndarray,
    counts: np.ndarray,
    sel: np.ndarray,
    k: int,
    corner_face: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Corners ``(s, k)`` of the faces ``sel`` ``(m,) bool``, all of ``k`` corners, by one
    compress of the flat corner list (far faster than gathering ``offsets + arange(k)``); also
    the face of every corner when it had to be made (pass it back in to reuse it)."""
    if np.count_nonzero(sel) * k == len(indices):  # every corner is one of theirs
        return indices.reshape(-1, k), corner_face
    if corner_face is None:
        corner_face = topology.corner_faces(counts)
    return indices[sel[corner_face]].reshape(-1, k), corner_face


def _clean_faces(
    points: np.ndarray,
    counts: np.ndarray,
    indices: np.ndarray,
    area_eps: float,
    drop_duplicates: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Remove repeated corners and classify faces.

    Returns
    -------
    status : (m,) int, one of the ``_*`` codes
    twin : (m,) int64, kept face a duplicate repeats, else -1
    new_counts : (m,) int64, corners left (meaningful for kept faces)
    new_indices : flat welded corner list of all faces after removing repeated corners
    """
    m = len(counts)
    status = np.full(m, _KEPT, dtype=np.int64)
    twin = np.full(m, -1, dtype=np.int64)
    status[counts < 3] = _TOO_FEW
    # a corner equal to the next one around the face is a collapsed edge: drop it (the next
    # corner is the next in the list but at a face's last corner, which wraps to its first)
    same = np.empty(len(indices), dtype=bool)
    np.equal(indices[:-1], indices[1:], out=same[:-1])
    offsets = topology.face_offsets(counts)
    nonempty = counts > 0
    last = offsets[1:][nonempty] - 1
    same[last] = indices[last] == indices[offsets[:-1][nonempty]]
    drop = np.flatnonzero(same)
    new_counts = np.asarray(counts, dtype=np.int64).copy()
    new_indices = indices
    if len(drop):  # few: their faces by a search instead of a pass over all corners
        face = np.searchsorted(offsets, drop, side="right") - 1
        np.subtract.at(new_counts, face, 1)
        new_indices = np.delete(indices, drop)
    kept = (status == _KEPT) & (new_counts >= 3)
    status[(status == _KEPT) & ~kept] = _COLLAPSED
    n = len(points)
    pts = np.ascontiguousarray(points.T)
    corner_face = None
    sizes = np.flatnonzero(np.bincount(new_counts[kept])) if kept.any() else []
    for k in sizes:  # a few sizes: 3, 4, the odd n-gon
        of_k = kept & (new_counts == k)
        fk = np.flatnonzero(of_k)
        rows, corner_face = _face_rows(new_indices, new_counts, of_k, int(k), corner_face)
        cols = list(np.ascontiguousarray(rows.T))
        scols = _sorted_columns(cols)
        distinct = np.ones(len(fk), dtype=np.int64)
        for j in range(k - 1):
            distinct += scols[j + 1] != scols[j]
        status[fk[distinct < 3]] = _COLLAPSED
        status[fk[(distinct >= 3) & (distinct < k)]] = _NONSIMPLE
        ok = distinct == k
        zero = ok.copy()
        zero[ok] = _polygon_area(pts, [c[ok] for c in cols]) <= area_eps
        status[fk[zero]] = _ZERO_AREA
        ok &= ~zero
        if drop_duplicates and ok.sum() > 1:
            fo = fk[ok]
            first = fo[_first_of_equal_rows([c[ok] for c in scols], n)]
            dup = first != fo
            status[fo[dup]] = _DUPLICATE
            twin[fo[dup]] = first[dup]
    return status, twin, new_counts, new_indices


# ----------------------------------------------------------------------------------------------
# fine bumps


def collapse_short_edges(
    points: np.ndarray,
    counts: np.ndarray,
    indices: np.ndarray,
    short: float,
    budget: float,
    radius: np.ndarray | None = None,
    max_rounds: int = 8,
) -> tuple[np.ndarray, np.ndarray, dict[str, int]]:
    """Collapse edges shorter than ``short`` while every vertex stays within ``budget`` of the
    input points it stands for.

    Each round collapses an independent set of the shortest edges (no face touches two of them),
    each to its midpoint, or onto its boundary end when one end is on the boundary, so outlines
    stay put. An edge is skipped when the collapse would break the surface (the polygon link
    condition: the two ends share no neighbours beyond the faces of the edge), join two boundary
    parts, flip a face, or push a vertex past ``budget`` from any input point merged into it.
    Since every face maps onto its image, the largest such distance bounds the Hausdorff
    deviation the collapses cause.

    Parameters
    ----------
    points : (p, 3) float
    counts, indices : the polygons (USD layout), corners distinct within each face
    short : float, edges shorter than this are candidates
    budget : float, the largest distance a vertex may end up from its input points
    radius : (p,) float, distance already used by each vertex (e.g. by welding), default 0

    Returns
    -------
    points : (p, 3) float64, moved (rows of merged-away vertices unused)
    merge : (p,) int64, the vertex each vertex was merged into (itself if kept)
    info : dict with "rounds", "collapsed"
    """
    from scipy.sparse import csr_matrix

    pts = np.array(points, dtype=np.float64)
    n = len(pts)
    merge = np.arange(n, dtype=np.int64)
    rad = np.zeros(n) if radius is None else np.array(radius, dtype=np.float64)
    counts = np.asarray(counts, dtype=np.int64)
    idx = np.asarray(indices, dtype=np.int64).copy()
    info = {"rounds": 0, "collapsed": 0}
    for _ in range(max_rounds):
        # drop corners merged onto their neighbour and faces left with < 3 corners
        face = topology.corner_faces(counts)
        keep = idx != idx[topology.next_corners(counts)]
        counts = np.bincount(face[keep], minlength=len(counts)).astype(np.int64)
        idx = idx[keep]
        alive = counts >= 3
        sel = alive[topology.corner_faces(counts)]
        counts, idx = counts[alive], idx[sel]
        if len(counts) == 0:
            break
        sides, sface, _ = topology.polygon_edges(counts, idx)
        keys = topology.edge_keys(sides[:, 0], sides[:, 1], n)
        order, start, gkey = topology.edge_face_incidence(keys)
        mult = np.diff(start)
        ev = topology.decode_edge_keys(gkey, n)
        a, b = ev[:, 0], ev[:, 1]
        length = np.linalg.norm(pts[a] - pts[b], axis=1)
        boundary = np.zeros(n, dtype=bool)
        boundary[ev[mult != 2].ravel()] = True  # boundary and non-manifold edges pin their ends
        cand = (length < short) & (mult <= 2)
        ba, bb = boundary[a], boundary[b]
        cand &= ~(ba & bb & (mult == 2))  # would pinch two boundary parts together
        # a triangle whose two other sides are both boundary would shrink to a bare segment
        # that no face covers: keep such ears
        side_group = np.empty(len(keys), dtype=np.int64)
        side_group[order] = np.repeat(np.arange(len(gkey)), mult)
        tri_side = counts[sface] == 3
        offs = topology.face_offsets(counts)[sface]
        pos_in = np.arange(len(keys)) - offs
        m1 = mult[side_group[offs + (pos_in + 1) % 3 * tri_side]] == 1
        m2 = mult[side_group[offs + (pos_in + 2) % 3 * tri_side]] == 1
        ear = np.zeros(len(gkey), dtype=bool)
        ear[side_group[tri_side & m1 & m2]] = True
        cand &= ~ear
        ci = np.flatnonzero(cand)
        if len(ci) == 0:
            break
        ca, cb = a[ci], b[ci]
        t = np.where(ba[ci] & ~bb[ci], 0.0, np.where(bb[ci] & ~ba[ci], 1.0, 0.5))
        pos = pts[ca] + t[:, None] * (pts[cb] - pts[ca])
        new_rad = np.maximum(
            rad[ca] + np.linalg.norm(pts[ca] - pos, axis=1),
            rad[cb] + np.linalg.norm(pts[cb] - pos, axis=1),
        )
        ok = new_rad <= budget
        # link condition over face neighbourhoods
        face_of_corner = topology.corner_faces(counts)
        inc = csr_matrix(
            (np.ones(len(idx), dtype=np.int32), (face_of_corner, idx)), shape=(len(counts), n)
        )
        adj = (inc.T @ inc).tocsr()
        adj.data[:] = 1
        common = np.asarray(adj[ca].multiply(adj[cb]).sum(axis=1)).ravel() - 2
        extra = np.add.reduceat(counts[sface[order]] - 2, start[:-1])[ci] if len(order) else 0
        ok &= common == extra
        ci, ca, cb, pos, new_rad = ci[ok], ca[ok], cb[ok], pos[ok], new_rad[ok]
        if len(ci) == 0:
            break
        # independent set: an edge wins if it is the shortest candidate within one face of both
        # ends, so no face sees two winners
        rank = np.empty(len(ci), dtype=np.int64)
        rank[np.lexsort((ci, length[ci]))] = np.arange(len(ci))
        best = np.full(n, len(ci), dtype=np.int64)
        np.minimum.at(best, ca, rank)
        np.minimum.at(best, cb, rank)
        coo = adj.tocoo()
        best2 = best.copy()
        np.minimum.at(best2, coo.row, best[coo.col])
        win = (best2[ca] == rank) & (best2[cb] == rank)
        ca, cb, pos, new_rad = ca[win], cb[win], pos[win], new_rad[win]
        # reject collapses that flip a face around them
        target = np.arange(n)
        target[cb] = ca
        newpos = pts.copy()
        newpos[ca] = pos
        owner = np.full(n, -1, dtype=np.int64)
        owner[ca] = np.arange(len(ca))
        owner[cb] = np.arange(len(ca))
        f_owner = np.full(len(counts), -1, dtype=np.int64)
        np.maximum.at(f_owner, face_of_corner, owner[idx])
        touched = np.flatnonzero(f_owner >= 0)
        tsel = np.isin(face_of_corner, touched)
        tc = counts[touched]
        old_n = _area_vectors(pts, tc, idx[tsel])
        new_n = _area_vectors(newpos, tc, target[idx[tsel]])
        collapsed_face = np.einsum("ij,ij->i", new_n, new_n) <= 1e-18 * np.einsum(
            "ij,ij->i", old_n, old_n
        )
        flip = (np.einsum("ij,ij->i", old_n, new_n) <= 0) & ~collapsed_face
        bad = np.zeros(len(ca), dtype=bool)
        bad[f_owner[touched[flip]]] = True
        ca, cb, pos, new_rad = ca[~bad], cb[~bad], pos[~bad], new_rad[~bad]
        if len(ca) == 0:
            break
        pts[ca] = pos
        rad[ca] = new_rad
        step = np.arange(n)
        step[cb] = ca
        merge = step[merge]
        idx = step[idx]
        info["rounds"] += 1
        info["collapsed"] += len(ca)
    return pts, merge, info


def _area_vectors(points: np.ndarray, counts: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Area vectors ``(m, 3)`` of polygons in the USD layout (fan from corner 0)."""
    face = topology.corner_faces(counts)
    first = indices[topology.face_offsets(counts)[:-1]][face]
    rel = points[indices] - points[first]
    cr = cross(rel, rel[topology.next_corners(counts)])
    return 0.5 * group_sum(cr, face, len(counts))


# ----------------------------------------------------------------------------------------------
# triangle pairing


_Vec = tuple[np.ndarray, np.ndarray, np.ndarray]


def _sub(a: _Vec, b: _Vec) -> _Vec:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _add(a: _Vec, b: _Vec) -> _Vec:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _dot3(a: _Vec, b: _Vec) -> np.ndarray:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross3(a: _Vec, b: _Vec) -> _Vec:
    """Cross product of vectors held as coordinate triples of ``(k,)`` arrays."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, b)


def pair_scores(
    points: np.ndarray, quads: np.ndarray, max_fold_deg: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Score candidate quads ``(u, b, v, a)`` made of triangles ``(u, v, a)`` and ``(v, u, b)``.

    Parameters
    ----------
    points : (p, 3) float
    quads : (k, 4) int, the shared edge is the diagonal ``quads[:, 0]``-``quads[:, 2]``
    max_fold_deg : float, fold at which the planarity factor reaches 0.5

    Returns
    -------
    score : (k,) float, ``quality * (1 - 0.5 * fold / max_fold)``
    quality : (k,) float in [0, 1], ``1 - max |corner angle - 90°| / 90°``
    fold_deg : (k,) float, angle between the two triangles' normals
    convex : (k,) bool, all four corners turn the same way around the quad normal
    """
    q = np.asarray(quads, dtype=np.int64)
    cols = np.ascontiguousarray(np.asarray(points, dtype=np.float64).T)
    if len(q) > _SCORE_BLOCK:  # blocks keep the many temporaries in cache on big meshes
        parts = [
            _pair_scores_block(cols, q[lo : lo + _SCORE_BLOCK], max_fold_deg)
            for lo in range(0, len(q), _SCORE_BLOCK)
        ]
        return tuple(np.concatenate(x) for x in zip(*parts, strict=True))  # type: ignore[return-value]
    return _pair_scores_block(cols, q, max_fold_deg)


_SCORE_BLOCK = 8192  # ~40 temporaries of 64 KB stay in L2 (65536: 2-3x slower on 40k pairs)


def _pair_scores_block(
    cols: np.ndarray, q: np.ndarray, max_fold_deg: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`pair_scores` of quads ``q`` ``(k, 4)`` over points held as ``(3, p)`` columns."""
    # structure of arrays: p[i] = (x, y, z) of corner i, each a contiguous (k,) array
    p = [tuple(cols[c][q[:, i]] for c in range(3)) for i in range(4)]
    e = [_sub(p[(i + 1) % 4], p[i]) for i in range(4)]  # e[i] leaves corner i
    le = [np.sqrt(_dot3(x, x)) for x in e]
    # deviation of a corner from 90° is asin |cos|: keep the largest |cos|
    cmax = np.zeros(len(q))
    for i in range(4):
        c = np.abs(_dot3(e[i], e[i - 1])) / np.maximum(le[i] * le[i - 1], 1e-300)
        np.maximum(cmax, c, out=cmax)
    quality = 1.0 - np.arcsin(np.minimum(cmax, 1.0)) / (0.5 * np.pi)
    n = _cross3(_sub(p[2], p[0]), _sub(p[3], p[1]))
    convex = np.ones(len(q), dtype=bool)
    for i in range(4):
        convex &= _dot3(_cross3(e[i - 1], e[i]), n) > 0
    d = _sub(p[2], p[0])  # the shared edge u -> v
    n1 = _cross3(d, _sub(p[3], p[0]))  # (u, v, a)
    n2 = _cross3(_sub(p[1], p[0]), d)  # (v, u, b), oriented like (u, v, a)
    cf = _dot3(n1, n2) / np.maximum(np.sqrt(_dot3(n1, n1) * _dot3(n2, n2)), 1e-300)
    fold = np.degrees(np.arccos(np.clip(cf, -1.0, 1.0)))
    score = quality * (1.0 - 0.5 * fold / max(max_fold_deg, 1e-9))
    return score, quality, fold, convex


def match_pairs(
    n_nodes: int,
    e0: np.ndarray,
    e1: np.ndarray,
    weight: np.ndarray,
    *,
    max_rounds: int = 64,
    augment_passes: int = 8,
    max_cardinality: bool = True,
    search_budget: int | None = None,
) -> tuple[np.ndarray, dict[str, int]]:
    """Maximum-cardinality matching, heavy pairs first, of a small-degree graph (triangles).

    1. Rounds of *locally dominant* edges (an edge heavier than every other edge at both its
       ends, ties broken by edge order) match exactly what a globally sorted greedy would, but
       each round is one vectorised pass; after ``max_rounds`` the few edges left are matched by
       the sorted greedy itself.
    2. Vectorised augmenting passes look for an unmatched node ``u`` next to a matched pair
       ``x-y`` whose ``y`` is next to another unmatched node ``w``: ``u-x, y-w`` replaces ``x-y``
       when the total weight grows (and the pair count always does); conflicting moves are
       resolved by the same dominance rule on the gain.
    3. With ``max_cardinality``: the same passes again for any gain (heaviest result first),
       then, in the connected components still holding two unmatched nodes, Edmonds' blossom
       search (breadth first, heavier edges first) from each unmatched node for an augmenting
       path of any length. A search that fails proves no augmenting path will ever pass
       through its alternating tree, so those nodes leave the graph (no node is walked by two
       failing searches), and the loop runs over the few nodes the vectorised phases left.
       The result is a maximum-cardinality matching unless ``search_budget`` runs out
       (``info["search_exhausted"]``; the matching stays valid, only some paths are not tried).
       Ties, and the choice among augmenting paths, lean to weight only cheaply: edges are tried
       heaviest first, so a maximum-cardinality matching of the greatest weight is not promised.

    Parameters
    ----------
    n_nodes : int
    e0, e1 : (k,) int, edge ends (no self loops)
    weight : (k,) float, positive
    max_cardinality : bool, phase 3 (off: phases 1-2 only, where weight may cost a pair)
    search_budget : int, bound on the blossom searches' steps (edges scanned, nodes walked or
        moved between blossoms); by default ``4 * nodes + 65536`` over the nodes of the
        components searched

    Returns
    -------
    mate : (n_nodes,) int64, matched node or -1
    info : dict with "rounds", "greedy_tail", "augmented" (every augmentation),
        "augmented_search" (those of the blossom searches), "searched" (their roots),
        "search_steps", "search_exhausted" (1 when the budget stopped them)
    """
    e0 = np.asarray(e0, dtype=np.int64)
    e1 = np.asarray(e1, dtype=np.int64)
    weight = np.asarray(weight, dtype=np.float64)
    mate = np.full(n_nodes, -1, dtype=np.int64)
    mate_w = np.zeros(n_nodes)
    info = {
        "rounds": 0,
        "greedy_tail": 0,
        "augmented": 0,
        "augmented_search": 0,
        "searched": 0,
        "search_exhausted": 0,
        "search_steps": 0,
    }
    if len(e0) == 0:
        return mate, info
    rank = np.empty(len(e0), dtype=np.int64)
    rank[np.lexsort((np.arange(len(e0)), -weight))] = np.arange(len(e0))
    alive = np.arange(len(e0))
    best = np.full(n_nodes, len(e0), dtype=np.int64)
    while len(alive) and info["rounds"] < max_rounds:
        info["rounds"] += 1
        a, b, r = e0[alive], e1[alive], rank[alive]
        best[a] = len(e0)
        best[b] = len(e0)
        np.minimum.at(best, a, r)
        np.minimum.at(best, b, r)
        win = (best[a] == r) & (best[b] == r)
        wa, wb, ww = a[win], b[win], weight[alive[win]]
        mate[wa], mate[wb] = wb, wa
        mate_w[wa] = mate_w[wb] = ww
        alive = alive[(mate[a] < 0) & (mate[b] < 0)]
    if len(alive):  # rare long monotone chains: finish with the plain sorted greedy
        for i in alive[np.argsort(rank[alive])]:
            a, b = e0[i], e1[i]
            if mate[a] < 0 and mate[b] < 0:
                mate[a], mate[b] = b, a
                mate_w[a] = mate_w[b] = weight[i]
                info["greedy_tail"] += 1
    ends = np.r_[e0, e1]
    other = np.r_[e1, e0]
    if not np.any((mate[ends] < 0) & (mate[other] >= 0)):
        return mate, info  # no unmatched node touches a pair: nothing to augment
    # node -> incident edges (CSR) for the augmenting passes
    w2 = np.r_[weight, weight]
    o = np.argsort(ends, kind="stable")
    ends, other, w2 = ends[o], other[o], w2[o]
    start = np.searchsorted(ends, np.arange(n_nodes + 1))
    csr = (ends, other, w2, start)
    info["augmented"] += _augment_short(mate, mate_w, csr, augment_passes, 1e-12)
    if not max_cardinality:
        return mate, info
    info["augmented"] += _augment_short(mate, mate_w, csr, augment_passes, -np.inf)
    free = (mate < 0) & (start[1:] > start[:-1])
    if np.count_nonzero(free) < 2:
        return mate, info
    # components of the graph that hold two unmatched nodes: only there can a path end twice
    # (the CSR is symmetric, so its strong components are the components, found fastest)
    idx_t = np.int32 if len(other) < 2**31 else np.int64
    g = csr_matrix(
        (np.ones(len(other)), other.astype(idx_t), start.astype(idx_t)), shape=(n_nodes, n_nodes)
    )
    _, comp = connected_components(g, directed=True, connection="strong")
    n_free = np.bincount(comp[free], minlength=comp.max() + 1)
    keep = n_free[comp] >= 2
    sub = np.flatnonzero(keep)
    if len(sub) == 0:
        return mate, info
    local = np.full(n_nodes, -1, dtype=np.int64)
    local[sub] = np.arange(len(sub))
    h = np.flatnonzero(keep[ends])  # both ends of an edge share a component
    hs = h[np.lexsort((-w2[h], ends[h]))]  # heavier edges first around each node
    a_start = np.searchsorted(local[ends[hs]], np.arange(len(sub) + 1)).tolist()
    a_nbr = local[other[hs]].tolist()
    m_sub = mate[sub]
    m_loc = np.where(m_sub >= 0, local[np.maximum(m_sub, 0)], -1).tolist()
    roots = np.flatnonzero(free[sub]).tolist()
    budget = 4 * len(sub) + 65536 if search_budget is None else int(search_budget)
    found, searched, steps = _blossom_searches(m_loc, a_start, a_nbr, roots, budget)
    info["augmented_search"] = found
    info["augmented"] += found
    info["searched"] = searched
    info["search_steps"] = steps
    info["search_exhausted"] = int(steps > budget)
    if found:
        m_loc = np.asarray(m_loc, dtype=np.int64)
        mate[sub] = np.where(m_loc >= 0, sub[np.maximum(m_loc, 0)], -1)
    return mate, info


def _augment_short(
    mate: np.ndarray,
    mate_w: np.ndarray,
    csr: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    passes: int,
    min_gain: float,
) -> int:
    """Vectorised passes of augmenting paths ``u - x = y - w`` gaining more than ``min_gain``.

    ``mate`` and ``mate_w`` (the weight of each node's pair) are updated in place; conflicting
    paths are resolved by dominance on the gain (larger first, ties by candidate order).
    Returns the number of augmentations.
    """
    ends, other, w2, start = csr
    n_nodes = len(mate)
    done = 0
    for _ in range(passes):
        # half edges u -> x with u unmatched and x matched
        h = np.flatnonzero((mate[ends] < 0) & (mate[other] >= 0))
        if len(h) == 0:
            break
        u, x, wux = ends[h], other[h], w2[h]
        y = mate[x]
        deg = start[y + 1] - start[y]
        rep = np.repeat(np.arange(len(h)), deg)
        j = start[y][rep] + (np.arange(len(rep)) - np.repeat(np.cumsum(deg) - deg, deg))
        w_node = other[j]
        gain = wux[rep] + w2[j] - mate_w[x][rep]
        ok = (mate[w_node] < 0) & (w_node != u[rep]) & (gain > min_gain)
        if not ok.any():
            break
        cu, cx, cy, cw, cg = u[rep][ok], x[rep][ok], y[rep][ok], w_node[ok], gain[ok]
        cwux, cwyw = wux[rep][ok], w2[j][ok]
        crank = np.empty(len(cg), dtype=np.int64)
        crank[np.lexsort((np.arange(len(cg)), -cg))] = np.arange(len(cg))
        bst = np.full(n_nodes, len(cg), dtype=np.int64)
        for nodes in (cu, cx, cy, cw):
            np.minimum.at(bst, nodes, crank)
        win = (bst[cu] == crank) & (bst[cx] == crank) & (bst[cy] == crank) & (bst[cw] == crank)
        cu, cx, cy, cw = cu[win], cx[win], cy[win], cw[win]
        mate[cu], mate[cx], mate[cy], mate[cw] = cx, cu, cw, cy
        mate_w[cu] = mate_w[cx] = cwux[win]
        mate_w[cy] = mate_w[cw] = cwyw[win]
        done += int(win.sum())
    return done


def _blossom_searches(
    mate: list[int], a_start: list[int], a_nbr: list[int], roots: list[int], budget: int
) -> tuple[int, int, int]:
    """Edmonds' augmenting path search from each root in turn, augmenting ``mate`` in place.

    ``mate`` is a list over nodes ``0..n-1`` (-1 unmatched), the graph a CSR of Python lists
    (``a_nbr[a_start[v]:a_start[v + 1]]``, in the order to try). Each search grows an
    alternating tree breadth first; an edge between two even (outer) nodes closes an odd cycle,
    which is contracted into its base (a *blossom*: every node in it becomes even); reaching an
    unmatched node that is not in the tree gives an augmenting path, which is flipped. A failed
    search leaves a *Hungarian* tree: no augmenting path of this or any later matching passes
    through it, so its nodes are removed for the searches after it.

    A blossom is a set of nodes (``blossom[v]`` names it, ``base_of[set]`` is its base); a
    contraction walks the two tree paths up to their common base and merges the sets on them,
    the smaller into the larger, so it costs the paths' length rather than the tree's size.

    Returns (augmentations, searches run, steps: edges scanned, path nodes walked, nodes moved
    between blossoms; the searches stop once they exceed ``budget``).
    """
    n = len(mate)
    parent = [-1] * n  # the even node an odd node was reached from (and blossom links)
    blossom = list(range(n))  # the set (a node id) holding each node
    base_of = list(range(n))  # base node of each set
    members: dict[int, list[int]] = {}  # nodes of the sets of more than one node
    even = [False] * n
    dead = [False] * n
    found = searched = 0
    spent = 0
    for root in roots:
        if mate[root] >= 0 or dead[root]:
            continue
        if spent > budget:
            break
        searched += 1
        tree = [root]
        even[root] = True
        queue = [root]
        qi = 0
        end = -1
        while qi < len(queue) and end < 0:
            v = queue[qi]
            qi += 1
            for k in range(a_start[v], a_start[v + 1]):
                to = a_nbr[k]
                if dead[to] or mate[v] == to:
                    continue
                bv, bt = base_of[blossom[v]], base_of[blossom[to]]
                if bv == bt:
                    continue
                if even[to]:  # an odd cycle: contract it into the paths' common base
                    seen = set()
                    a = bv
                    while True:
                        seen.add(a)
                        if mate[a] < 0:
                            break
                        a = base_of[blossom[parent[mate[a]]]]
                    b = bt
                    while b not in seen:
                        b = base_of[blossom[parent[mate[b]]]]
                    sets = {blossom[b]}
                    for x, child in ((v, to), (to, v)):
                        while base_of[blossom[x]] != b:
                            y = mate[x]
                            sets.add(blossom[x])
                            sets.add(blossom[y])
                            if not even[y]:  # an odd node on the cycle turns even
                                even[y] = True
                                queue.append(y)
                            parent[x] = child
                            child = y
                            x = parent[y]
                            spent += 1
                    big = max(sets, key=lambda s: len(members.get(s, ())))
                    into = members.setdefault(big, [big])
                    for s in sets:
                        if s != big:
                            moved = members.pop(s, [s])
                            for x in moved:
                                blossom[x] = big
                            into.extend(moved)
                            spent += len(moved)
                    base_of[big] = b
                elif parent[to] < 0:
                    parent[to] = v
                    tree.append(to)
                    if mate[to] < 0:
                        end = to
                        break
                    m = mate[to]
                    even[m] = True
                    tree.append(m)
                    queue.append(m)
            spent += a_start[v + 1] - a_start[v]
            if spent > budget:
                break
        if end >= 0:  # flip the path end .. root
            v = end
            while v >= 0:
                pv = parent[v]
                nxt = mate[pv]
                mate[v] = pv
                mate[pv] = v
                v = nxt
            found += 1
        elif spent <= budget:  # complete and failed: a Hungarian tree
            for i in tree:
                dead[i] = True
        for i in tree:
            parent[i] = -1
            blossom[i] = i
            base_of[i] = i
            even[i] = False
        members.clear()
    return found, searched, spent


def pair_triangles(
    points: np.ndarray,
    tris: np.ndarray,
    params: PreprocessParams,
    blocked_keys: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, int]]:
    """Pair triangles sharing an edge into quads by a global matching.

    Parameters
    ----------
    points : (p, 3) float
    tris : (t, 3) int, in winding order
    params : thresholds ``pair_min_quality`` and ``pair_max_fold_deg``
    blocked_keys : (k,) int64 edge keys (:func:`topology.edge_keys` with ``len(points)``) also
        used by faces other than these triangles; such edges are not merged across

    Returns
    -------
    pairs : (k, 2) int64 triangle indices, the first gives the quad's winding
    quads : (k, 4) int64 ``(u, b, v, a)`` over the shared edge ``u-v`` of ``(u, v, a)``
    score : (k,) float
    info : matching counters
    """
    tris = np.asarray(tris, dtype=np.int64)
    nt, nv = len(tris), len(points)
    empty = np.zeros((0, 2), dtype=np.int64)
    if nt < 2:
        return empty, np.zeros((0, 4), dtype=np.int64), np.zeros(0), {}
    u = tris.ravel()
    v = tris[:, [1, 2, 0]].ravel()
    opp = tris[:, [2, 0, 1]].ravel()
    keys = topology.edge_keys(u, v, nv)
    order, start, gkey = topology.edge_face_incidence(keys)
    two = np.diff(start) == 2
    if blocked_keys is not None and len(blocked_keys) and len(gkey):
        # gkey is sorted and unique: a binary search per blocked key, where np.isin would
        # hash both sides (superlinear on big meshes)
        at = np.minimum(np.searchsorted(gkey, blocked_keys), len(gkey) - 1)
        two[at[gkey[at] == blocked_keys]] = False
    g = np.flatnonzero(two)
    s0, s1 = order[start[g]], order[start[g] + 1]  # sides, s0 < s1 (stable sort)
    t0, t1 = s0 // 3, s1 // 3
    quads = np.stack([u[s0], opp[s1], v[s0], opp[s0]], axis=1)
    valid = (t0 != t1) & (opp[s0] != opp[s1])
    score, quality, fold, convex = pair_scores(points, quads, params.pair_max_fold_deg)
    valid &= convex & (quality >= params.pair_min_quality) & (fold <= params.pair_max_fold_deg)
    valid &= score > 0
    t0, t1, quads, score = t0[valid], t1[valid], quads[valid], score[valid]
    mate, info = match_pairs(nt, t0, t1, score)
    sel = mate[t0] == t1
    info["candidates"] = len(t0)
    return np.stack([t0[sel], t1[sel]], axis=1), quads[sel], score[sel], info


# ----------------------------------------------------------------------------------------------
# Hausdorff distance


def _as_triangles(faces: np.ndarray | tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """(k, 3) triangles from (k, 3) tris, (k, 4) quads or a (counts, indices) pair; drop repeats."""
    if isinstance(faces, tuple):
        tris, _ = topology.fan_triangles(*faces)
    else:
        faces = np.asarray(faces, dtype=np.int64)
        if faces.ndim != 2 or faces.shape[1] < 3:
            raise ValueError("faces must be (k, 3), (k, 4) or (counts, indices)")
        k = faces.shape[1]
        # the fan of every face from its corner 0, face by face (topology.fan_triangles' order)
        fan = np.stack([np.zeros(k - 2, dtype=np.int64), np.arange(1, k - 1), np.arange(2, k)], 1)
        tris = np.take(faces, fan.ravel(), axis=1).reshape(-1, 3)
    ok = (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])
    return tris[ok]


def _surface_samples(
    points: np.ndarray, tris: np.ndarray, level: int
) -> tuple[np.ndarray, np.ndarray]:
    """Barycentric lattice samples ``i/L, j/L, k/L`` on every triangle and their owner."""
    ij = np.array([(i, j) for i in range(level + 1) for j in range(level + 1 - i)], dtype=float)
    bary = np.c_[ij, level - ij.sum(axis=1)] / level  # (s, 3)
    tp = np.take(points, tris, axis=0)  # (t, 3, 3)
    samples = np.einsum("sk,tkd->tsd", bary, tp).reshape(-1, 3)
    owner = np.repeat(np.arange(len(tris)), len(bary))
    return samples, owner


def _sample_distances(
    q: np.ndarray, pb: np.ndarray, tb: np.ndarray, level: int, k: int
) -> tuple[np.ndarray, np.ndarray]:
    """Distance of points ``q`` ``(n, 3)`` to the surface ``tb``: the exact distance to the
    triangles owning the ``k`` nearest lattice samples of ``tb``; also the distance of the
    ``k``-th nearest sample (``inf`` when ``tb`` has fewer than ``k`` samples)."""
    sb, ob = _surface_samples(pb, tb, level)
    tree = cKDTree(sb)
    kk = min(k, len(sb))
    d = np.empty(len(q))
    dk = np.full(len(q), np.inf)
    for lo in range(0, len(q), 65536):  # bound memory on big meshes
        qq = q[lo : lo + 65536]
        dist, idx = tree.query(qq, k=kk)
        idx, dist = idx.reshape(len(qq), kk), dist.reshape(len(qq), kk)
        d[lo : lo + 65536] = nearest_candidate(qq, ob[idx], pb, tb)[0]
        if kk == k:
            dk[lo : lo + 65536] = dist[:, -1]
    return d, dk


def _col_min(points: np.ndarray) -> np.ndarray:
    """``points.min(axis=0)`` of ``(n, 3)`` points, column by column (far faster)."""
    return np.array([points[:, c].min() for c in range(points.shape[1])])


def _col_max(points: np.ndarray) -> np.ndarray:
    """``points.max(axis=0)`` of ``(n, 3)`` points, column by column (far faster)."""
    return np.array([points[:, c].max() for c in range(points.shape[1])])


def _near_triangles(
    q: np.ndarray, pb: np.ndarray, tb: np.ndarray, diam: np.ndarray, radius: float
) -> np.ndarray:
    """Triangles ``(t,) bool`` of ``tb`` holding every point within ``radius`` of some point of
    ``q`` (and a few more).

    A triangle of diameter ``D`` with a point within ``radius`` of ``q`` has its corners within
    ``radius + D``. Triangles are grouped by ``D <= radius * 2**j``; group ``j`` is searched on a
    grid of cells of side ``radius * 2**(j + 1)``, where such a corner lies in ``q``'s cell or a
    neighbour. The cells of every level are the finest cells shifted right, so each group costs
    one vectorised look-up of its corners; a look-up of the candidates' centroids among ``q``
    then drops those whose centroid is farther than ``radius + D``.
    """
    origin = np.minimum(_col_min(pb), _col_min(q))
    qcell = np.floor((q - origin) / radius).astype(np.int64)
    level = np.zeros(len(tb), dtype=np.int64)
    big = diam > radius
    level[big] = np.ceil(np.log2(diam[big] / radius)).astype(np.int64)
    offs = np.stack(np.meshgrid(*[np.arange(-1, 2)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    # Bit j of a vertex: its cell at level j is q's or a neighbour. Such a vertex is one at
    # every coarser level too, so the levels are tested from the coarsest down, each among the
    # vertices that passed the one above: about one pass over the vertices in all.
    used = np.zeros(len(pb), dtype=bool)
    used[tb] = True
    vi = np.flatnonzero(used)
    vcell = np.floor((np.take(pb, vi, axis=0) - origin) / radius).astype(np.int64)  # >= 0
    vbits = np.zeros(len(pb), dtype=np.int64)
    for j in np.unique(level)[::-1]:  # a few levels: the spread of triangle sizes
        shift = j + 1
        # cells + 1 so the neighbours of cell 0 stay >= 0; nc bounds every packed coordinate
        vc = (vcell >> shift) + 1
        qb = (qcell >> shift) + 1
        nc = np.maximum(_col_max(vc), _col_max(qb) + 1) + 1  # the neighbours' cells too
        # keys are linear in the cell: the keys of q's cells and their neighbours are the
        # distinct keys of its cells plus the 27 offsets' keys (far fewer than 27 per point)
        base = np.unique((qb[:, 0] * nc[1] + qb[:, 1]) * nc[2] + qb[:, 2])
        shifts = (offs[:, 0] * nc[1] + offs[:, 1]) * nc[2] + offs[:, 2]
        qkeys = np.unique((base[:, None] + shifts[None, :]).ravel())
        vkeys = (vc[:, 0] * nc[1] + vc[:, 1]) * nc[2] + vc[:, 2]
        at = np.minimum(np.searchsorted(qkeys, vkeys), len(qkeys) - 1)
        hit = qkeys[at] == vkeys
        vi, vcell = vi[hit], vcell[hit]
        vbits[vi] |= np.int64(1) << j
        if len(vi) == 0:
            break
    # a triangle of level j is near when a corner has bit j
    near = ((vbits[tb[:, 0]] | vbits[tb[:, 1]] | vbits[tb[:, 2]]) >> level) & 1 == 1
    # the cells over-cover (up to a few diameters around q): keep the triangles whose centroid
    # is within radius + diameter of q, as any triangle with a point within radius is
    cand = np.flatnonzero(near)
    if len(cand):
        cen = (pb[tb[cand, 0]] + pb[tb[cand, 1]] + pb[tb[cand, 2]]) / 3.0
        dist, _ = cKDTree(q).query(cen, distance_upper_bound=radius + float(diam[cand].max()))
        near[cand[dist > radius + diam[cand]]] = False
    return near


def _local_sample_distances(
    q: np.ndarray, pb: np.ndarray, tb: np.ndarray, level: int, k: int
) -> np.ndarray:
    """:func:`_sample_distances` for few points next to a large surface: the same candidates,
    looked up among the triangles near the points only (:func:`_near_triangles`); a point
    whose ``k``-th nearest sample there is farther than the covered radius is looked up again
    with a wider radius, so the nearest samples (and the result) are those of the whole surface.
    """
    pt = np.ascontiguousarray(pb.T)
    a, b, c = (_gather(pt, np.ascontiguousarray(tb[:, i])) for i in range(3))

    def sq(u: _Vec, v: _Vec) -> np.ndarray:
        d = _sub(u, v)
        return (d[0] * d[0] + d[2] * d[2]) + d[1] * d[1]  # _dot's (einsum's) order of the terms

    diam = np.sqrt(np.maximum(np.maximum(sq(a, b), sq(b, c)), sq(c, a)))
    del a, b, c
    extent = float(
        np.max(np.maximum(_col_max(pb), _col_max(q)) - np.minimum(_col_min(pb), _col_min(q)))
    )
    # the k nearest samples of a point on the surface are within a lattice step or two
    radius = float(np.median(diam)) / (2 * level)
    radius = max(radius, extent / 2**19, 1e-300)  # > 0, and the grid's cell keys fit in int64
    d = np.empty(len(q))
    todo = np.arange(len(q))
    while len(todo):
        near = _near_triangles(q[todo], pb, tb, diam, radius)
        if 2 * near.sum() > len(tb):  # as good as the whole surface
            d[todo] = _sample_distances(q[todo], pb, tb, level, k)[0]
            break
        ok = np.zeros(len(todo), dtype=bool)
        if near.any():
            dt, dk = _sample_distances(q[todo], pb, tb[near], level, k)
            ok = dk <= 0.99 * radius  # margin for rounding in the cell indices
            d[todo[ok]] = dt[ok]
        todo = todo[~ok]
        radius *= 4.0
    return d


def _one_sided_per_triangle(
    pa: np.ndarray, ta: np.ndarray, pb: np.ndarray, tb: np.ndarray, level: int, k: int
) -> np.ndarray:
    """Largest sampled distance from each triangle of ``ta`` to the surface ``tb``."""
    out = np.zeros(len(ta))
    if len(ta) == 0:
        return out
    if len(tb) == 0:
        return np.full(len(ta), np.inf)
    sa, oa = _surface_samples(pa, ta, level)
    if 16 * len(ta) < len(tb):
        # a few faces (dropped ones, small parts) against a big mesh: sampling the whole
        # mesh would cost far more than the answer, which only depends on the mesh near them;
        # neighbouring faces share their edges' samples (bit for bit), measured once each
        uniq, inv = np.unique(sa, axis=0, return_inverse=True)
        d = _local_sample_distances(uniq, pb, tb, level, k)[inv.reshape(-1)]
    else:
        d = _sample_distances(sa, pb, tb, level, k)[0]
    np.maximum.at(out, oa, d)
    return out


def _one_sided(
    pa: np.ndarray, ta: np.ndarray, pb: np.ndarray, tb: np.ndarray, level: int, k: int
) -> float:
    d = _one_sided_per_triangle(pa, ta, pb, tb, level, k)
    return float(d.max()) if len(d) else 0.0


def hausdorff(
    points_a: np.ndarray,
    faces_a: np.ndarray | tuple[np.ndarray, np.ndarray],
    points_b: np.ndarray,
    faces_b: np.ndarray | tuple[np.ndarray, np.ndarray],
    *,
    level: int = 4,
    candidates: int = 8,
) -> float:
    """Estimate of the symmetric Hausdorff distance between two polygon surfaces.

    Each surface is sampled on a barycentric lattice of ``level`` steps per triangle edge
    (vertices, edge points, interior); every sample's distance to the other surface is the exact
    point-to-triangle distance to the triangles owning its ``candidates`` nearest samples there.
    The result is exact up to the sampling of the sup (it can only miss a worse point between
    samples, by at most the lattice spacing) and the rare nearest triangle not among the
    candidates (which can only over-estimate).

    Parameters
    ----------
    points_a, points_b : (n, 3) float
    faces_a, faces_b : (k, 3) triangles, (k, 4) quads (split along their 0-2 diagonal; a
        trapezoid ``a, b, t, t`` is one triangle) or a ``(face_counts, face_indices)`` pair
        (fan-triangulated)

    Returns
    -------
    float, in the units of the points (``inf`` if exactly one surface is empty)
    """
    pa = np.asarray(points_a, dtype=np.float64)
    pb = np.asarray(points_b, dtype=np.float64)
    ta, tb = _as_triangles(faces_a), _as_triangles(faces_b)
    return max(
        _one_sided(pa, ta, pb, tb, level, candidates), _one_sided(pb, tb, pa, ta, level, candidates)
    )


# ----------------------------------------------------------------------------------------------
# the phase


def check_mesh(mesh: HairMesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The one check of a mesh's arrays, naming the prim: (n, 3) finite points, face counts that
    add up to the indices, indices inside the points. Returns points, counts and indices as
    float64 / int64; raises GeometryError (a mesh no phase can work with) on any fault."""
    points = np.asarray(mesh.points, dtype=np.float64)
    counts = np.asarray(mesh.face_counts, dtype=np.int64)
    indices = np.asarray(mesh.face_indices, dtype=np.int64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise GeometryError(f"points must be (n, 3), got {points.shape}", prim=mesh.name)
    if counts.ndim != 1 or indices.ndim != 1:
        raise GeometryError("faceVertexCounts and faceVertexIndices must be 1-d", prim=mesh.name)
    if np.any(counts < 0):
        raise GeometryError("faceVertexCounts has a negative count", prim=mesh.name)
    if int(counts.sum()) != len(indices):
        raise GeometryError(
            f"faceVertexCounts sum to {int(counts.sum())} but there are {len(indices)} "
            "faceVertexIndices",
            prim=mesh.name,
        )
    if len(indices) and (indices.min() < 0 or indices.max() >= len(points)):
        raise GeometryError(
            f"faceVertexIndices reach outside the {len(points)} points", prim=mesh.name
        )
    bad = ~np.isfinite(points).all(axis=1) if not np.isfinite(points).all() else None
    if bad is not None:
        raise GeometryError(
            f"{int(bad.sum())} point(s) are NaN or infinite (first: {int(np.argmax(bad))})",
            prim=mesh.name,
        )
    return points, counts, indices


def preprocess(
    mesh: HairMesh, params: PreprocessParams | None = None, diag: float | None = None
) -> QuadMesh:
    """Turn a hair mesh into the paper's intermediate all-quad model (§3.2 (1)).

    Parameters
    ----------
    mesh : HairMesh, any polygons (faces with fewer than 3 corners are dropped)
    params : PreprocessParams, default values when None
    diag : float, length that relative tolerances scale with (the bounding-box diagonal of all
        hair meshes together); default this mesh's own

    Returns
    -------
    QuadMesh; ``stats`` holds the counts, ``tri_pair_share`` (share of the kept triangles
    paired into quads) and ``hausdorff`` (deviation from the input, fraction of ``diag``).
    """
    params = params or PreprocessParams()
    points_in, counts, indices = check_mesh(mesh)
    if len(counts) == 0:
        raise GeometryError("mesh has no faces", prim=mesh.name)
    if diag is None:
        diag = bbox_diagonal(points_in)
    diag = float(diag) if diag and np.isfinite(diag) and diag > 0 else 1.0
    uv = corner_uvs(mesh.uv, len(indices)) if params.uv_seams else None
    # The phases break ties by index (which triangles pair, which face of a double-sided card
    # is kept, which branch is the elder): numbered in an order set by the shape alone, an
    # export that numbers the same hair differently gets the same rig. The faces are ordered
    # by their welded corners, so a card's back face and its front compare the same way, and
    # the side facing out is kept.
    vo = topology.canonical_points(points_in)
    rank = np.empty(len(vo), dtype=np.int64)
    rank[vo] = np.arange(len(vo))
    points_c, indices_r = points_in[vo], rank[indices]
    welded = weld(points_c, params.weld_tolerance * diag)
    fo, co = topology.canonical_faces(counts, welded[1][indices_r], welded[0])
    q = _quads(
        mesh.name, points_c, counts[fo], indices_r[co], None if uv is None else uv[co], params,
        diag, welded,
    )  # fmt: skip
    # back to the input's numbering of points and faces
    face_quad = np.empty_like(q.face_quad)
    face_quad[fo] = q.face_quad
    face_twin = np.empty_like(q.face_twin)
    face_twin[fo] = np.where(q.face_twin >= 0, fo[np.maximum(q.face_twin, 0)], -1)
    src = np.where(q.quad_source >= 0, fo[np.maximum(q.quad_source, 0)], -1)
    return replace(
        q, vertex_map=q.vertex_map[rank], quad_source=src, face_quad=face_quad,
        face_twin=face_twin,
    )  # fmt: skip


def _quads(
    name: str,
    points_in: np.ndarray,
    counts: np.ndarray,
    indices: np.ndarray,
    uv: np.ndarray | None,
    params: PreprocessParams,
    diag: float,
    welded: tuple[np.ndarray, np.ndarray],
) -> QuadMesh:
    """:func:`preprocess` of a checked mesh in its canonical order, welded (``weld``'s points
    and vertex map)."""
    tol = params.weld_tolerance * diag
    points, vertex_map = welded
    if uv is not None:
        points, vertex_map = _part_seams(
            points, vertex_map, counts, indices, uv, params.uv_seam_length * diag
        )
    fidx = vertex_map[indices]
    area_eps = 0.5 * max(tol, 1e-9 * diag) ** 2
    status, twin, ncounts, nidx = _clean_faces(
        points, counts, fidx, area_eps, params.drop_duplicates
    )
    n_welded = len(points)
    n_bump = 0
    binfo: dict[str, float] = {}
    if params.bump_tolerance > 0:
        points, vertex_map, status, twin, ncounts, nidx, binfo = _remove_bumps(
            points_in,
            counts,
            indices,
            points,
            vertex_map,
            status,
            twin,
            ncounts,
            nidx,
            params,
            diag,
            area_eps,
        )
        n_bump = int(np.sum(status == _BUMP))
    base_quads, base_src, tris, tsrc, n_ngons = _pieces(points, status, ncounts, nidx)

    qkeys = _blocked_keys(points, base_quads, tris)
    pairs, pquads, pscore, pinfo = pair_triangles(points, tris, params, blocked_keys=qkeys)
    paired = np.zeros(len(tris), dtype=bool)
    paired[pairs.ravel()] = True
    lone = np.flatnonzero(~paired)
    trap = _trapezoids(points, tris[lone])

    quads, src, face_quad = _assemble(
        len(counts), base_quads, base_src, pquads, tsrc[pairs], trap, tsrc[lone]
    )
    face_twin = np.where(status == _DUPLICATE, twin, -1)

    h = _deviation(points_in, counts, indices, points, vertex_map, status, quads, binfo)

    n_tri_in = int(np.sum(counts == 3))
    n_pool = len(tris)
    stats = {
        "diag": diag,
        "n_points_in": float(len(points_in)),
        "n_points_out": float(len(points)),
        "n_faces_in": float(len(counts)),
        "n_triangles_in": float(n_tri_in),
        "n_quads_in": float(np.sum(counts == 4)),
        "n_ngons_in": float(np.sum(counts >= 5)),
        "n_quads_out": float(len(quads)),
        "n_pairs": float(len(pairs)),
        "n_trapezoids": float(len(lone)),
        "n_triangles_pooled": float(n_pool),
        "tri_pair_share": float(2 * len(pairs) / n_pool) if n_pool else 1.0,
        "pair_mean_score": float(pscore.mean()) if len(pscore) else 0.0,
        "pair_rounds": float(pinfo.get("rounds", 0)),
        "pair_augmented": float(pinfo.get("augmented", 0)),
        "weld_merged": float(len(points_in) - n_welded),
        "duplicates_dropped": float(np.sum(status == _DUPLICATE)),
        "degenerate_dropped": float(
            np.sum(np.isin(status, [_COLLAPSED, _NONSIMPLE, _ZERO_AREA, _TOO_FEW]))
        ),
        "hausdorff": h / diag,
        "bump_collapsed": float(binfo.get("collapsed", 0)),
        "bump_faces_removed": float(n_bump),
        "bump_loose_faces": float(binfo.get("loose_faces", 0)),
    }
    diagnostics = _diagnostics(name, status, len(lone), n_ngons)
    return QuadMesh(
        points=points,
        quads=quads,
        vertex_map=vertex_map,
        quad_source=src,
        face_quad=face_quad,
        face_twin=face_twin,
        stats=stats,
        diagnostics=diagnostics,
    )


def _part_seams(
    points: np.ndarray,
    vertex_map: np.ndarray,
    counts: np.ndarray,
    indices: np.ndarray,
    uv: np.ndarray,
    min_length: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The weld undone along the UV seams between cards side by side, each island at least
    ``min_length`` long (:func:`seams_apart`): each original vertex there goes to a copy of its
    welded vertex for its own side. An original vertex that faces on both sides share (one
    vertex, two UVs) stays welded. Returns the points and the vertex map."""
    corners = vertex_map[indices]
    parted, _ = seams_apart(points, counts, corners, uv, min_length)
    if parted is corners:
        return points, vertex_map
    n, big = len(points), np.iinfo(np.int64).max
    lo = np.full(len(vertex_map), big)
    hi = np.full(len(vertex_map), -1)
    np.minimum.at(lo, indices, parted)
    np.maximum.at(hi, indices, parted)
    vm = np.where((hi >= 0) & (lo == hi), lo, vertex_map)
    moved = vm >= n
    if not moved.any():
        return points, vertex_map
    # only the copies some original vertex uses, numbered on from the welded vertices
    copy_of = np.zeros(int(parted.max()) - n + 1, dtype=np.int64)
    new = parted >= n
    copy_of[parted[new] - n] = corners[new]
    extra = np.unique(vm[moved])
    vm[moved] = n + np.searchsorted(extra, vm[moved])
    return np.concatenate([points, points[copy_of[extra - n]]]), vm


def _pieces(
    points: np.ndarray, status: np.ndarray, ncounts: np.ndarray, nidx: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """The kept faces as quads and a pool of triangles to pair, each with its source face:
    quads (q, 4), their faces (q,), triangles (t, 3) in face order (so the lower face of a pair
    gives its winding), their faces (t,), and how many n-gons were split into strips."""
    kept = status == _KEPT
    sel4 = kept & (ncounts == 4)
    sel3 = kept & (ncounts == 3)
    rows4, cface = _face_rows(nidx, ncounts, sel4, 4)
    rows3, cface = _face_rows(nidx, ncounts, sel3, 3, cface)
    quad_parts, quad_src = [rows4], [np.flatnonzero(sel4)]
    tri_parts, tri_src = [rows3], [np.flatnonzero(sel3)]
    n_ngons = 0
    for k in np.unique(ncounts[kept & (ncounts >= 5)]):  # polygon sizes: few
        fk = np.flatnonzero(kept & (ncounts == k))
        n_ngons += len(fk)
        rows, cface = _face_rows(nidx, ncounts, kept & (ncounts == k), int(k), cface)
        q, qp, t, tp = topology.split_polygon_strips(points, rows)
        quad_parts.append(q)
        quad_src.append(fk[qp])
        tri_parts.append(t)
        tri_src.append(fk[tp])
    tris = np.concatenate(tri_parts).astype(np.int64)
    tsrc = np.concatenate(tri_src).astype(np.int64)
    o = np.argsort(tsrc, kind="stable")
    return (
        np.concatenate(quad_parts).astype(np.int64), np.concatenate(quad_src).astype(np.int64),
        tris[o], tsrc[o], n_ngons,
    )  # fmt: skip


def _blocked_keys(points: np.ndarray, quads: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Edge keys of the quad edges triangles must not be paired across: only those between two
    triangle vertices can be a triangle's edge."""
    in_tri = np.zeros(len(points), dtype=bool)
    in_tri[tris] = True
    ends = np.take(in_tri, quads)
    qe = np.flatnonzero(ends & ends[:, [1, 2, 3, 0]])
    qa = quads.ravel()[qe]
    qb = quads.ravel()[qe + np.where(qe % 4 == 3, -3, 1)]
    return topology.edge_keys(qa, qb, len(points))


def _assemble(
    m: int,
    quads: np.ndarray,
    quad_face: np.ndarray,
    paired: np.ndarray,
    pair_faces: np.ndarray,
    trapezoids: np.ndarray,
    trap_face: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The quads of the result (the faces' own, paired triangles, trapezoids) in the order of
    their first source face, their source faces (q, 2) (-1: one face) and each of the ``m``
    original faces' first quad (-1: set aside)."""
    out = np.concatenate([quads, paired, trapezoids])
    src = np.concatenate(
        [
            np.c_[quad_face, np.full(len(quad_face), -1)],
            pair_faces,
            np.c_[trap_face, np.full(len(trap_face), -1)],
        ]
    ).astype(np.int64)
    # one stable sort of a packed key, fast on the long sorted runs the pieces come in
    o = np.argsort(src[:, 0] * np.int64(m + 1) + (src[:, 1] + 1), kind="stable")
    out, src = np.take(out, o, axis=0), np.take(src, o, axis=0)
    face_quad = np.full(m, -1, dtype=np.int64)
    qi = np.arange(len(out), dtype=np.int64)
    # a face split into several pieces maps to its first one
    first_quad = np.full(m, len(out), dtype=np.int64)
    np.minimum.at(first_quad, src[:, 0], qi)
    has2 = src[:, 1] >= 0
    np.minimum.at(first_quad, src[has2, 1], qi[has2])
    face_quad[first_quad < len(out)] = first_quad[first_quad < len(out)]
    return out, src, face_quad


def _deviation(
    points_in: np.ndarray,
    counts: np.ndarray,
    indices: np.ndarray,
    points: np.ndarray,
    vertex_map: np.ndarray,
    status: np.ndarray,
    quads: np.ndarray,
    binfo: dict[str, float],
) -> float:
    """How far (scene units) the result may lie from the input surface, a Hausdorff bound.

    With no points moved but the weld, every kept face maps to its welded image, so the largest
    vertex displacement bounds the deviation; dropped degenerate faces are measured explicitly
    against the result.
    """
    used = np.zeros(len(points_in), dtype=bool)
    used[indices] = True
    if not binfo.get("collapsed", 0):
        # a point alone in its weld group stays exactly where it was (its mean is itself)
        used &= np.bincount(vertex_map, minlength=len(points))[vertex_map] > 1
    disp = np.linalg.norm(points_in[used] - np.take(points, vertex_map[used], axis=0), axis=1)
    h = float(disp.max()) if len(disp) else 0.0
    # faces removed with bumps: collapsed ones map onto their neighbours (see
    # collapse_short_edges), loose parts were measured when they were chosen
    h = max(h, float(binfo.get("loose_distance", 0.0)))
    degenerate = np.isin(status, [_COLLAPSED, _NONSIMPLE, _ZERO_AREA])
    if degenerate.any():
        sel = np.repeat(degenerate, counts)
        deg_tris = _as_triangles((counts[degenerate], indices[sel]))
        # whether a dropped face is welded onto the result only asks about the result's
        # triangles at its corners: those of the quads touching them, not all of them (a
        # single collapsed face of a 400k-face mesh cost 50 ms for the whole triangulation)
        welded = vertex_map[deg_tris]
        asked = np.zeros(len(points), dtype=bool)
        asked[welded] = True
        quads = np.asarray(quads)
        touching = _as_triangles(quads[asked[quads].any(axis=1)])
        deg_tris = deg_tris[~_welded_onto(welded, touching, len(points))]
        if len(deg_tris):
            h = max(h, _one_sided(points_in, deg_tris, points, _as_triangles(quads), 4, 8))
    return h


def _diagnostics(prim: str, status: np.ndarray, n_lone: int, n_ngons: int) -> tuple:
    """What preprocessing tells the user: faces dropped (by reason), duplicates set aside,
    triangles left unpaired, n-gons split."""
    out = [
        Diagnostic("faces-dropped", f"{c} face(s) dropped: {reason}", "warning", prim=prim,
                   count=c)
        for code, reason in _REASONS.items()
        if (c := int(np.sum(status == code)))
    ]  # fmt: skip
    notes = (
        (int(np.sum(status == _DUPLICATE)), "faces-duplicate",
         "face(s) repeat another face (double-sided?) and were set aside"),
        (n_lone, "triangles-unpaired", "triangle(s) found no partner and became trapezoids"),
        (n_ngons, "ngons-split", "n-gon(s) split into quads"),
    )  # fmt: skip
    out += [
        Diagnostic(code, f"{c} {text}", "info", prim=prim, count=c) for c, code, text in notes if c
    ]
    return tuple(out)


def _welded_onto(welded: np.ndarray, result: np.ndarray, n: int) -> np.ndarray:
    """Triangles ``(k,) bool`` whose welded corners ``welded`` ``(k, 3)`` are one vertex or two
    (a collapsed face) that are a vertex or an edge of the ``result`` triangles.

    Such a triangle's lattice samples map, by the weld, onto lattice samples of the result
    (one per edge parameter ``i / 4``), so each lies within the largest weld displacement of
    its corners (already in the Hausdorff estimate) of a sample there: the sampled distance
    adds nothing but rounding, and the triangles need no search of the surface.
    """
    s = np.sort(welded, axis=1)
    one = s[:, 0] == s[:, 2]
    two = ~one & ((s[:, 0] == s[:, 1]) | (s[:, 1] == s[:, 2]))
    out = np.zeros(len(welded), dtype=bool)
    if len(result) == 0:
        return out
    in_result = np.zeros(n, dtype=bool)
    in_result[result] = True
    out[one] = in_result[s[one, 0]]
    # edges among the few vertices asked about only, not all of the result's
    asked = np.zeros(n, dtype=bool)
    asked[s[two]] = True
    r = result[asked[result].sum(axis=1) >= 2]
    ekeys = np.unique(topology.edge_keys(r, r[:, [1, 2, 0]], n))
    keys = topology.edge_keys(s[two, 0], s[two, 2], n)
    if len(ekeys):
        at = np.minimum(np.searchsorted(ekeys, keys), len(ekeys) - 1)
        out[two] = ekeys[at] == keys
    return out


def _remove_bumps(
    points_in,
    counts,
    indices,
    points,
    vertex_map,
    status,
    twin,
    ncounts,
    nidx,
    params,
    diag,
    area_eps,
):
    """Collapse fine detail (:func:`collapse_short_edges`) and re-clean the faces."""
    kept = status == _KEPT
    disp = np.linalg.norm(points_in - points[vertex_map], axis=1)
    rad = np.zeros(len(points))
    np.maximum.at(rad, vertex_map, disp)
    status = status.copy()
    twin = twin.copy()
    loose, loose_dist = _small_loose_parts(
        points, ncounts, nidx, kept, params.bump_tolerance * diag, params.max_hausdorff * diag, rad
    )
    status[loose] = _BUMP
    kept = status == _KEPT
    corner_kept = kept[topology.corner_faces(ncounts)]
    moved, merge, info = collapse_short_edges(
        points,
        ncounts[kept],
        nidx[corner_kept],
        params.bump_tolerance * diag,
        params.max_hausdorff * diag,
        rad,
    )
    info["loose_faces"] = int(loose.sum())
    info["loose_distance"] = loose_dist
    if info["collapsed"] == 0:
        return points, vertex_map, status, twin, ncounts, nidx, info
    vertex_map = merge[vertex_map]
    alive = np.zeros(len(points), dtype=bool)
    alive[vertex_map] = True
    new_id = np.cumsum(alive) - 1
    points, vertex_map = moved[alive], new_id[vertex_map]
    status2, twin2, ncounts, nidx = _clean_faces(
        points, counts, vertex_map[indices], area_eps, params.drop_duplicates
    )
    lost = kept & (status2 != _KEPT)
    dup = lost & (status2 == _DUPLICATE)
    status[lost] = _BUMP
    status[dup] = _DUPLICATE
    twin[dup] = twin2[dup]
    return points, vertex_map, status, twin, ncounts, nidx, info


def _small_loose_parts(
    points: np.ndarray,
    counts: np.ndarray,
    indices: np.ndarray,
    kept: np.ndarray,
    size: float,
    budget: float,
    radius: np.ndarray,
) -> tuple[np.ndarray, float]:
    """Kept faces ``(m,) bool`` of connected parts smaller than ``size`` (bounding-box diagonal)
    lying within ``budget`` of the rest of the surface, so removing them hides no shape; and the
    largest distance of a removed part from the rest."""
    out = np.zeros(len(counts), dtype=bool)
    face = topology.corner_faces(counts)
    ck = kept[face]
    if not ck.any():
        return out, 0.0
    n = len(points)
    nxt = topology.next_corners(counts)
    e0, e1 = indices[ck], indices[nxt][ck]
    n_parts, label = topology.components(e0, e1, n)
    used = np.zeros(n, dtype=bool)
    used[e0] = True
    lo = np.full((n_parts, 3), np.inf)
    hi = np.full((n_parts, 3), -np.inf)
    for c in range(3):
        np.minimum.at(lo[:, c], label[used], points[used, c])
        np.maximum.at(hi[:, c], label[used], points[used, c])
    small = np.linalg.norm(hi - lo, axis=1) < size
    fpart = np.full(len(counts), -1, dtype=np.int64)
    fpart[face[ck]] = label[indices[ck]]
    cand = kept & (fpart >= 0) & small[np.maximum(fpart, 0)]
    if not cand.any() or cand.sum() == kept.sum():
        return out, 0.0
    sel_c = cand[face]
    sel_r = (kept & ~cand)[face]
    tris_c, tface = topology.fan_triangles(counts[cand], indices[sel_c])
    tris_r, _ = topology.fan_triangles(counts[kept & ~cand], indices[sel_r])
    d = _one_sided_per_triangle(points, tris_c, points, tris_r, 4, 8)
    d += radius[tris_c].max(axis=1)  # welding already moved these points this far
    part_d = np.zeros(n_parts)
    tpart = fpart[np.flatnonzero(cand)][tface]
    np.maximum.at(part_d, tpart, d)
    out[cand] = part_d[fpart[cand]] <= budget
    return out, float(part_d[np.unique(fpart[out])].max()) if out.any() else 0.0


def _trapezoids(points: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Triangles ``(k, 3)`` as trapezoids ``(a, b, t, t)`` (``a-b`` shortest); winding kept."""
    if len(tris) == 0:
        return np.zeros((0, 4), dtype=np.int64)
    p = points[tris]
    length = np.linalg.norm(np.roll(p, -1, axis=1) - p, axis=2)  # edge i: corner i -> i+1
    i = np.argmin(length, axis=1)
    r = np.arange(len(tris))
    a, b, t = tris[r, i], tris[r, (i + 1) % 3], tris[r, (i + 2) % 3]
    return np.stack([a, b, t, t], axis=1)
