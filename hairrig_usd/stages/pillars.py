"""Pillar synthesis (§3.2 (3)): belts that ring a bundle merge into tubes with centred chains.

Outline, every step vectorised over all node edges of the mesh except where noted:

1. *Rails*: each belt's node edges are oriented consistently along the belt, so ``L[i]`` and
   ``L[i + 1]`` are joined by a side edge of face ``i`` (likewise ``R``).
2. *Node loops*: at a node-edge end ``v`` the node edge of a neighbouring belt is its partner when
   the two belts share a side edge at ``v`` (the interpretation's "side-by-side belts share their
   side edges"). Node edges whose two ends each have exactly one partner, chained into a cycle,
   are a node loop: the bundle's cross-section at one station. Coincident node edges (a belt ending
   where the next one starts) count once. Cards give open chains, never loops.
3. *Bundles*: loops are linked through the belts that run from one to the next (over missing
   stations too, which are interpolated later); linked loops form a path, ordered by station, and
   each link maps the vertex positions of one loop onto the next so every loop of a bundle is read
   in one canonical vertex order.
4. *Regions* (per bundle, a Python loop over bundles): the widest loop is projected onto its
   best-fit plane and triangulated (constrained Delaunay,
   :func:`~hairrig_usd.geometry.triangulate.cdt`); triangles merge greedily while the union stays
   about as round as its rounder part (isoperimetric quotient 4πA/P², see
   :func:`partition_loop`). The partition, as sets of canonical loop vertices, is applied at every
   station, so each region sweeps a continuous tube: one pillar.
5. *Pillars*: centres are the area centroids of the region polygons, radii the length-weighted
   mean distance of their boundary to the centre; missing stations are interpolated. A bundle
   end closed by a cone of faces into one vertex (fan trapezoids in the belts, or fan triangles
   paired into quads of their own) ends at that vertex (radius 0). Each belt joins the pillar
   holding most of its node edges; unassigned belts lying on an open end (an n-gon cap, cone
   faces) join that end's pillar. Pillars shorter than they are wide (a scalp dome, a hair ball)
   are kept but reported (``pillar-stubby``).

The user's mesh is never changed; added edges and interpolated node faces live only here.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

from ..geometry.topology import components, unique_rows
from ..geometry.triangulate import loop_cdt
from ..geometry.vectors import cross, norms
from ..params import PillarParams
from ..types import Belts, Diagnostic, Pillar, Pillars, QuadMesh

__all__ = ["find_pillars", "partition_loop", "polygon_centroids", "roundness"]


# ---------------------------------------------------------------------------------------------
# Small geometric kernels
# ---------------------------------------------------------------------------------------------


def roundness(area: np.ndarray | float, perimeter: np.ndarray | float) -> np.ndarray:
    """Isoperimetric quotient 4πA/P² (1 for a disc, 0 for a segment)."""
    a = np.asarray(area, dtype=np.float64)
    p = np.asarray(perimeter, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        q = 4.0 * np.pi * a / (p * p)
    return np.where(p > 0, q, 0.0)


def polygon_centroids(polys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Area centroids, areas and mean boundary radii of closed 3D polygons.

    Parameters
    ----------
    polys : (s, m, 3) float
        ``s`` polygons of ``m`` vertices each, in boundary order (closing edge implied).

    Returns
    -------
    centers : (s, 3) float
        Area centroid (in the polygon's mean plane); the vertex mean where the area vanishes.
    areas : (s,) float
        Vector-area magnitude.
    radii : (s,) float
        Length-weighted mean distance of the boundary to the centre.
    """
    X = np.asarray(polys, dtype=np.float64)
    m0 = X.mean(axis=1, keepdims=True)
    a = X - m0
    b = np.roll(a, -1, axis=1)
    cr = np.empty_like(a)  # (s, m, 3): twice the fan triangles' vector areas (np.cross's sums)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    np.subtract(a1 * b2, a2 * b1, out=cr[..., 0])
    np.subtract(a2 * b0, a0 * b2, out=cr[..., 1])
    np.subtract(a0 * b1, a1 * b0, out=cr[..., 2])
    avec = cr.sum(axis=1) * 0.5
    area = np.linalg.norm(avec, axis=1)
    scale = norms(a).max(axis=1) if X.shape[1] else np.zeros(len(X))
    ok = area > 1e-12 * np.maximum(scale, 1e-300) ** 2
    nrm = np.zeros_like(avec)
    nrm[ok] = avec[ok] / area[ok, None]
    w = 0.5 * np.einsum("smk,sk->sm", cr, nrm)  # signed fan-triangle areas
    wsum = w.sum(axis=1)
    good = ok & (np.abs(wsum) > 0)
    if good.all():  # the usual case: no masked copies of the (s, m, 3) arrays
        off = np.einsum("sm,smk->sk", w, (a + b) / 3.0) / wsum[:, None]
    else:
        off = np.zeros_like(avec)
        off[good] = np.einsum("sm,smk->sk", w[good], (a[good] + b[good]) / 3.0) / wsum[good, None]
    centers = m0[:, 0, :] + off
    d = norms(X - centers[:, None, :])
    seg = norms(np.roll(X, -1, axis=1) - X)
    num = (seg * 0.5 * (d + np.roll(d, -1, axis=1))).sum(axis=1)
    den = seg.sum(axis=1)
    radii = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
    return centers, area, radii


_CENTROID_BLOCK = 8192


def _batched_centroids(polys: list[np.ndarray], pts: np.ndarray):
    """:func:`polygon_centroids` of many ``(s_i, m_i)`` vertex-index arrays in few numpy calls.

    Polygons are padded to a common width by repeating their last vertex: a zero-length edge and
    zero-area fan triangles change neither the centroid nor the length-weighted radius.
    """
    out_c: list[np.ndarray | None] = [None] * len(polys)
    out_r: list[np.ndarray | None] = [None] * len(polys)
    widths = np.array([p.shape[1] for p in polys])
    buckets = np.ceil(np.log2(np.maximum(widths, 1))).astype(int)
    for bk in np.unique(buckets):
        ids = np.nonzero(buckets == bk)[0]
        w = int(widths[ids].max())
        rows = []
        for i in ids.tolist():
            v = polys[i]
            if v.shape[1] < w:
                v = np.concatenate([v, np.repeat(v[:, -1:], w - v.shape[1], axis=1)], axis=1)
            rows.append(v)
        stacked = np.concatenate(rows)
        # blocks of ~8192 corners: the (s, w, 3) temporaries stay in cache (each row's numbers
        # are its own, whatever the block)
        step = max(1, _CENTROID_BLOCK // w)
        parts = [
            polygon_centroids(np.take(pts, stacked[lo : lo + step], axis=0))
            for lo in range(0, len(stacked), step)
        ]
        c = np.concatenate([x[0] for x in parts])
        r = np.concatenate([x[2] for x in parts])
        cuts = np.cumsum([polys[i].shape[0] for i in ids.tolist()])[:-1]
        for i, ci, ri in zip(ids.tolist(), np.split(c, cuts), np.split(r, cuts), strict=True):
            out_c[i], out_r[i] = ci, ri
    return out_c, out_r


def _loop_shapes(pts: np.ndarray, ring_v: np.ndarray, off: np.ndarray, which: np.ndarray):
    """Vector-area magnitude of every loop at once; area centroid and largest vertex distance
    of the loops ``which`` only (zero for the others): only bundle ends need them."""
    n = np.diff(off)
    loop_of = np.repeat(np.arange(len(n)), n)
    P = np.take(pts, ring_v, axis=0)  # np.take gathers rows 5x faster than indexing
    m0 = np.add.reduceat(P, off[:-1], axis=0) / n[:, None]
    nxt = np.arange(len(ring_v)) + 1
    nxt[off[1:] - 1] = off[:-1]
    m0_of = np.take(m0, loop_of, axis=0)
    a = P - m0_of
    b = np.take(P, nxt, axis=0) - m0_of
    cr = cross(a, b)  # np.cross's and np.linalg.norm's numbers, without their set-up
    avec = 0.5 * np.add.reduceat(cr, off[:-1], axis=0)
    area = norms(avec)
    centre = np.zeros((len(n), 3))
    rmax = np.zeros(len(n))
    if len(which) == 0:
        return area, centre, rmax
    # the rows of the loops ``which``, loop after loop (each loop's sums are its own)
    cnt = n[which]
    sub_off = np.zeros(len(which) + 1, dtype=np.int64)
    np.cumsum(cnt, out=sub_off[1:])
    rows = np.repeat(off[which] - sub_off[:-1], cnt) + np.arange(sub_off[-1])
    of = np.repeat(np.arange(len(which)), cnt)
    a, b, cr, P = a[rows], b[rows], cr[rows], P[rows]
    nrm = avec[which] / np.where(area[which] > 0, area[which], 1.0)[:, None]
    w = 0.5 * np.einsum("ik,ik->i", cr, np.take(nrm, of, axis=0))
    wsum = np.add.reduceat(w, sub_off[:-1])
    mom = np.add.reduceat(w[:, None] * (a + b) / 3.0, sub_off[:-1], axis=0)
    ok = np.abs(wsum) > 1e-300
    c = m0[which] + np.where(ok[:, None], mom / np.where(ok, wsum, 1.0)[:, None], 0.0)
    dist = norms(P - np.take(c, of, axis=0))
    centre[which] = c
    rmax[which] = np.maximum.reduceat(dist, sub_off[:-1])
    return area, centre, rmax


def _plane_2d(P: np.ndarray) -> np.ndarray:
    """Project (n, 3) points onto their best-fit plane (SVD) -> (n, 2)."""
    c = P - P.mean(axis=0)
    _, _, vt = np.linalg.svd(c, full_matrices=False)
    return c @ vt[:2].T


def _planes_2d(rings: list[np.ndarray], pts: np.ndarray) -> list[np.ndarray | None]:
    """:func:`_plane_2d` of the points of many vertex rings, the rings of one length in one
    batched SVD (the same numbers, ring by ring); None for a ring of a batch whose SVD failed
    (:func:`_plane_2d` of it raises where it is needed)."""
    out: list[np.ndarray | None] = [None] * len(rings)
    by_n: dict[int, list[int]] = {}
    for i, r in enumerate(rings):
        by_n.setdefault(len(r), []).append(i)
    for ids in by_n.values():
        X = np.take(pts, np.stack([rings[i] for i in ids]), axis=0)  # (k, n, 3)
        c = X - X.mean(axis=1, keepdims=True)
        try:
            _, _, vt = np.linalg.svd(c, full_matrices=False)
        except np.linalg.LinAlgError:
            continue
        flat = c @ np.swapaxes(vt[:, :2], 1, 2)
        for j, i in enumerate(ids):
            out[i] = flat[j]
    return out


def _quad_merges(P: np.ndarray, min_roundness: float, merge_ratio: float) -> bool:
    """Whether :func:`partition_loop` surely keeps the quadrilateral ``P`` ((4, 2) float) whole,
    whichever diagonal its triangulation takes: convex, no angle near 0 or 180 degrees and no
    edge far shorter than another (so every engine triangulates it into two triangles), and for
    both diagonals the two triangles merge (the union gains, or one triangle is below
    ``min_roundness``) by a margin far above rounding. False means "not sure": triangulate."""
    x, y = P[:, 0].tolist(), P[:, 1].tolist()
    ex = [x[(i + 1) % 4] - x[i] for i in range(4)]
    ey = [y[(i + 1) % 4] - y[i] for i in range(4)]
    el = [math.sqrt(ex[i] * ex[i] + ey[i] * ey[i]) for i in range(4)]
    if min(el) <= 1e-3 * max(el):
        return False
    turn = [(ex[i - 1] * ey[i] - ey[i - 1] * ex[i]) / (el[i - 1] * el[i]) for i in range(4)]
    if not (min(turn) > 0.05 or max(turn) < -0.05):  # sine of every corner's turn
        return False
    margin = 1e-9
    four_pi = 4.0 * math.pi
    for a, b, c, d in ((0, 1, 2, 3), (1, 2, 3, 0)):  # diagonal a-c: triangles abc, cda
        diag = math.hypot(x[c] - x[a], y[c] - y[a])
        q, area, perim = [], 0.0, 0.0
        for i, j, k in ((a, b, c), (c, d, a)):
            ar = 0.5 * abs((x[j] - x[i]) * (y[k] - y[i]) - (y[j] - y[i]) * (x[k] - x[i]))
            pe = el[i] + el[j] + diag  # its two quadrilateral edges (i -> j, j -> k) and a-c
            q.append(four_pi * ar / (pe * pe))
            area, perim = area + ar, perim + pe
        pu = perim - 2.0 * diag
        q_union = four_pi * area / (pu * pu)
        if not (q_union - merge_ratio * max(q) > 1e-12 + margin or min(q) < min_roundness - margin):
            return False
    return True


def partition_loop(
    points2d: np.ndarray,
    min_roundness: float = 0.45,
    merge_ratio: float = 0.9,
    engine: str = "auto",
) -> list[np.ndarray]:
    """Split a simple polygon into near-circular regions bounded by chords between its vertices.

    The polygon is triangulated (constrained Delaunay); adjacent regions merge greedily, always
    the pair that gains most, as long as the union keeps ``merge_ratio`` of the rounder part's
    roundness (the roundness of a region of a sampled loop is noisy: with 1.0 a jittered round
    loop stays in pieces; a union of two near-discs side by side loses ~12%, so 0.9 keeps them
    apart). Regions
    still below ``min_roundness`` (or touching no polygon edge) are then merged into the
    neighbour that gives the roundest union.

    Parameters
    ----------
    points2d : (n, 2) float
        Polygon vertices in boundary order.
    min_roundness : float
        Isoperimetric quotient every final region should reach.
    merge_ratio : float
        Fraction of the rounder part's roundness a union must keep to be merged.
    engine : str
        :func:`~hairrig_usd.geometry.triangulate.cdt` engine.

    Returns
    -------
    list of (k,) int64
        One sorted array of polygon vertex indices per region (boundary order up to rotation).

    Raises
    ------
    ValueError
        When the polygon cannot be triangulated (not simple, degenerate).
    """
    P = np.asarray(points2d, dtype=np.float64)
    n = len(P)
    if n == 4 and _quad_merges(P, min_roundness, merge_ratio):
        return [np.arange(4, dtype=np.int64)]
    tri = loop_cdt(P, engine=engine)  # the loop's edges, i -> i + 1 (mod n)
    if len(tri) == 0:
        raise ValueError("empty triangulation")
    if len(tri) == 1:
        return [np.arange(n, dtype=np.int64)]
    t = len(tri)
    # Triangle areas, perimeters and shared edges in plain Python floats: a cross-section has
    # tens of triangles, where numpy's per-call cost dominates. The arithmetic is numpy's
    # (cross products, root of dx^2 + dy^2, sums left to right), so the numbers are the same.
    px, py = P[:, 0].tolist(), P[:, 1].tolist()
    tl = tri.tolist()
    area: list[float] = []
    perim: list[float] = []
    has_loop_edge: list[bool] = []
    ekey: list[int] = []
    elen: list[float] = []
    last = n - 1
    for v0, v1, v2 in tl:
        x0, y0, x1, y1, x2, y2 = px[v0], py[v0], px[v1], py[v1], px[v2], py[v2]
        area.append(0.5 * abs((x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)))
        p = 0.0
        edge = False
        for u, w in ((v0, v1), (v1, v2), (v2, v0)):
            lo, hi = (u, w) if u < w else (w, u)
            dx, dy = px[lo] - px[hi], py[lo] - py[hi]
            length = math.sqrt(dx * dx + dy * dy)
            elen.append(length)
            ekey.append(lo * n + hi)
            p += length
            edge = edge or hi - lo == 1 or (lo == 0 and hi == last)
        perim.append(p)
        has_loop_edge.append(edge)
    order = sorted(range(3 * t), key=ekey.__getitem__)  # stable, as argsort(kind="stable")
    t1: list[int] = []
    t2: list[int] = []
    shared: list[float] = []
    for k0, k1 in zip(order[:-1], order[1:], strict=True):
        if ekey[k0] == ekey[k1]:
            t1.append(k0 // 3)
            t2.append(k1 // 3)
            shared.append(elen[k0])

    # Region bookkeeping in plain Python: a cross-section has tens of triangles.
    reg_area = dict(enumerate(area))
    reg_perim = dict(enumerate(perim))
    reg_edge = dict(enumerate(has_loop_edge))
    reg_tris: dict[int, list[int]] = {i: [i] for i in range(t)}
    adj: dict[int, dict[int, float]] = {i: {} for i in range(t)}
    for a, b, s in zip(t1, t2, shared, strict=True):
        adj[a][b] = adj[a].get(b, 0.0) + s
        adj[b][a] = adj[b].get(a, 0.0) + s

    four_pi = 4.0 * np.pi

    def q_of(r: int) -> float:
        p = reg_perim[r]
        return four_pi * reg_area[r] / (p * p) if p > 0 else 0.0

    def q_union(r: int, s: int) -> float:
        p = reg_perim[r] + reg_perim[s] - 2 * adj[r][s]
        return four_pi * (reg_area[r] + reg_area[s]) / (p * p) if p > 0 else 0.0

    def merge(r: int, s: int) -> None:
        """Merge region s into r."""
        reg_perim[r] = reg_perim[r] + reg_perim[s] - 2 * adj[r][s]
        reg_area[r] += reg_area.pop(s)
        reg_perim.pop(s)
        reg_edge[r] = reg_edge[r] or reg_edge.pop(s)
        reg_tris[r].extend(reg_tris.pop(s))
        for u, length in adj.pop(s).items():
            if u == r:
                continue
            adj[u].pop(s)
            adj[u][r] = adj[u].get(r, 0.0) + length
            adj[r][u] = adj[r].get(u, 0.0) + length
        adj[r].pop(s, None)

    tol = 1e-12
    # Each step merges the pair of greatest gain, the first in (region, neighbour) order on
    # ties. Every region r keeps its best pair (r, s > r), first of the largest gain among its
    # neighbours in order: a merge changes only the pairs and neighbour lists of the merged
    # region and its neighbours, so only theirs are found again, and a step scans one best per
    # region rather than every pair (the same pair as scanning all of them, ties included).
    q_reg = {i: q_of(i) for i in reg_area}
    best_gain: dict[int, float] = {}  # in region order, as adj
    best_nbr: dict[int, int] = {}

    def find_best(r: int) -> None:
        g_best, s_best = -math.inf, -1
        pr, ar, qr = reg_perim[r], reg_area[r], q_reg[r]
        for s, shared_len in adj[r].items():
            if s <= r:
                continue
            p = pr + reg_perim[s] - 2 * shared_len  # q_union(r, s), inline
            qu = four_pi * (ar + reg_area[s]) / (p * p) if p > 0 else 0.0
            gain = qu - merge_ratio * max(qr, q_reg[s])
            if gain > g_best:
                g_best, s_best = gain, s
        best_gain[r] = g_best
        best_nbr[r] = s_best

    for r in adj:
        find_best(r)
    while True:
        best, pick = tol, -1
        for r, g in best_gain.items():
            if g > best:
                best, pick = g, r
        if pick < 0:
            break
        r, s = pick, best_nbr[pick]
        merge(r, s)
        q_reg[r] = q_of(r)
        del q_reg[s], best_gain[s], best_nbr[s]
        find_best(r)
        for u in adj[r]:
            if u < s:  # a neighbour above s pairs with neither r nor s (both below it)
                find_best(u)

    # Clean-up: no region stays too far from a disc or without a belt of its own.
    while len(reg_area) > 1:
        bad = [r for r in reg_area if (q_of(r) < min_roundness or not reg_edge[r]) and adj[r]]
        if not bad:
            break
        r = min(bad, key=lambda x: (reg_edge[x], q_of(x)))
        s = max(adj[r], key=lambda x: q_union(r, x))
        merge(s, r)

    regions = []
    for r in sorted(reg_tris):
        vs = {v for i in reg_tris[r] for v in tl[i]}
        regions.append(np.array(sorted(vs), dtype=np.int64))
    return regions


# ---------------------------------------------------------------------------------------------
# Topology: rails, node loops, bundles
# ---------------------------------------------------------------------------------------------


def _rails(quads: QuadMesh, belts: Belts):
    """Node-edge instances of all belts with consistently oriented rails.

    Returns ``(inst_belt, inst_station, L, R, start)``: per instance (all belts' node edges
    concatenated in belt then strip order) its belt, station, rail vertices; ``start[b]`` is the
    first instance of belt ``b`` (``start[-1]`` the total).
    """
    blist = belts.belts
    nb = len(blist)
    faces_l = [b.faces for b in blist]
    ks = np.fromiter(map(len, faces_l), dtype=np.int64, count=nb)
    start = np.zeros(nb + 1, dtype=np.int64)
    np.cumsum(ks + 1, out=start[1:])
    # one concatenate of the belts' own arrays (thousands of belts on real hair), cast once
    ne = np.concatenate([b.node_edges for b in blist]).astype(np.int64, copy=False).reshape(-1, 2)
    faces = np.concatenate(faces_l).astype(np.int64, copy=False)
    if len(ne) != start[-1]:
        raise ValueError("every belt needs n_faces + 1 node edges")
    inst_belt = np.repeat(np.arange(nb), ks + 1)
    inst_station = np.arange(start[-1]) - start[inst_belt]
    face_belt = np.repeat(np.arange(nb), ks)
    face_inst = np.arange(len(faces)) + face_belt  # belt b's faces start b instances later
    # np.take gathers rows faster than indexing
    e_in = np.take(ne, face_inst, axis=0)
    e_out = np.take(ne, face_inst + 1, axis=0)
    q = np.take(np.asarray(quads.quads, dtype=np.int64), faces, axis=0)
    a, b = e_in[:, 0], e_in[:, 1]
    p = np.argmax(q == a[:, None], axis=1)
    at = np.arange(0, 4 * len(faces), 4)
    qf = q.ravel()
    n1 = qf[at + (p + 1) % 4]
    n2 = qf[at + (p + 3) % 4]
    side = np.where(n1 == b, n2, n1)  # the vertex a's side edge leads to
    flip = (side == e_out[:, 1]) & (side != e_out[:, 0]) & (a != b)
    x = np.zeros(start[-1], dtype=np.int64)
    x[face_inst + 1] = flip
    cs = np.cumsum(x)
    o = (cs - cs[start[inst_belt]]) % 2
    L = np.where(o == 0, ne[:, 0], ne[:, 1])
    R = np.where(o == 0, ne[:, 1], ne[:, 0])
    return inst_belt, inst_station, L, R, start, ks


def _group_sort(key: np.ndarray) -> np.ndarray:
    """A permutation sorting the non-negative int64 ``key`` (ties in row order): the key and the
    row packed into one int64 and sorted by value when they fit, faster than ``argsort``; keys
    made of long ascending runs (belts along vertex numbering) by a stable argsort, whose merge
    sort takes runs whole (synth 100k side edges ~10 -> ~4 ms)."""
    n = len(key)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    if 4 * np.count_nonzero(key[1:] < key[:-1]) < n:
        return np.argsort(key, kind="stable")
    bits = max(int(n - 1).bit_length(), 1)
    if int(key.max()) < 1 << (62 - bits):
        return np.sort((key << bits) | np.arange(n)) & ((1 << bits) - 1)
    return np.argsort(key)


def _group_pairs(keys: np.ndarray, vals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs of ``vals`` sharing a key that occurs exactly twice; ``keys`` sorted."""
    if len(keys) == 0:
        e = np.zeros(0, dtype=np.int64)
        return e, e
    first = np.r_[True, keys[1:] != keys[:-1]]
    grp = np.cumsum(first) - 1
    cnt = np.bincount(grp)
    i = np.nonzero(first & (cnt[grp] == 2))[0]
    return vals[i], vals[i + 1]


class _Loops:
    """Node loops: ``ring_v[off[l]:off[l+1]]`` are the vertices of loop ``l`` in cyclic order and
    ``ring_e`` the node edge (unique-edge id) from each vertex to the next."""

    def __init__(self, off, ring_v, ring_e, edge_loop, edge_pos):
        self.off = off
        self.ring_v = ring_v
        self.ring_e = ring_e
        self.edge_loop = edge_loop
        self.edge_pos = edge_pos

    @property
    def n(self) -> np.ndarray:
        return np.diff(self.off)


def _node_loops(L, R, inst_station, ks_inst, n_points):
    """Unique node edges (``E``: each instance's edge, -1 for none; ``by_e``: the instances
    ordered by edge, in order within one) and the loops they close into."""
    K = len(L)
    nd = L != R
    lo = np.minimum(L, R)
    hi = np.maximum(L, R)
    key = lo * n_points + hi
    E = np.full(K, -1, dtype=np.int64)
    # unique edges by one stable sort, which also lists each edge's instances in order
    nd_inst = np.nonzero(nd)[0]
    kk = key[nd_inst]
    by_e = nd_inst[_group_sort(kk)]
    sk = key[by_e]
    new_e = np.ones(len(sk), dtype=bool)
    new_e[1:] = sk[1:] != sk[:-1]
    uniq = sk[new_e]
    E[by_e] = np.cumsum(new_e) - 1
    U = len(uniq)
    elo = uniq // n_points
    ehi = uniq % n_points

    # Slots (edge, end vertex) with the side edges leaving that vertex along the belt. Two slots
    # are partners when the side edge v -> w leaving them is the same and no third slot leaves
    # by it. A directed side edge comes only from the faces with that undirected edge, so the
    # faces' side edges are grouped once by their undirected edge (half the rows of grouping
    # directed edges); a group of two faces pairs directly, larger (non-manifold) groups take
    # the general path.
    t = np.nonzero(inst_station < ks_inst)[0]  # the instance entering each face
    side_v = np.concatenate([L[t], R[t]])
    side_w = np.concatenate([L[t + 1], R[t + 1]])
    t = np.concatenate([t, t])
    real = side_v != side_w
    t, side_v, side_w = t[real], side_v[real], side_w[real]
    # slot of the row leaving v (from edge t) and of the row leaving w (from edge t + 1);
    # -1 where that edge is no node edge (no row)
    e_v, e_w = E[t], E[t + 1]
    slot_v = np.where(e_v >= 0, 2 * e_v + (side_v == ehi[e_v]), -1)
    slot_w = np.where(e_w >= 0, 2 * e_w + (side_w == ehi[e_w]), -1)
    fwd = side_v < side_w
    s_lo = np.where(fwd, slot_v, slot_w)  # the row leaving the lower vertex
    s_hi = np.where(fwd, slot_w, slot_v)
    ukey = np.minimum(side_v, side_w) * n_points + np.maximum(side_v, side_w)
    gs = _group_sort(ukey)
    ukey, s_lo, s_hi = ukey[gs], s_lo[gs], s_hi[gs]
    m = len(ukey)
    head = np.ones(m, dtype=bool)
    head[1:] = ukey[1:] != ukey[:-1]
    gstart = np.nonzero(head)[0]
    gsize = np.diff(np.r_[gstart, m])
    i = gstart[gsize == 2]
    pair_l = []
    for sl in (s_lo, s_hi):
        a, b = sl[i], sl[i + 1]
        two = (a >= 0) & (b >= 0) & (a != b)
        pair_l.append((np.minimum(a, b)[two], np.maximum(a, b)[two]))
    if (gsize > 2).any():
        big = np.repeat(gsize > 2, gsize)
        gk, bl, bh = 2 * ukey[big], s_lo[big], s_hi[big]
        hl, hh = bl >= 0, bh >= 0
        rows = unique_rows((np.r_[gk[hl], gk[hh] + 1], np.r_[bl[hl], bh[hh]]))
        pair_l.append(_group_pairs(*rows))
    s1 = np.concatenate([p[0] for p in pair_l])
    s2 = np.concatenate([p[1] for p in pair_l])
    keep = (s1 // 2) != (s2 // 2)
    s1, s2 = s1[keep], s2[keep]
    # A slot is good when all its pairs are with one partner: scatter one partner per slot,
    # then any pair that disagrees with it spoils the slot.
    x, y = np.concatenate([s1, s2]), np.concatenate([s2, s1])
    partner = np.full(2 * U, -1, dtype=np.int64)
    partner[x] = y
    good = np.zeros(2 * U, dtype=bool)
    good[x] = True
    good[x[partner[x] != y]] = False
    elig = good[0::2] & good[1::2]
    p0 = partner[0::2] // 2
    p1 = partner[1::2] // 2
    ok = elig.copy()
    ok[elig] &= elig[p0[elig]] & elig[p1[elig]]
    src = np.nonzero(ok)[0]
    # each eligible edge's row holds its two partners: the CSR built directly, no sort
    indptr = np.zeros(U + 1, dtype=np.int64)
    indptr[src + 1] = 2
    np.cumsum(indptr, out=indptr)
    nbrs = np.stack([p0[src], p1[src]], axis=1).reshape(-1)
    g = csr_matrix((np.ones(len(nbrs)), nbrs, indptr), shape=(U, U))
    _, comp = connected_components(g, directed=False)
    bad_comp = np.bincount(
        comp, weights=(~ok).astype(np.float64), minlength=comp.max() + 1 if U else 0
    )
    size = np.bincount(comp) if U else np.zeros(0, np.int64)
    in_loop = ok & (bad_comp[comp] == 0) & (size[comp] >= 3)

    # Order each loop by walking it, all loops at once (steps = longest loop).
    members = np.nonzero(in_loop)[0]
    mcomp = comp[members]
    order = np.argsort(mcomp, kind="stable")
    members = members[order]
    mcomp = mcomp[order]
    first = np.r_[True, mcomp[1:] != mcomp[:-1]] if len(members) else np.zeros(0, bool)
    starts = members[first]  # smallest edge id of each loop (members sorted within comp)
    nloop = len(starts)
    lens = np.diff(np.r_[np.nonzero(first)[0], len(members)])
    off = np.zeros(nloop + 1, dtype=np.int64)
    np.cumsum(lens, out=off[1:])
    ring_v = np.full(off[-1], -1, dtype=np.int64)
    ring_e = np.full(off[-1], -1, dtype=np.int64)
    cur_e = starts.copy()
    cur_v = ehi[cur_e]
    ring_v[off[:-1]] = elo[cur_e]
    ring_e[off[:-1]] = cur_e
    for i in range(1, int(lens.max()) if nloop else 0):
        act = np.nonzero(lens > i)[0]
        ce, cv = cur_e[act], cur_v[act]
        sl = 2 * ce + (cv == ehi[ce])
        ps = partner[sl]
        nxt = ps // 2
        nv = np.where(ps % 2 == 0, ehi[nxt], elo[nxt])
        ring_v[off[act] + i] = cv
        ring_e[off[act] + i] = nxt
        cur_e[act] = nxt
        cur_v[act] = nv
    # A loop must close on its start and visit each vertex once.
    loop_of = np.repeat(np.arange(nloop), lens)
    closed = np.ones(nloop, dtype=bool)
    if nloop:
        closed &= cur_v == ring_v[off[:-1]]
        # no vertex twice in one loop (the distinct count is the length): sorted keys of
        # (loop, vertex) with no two equal neighbours
        lv = np.sort(loop_of * (n_points + 1) + (ring_v + 1))
        twice = lv[1:][lv[1:] == lv[:-1]] // (n_points + 1)
        closed[twice] = False
        closed &= np.bincount(loop_of, weights=(ring_e < 0), minlength=nloop) == 0
    if not closed.all():
        keep_l = closed[loop_of]
        ring_v, ring_e, loop_of = ring_v[keep_l], ring_e[keep_l], loop_of[keep_l]
        lens = lens[closed]
        off = np.zeros(len(lens) + 1, dtype=np.int64)
        np.cumsum(lens, out=off[1:])
        loop_of = np.repeat(np.arange(len(lens)), lens)
    edge_loop = np.full(U, -1, dtype=np.int64)
    edge_pos = np.full(U, -1, dtype=np.int64)
    edge_loop[ring_e] = loop_of
    edge_pos[ring_e] = np.arange(len(ring_e)) - off[loop_of]
    return E, by_e, _Loops(off, ring_v, ring_e, edge_loop, edge_pos)


def _link_loops(loops: _Loops, E, L, inst_belt, inst_station):
    """Loop-to-loop links through belts: ``(l1, l2, sigma, tau, gap)`` rows, ``l1 < l2``.

    Vertex position ``j`` of loop ``l1`` is position ``(sigma * j + tau) % n`` of loop ``l2``.
    """
    member = E >= 0
    member[member] = loops.edge_loop[E[member]] >= 0
    t = np.nonzero(member)[0]
    empty = np.zeros((0, 5), dtype=np.int64)
    if len(t) < 2:
        return empty
    e = E[t]
    lp = loops.edge_loop[e]
    pos = loops.edge_pos[e]
    n = loops.n[lp]
    fwd = L[t] == loops.ring_v[loops.off[lp] + pos]
    posL = np.where(fwd, pos, (pos + 1) % n)
    a = np.arange(len(t) - 1)
    b = a + 1
    same = (inst_belt[t[a]] == inst_belt[t[b]]) & (lp[a] != lp[b]) & (n[a] == n[b])
    a, b = a[same], b[same]
    if len(a) == 0:  # loops that no belt runs between (degenerate or lone cross-sections)
        return empty
    nn = n[a]
    sig = np.where(fwd[a] == fwd[b], 1, -1)
    tau = (posL[b] - sig * posL[a]) % nn
    gap = inst_station[t[b]] - inst_station[t[a]]
    l1, l2 = lp[a], lp[b]
    swap = l1 > l2
    l1, l2 = np.where(swap, l2, l1), np.where(swap, l1, l2)
    tau = np.where(swap & (sig == 1), (-tau) % nn, tau)
    cols, votes = unique_rows((l1, l2, sig, tau, gap), return_counts=True)
    rows = np.stack(cols, axis=1)
    # The most voted transform per loop pair.
    order = np.lexsort((-votes, rows[:, 1], rows[:, 0]))
    rows = rows[order]
    first = np.r_[True, (rows[1:, :2] != rows[:-1, :2]).any(axis=1)]
    return rows[first]


# ---------------------------------------------------------------------------------------------
# The phase
# ---------------------------------------------------------------------------------------------


def _empty(nb: int, diags=(), stats=None) -> Pillars:
    return Pillars(
        pillars=(),
        belt_pillar=np.full(nb, -1, dtype=np.int64),
        stats=stats or {"pillars": 0.0},
        diagnostics=tuple(diags),
    )


def find_pillars(quads: QuadMesh, belts: Belts, params: PillarParams | None = None) -> Pillars:
    """Merge the belts ringing each bundle into pillars (§3.2 (3)).

    Parameters
    ----------
    quads : QuadMesh
        The preprocessed mesh the belts index.
    belts : Belts
        Its belts.
    params : PillarParams, optional

    Returns
    -------
    Pillars
        One :class:`~hairrig_usd.types.Pillar` per near-circular region of each bundle, with its
        node-face centres and radii per station (interpolated where stations are missing), in the
        strip order of its first belt; ``belt_pillar`` maps every belt to its pillar or -1.
    """
    params = params or PillarParams()
    nb = len(belts.belts)
    if not params.enabled or nb == 0:
        return _empty(nb)
    pts = np.asarray(quads.points, dtype=np.float64)
    inst_belt, inst_station, L, R, _start, ks = _rails(quads, belts)
    ks_inst = ks[inst_belt]
    E, by_e, loops = _node_loops(L, R, inst_station, ks_inst, len(pts))
    nloop = len(loops.n)
    if nloop == 0:
        return _empty(nb, stats={"pillars": 0.0, "loops": 0.0})
    diags: list[Diagnostic] = []

    comp, station, order, sig, tau = _bundles(loops, E, L, inst_belt, inst_station, diags)
    jobs, ends, n_interp, n_fail = _bundle_jobs(
        pts, quads, loops, comp, order, station, sig, tau, params
    )
    results = _node_faces(jobs, pts)
    npil = len(results)
    if npil == 0:
        return _empty(nb, diags, {"pillars": 0.0, "loops": float(nloop)})

    # Belts vote for the pillar holding most of their node edges (instances of each edge).
    e_start = np.searchsorted(E[by_e], np.arange(len(loops.edge_loop) + 1))
    belt_pillar, mb_l, cut_l, flip_l = _votes(results, by_e, e_start, inst_belt, inst_station, nb)

    pillars: list[Pillar] = []
    remap = np.full(npil, -1, dtype=np.int64)
    flipped: list[bool] = []
    for pi, (c, r, _, _) in enumerate(results):
        if cut_l[pi] == cut_l[pi + 1]:
            continue
        flip = flip_l[pi]  # the first belt runs against the bundle's station order
        if flip:
            c, r = c[::-1], r[::-1]
        remap[pi] = len(pillars)
        flipped.append(flip)
        pillars.append(Pillar(belts=tuple(mb_l[cut_l[pi] : cut_l[pi + 1]]), centers=c, radii=r))
    belt_pillar = np.where(belt_pillar >= 0, remap[np.maximum(belt_pillar, 0)], -1)
    ends = [(v, c, r, [int(remap[i]) for i in m if remap[i] >= 0], k) for v, c, r, m, k in ends]
    before = belt_pillar
    belt_pillar, n_cap = _absorb_caps(quads, belts, belt_pillar, pillars, ends)
    if n_cap:
        pillars = _close_capped_ends(quads, belts, before, belt_pillar, pillars, ends, flipped)
    stubby = sum(
        float(np.linalg.norm(np.diff(p.centers, axis=0), axis=1).sum()) < float(p.radii.max())
        for p in pillars
    )
    if stubby:
        # A dome (a scalp cap, a hair ball) is a closed tube too, but not an elongated bundle.
        diags.append(
            Diagnostic(
                "pillar-stubby",
                "pillars shorter than they are wide (a dome or a ball rather than a bundle)",
                severity="info",
                count=int(stubby),
            )
        )
    if n_fail:
        diags.append(
            Diagnostic(
                "pillar-cdt-failed",
                "cross-sections that could not be triangulated were kept whole",
                count=n_fail,
            )
        )
    stats = {
        "pillars": float(len(pillars)),
        "loops": float(nloop),
        "pillar_belts": float((belt_pillar >= 0).sum()),
        "interpolated_stations": float(n_interp),
        "cap_belts": float(n_cap),
    }
    return Pillars(
        pillars=tuple(pillars),
        belt_pillar=belt_pillar.astype(np.int64),
        stats=stats,
        diagnostics=tuple(diags),
    )


def _bundles(
    loops: _Loops,
    E: np.ndarray,
    L: np.ndarray,
    inst_belt: np.ndarray,
    inst_station: np.ndarray,
    diags: list[Diagnostic],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Bundles: node loops chained through belts (junctions of more than two left out, cycles
    broken). Each loop's bundle ``comp``, its ``station`` from the bundle's lowest-numbered end
    loop, the loops in (bundle, station) ``order``, and the rotation and reflection (``sig``,
    ``tau``) that put each loop's ring in its bundle's canonical vertex order."""
    nloop = len(loops.n)
    links = _link_loops(loops, E, L, inst_belt, inst_station)
    deg = np.bincount(links[:, :2].ravel(), minlength=nloop)
    junction = deg > 2
    if junction.any():
        diags.append(
            Diagnostic(
                "pillar-junction",
                "node loops joining more than two others were left out of pillars",
                severity="info",
                count=int(junction.sum()),
            )
        )
        links = links[~(junction[links[:, 0]] | junction[links[:, 1]])]
    links = _break_cycles(links, nloop)
    deg = np.bincount(links[:, :2].ravel(), minlength=nloop)
    g = coo_matrix((links[:, 4].astype(np.float64), (links[:, 0], links[:, 1])), shape=(nloop,) * 2)
    ncomp, comp = connected_components(g, directed=False)
    # Start each bundle at its lowest-numbered end loop.
    cand = np.nonzero(deg <= 1)[0]
    first_end = np.full(ncomp, -1, dtype=np.int64)
    first_end[comp[cand[::-1]]] = cand[::-1]
    dist, pred, _ = dijkstra(
        g, directed=False, indices=first_end, return_predecessors=True, min_only=True
    )
    station = np.rint(dist).astype(np.int64)

    # Canonical vertex order of every loop: compose link transforms from the bundle's start.
    nl = loops.n
    order = np.lexsort((station, comp))
    sig, tau = _compose_links(links, pred, nl)
    return comp, station, order, sig, tau


def _bundle_jobs(
    pts: np.ndarray,
    quads: QuadMesh,
    loops: _Loops,
    comp: np.ndarray,
    order: np.ndarray,
    station: np.ndarray,
    sig: np.ndarray,
    tau: np.ndarray,
    params: PillarParams,
) -> tuple[list, list, int, int]:
    """One job per near-circular region of each bundle of two or more loops: (stations, region
    edges (S, k), cone tips, vertex ids (S, m)); the bundles' open ends (no tip) for end caps:
    (ring vertices, centre, reach, job indices, which end); the stations interpolated, and the
    cross-sections that could not be partitioned."""
    nl = loops.n
    Qall = np.asarray(quads.quads, dtype=np.int64)
    comp_order = comp[order]
    cuts = np.r_[0, np.nonzero(np.diff(comp_order))[0] + 1, len(order)]
    long_b = np.nonzero(np.diff(cuts) > 1)[0]  # bundles of two or more loops
    end_k = np.r_[cuts[long_b], cuts[long_b + 1] - 1]  # end loops (positions in order)
    inner_k = np.r_[cuts[long_b] + 1, cuts[long_b + 1] - 2]
    near_end = np.unique(order[np.r_[end_k, inner_k]])
    loop_area, loop_centre, loop_rmax = _loop_shapes(pts, loops.ring_v, loops.off, near_end)
    # Canonical rings of all loops at once, in bundle order: loop order[k] is rows
    # cstart[k]:cstart[k + 1] (edge j joins vertex j and j + 1).
    nn = nl[order]
    cstart = np.zeros(len(order) + 1, dtype=np.int64)
    np.cumsum(nn, out=cstart[1:])
    nrep = np.repeat(nn, nn)
    jj = np.arange(cstart[-1]) - np.repeat(cstart[:-1], nn)
    srep = np.repeat(sig[order], nn)
    ringpos = (srep * jj + np.repeat(tau[order], nn)) % nrep
    orep = np.repeat(loops.off[order], nn)
    cverts = loops.ring_v[orep + ringpos]
    cedges = loops.ring_e[orep + np.where(srep == 1, ringpos, (ringpos - 1) % nrep)]
    # Cone tips of both ends of every bundle of two or more loops, all tested at once.
    tips = _cone_tips(cverts, cstart, end_k, inner_k, Qall, len(pts))
    tip_of = {}
    for i, b in enumerate(long_b.tolist()):
        tip_of[b] = [tips[i], tips[i + len(long_b)]]
    # One job per region: (stations, region edges (S, k), tips, vertex ids (S, m)).
    jobs: list[tuple[np.ndarray, np.ndarray, list, np.ndarray]] = []
    # Open bundle ends (no tip), for end caps: ring vertices, centre, radius, job indices.
    ends: list[tuple[np.ndarray, np.ndarray, float, list[int]]] = []
    n_interp = 0
    n_fail = 0
    # The largest loop of every bundle of more than three vertices a loop, projected on its
    # plane for the partition, all at once.
    split: list[int] = []
    rings: list[np.ndarray] = []
    for ci in long_b.tolist():
        a, b = int(cuts[ci]), int(cuts[ci + 1])
        n = int(nn[a])
        if n > 3:
            rep = int(np.argmax(loop_area[order[a:b]]))
            split.append(ci)
            rings.append(cverts[cstart[a] + rep * n : cstart[a] + (rep + 1) * n])
    plane_of = dict(zip(split, _planes_2d(rings, pts), strict=True))
    for ci in long_b.tolist():  # one pass per bundle (a lone loop has no tip: not a bundle)
        a, b = int(cuts[ci]), int(cuts[ci + 1])
        lps = order[a:b]
        n = int(nn[a])
        st = station[lps]
        j = np.arange(n)
        verts = cverts[cstart[a] : cstart[b]].reshape(b - a, n)
        edges = cedges[cstart[a] : cstart[b]].reshape(b - a, n)
        tip = tip_of[ci]
        regions = [j]
        if n > 3:
            try:
                flat = plane_of[ci]
                if flat is None:
                    rep = int(np.argmax(loop_area[lps]))
                    flat = _plane_2d(pts[verts[rep]])
                regions = partition_loop(
                    flat,
                    min_roundness=params.min_roundness,
                    merge_ratio=params.merge_ratio,
                    engine=params.engine,
                )
            except ValueError:
                n_fail += 1
        n_interp += int(st[-1] - st[0]) + 1 - len(st)
        first_job = len(jobs)
        for reg in regions:
            if len(reg) == n:  # the whole loop (most bundles): every edge
                jobs.append((st, edges, tip, verts))
                continue
            inreg = np.zeros(n, dtype=bool)
            inreg[reg] = True
            redges = np.nonzero(inreg & np.roll(inreg, -1))[0]
            if len(redges):
                jobs.append((st, edges[:, redges], tip, verts[:, reg]))
        mine = list(range(first_job, len(jobs)))
        if mine:
            for k, end, nxt in ((0, 0, 1), (1, len(lps) - 1, len(lps) - 2)):
                if tip[k] is None:
                    lp = lps[end]
                    # A cap may reach a ring radius out, or a station beyond the end (a cone).
                    step = (
                        float(np.linalg.norm(loop_centre[lp] - loop_centre[lps[nxt]]))
                        if len(lps) > 1
                        else 0.0
                    )
                    reach = 1.25 * float(loop_rmax[lp]) + 1.5 * step
                    ends.append((verts[end], loop_centre[lp], reach, mine, k))
    return jobs, ends, n_interp, n_fail


def _node_faces(jobs: list, pts: np.ndarray) -> list:
    """Each job's node-face centres and radii per station (missing stations interpolated, a
    cone's tip added as a radius-0 end), with its region edges and stations."""
    centres, radii = _batched_centroids([jb[3] for jb in jobs], pts) if jobs else ([], [])
    results: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
    for (st, redges, tip, _), c, r in zip(jobs, centres, radii, strict=True):
        rel = st - st[0]
        if rel[-1] + 1 != len(st):  # missing stations: interpolate their node faces
            full = np.arange(rel[-1] + 1)
            c = np.stack([np.interp(full, rel, c[:, d]) for d in range(3)], axis=1)
            r = np.interp(full, rel, r)
        if tip[0] is not None:
            c = np.vstack([pts[tip[0]][None], c])
            r = np.r_[0.0, r]
        if tip[1] is not None:
            c = np.vstack([c, pts[tip[1]][None]])
            r = np.r_[r, 0.0]
        results.append((c, r, redges, st))
    return results


def _votes(
    results: list,
    by_e: np.ndarray,
    e_start: np.ndarray,
    inst_belt: np.ndarray,
    inst_station: np.ndarray,
    nb: int,
) -> tuple[np.ndarray, list[int], list[int], list[bool]]:
    """Each belt joins the pillar holding most of its node edges. Returns every belt's pillar
    (-1: none), the pillars' members (most voted first, ties by belt) as a flat list cut by
    ``cut`` and whether each pillar's first belt runs against its bundle's station order."""
    npil = len(results)
    # every instance of every pillar's edges, pillar by pillar, in one gather
    es_all = np.concatenate([es.ravel() for _, _, es, _ in results])
    es_pil = np.repeat(np.arange(npil), [es.size for _, _, es, _ in results])
    es_st = np.concatenate([np.repeat(st, es.shape[1]) for _, _, es, st in results])
    inst, rep_e = _gather(by_e, e_start, es_all)
    vp = es_pil[rep_e]
    vb = inst_belt[inst]
    vs = es_st[rep_e]
    vi = inst_station[inst]
    # Count votes per (belt, pillar); each belt takes its most voted pillar.
    vkey = vb * npil + vp
    if nb * npil <= 4 * len(vkey) + 1_000_000:  # a dense count: no sort
        nvotes = np.bincount(vkey, minlength=nb * npil)
        pairs = np.nonzero(nvotes)[0]
        nvotes = nvotes[pairs]
    else:
        pairs, nvotes = np.unique(vkey, return_counts=True)
    pb, pp = pairs // npil, pairs % npil
    best = np.lexsort((-nvotes, pb))
    pb, pp, nvotes = pb[best], pp[best], nvotes[best]
    top = np.r_[True, pb[1:] != pb[:-1]]
    belt_pillar = np.full(nb, -1, dtype=np.int64)
    belt_pillar[pb[top]] = pp[top]
    belt_votes = np.zeros(nb, dtype=np.int64)
    belt_votes[pb[top]] = nvotes[top]

    # Members of each pillar, most voted first (ties by belt); the first one's lowest and
    # highest station votes tell whether it runs against the bundle's station order.
    mb = np.nonzero(belt_pillar >= 0)[0]
    mb = mb[np.lexsort((mb, -belt_votes[mb], belt_pillar[mb]))]
    mcut = np.searchsorted(belt_pillar[mb], np.arange(npil + 1))
    lead = np.full(npil, -1, dtype=np.int64)
    has_m = mcut[1:] > mcut[:-1]
    lead[has_m] = mb[mcut[:-1][has_m]]
    sel = np.nonzero(vb == lead[vp])[0]
    lo_v = sel[np.lexsort((sel, vs[sel], vp[sel]))]
    hi_v = sel[np.lexsort((sel, -vs[sel], vp[sel]))]
    gcut = np.searchsorted(vp[lo_v], np.arange(npil))
    gcut = np.minimum(gcut, max(len(sel) - 1, 0))
    flip_p = np.zeros(npil, dtype=bool)
    if len(sel):
        flip_p = vi[hi_v[gcut]] < vi[lo_v[gcut]]
    mb_l = mb.tolist()
    cut_l = mcut.tolist()
    flip_l = (flip_p & has_m).tolist()
    return belt_pillar, mb_l, cut_l, flip_l


def _gather(by_e: np.ndarray, e_start: np.ndarray, ee: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All instances of the edges ``ee`` and, for each, its position in ``ee``."""
    cnt = e_start[ee + 1] - e_start[ee]
    rep = np.repeat(np.arange(len(ee)), cnt)
    within = np.arange(len(rep)) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    return by_e[e_start[ee][rep] + within], rep


def _compose_links(links: np.ndarray, pred: np.ndarray, nl: np.ndarray):
    """``(sigma, tau)`` of every loop: its link transform composed along its predecessors from
    the bundle's start (``sigma = 1, tau = 0`` there), by pointer doubling over all loops at once.

    The transforms are affine maps ``j -> sigma j + tau`` modulo the loop size, so composing
    them in any grouping gives the same integers as one step per loop.
    """
    nloop = len(nl)
    par = np.where(pred >= 0, pred, -1).astype(np.int64)
    sig = np.ones(nloop, dtype=np.int64)
    tau = np.zeros(nloop, dtype=np.int64)
    has = np.nonzero(par >= 0)[0]
    if len(has) == 0:
        return sig, tau
    lk = links[:, 0] * nloop + links[:, 1]
    srt = np.argsort(lk, kind="stable") if (np.diff(lk) <= 0).any() else None
    if srt is not None:
        lk = lk[srt]
    a, b = np.minimum(has, par[has]), np.maximum(has, par[has])
    row = np.searchsorted(lk, a * nloop + b)
    if srt is not None:
        row = srt[row]
    s_, t_ = links[row, 2], links[row, 3]
    # the link is stored from its lower loop; read from the higher one a shift runs backwards
    t_ = np.where((par[has] > has) & (s_ == 1), -t_, t_)
    sig[has] = s_
    tau[has] = t_ % nl[has]
    # f_l = (sig_l, tau_l) o f_par(l); doubling halves every chain's remaining length per step
    while True:
        act = np.nonzero(par >= 0)[0]
        if len(act) == 0:
            return sig, tau
        p = par[act]
        tau[act] = (sig[act] * tau[p] + tau[act]) % nl[act]
        sig[act] = sig[act] * sig[p]
        par[act] = par[p]


def _break_cycles(links: np.ndarray, nloop: int) -> np.ndarray:
    """Drop one link of every ring of loops (a tube closed on itself) so bundles are paths."""
    if len(links) == 0:
        return links
    ncomp, comp = components(links[:, 0], links[:, 1], nloop)
    deg = np.bincount(links[:, :2].ravel(), minlength=nloop)
    has_end = np.zeros(ncomp, dtype=bool)
    has_end[comp[deg <= 1]] = True
    lc = comp[links[:, 0]]
    cyc = ~has_end[lc]
    if not cyc.any():
        return links
    idx = np.nonzero(cyc)[0]
    first = idx[np.unique(lc[idx], return_index=True)[1]]
    keep = np.ones(len(links), dtype=bool)
    keep[first] = False
    return links[keep]


def _cone_tips(cverts, cstart, end_k, inner_k, Q, nv) -> list[int | None]:
    """The apex of a cone of faces closing each bundle end, or None: ring ``end_k[i]`` (rows
    ``cstart[k]:cstart[k + 1]`` of ``cverts``) with ``inner_k[i]`` the next loop inwards.

    The faces beyond the end ring (touching it, but not the tube's faces between the ring and
    the next loop) must touch every ring vertex and have exactly one vertex off the ring: a fan
    into one vertex, whether its triangles are trapezoids of the belts or were paired into quads
    of their own. All ends are tested at once, each against its own ring and inner loop.
    """
    nr = len(end_k)
    if nr == 0:
        return []

    def rows(ks):  # the vertices of loops ks, their end's index, the loops' sizes
        cnt = cstart[ks + 1] - cstart[ks]
        first = np.repeat(cstart[ks] - (np.cumsum(cnt) - cnt), cnt)
        return cverts[first + np.arange(int(cnt.sum()))], np.repeat(np.arange(nr), cnt), cnt

    rv, rid, rlen = rows(end_k)
    iv, iid, _ = rows(inner_k)
    # (ring, quad) pairs: every quad with a corner on a ring, once per such corner (harmless)
    touch = np.zeros(nv, dtype=bool)
    touch[rv] = True
    tq = np.take(touch, Q)  # by columns: any(axis=1) over (q, 4) is slow
    cq = np.nonzero(tq[:, 0] | tq[:, 1] | tq[:, 2] | tq[:, 3])[0]
    corner = Q[cq].ravel()
    vo = np.argsort(rv, kind="stable")
    vs = rv[vo]
    lo = np.searchsorted(vs, corner, "left")
    cnt = np.searchsorted(vs, corner, "right") - lo
    total = int(cnt.sum())
    within = np.arange(total) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    pr = rid[vo[np.repeat(lo, cnt) + within]]
    V = Q[np.repeat(np.repeat(cq, 4), cnt)]  # (pairs, 4)
    # corner states as the ring sees them: 1 on the ring, 2 on the inner loop, 0 beyond
    keys = pr[:, None] * nv + V
    rk = np.sort(rid * nv + rv)
    ik = np.sort(iid * nv + iv)

    def member(sorted_keys, k):
        pos = np.minimum(np.searchsorted(sorted_keys, k), len(sorted_keys) - 1)
        return sorted_keys[pos] == k

    on_ring = member(rk, keys)
    on_inner = member(ik, keys) & ~on_ring
    beyond = (~on_ring & ~on_inner).any(axis=1)
    pr, V, on_ring = pr[beyond], V[beyond], on_ring[beyond]
    has = np.bincount(pr, minlength=nr) > 0
    rep = np.repeat(pr, 4)
    off_r, off_v = unique_rows((rep[~on_ring.ravel()], V.ravel()[~on_ring.ravel()]))
    in_r = unique_rows((rep[on_ring.ravel()], V.ravel()[on_ring.ravel()]))[0]
    n_off = np.bincount(off_r, minlength=nr)
    apex = np.full(nr, -1, dtype=np.int64)
    apex[off_r] = off_v
    ok = has & (n_off == 1) & (np.bincount(in_r, minlength=nr) == rlen)
    return [int(x) if k else None for x, k in zip(apex.tolist(), ok.tolist(), strict=True)]


def _close_capped_ends(quads, belts, before, after, pillars, ends, flipped) -> list[Pillar]:
    """Pillars with their new cap belts; a cap closing into one vertex (a cone of faces the
    belt phase did not link, e.g. paired fan triangles) adds that vertex as a last node face."""
    Q = np.asarray(quads.quads, dtype=np.int64)
    pts = np.asarray(quads.points, dtype=np.float64)
    out = list(pillars)
    new = np.nonzero((before < 0) & (after >= 0))[0]
    for ring, centre, _, cands, k in ends:
        for pi in cands:
            mine = [b for b in new.tolist() if after[b] == pi]
            if not mine:
                continue
            vv = np.unique(Q[np.concatenate([belts.belts[b].faces for b in mine])].ravel())
            extra = np.setdiff1d(vv, ring)
            p = out[pi]
            c, r = p.centers, p.radii
            at_start = (k == 0) != flipped[pi]
            if len(extra) == 1 and len(c) >= 2:
                t = pts[extra[0]]
                inward = c[1] - c[0] if at_start else c[-2] - c[-1]
                # Only a vertex beyond the end face (away from the tube) is a tip.
                if np.dot(t - centre, inward) < 0:
                    c = np.vstack([t[None], c]) if at_start else np.vstack([c, t[None]])
                    r = np.r_[0.0, r] if at_start else np.r_[r, 0.0]
            out[pi] = Pillar(belts=(*p.belts, *mine), centers=c, radii=r)
    return out


def _absorb_caps(quads, belts, belt_pillar, pillars, ends, passes: int = 4):
    """Small unassigned belts lying on an open pillar end (an end cap) join that pillar.

    A belt qualifies when it touches one end ring in two or more vertices, its other vertices
    belong to no pillar, and all its vertices lie within the end's reach of its centre (1.25 ring
    radii plus 1.5 station steps, so a card leaving the tube end is not swallowed). Caps of
    several rings are taken ring by ring. Returns the new ``belt_pillar`` and the number of belts
    absorbed.
    """
    belt_pillar = belt_pillar.copy()
    if not ends or not pillars:
        return belt_pillar, 0
    Q = np.asarray(quads.quads, dtype=np.int64)
    pts = np.asarray(quads.points, dtype=np.float64)
    nv = len(pts)
    end_of = np.full(nv, -1, dtype=np.int64)
    for k, e in enumerate(ends):
        end_of[e[0]] = k
    centre = np.array([e[1] for e in ends])
    radius = np.array([e[2] for e in ends])
    face_belt = np.asarray(belts.face_belt, dtype=np.int64)
    absorbed = 0
    for _ in range(passes):
        free = belt_pillar[face_belt] < 0
        used = np.zeros(nv, dtype=bool)
        used[Q[~free].ravel()] = True
        # Only belts touching an end ring can qualify: look at their faces alone.
        near = np.zeros(len(belts.belts), dtype=bool)
        ring = np.take(end_of, Q) >= 0  # any corner on a ring, by columns (any(axis=1) is slow)
        near[face_belt[free & (ring[:, 0] | ring[:, 1] | ring[:, 2] | ring[:, 3])]] = True
        fa = np.nonzero(free & near[face_belt])[0]
        if len(fa) == 0:
            break
        fb = face_belt[fa]
        V = Q[fa]  # (F, 4)
        ev = end_of[V]
        nbig = len(ends)
        on_ring = ev >= 0
        blocked = (used[V] & ~on_ring).any(axis=1)
        emax = np.where(on_ring, ev, -1).max(axis=1)
        emin = np.where(on_ring, ev, nbig).min(axis=1)
        nb = len(belts.belts)
        bad = np.zeros(nb, dtype=bool)
        np.logical_or.at(bad, fb, blocked)
        bmax = np.full(nb, -1, dtype=np.int64)
        np.maximum.at(bmax, fb, emax)
        bmin = np.full(nb, nbig, dtype=np.int64)
        np.minimum.at(bmin, fb, emin)
        bad |= (bmax < 0) | (bmin != bmax)
        # Ring vertices touched: at least two distinct per belt.
        flat_on = on_ring.ravel()
        rv = unique_rows((np.repeat(fb, 4)[flat_on], V.ravel()[flat_on]))[0]
        touch = np.bincount(rv, minlength=nb) if len(rv) else np.zeros(nb, np.int64)
        bad |= touch < 2
        eb = np.maximum(bmax, 0)
        dist = np.linalg.norm(pts[V] - centre[eb[fb]][:, None, :], axis=2).max(axis=1)
        far = dist > radius[eb[fb]]
        np.logical_or.at(bad, fb, far)
        take = np.nonzero(~bad & (belt_pillar < 0))[0]
        if len(take) == 0:
            break
        for b in take.tolist():  # a few cap belts
            e = int(bmax[b])
            cands = ends[e][3]
            if not cands:
                continue
            mid = pts[Q[belts.belts[b].faces].ravel()].mean(axis=0)
            belt_pillar[b] = min(
                cands, key=lambda i: float(np.linalg.norm(pillars[i].centers - mid, axis=1).min())
            )
            absorbed += 1
            # Its vertices now extend that end's ring, so caps of several rings come in next.
            vv = Q[belts.belts[b].faces].ravel()
            end_of[vv[end_of[vv] < 0]] = e
    return belt_pillar, absorbed
