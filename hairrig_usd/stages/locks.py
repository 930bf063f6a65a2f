"""Locks: the pieces of hair a rigger sees, each with one centre line from the scalp to its tip.

A lock is decided from the surface itself, not from clean quads, so it survives triangle soups,
seams, duplicate shells and open tubes:

1. **Pieces.** The welded surface falls into connected pieces. Closed round pieces (hair
   balls, buns) and scalp caps are set apart; pieces smaller than ``min_piece`` of the hair's
   size ride rigidly on the head.
2. **Root region.** Hair hangs from the head: a piece's root region is where it touches a scalp
   cap, else its vertices of lowest *scalp potential* (near the head centre and high up,
   :class:`~hairrig_usd.stages.roots.Head`).
3. **Distance from the root.** Geodesic distance over the piece from its root region, by the
   heat method (``potpourri3d``) or, without it, by Dijkstra over the edges.
4. **Level sets.** The distance is cut into slabs (64 along the piece at most, about 1% of the
   hair's size each); every connected part of a slab is a node, its *cross-section* the exact
   iso-curve at mid-slab (marching triangles), whose length-weighted centroid lies on the
   lock's axis (inside a tube, on the middle of a card, between layers of a folded sheet).
   Nodes of neighbouring slabs that share a triangle are linked: a tree from the root region to
   the free ends (a Reeb graph of the distance).
5. **Tips.** Every leaf is a free end; a leaf counts as a lock (or a finger of one) when it
   hangs at least ``min_length`` of the hair's size, and ``min_aspect`` of its own width, past
   where it parts from a longer branch. Shorter branches (corners of a tip, bumps) stay with
   the branch they hang from.
6. **Territory.** The part of the surface only one tip lies below is that tip's; a part above
   several tips (a cap the bangs hang from, the trunk of fingers) is shared out the way hair
   runs: each vertex goes to the tip that steepest ascent of the distance leads it to.
7. **Centre line.** The centroids of a lock's own share of each cross-section, root first. Where
   a lock is exactly one clean strand of the paper's method (a pillar, a belt, the bands of a
   card), that strand's centre line is used instead: the paper's cross-sections are exact there.

The result is :class:`~hairrig_usd.types.Locks`; :mod:`.chains` puts joints on each line.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import connected_components, dijkstra

from ..geometry import polyline
from ..geometry.proximity import contacts, quad_triangles
from ..geometry.topology import components, unique_rows
from ..geometry.vectors import group_scatter, group_sum, norms
from ..params import LockParams
from ..types import Diagnostic, Lock, Locks, QuadMesh
from .roots import Head, bowls_over, direction_spread, empty_radius, fit_sphere, is_bowl
from .strands import Strand, point_distance, sheet_chain_count, short_median

# An open cross-section bent no further than a semicircle is at most 1.33 times as long as twice
# its largest distance from its centroid; a closed one (a tube, a flat two-sided card) at least 2
_OPEN_SECTION = 1.6

# ----------------------------------------------------------------------------- the surface


@dataclass(frozen=True)
class Surface:
    """The triangles of a :class:`QuadMesh` and their connectivity."""

    points: np.ndarray  # (p, 3) float
    tris: np.ndarray  # (t, 3) int, no repeated corner
    tri_quad: np.ndarray  # (t,) int quad of each triangle
    edges: np.ndarray  # (e, 2) int unique edges, sorted pairs
    piece: np.ndarray  # (p,) int connected piece of each vertex (-1: in no triangle)
    n_pieces: int
    twins: np.ndarray  # (m, 2) int sides (3 t + 0, 1, 2: 01, 12, 20) next on one edge
    twin_ends: np.ndarray  # (m, 2) int the vertices of that edge
    by_piece: np.ndarray  # (used,) int the vertices in triangles, by piece, stably
    piece_start: np.ndarray  # (n_pieces,) int where each piece starts in by_piece

    @property
    def tri_piece(self) -> np.ndarray:
        return self.piece[self.tris[:, 0]]

    def potential(self, head: Head) -> np.ndarray:
        """(p,) float ``head.potential`` of every point, kept for the last head asked (read
        only)."""
        got = self.__dict__.get("_potential")
        if got is None or got[0] is not head:
            got = self.__dict__["_potential"] = (head, head.potential(self.points))
        return got[1]

    @cached_property
    def boxes(self) -> tuple[np.ndarray, np.ndarray]:
        """Each piece's bounding box: its least and greatest corners ((n_pieces, 3) float)."""
        p = self.points[self.by_piece]
        lo, hi = (f.reduceat(p, self.piece_start, axis=0) for f in (np.minimum, np.maximum))
        return lo, hi

    @cached_property
    def sizes(self) -> np.ndarray:
        """(n_pieces,) float: the diagonal of each piece's bounding box."""
        lo, hi = self.boxes
        ext = np.square(hi - lo)
        return np.sqrt(ext[:, 0] + ext[:, 1] + ext[:, 2])

    @cached_property
    def edge_len(self) -> np.ndarray:
        """(e,) float length of each edge."""
        return _distances(self.columns, self.edges[:, 0], self.edges[:, 1])

    def vertices_of(self, p: int) -> np.ndarray:
        """The vertices of piece ``p``, ascending (``piece == p`` without a pass over all)."""
        end = self.piece_start[p + 1] if p + 1 < self.n_pieces else len(self.by_piece)
        return self.by_piece[self.piece_start[p] : end]

    @cached_property
    def columns(self) -> np.ndarray:
        """(3, p) float the points by coordinate, contiguous (read only)."""
        return np.ascontiguousarray(np.asarray(self.points, dtype=float).T)

    @cached_property
    def twin_tris(self) -> tuple[np.ndarray, np.ndarray]:
        """The triangles of each twin's two sides ((m,) int each)."""
        return self.twins[:, 0] // 3, self.twins[:, 1] // 3

    @cached_property
    def _piece_tris(self) -> tuple[np.ndarray, np.ndarray]:
        """The triangles by piece, stably, and where each piece's start ((n_pieces + 1,))."""
        order = np.argsort(self.tri_piece, kind="stable")
        count = np.bincount(self.tri_piece, minlength=self.n_pieces)
        return order, np.r_[0, np.cumsum(count)]

    def tris_of(self, p: int) -> np.ndarray:
        """The triangles of piece ``p``, ascending (``tri_piece == p`` without a pass over
        all)."""
        order, start = self._piece_tris
        return order[start[p] : start[p + 1]]

    @cached_property
    def local(self) -> np.ndarray:
        """(p,) int each vertex's index among its piece's (:meth:`vertices_of`; -1: in none)."""
        out = np.full(len(self.points), -1, dtype=np.int64)
        count = np.diff(np.r_[self.piece_start, len(self.by_piece)])
        out[self.by_piece] = np.arange(len(self.by_piece)) - np.repeat(self.piece_start, count)
        return out

    def per_piece(self, values: np.ndarray, fn) -> np.ndarray:
        """``fn`` (np.minimum, np.maximum) of ``values`` ((p, ...) per vertex) over each
        piece's vertices: (n_pieces, ...)."""
        return fn.reduceat(values[self.by_piece], self.piece_start, axis=0)


def _sort_unique(key: np.ndarray):
    """np.unique(key, return_inverse=True) for (k,) int ``key`` by a stable sort (quick on the
    runs that neighbouring faces make), with that sort's order and where each new value starts
    in it: (unique, inverse, order, new (k,) bool)."""
    order = np.argsort(key, kind="stable")
    sk = key[order]
    new = np.ones(len(sk), dtype=bool)
    new[1:] = sk[1:] != sk[:-1]
    inv = np.empty(len(key), dtype=np.int64)
    inv[order] = np.cumsum(new) - 1
    return sk[new], inv, order, new


def _distances(columns: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """|points[i] - points[j]| row by row from the points' (3, p) ``columns``
    (:attr:`Surface.columns`), bit for bit as np.linalg.norm(axis=1) sums the squares
    ((x² + y²) + z²), by coordinate: several times quicker on long lists."""
    out = np.zeros(len(i))
    for k, c in enumerate(columns):
        x = c[i] - c[j]
        out = out + x * x if k else x * x
    return np.sqrt(out)


def _tri_areas(s: Surface, t: np.ndarray) -> np.ndarray:
    """(k,) float areas of triangles ``t``, bit for bit ``0.5 * norms(cross(b - a, c - a))``,
    by coordinate columns: gathering (k, 3, 3) corners and slicing them costs several times
    more."""
    c = s.columns
    i, j, k = (s.tris[t, m] for m in range(3))
    u = [c[m][j] - c[m][i] for m in range(3)]
    v = [c[m][k] - c[m][i] for m in range(3)]
    x = u[1] * v[2] - u[2] * v[1]
    y = u[2] * v[0] - u[0] * v[2]
    z = u[0] * v[1] - u[1] * v[0]
    return 0.5 * np.sqrt((x * x + y * y) + z * z)


def surface(quads: QuadMesh, keep: np.ndarray | None = None) -> Surface:
    """Triangles of ``quads`` (the kept quads only, ``keep`` (q,) bool) with edges and pieces."""
    # quad_triangles' two triangles per quad (012, then 023), those with no repeated corner
    # (a trapezoid's apex repeats) of the kept quads: tested on the quads' columns and
    # gathered once, not built whole and then masked
    q = np.asarray(quads.quads, dtype=np.int64)
    c0, c1, c2, c3 = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    diag = c0 != c2
    ok1, ok2 = diag & (c0 != c1) & (c1 != c2), diag & (c2 != c3) & (c0 != c3)
    if keep is not None:
        kept = np.asarray(keep, bool)
        ok1 &= kept
        ok2 &= kept
    if ok1.all() and ok2.all():  # nothing degenerate or excluded
        tris, src = quad_triangles(q)
    else:
        first, second = np.flatnonzero(ok1), np.flatnonzero(ok2)
        tris = np.empty((len(first) + len(second), 3), dtype=np.int64)
        tris[: len(first)] = q[first, :3]
        tris[len(first) :, 0] = c0[second]
        tris[len(first) :, 1:] = q[second, 2:4]
        src = np.concatenate([first, second])
    n = len(quads.points)
    # one key per side (01, 12, 20); one stable sort of them (quick on the runs neighbouring
    # faces make) gives the unique edges and the sides sharing one; built in place (these
    # arrays are the mesh's largest)
    v = np.empty_like(tris)
    v[:, :2], v[:, 2] = tris[:, 1:], tris[:, 0]
    key = np.minimum(tris, v)
    np.maximum(tris, v, out=v)
    key *= n
    key += v
    key = key.ravel()
    side_order = np.argsort(key, kind="stable")
    sk = key[side_order]
    new = np.ones(len(sk), dtype=bool)
    np.not_equal(sk[1:], sk[:-1], out=new[1:])
    ukey = sk[new]
    edges = np.stack(np.divmod(ukey, max(n, 1)), axis=1)
    # the edges are sorted, unique pairs: already a CSR matrix's rows
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(edges[:, 0], minlength=n), out=indptr[1:])
    graph = sparse.csr_matrix((np.ones(len(edges)), edges[:, 1], indptr), shape=(n, n))
    _, lab = connected_components(graph, directed=False)
    used = np.zeros(n, dtype=bool)
    used[tris.ravel()] = True
    piece = np.full(n, -1, dtype=np.int64)
    present = np.zeros(int(lab.max(initial=-1)) + 1, dtype=bool)
    present[lab[used]] = True
    piece[used] = (np.cumsum(present) - 1)[lab[used]]  # the components with faces, in order
    n_pieces = int(piece.max() + 1) if used.any() else 0
    by_piece = np.argsort(piece, kind="stable")[n - int(used.sum()) :]
    count = np.bincount(piece[used], minlength=n_pieces)
    # consecutive sides of one edge (an edge of k faces makes k - 1 twins)
    same = np.flatnonzero(~new[1:])
    twins = np.stack([side_order[same], side_order[same + 1]], axis=1)
    twin_ends = np.stack(np.divmod(sk[same], max(n, 1)), axis=1)
    return Surface(
        quads.points, tris, src, edges, piece, n_pieces, twins, twin_ends, by_piece,
        np.cumsum(count) - count,
    )  # fmt: skip


def _edge_graph(s: Surface, across: bool = False) -> sparse.csr_matrix:
    """The edges as a weighted graph; with ``across``, also a straight link between the two
    corners opposite each interior edge (Dijkstra's distances then stray far less from true
    geodesics: edge paths zigzag, most of all across large triangles)."""
    n = len(s.points)
    e, w = s.edges, s.edge_len
    if across:
        # the corner facing each twin side (01, 12, 20 face corners 2, 0, 1): the corners
        # rotated once by slices, then one gather by side (quicker than the flat index of
        # each, whose % 3 costs more than the copy)
        t = s.tris
        facing = np.empty_like(t)
        facing[:, 0], facing[:, 1:] = t[:, 2], t[:, :2]
        extra = facing.ravel()[s.twins]
        ok = extra[:, 0] != extra[:, 1]
        if not ok.all():  # a corner shared round an edge (a fold): no copy otherwise
            extra = extra[ok]
        e = np.concatenate([e, extra])
        w = np.concatenate([w, _distances(s.columns, extra[:, 0], extra[:, 1])])
    return sparse.coo_matrix((np.maximum(w, 1e-300), (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()


# ----------------------------------------------------------------------------- distances


class Geodesics:
    """Geodesic distance over a :class:`Surface` from source vertices, solver built once.

    ``engine``: "heat" (potpourri3d's heat method on an intrinsic triangulation, robust on
    non-manifold soups), "graph" (Dijkstra over the edges and links across them) or "auto":
    heat up to ``heat_limit`` vertices when potpourri3d imports and can factor the surface, else
    graph. Heat's level sets follow true geodesics across coarse triangles, where edge paths
    zigzag (a low-poly shell grows spurious tips); on large meshes its factorisation costs far
    more than the rest of the phase, while small triangles keep edge paths close.
    """

    def __init__(
        self, s: Surface, engine: str = "auto", robust: bool = True, heat_limit: int = 60_000
    ):
        self.s = s
        self.robust = robust
        self.used = np.flatnonzero(s.piece >= 0)
        self.remap = np.full(len(s.points), -1, dtype=np.int64)
        self.remap[self.used] = np.arange(len(self.used))
        self.solver = None
        self.engine = "graph"
        self.fell_back = False  # a heat solve went wrong: the rest are by graph
        if engine == "heat" or (engine == "auto" and len(self.used) <= heat_limit):
            self.solver = self._heat_solver(strict=engine == "heat")
            if self.solver is not None:
                self.engine = "heat"
        self._graph = None

    def _heat_solver(self, strict: bool):
        try:
            import potpourri3d as pp3d
        except ImportError:
            if strict:
                raise
            return None
        try:
            return pp3d.MeshHeatMethodDistanceSolver(
                np.ascontiguousarray(self.s.points[self.used], dtype=np.float64),
                np.ascontiguousarray(self.remap[self.s.tris], dtype=np.int64),
                use_robust=self.robust,
            )
        except (RuntimeError, ValueError):  # a degenerate soup the solver cannot factor
            if strict:
                raise
            return None

    def __call__(self, sources: np.ndarray) -> np.ndarray:
        """(p,) float distance from the nearest source of each vertex's piece (``sources``
        (p,) bool, one at least in every piece); 0 for vertices in no triangle."""
        src = np.flatnonzero(sources & (self.s.piece >= 0))
        if self.solver is not None:
            dist = np.asarray(self.solver.compute_distance_multisource(self.remap[src]), float)
            # the heat method's distance dips a little below zero by its sources: clamp
            if np.isfinite(dist).all():
                out = np.zeros(len(self.s.points))
                out[self.used] = np.maximum(dist, 0.0)
                return out
            self.solver, self.engine = None, "graph"  # a solve that went wrong: fall back
            self.fell_back = True
        if self._graph is None:
            self._graph = _edge_graph(self.s, across=True)
        d = dijkstra(self._graph, directed=False, indices=src, min_only=True)
        return np.where((self.s.piece >= 0) & np.isfinite(d), d, 0.0)


# ----------------------------------------------------------------------------- level sets


@dataclass(frozen=True)
class Slabs:
    """Connected parts of the surface between consecutive levels of a distance, as nodes.

    A (triangle, slab) *pair* is the part of a triangle between two levels; pairs joined through
    a shared edge within the slab are one node. ``seg_*`` are the mid-slab iso-curve pieces, one
    per crossing pair: its triangle, node, slab and end points.
    """

    slab: np.ndarray  # (n,) int slab of each node
    width: np.ndarray  # (n,) float length of its mid-slab iso-curve
    links: np.ndarray  # (m, 2) int (node in slab k, node in slab k + 1) sharing a triangle
    pair_tri: np.ndarray  # (P,) int
    pair_slab: np.ndarray  # (P,) int
    pair_node: np.ndarray  # (P,) int
    seg_tri: np.ndarray  # (S,) int
    seg_node: np.ndarray  # (S,) int
    seg_a: np.ndarray  # (S, 3) float
    seg_b: np.ndarray  # (S, 3) float
    tri_lo: np.ndarray  # (t,) int first slab of each triangle
    tri_hi: np.ndarray  # (t,) int last slab of each triangle

    @property
    def n(self) -> int:
        return len(self.slab)

    @cached_property
    def seg_mid(self) -> np.ndarray:
        """(S, 3) float the middle of each segment (read only)."""
        return 0.5 * (self.seg_a + self.seg_b)

    @cached_property
    def seg_len(self) -> np.ndarray:
        """(S,) float the length of each segment (read only)."""
        return norms(self.seg_b - self.seg_a)

    @property
    def tri_first(self) -> np.ndarray:
        """(t,) int the pair of each triangle's first slab (pairs run triangle by triangle)."""
        span = self.tri_hi - self.tri_lo + 1
        return np.cumsum(span) - span


def _unique_rows(pairs: np.ndarray, return_counts: bool = False):
    """The distinct rows of (m, 2) int ``pairs``, sorted, as ``np.unique(pairs, axis=0)`` gives
    them (and how often each occurs): :func:`~..geometry.topology.unique_rows` on its columns."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    got = unique_rows((pairs[:, 0], pairs[:, 1]), return_counts)
    cols, counts = got if return_counts else (got, None)
    rows = np.stack(cols, axis=1)
    return (rows, counts) if return_counts else rows


def _ranges(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every (row, value) with lo[row] <= value <= hi[row]."""
    span = np.maximum(hi - lo + 1, 0)
    row = np.repeat(np.arange(len(lo)), span)
    start = np.cumsum(span) - span
    return row, np.arange(len(row)) + (lo - start)[row]


def level_slabs(s: Surface, level: np.ndarray) -> Slabs:
    """Slabs of a scalar ``level`` per vertex ((p,) float) with unit spacing: slab ``k`` is
    ``k <= level < k + 1``; its cross-section is the iso-curve at ``k + 0.5``."""
    tris = s.tris
    # per corner, then by columns: reductions along an axis of 3 cost far more
    fv = np.floor(level).astype(np.int64)
    fl = fv[tris]
    lo = np.minimum(np.minimum(fl[:, 0], fl[:, 1]), fl[:, 2])
    hi = np.maximum(np.maximum(fl[:, 0], fl[:, 1]), fl[:, 2])
    # every (triangle, slab) it spans, triangle by triangle (by repeats, not gathers)
    span = hi - lo + 1
    first = np.cumsum(span) - span  # pair index of (t, lo[t])
    n_pairs = int(first[-1] + span[-1]) if len(span) else 0
    pair_tri = np.repeat(np.arange(len(tris)), span)
    pair_slab = np.arange(n_pairs) + np.repeat(lo - first, span)

    # triangles sharing an edge are joined in every slab the edge crosses: its first slab for
    # every edge, then the rest of the few that cross more (the order of a graph's edges
    # does not change its components' labels)
    ta, tb = s.twin_tris
    fa, fb = fv[s.twin_ends[:, 0]], fv[s.twin_ends[:, 1]]
    k_lo, k_hi = np.minimum(fa, fb), np.maximum(fa, fb)
    base = first - lo  # pair of (t, k): base[t] + k
    more = np.flatnonzero(k_hi > k_lo)
    row, k = _ranges(k_lo[more] + 1, k_hi[more])
    m = len(ta)
    pa, pb = np.empty(m + len(row), dtype=np.int64), np.empty(m + len(row), dtype=np.int64)
    np.add(base[ta], k_lo, out=pa[:m])
    np.add(base[tb], k_lo, out=pb[:m])
    more = more[row]
    np.add(pa[more], k - k_lo[more], out=pa[m:])  # base[ta] + k
    np.add(pb[more], k - k_lo[more], out=pb[m:])
    n_nodes, pair_node = components(pa, pb, n_pairs)
    slab = np.zeros(n_nodes, dtype=np.int64)
    slab[pair_node] = pair_slab

    # a triangle reaching into the next slab links its two parts
    nxt = np.flatnonzero(pair_slab < hi[pair_tri])
    a, b = pair_node[nxt], pair_node[nxt + 1]
    # neighbouring triangles repeat their links: drop runs of one before the sort
    run = np.ones(len(a), dtype=bool)
    run[1:] = (a[1:] != a[:-1]) | (b[1:] != b[:-1])
    links = _unique_rows(np.stack([a[run], b[run]], axis=1))

    # mid-slab iso-curves (marching triangles)
    mid = pair_slab + 0.5
    lv = level[tris]
    lv_lo = np.minimum(np.minimum(lv[:, 0], lv[:, 1]), lv[:, 2])
    lv_hi = np.maximum(np.maximum(lv[:, 0], lv[:, 1]), lv[:, 2])
    cp = np.flatnonzero((lv_lo[pair_tri] < mid) & (lv_hi[pair_tri] > mid))
    D = lv[pair_tri[cp]] - mid[cp, None]
    # a segment joins the two sides (01, 12, 20) whose ends lie strictly either side of mid,
    # the first of them in that order its first end (a corner on mid leaves no segment)
    side = [D[:, i] * D[:, j] < 0 for i, j in ((0, 1), (1, 2), (2, 0))]
    ok = side[0].astype(np.int64) + side[1] + side[2] == 2
    cp, D = cp[ok].ravel(), D[ok].ravel()
    corner = tris[pair_tri[cp]].ravel()
    rows = 3 * np.arange(len(cp))  # flat indices: quicker than (row, column) pairs
    cols = s.columns

    def cut(i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """Where side (i, j) of each row's triangle crosses mid (by coordinate columns:
        quicker than rows of 3)."""
        di, dj = D[rows + i], D[rows + j]
        ci, cj = corner[rows + i], corner[rows + j]
        t = di / (di - dj)
        out = np.empty((len(t), 3))
        for k, c in enumerate(cols):
            out[:, k] = c[ci] + t * (c[cj] - c[ci])
        return out

    first_side = np.where(side[0][ok], 0, 1)  # side 01, else 12
    last_side = np.where(side[2][ok], 2, 1)  # side 20, else 12
    seg_a = cut(first_side, first_side + 1)
    seg_b = cut(last_side, (last_side + 1) % 3)
    seg_len = norms(seg_b - seg_a)
    width = np.bincount(pair_node[cp], seg_len, n_nodes)
    return Slabs(
        slab, width, links, pair_tri, pair_slab, pair_node,
        pair_tri[cp], pair_node[cp], seg_a, seg_b, lo, hi,
    )  # fmt: skip


def collapse_loops(sl: Slabs) -> Slabs:
    """The same slabs with every loop of their graph collapsed, one node per slab around it.

    Where parts of a cross-section that parted nearer the root meet again farther on (the two
    arcs of a tube rooted on its side meeting round its back, a lock with a hole, the fronts of
    two patches of one root region), the nodes that meet are one: working from the far slabs
    to the root, the nodes one slab nearer the root linked to one node are merged.
    """
    if len(sl.links) == 0:
        return sl
    label = np.arange(sl.n)
    # the links by the slab of their end nearer the root, far slabs first
    order = np.argsort(-sl.slab[sl.links[:, 0]], kind="stable")
    lo, hi = sl.links[order, 0], sl.links[order, 1]
    cuts = np.flatnonzero(np.diff(sl.slab[lo])) + 1
    for a, b in zip(np.split(lo, cuts), np.split(hi, cuts)):  # slabs: 64 at most
        # members one slab nearer the root of one (merged) node: join them in a chain (not
        # merged yet: a slab's nodes merge only here, each into its least member)
        b = label[b]
        order = np.argsort(b, kind="stable")
        a, b = a[order], b[order]
        same = b[1:] == b[:-1]
        if not same.any():
            continue
        ids, inv = np.unique(np.stack([a[:-1][same], a[1:][same]]), return_inverse=True)
        label[ids] = ids[_least_linked(inv.reshape(2, -1), len(ids))]
    if np.array_equal(label, np.arange(sl.n)):
        return sl
    uniq, node = np.unique(label, return_inverse=True)
    slab = np.zeros(len(uniq), dtype=np.int64)
    slab[node] = sl.slab
    width = np.bincount(node, sl.width, len(uniq))
    links = _unique_rows(node[sl.links])
    return Slabs(
        slab, width, links, sl.pair_tri, sl.pair_slab, node[sl.pair_node],
        sl.seg_tri, node[sl.seg_node], sl.seg_a, sl.seg_b, sl.tri_lo, sl.tri_hi,
    )  # fmt: skip


def _least_linked(edges: np.ndarray, n: int) -> np.ndarray:
    """(n,) int the least node linked to each through ``edges`` ((2, m) int): labels take
    their neighbours' least and jump to their label's label until nothing changes (a few
    rounds on the short chains here, with no graph to build)."""
    lab = np.arange(n)
    u, v = edges
    while True:
        low = np.minimum(lab[u], lab[v])
        new = lab.copy()
        np.minimum.at(new, u, low)
        np.minimum.at(new, v, low)
        new = new[new]
        if np.array_equal(new, lab):
            return lab
        lab = new


def slab_tree(sl: Slabs) -> np.ndarray:
    """(n,) int parent of each node: its neighbour one slab nearer the root with the longest
    cross-section (-1 for the nodes the root region starts)."""
    parent = np.full(sl.n, -1, dtype=np.int64)
    if len(sl.links):
        lo, hi = sl.links[:, 0], sl.links[:, 1]
        order = np.lexsort((-sl.width[lo], hi))
        lo, hi = lo[order], hi[order]
        first = np.r_[True, hi[1:] != hi[:-1]]
        parent[hi[first]] = lo[first]
    return parent


def _by_level(slab: np.ndarray) -> list[np.ndarray]:
    """Nodes grouped by slab, from the farthest slab to the root."""
    order = np.argsort(-slab, kind="stable")
    cut = np.flatnonzero(np.diff(slab[order])) + 1
    return np.split(order, cut)


def tips(
    parent: np.ndarray,
    slab: np.ndarray,
    piece: np.ndarray,
    step: np.ndarray,
    width: np.ndarray,
    min_length: float,
    min_aspect: float,
    fork_aspect: float = 0.0,
    fork_ratio: float = 2.5,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The significant free ends of a slab tree and which of them owns each node.

    ``piece`` (n,) int: each node's piece; ``step`` (n,) float: the slab spacing of each node's
    piece, in scene units; ``width`` (n,)
    float: each node's width across. A leaf is significant when its branch reaches at least
    ``min_length`` and ``min_aspect`` x the width where it starts beyond the slab where it parts
    from a farther-reaching sibling; the farthest leaf below each root always is.

    Returns the significant leaves (k,) int, the owner of each node (n,) int (the one
    significant leaf below it, -1 where several are: a shared trunk) and how many significant
    leaves lie below each node (n,) int.
    """
    n = len(parent)
    levels = _by_level(slab)
    far = slab.astype(float)
    leaf = np.arange(n)
    for nodes in levels:  # children before parents: one slab at a time
        kids = nodes[parent[nodes] >= 0]
        if len(kids) == 0:
            continue
        p = parent[kids]
        order = np.lexsort((kids, -far[kids], p))  # per parent: farthest first, then lowest
        kids, p = kids[order], p[order]
        first = np.r_[True, p[1:] != p[:-1]]
        better = far[kids[first]] > far[p[first]]
        far[p[first][better]] = far[kids[first][better]]
        leaf[p[first][better]] = leaf[kids[first][better]]
    has = parent >= 0
    kid = np.flatnonzero(has)
    p = parent[kid]
    # the sibling continuing the parent's branch is the one whose far leaf is the parent's
    elder = leaf[kid] == leaf[p]
    # A reach is a whole number of slabs, and the default lengths are whole numbers of the
    # default slab: an exact tie, which rounding would settle differently at another scale
    # (Uka at 100x lost 7 of its 69 locks). Ties count, at any scale.
    min_length = min_length * (1.0 - 1e-9)
    reach = (far[kid] - slab[p]) * step[kid]
    # a branch much narrower than where it parts (a lock off a cap) hangs min_aspect x its own
    # width; a fork of a lock into parts about as wide as it must reach fork_aspect x its width
    narrow = width[p] >= fork_ratio * width[kid]
    need = np.where(narrow, min_aspect * width[kid], fork_aspect * width[p])
    young = kid[~elder & (reach >= min_length) & (reach >= need)]
    # Roots of one piece are siblings under the piece: the one reaching farthest is its main
    # branch; another patch of the root region (slab 0) counts when it hangs far enough, a pit
    # of the distance away from the root region (the heat method leaves a few) never does.
    roots = np.flatnonzero(~has)
    order = np.lexsort((roots, -far[roots], piece[roots]))
    roots = roots[order]
    main = np.r_[True, piece[roots][1:] != piece[roots][:-1]]
    reach = (far[roots] - slab[roots]) * step[roots]
    extra = roots[
        ~main & (slab[roots] == 0) & (reach >= min_length) & (reach >= min_aspect * width[roots])
    ]
    sig = np.unique(np.concatenate([leaf[roots[main]], leaf[extra], leaf[young]]))
    is_sig = np.zeros(n, dtype=bool)
    is_sig[sig] = True
    count = is_sig.astype(np.int64)
    one = np.where(is_sig, np.arange(n), -1)
    for nodes in levels:
        kids = nodes[parent[nodes] >= 0]
        np.add.at(count, parent[kids], count[kids])
        np.maximum.at(one, parent[kids], one[kids])
    owner = np.where(count == 1, one, -1)
    for nodes in reversed(levels):  # a branch without a tip of its own takes its parent's
        lone = nodes[(count[nodes] == 0) & (parent[nodes] >= 0)]
        owner[lone] = owner[parent[lone]]
    return sig, owner, count


def ascent(s: Surface, d: np.ndarray) -> np.ndarray:
    """(p,) int: the vertex steepest ascent of ``d`` over the edges ends at, for every vertex."""
    a = np.concatenate([s.edges[:, 0], s.edges[:, 1]])
    b = np.concatenate([s.edges[:, 1], s.edges[:, 0]])
    slope = (d[b] - d[a]) / np.maximum(np.concatenate([s.edge_len, s.edge_len]), 1e-300)
    up = slope > 0
    a, b, slope = a[up], b[up], slope[up]
    n = len(s.points)
    # per vertex, the neighbour of steepest ascent (the lowest one among equals)
    steepest = np.full(n, -np.inf)
    np.maximum.at(steepest, a, slope)
    top = slope == steepest[a]
    nxt = np.full(n, n)
    np.minimum.at(nxt, a[top], b[top])
    nxt = np.where(nxt < n, nxt, np.arange(n))
    for _ in range(64):  # pointer jumping: log2 of the longest path
        jumped = nxt[nxt]
        if np.array_equal(jumped, nxt):
            break
        nxt = jumped
    return nxt


# ----------------------------------------------------------------------------- roots


def root_sources(
    s: Surface,
    head: Head,
    band: float,
    cap_tris: np.ndarray | None = None,
    touch: float = 0.0,
    growers: np.ndarray | None = None,
) -> tuple[np.ndarray, list[str]]:
    """The root region of every piece ((p,) bool) and how each was found.

    A piece growing from a scalp cap (``growers`` (n_pieces,) bool; ``cap_tris``: (k, 3) int
    triangles of the caps, into the same points) starts where it comes within ``touch`` (scene
    units) of it; any other piece at its vertices of lowest scalp potential, within ``band`` x
    the piece's size of its least.
    """
    pts = s.points
    phi = s.potential(head)
    used = s.piece >= 0
    pid = s.piece[used]
    vid = np.flatnonzero(used)
    lo = s.per_piece(phi, np.minimum)
    size = s.sizes
    src = np.zeros(len(pts), dtype=bool)
    src[vid] = phi[used] <= lo[pid] + band * size[pid]
    methods = ["head distance"] * s.n_pieces
    if cap_tris is not None and len(cap_tris) and growers is not None and growers.any():
        probe = vid[growers[pid]]
        pi, _, _ = contacts(pts[probe], np.full(len(probe), max(touch, 1e-12)), pts, cap_tris)
        touching = np.zeros(len(pts), dtype=bool)
        touching[probe[pi]] = True
        for p in np.unique(s.piece[touching]):
            mine = s.vertices_of(p)
            src[mine] = touching[mine]
            methods[int(p)] = "cap contact"
    return src, methods


# ----------------------------------------------------------------------------- caps


def find_cap_pieces(
    s: Surface, sources: np.ndarray, head: Head, touch: float, min_roots: int = 3
) -> tuple[np.ndarray, np.ndarray]:
    """Pieces that are a scalp cap, and pieces that grow from one ((n_pieces,) bool each).

    A cap lies over the head like a bowl (at a nearly constant distance from the head centre,
    filling the patch of directions it spans) and three or more other pieces grow from it: their
    root regions come within ``touch`` (scene units) of it, and their far end (the vertex
    farthest from the root region) lies a quarter of that distance away from it and gains as
    much scalp potential (hair leaves the scalp; locks lying side by side do not grow from
    each other).
    """
    out = np.zeros(s.n_pieces, dtype=bool)
    growers = np.zeros(s.n_pieces, dtype=bool)
    probe = np.flatnonzero(sources & (s.piece >= 0))
    if s.n_pieces < min_roots + 1 or len(probe) == 0:
        return out, growers
    # a cap lies at a nearly constant distance from the head centre and spans a broad patch:
    # only such pieces are tested for what touches them
    used = s.piece >= 0
    r = norms(s.points - head.center)
    cnt = np.maximum(np.bincount(s.piece[used], minlength=s.n_pieces), 1)
    mean = np.bincount(s.piece[used], r[used], s.n_pieces) / cnt
    var = np.bincount(s.piece[used], r[used] ** 2, s.n_pieces) / cnt - mean**2
    flat = np.sqrt(np.maximum(var, 0.0)) <= 0.15 * mean
    flat &= _broad_pieces(s, flat, head.center)
    if not flat.any():
        return out, growers
    # the 32 most root-like vertices of each root region are enough to tell what it touches
    phi = head.potential(s.points[probe])
    order = np.lexsort((phi, s.piece[probe]))
    rank = np.arange(len(order)) - np.searchsorted(s.piece[probe][order], s.piece[probe][order])
    probe = probe[order[rank < 32]]
    pairs = _touching(s, probe, flat, touch)
    if len(pairs) == 0:
        return out, growers
    # each starter's root centre, far end and length
    pts = s.points
    sp = s.piece[probe]
    cnt = np.maximum(np.bincount(sp, minlength=s.n_pieces), 1)
    root = group_sum(pts[probe], sp, s.n_pieces) / cnt[:, None]
    used = np.flatnonzero(s.piece >= 0)
    far = norms(pts[used] - root[s.piece[used]])
    order = np.lexsort((-far, s.piece[used]))
    first = order[np.r_[True, s.piece[used][order][1:] != s.piece[used][order][:-1]]]
    tip = np.zeros((s.n_pieces, 3))
    length = np.zeros(s.n_pieces)
    tip[s.piece[used][first]] = pts[used][first]
    length[s.piece[used][first]] = far[first]
    gain = head.potential(tip) - head.potential(root)
    for c in np.unique(pairs[:, 0]):  # pieces others start on: few
        starters = pairs[pairs[:, 0] == c, 1]
        if len(starters) < min_roots:
            continue
        vid = s.vertices_of(c)
        v = pts[vid]
        # each starter's far end from the nearest vertex of the cap (starters: a few)
        away = np.array([norms(v - tip[k]).min() for k in starters])
        grow = (away >= 0.25 * length[starters]) & (gain[starters] >= 0.25 * length[starters])
        # (c is a flat piece: already found broad)
        if grow.sum() >= min_roots and len(vid) >= 6:
            out[c] = is_bowl(v, s.local[s.tris[s.tris_of(c)]], head.center)
            growers[starters[grow]] = out[c]
    return out, growers


def _touching(s: Surface, probe: np.ndarray, flat: np.ndarray, touch: float) -> np.ndarray:
    """(m, 2) int distinct (flat piece, other piece) pairs, sorted, where a ``probe`` vertex of
    the other piece lies within ``touch`` of the flat piece's triangles, as :func:`contacts`
    finds them, with far fewer exact tests: none of a probe against its own piece (it lies on
    it), none for pairs of pieces a probe already touches at a corner (within ``touch`` of it,
    less a hair for rounding: the triangle is nearer still)."""
    from scipy.spatial import cKDTree

    pts, n = s.points, s.n_pieces
    at = pts[probe]
    probe_piece = s.piece[probe]
    probe_tree = cKDTree(at)
    fv = s.by_piece[flat[s.piece[s.by_piece]]]
    slack = 1e-9 * touch + 1e-12 * float(np.abs(pts[fv]).max(initial=1.0))
    m = probe_tree.sparse_distance_matrix(cKDTree(pts[fv]), touch - slack, output_type="ndarray")
    sure = s.piece[fv[m["j"]]] * n + probe_piece[m["i"]]
    sure = np.unique(sure[s.piece[fv[m["j"]]] != probe_piece[m["i"]]])
    # Only the probes inside the bounding box (grown by touch) of a flat piece not their own
    # whose touching is in doubt are searched, against that piece's triangles: the rest lie
    # too far from every triangle they might touch.
    caps = np.flatnonzero(flat)
    lo, hi = s.boxes[0][caps], s.boxes[1][caps]
    grow = touch + slack
    inside = ((at[:, None] >= lo - grow) & (at[:, None] <= hi + grow)).all(axis=2)
    inside &= caps != probe_piece[:, None]
    inside &= ~np.isin(caps * n + probe_piece[:, None], sure)
    ask, caps = np.flatnonzero(inside.any(axis=1)), caps[inside.any(axis=0)]
    if len(ask) == 0:
        return np.stack(np.divmod(sure, n), axis=1)
    at, probe_piece = at[ask], probe_piece[ask]
    tri = np.concatenate([s.tris_of(c) for c in caps])
    tri_piece = s.tri_piece[tri]

    def known(pi: np.ndarray, ti: np.ndarray) -> np.ndarray:
        key = tri_piece[ti] * n + probe_piece[pi]
        return (tri_piece[ti] == probe_piece[pi]) | np.isin(key, sure)

    pi, ti, _ = contacts(at, np.full(len(at), touch), pts, s.tris[tri], skip=known)
    key = np.unique(np.concatenate([sure, tri_piece[ti] * n + probe_piece[pi]]))
    return np.stack(np.divmod(key, n), axis=1)


def _broad_pieces(s: Surface, which: np.ndarray, center: np.ndarray, least: float = 0.2):
    """(n_pieces,) bool: the pieces of ``which`` whose vertices cover a broad patch of
    directions from ``center`` (:func:`~hairrig_usd.stages.roots.direction_spread` at least
    ``least`` radians). A scalp cap does; a card lying along the scalp, a bang over the
    forehead, is a narrow strip. All pieces at once."""
    out = np.zeros(s.n_pieces, dtype=bool)
    v = s.by_piece[which[s.piece[s.by_piece]]]
    if len(v) == 0:
        return out
    d = s.points[v] - center
    d = d / np.maximum(norms(d), 1e-300)[:, None]
    pieces, rank = np.unique(s.piece[v], return_inverse=True)
    out[pieces] = direction_spread(d, rank.reshape(-1), len(pieces))[1] >= least
    return out


# ----------------------------------------------------------------------------- the phase


@dataclass(frozen=True)
class _Field:
    """A distance from the root regions, its slabs and tree, and the tips found in it."""

    d: np.ndarray  # (p,) float
    step: np.ndarray  # (pieces,) float slab spacing
    level: np.ndarray  # (p,) float d / step
    slabs: Slabs
    node_piece: np.ndarray  # (n,) int
    parent: np.ndarray  # (n,) int
    tips: np.ndarray  # (k,) int significant leaves
    owner: np.ndarray  # (n,) int
    count: np.ndarray  # (n,) int significant leaves below


def _field(s: Surface, geo: Geodesics, sources: np.ndarray, params: LockParams, diag: float):
    d = geo(sources)
    used = s.piece >= 0
    reach = s.per_piece(d, np.maximum)
    reach = np.where(np.isfinite(reach), reach, 0.0)
    step = np.maximum(
        reach / params.max_slabs, np.minimum(params.slab * diag, reach / params.min_slabs)
    )
    step = np.maximum(step, 1e-12 * diag)
    level = np.where(used, d / step[np.maximum(s.piece, 0)], 0.0)
    sl = collapse_loops(level_slabs(s, level))
    node_piece = np.zeros(sl.n, dtype=np.int64)
    node_piece[sl.pair_node] = s.tri_piece[sl.pair_tri]
    parent = slab_tree(sl)
    # a thin double-sided card or closed shell has a cross-section twice its width
    sig, owner, count = tips(
        parent, sl.slab, node_piece, step[node_piece], 0.5 * sl.width, params.min_length * diag,
        params.min_aspect, params.fork_aspect, params.fork_ratio,
    )  # fmt: skip
    return _Field(d, step, level, sl, node_piece, parent, sig, owner, count)


def _reroot(s: Surface, f: _Field, sources: np.ndarray, head: Head, margin: float) -> np.ndarray:
    """Pieces whose root region is not where they hang from.

    The root region of a piece with two or more free ends stands only when its potential lies
    well below (``margin`` x the piece's reach) that of the most root-like of them: the crown
    a lock over it or the bangs of a cap hang from, the trunk of fingers. Otherwise (a strand
    whose middle or side comes out a little nearer a head estimated off the mark) the piece is
    rooted at that free end instead. Returns the new sources ((p,) bool).
    """
    sl = f.slabs
    per_piece = np.bincount(f.node_piece[f.tips], minlength=s.n_pieces)
    if not (per_piece >= 2).any():
        return sources
    phi = s.potential(head)
    reach = s.per_piece(f.d, np.maximum)
    out = sources.copy()
    # every tip's end (its vertices within a slab of its farthest) and least potential there,
    # for all tips of such pieces at once
    tips = f.tips[per_piece[f.node_piece[f.tips]] >= 2]
    sel = np.flatnonzero(np.isin(sl.pair_node, tips))
    tv = _unique_rows(
        np.stack([np.repeat(sl.pair_node[sel], 3), s.tris[sl.pair_tri[sel]].ravel()], axis=1)
    )
    node, v = tv[:, 0], tv[:, 1]
    far = np.full(sl.n, -np.inf)
    np.maximum.at(far, node, f.d[v])
    end = f.d[v] >= far[node] - f.step[f.node_piece[node]]  # the end of the tip
    node, v = node[end], v[end]
    least = np.full(sl.n, np.inf)
    np.minimum.at(least, node, phi[v])
    for p in np.flatnonzero(per_piece >= 2):  # pieces with several free ends: tens
        mine = s.vertices_of(p)
        mine_tips = f.tips[f.node_piece[f.tips] == p]
        best = mine_tips[np.argmin(least[mine_tips])]  # the first of the most root-like
        if phi[mine[sources[mine]]].min() > least[best] - margin * reach[p]:
            out[mine] = False
            out[v[node == best]] = True
    return out


def _bowls(
    s: Surface, f: _Field, head: Head, caps: np.ndarray, cen: np.ndarray, bounds: np.ndarray
) -> np.ndarray:
    """(n_pieces,) bool: caps that are a bare bowl under the hair, no lock of their own.

    The centre line of a bowl's cross-sections (rings round the head) runs inside the head; a
    cap with locks of its own (lock sheets over a dome, cut apart by the hair's flow) has them
    along the hair, as far from the head centre as the cap itself.
    """
    out = np.zeros(s.n_pieces, dtype=bool)
    for p in np.flatnonzero(caps):  # caps: one or two
        r = float(np.median(np.linalg.norm(s.points[s.vertices_of(p)] - head.center, axis=1)))
        mine = np.flatnonzero(f.node_piece[f.tips] == p)
        depth = [  # how deep each lock's line dips towards the head centre
            np.linalg.norm(cen[bounds[k] : bounds[k + 1]] - head.center, axis=1).min()
            for k in mine
            if bounds[k + 1] > bounds[k]
        ]
        out[p] = bool(depth) and max(depth) < 0.5 * r
    return out


def wrapping(
    s: Surface,
    f: _Field,
    head: Head,
    scalp: float,
    spread: float = 0.5,
    near: float = 1.3,
    band: float = 1.05,
) -> np.ndarray:
    """(n,) bool: nodes that are part of a cap the locks hang from.

    A cap's cross-section lies on the scalp (its median distance from the head centre within
    ``near`` x ``scalp``, the scalp's radius) and spans a wide angle seen from the head centre
    (its points more than ``spread`` radians from their mean direction): a ring round the crown,
    a band across the head; with an up axis, starting above the head centre (it may run on down
    the head's sides). A lock is far narrower than the head; hair hanging below the head (a
    cape, a wide card) lies off the scalp. Every node
    between a cap's node and the root region is part of the cap too (the small rings round the
    crown).
    """
    sl = f.slabs
    rel = sl.seg_mid - head.center
    r = norms(rel)
    u = rel / np.maximum(r, 1e-300)[:, None]
    mean = group_sum(u, sl.seg_node, sl.n).astype(float)  # float when there are no segments
    mean /= np.maximum(np.linalg.norm(mean, axis=1), 1e-300)[:, None]
    angle = np.arccos(np.clip(np.einsum("ij,ij->i", u, mean[sl.seg_node]), -1.0, 1.0))
    widest = np.zeros(sl.n)
    np.maximum.at(widest, sl.seg_node, angle)
    count = np.bincount(sl.seg_node, minlength=sl.n)

    def median_within(limit: float) -> np.ndarray:
        """Nodes whose median distance (the (count // 2)-th least, inf for none) is within
        ``limit``: more than count // 2 of their points are, no sort needed."""
        return np.bincount(sl.seg_node[r <= limit], minlength=sl.n) > count // 2

    wide = (widest > spread) & median_within(near * scalp)
    out = wide.copy()
    levels = _by_level(sl.slab)
    if head.up is not None:
        # A cap rests on the head: it starts above the head centre and may run on down its
        # sides; a wide card hanging below the head never starts one.
        height = np.bincount(sl.seg_node, rel @ head.up, sl.n) / np.maximum(count, 1)
        out &= height > 0
        for nodes in reversed(levels):  # root first: a wide part below a cap continues it
            below = nodes[wide[nodes] & ~out[nodes] & (f.parent[nodes] >= 0)]
            out[below] = out[f.parent[below]]
    out |= _band(f, median_within(band * scalp), wide, levels)
    for nodes in levels:
        kids = nodes[out[nodes] & (f.parent[nodes] >= 0)]
        out[f.parent[kids]] = True
    return out


def _band(f: _Field, hug: np.ndarray, wide: np.ndarray, levels: list[np.ndarray]) -> np.ndarray:
    """(n,) bool: nodes of a narrow band lying on the scalp with its root region in its middle
    (a band over the head joining twin tails): the nodes reached from the root region through
    cross-sections that hug the scalp (``hug``), in pieces whose locks part at the root region
    and that have no ``wide`` ring (bangs part on their cap, and hug the forehead below it). A
    lock that leaves the scalp at once (an ahoge) has no such run, fingers fork down their
    trunk, and one lock alone parts from nothing."""
    sl = f.slabs
    on = np.zeros(sl.n, dtype=bool)
    for nodes in reversed(levels):  # root first
        top = f.parent[nodes] < 0
        on[nodes[top]] = hug[nodes[top]]
        kids = nodes[~top]
        on[kids] = hug[kids] & on[f.parent[kids]]
    child = np.flatnonzero((f.parent >= 0) & (f.count > 0))
    branches = np.bincount(f.parent[child], minlength=sl.n)
    # the locks part right at the root region, which lies between them (fingers fork lower)
    parting = on & (branches >= 2) & (sl.slab <= 3)
    # a cap is wide over several levels; a band only where its two sides part
    w = _unique_rows(np.c_[f.node_piece[wide], sl.slab[wide]])
    levels_wide = np.bincount(w[:, 0], minlength=int(f.node_piece.max(initial=0)) + 1)
    band = np.unique(f.node_piece[parting])
    band = band[levels_wide[band] < 3]
    return on & np.isin(f.node_piece, band)


def _tri_nodes(s: Surface, f: _Field) -> np.ndarray:
    """(t,) int: the node each triangle lies in at its mean level."""
    lv = f.level[s.tris]
    mean = (lv[:, 0] + lv[:, 1] + lv[:, 2]) / 3.0  # np.mean's sum, in its order
    lo, hi = f.slabs.tri_lo, f.slabs.tri_hi
    at = np.clip(np.floor(mean).astype(np.int64), lo, hi)
    return f.slabs.pair_node[f.slabs.tri_first + at - lo]


def _territories(s: Surface, f: _Field, small: np.ndarray, tri_node: np.ndarray) -> np.ndarray:
    """(t,) int lock of each triangle (-2: rides rigidly, a small piece).

    A triangle below one tip only is that tip's; one in a shared part goes to the tip steepest
    ascent of the distance leads its corners to, else to the nearest triangle that has one.
    """
    lock_of = np.full(f.slabs.n, -1, dtype=np.int64)
    lock_of[f.tips] = np.arange(len(f.tips))
    own = f.owner[tri_node]
    tri_lock = np.where(own >= 0, lock_of[np.maximum(own, 0)], -1)
    tri_lock[small[s.tri_piece]] = -2
    if not (tri_lock == -1).any():
        return tri_lock
    vlab = np.full(len(s.points), -1, dtype=np.int64)
    mine = tri_lock >= 0
    vlab[s.tris[mine].ravel()] = np.repeat(tri_lock[mine], 3)
    vlab = np.where(vlab >= 0, vlab, vlab[ascent(s, f.d)])
    todo = (s.piece >= 0) & (vlab < 0)
    todo[todo] = ~small[s.piece[todo]]
    if todo.any() and (vlab >= 0).any():
        _, _, near = dijkstra(
            _edge_graph(s), directed=False, indices=np.flatnonzero(vlab >= 0), min_only=True,
            return_predecessors=True,
        )  # fmt: skip
        fill = todo & (near >= 0)
        vlab[fill] = vlab[near[fill]]
    t3 = vlab[s.tris]
    vote = np.where(t3[:, 1] == t3[:, 2], t3[:, 1], t3[:, 0])
    return np.where(tri_lock == -1, vote, tri_lock)


def _stations(
    s: Surface,
    f: _Field,
    tri_lock: np.ndarray,
    n_locks: int,
    cap_tri: np.ndarray,
    tri_node: np.ndarray,
):
    """Each lock's share of every cross-section, rows root first: centroids (m, 3), half widths
    (m,), widths along the surface (m,), whether the row is closed (m,) bool, areas (m,), whether
    the row lies (mostly) in a cap (m,) bool, the bounds of each lock's rows ((n_locks + 1,) int)
    and each row's slab (m,) int.

    An open row's width along the surface is its iso-curve's run square to the lock's line (a
    level set cutting a card aslant is longer than the card is wide; a sheet curving round the
    head is wider than its chord); a closed row (a tube, a two-sided card) is as wide as its
    chord. A row's area is that of its lock's triangles in its slab, less the root region's.
    """
    sl = f.slabs
    seg_lock = tri_lock[sl.seg_tri]
    ok = seg_lock >= 0
    slab = sl.slab[sl.seg_node][ok]
    seg_len, mid = sl.seg_len[ok], sl.seg_mid[ok]
    stride = int(slab.max(initial=0)) + 1
    ukey, inv, order, new = _sort_unique(seg_lock[ok] * stride + slab)
    w = np.maximum(np.bincount(inv, seg_len, len(ukey)).astype(float), 1e-300)
    cen = group_sum(seg_len[:, None] * mid, inv, len(ukey))
    cen = cen.astype(float).reshape(-1, 3) / w[:, None]
    # each row's largest distance from its centroid: one reduceat over the sort (ufunc.at is
    # slow)
    spread = np.zeros(len(ukey))
    if len(ukey):
        spread = np.maximum.reduceat(norms(mid - cen[inv])[order], np.flatnonzero(new))
    on_cap = np.bincount(inv, seg_len * cap_tri[sl.seg_tri][ok], len(ukey)) > 0.5 * w
    lock = ukey // stride
    bounds = np.searchsorted(lock, np.arange(n_locks + 1))
    # the line's direction at each row: from the row before it to the row after, in its lock
    row = np.arange(len(ukey))
    last = max(len(ukey) - 1, 0)
    nxt, prv = np.minimum(row + 1, last), np.maximum(row - 1, 0)
    nxt, prv = np.where(lock[nxt] == lock, nxt, row), np.where(lock[prv] == lock, prv, row)
    t = cen[nxt] - cen[prv]
    t = (t / np.maximum(norms(t), 1e-300)[:, None])[inv]
    d = (sl.seg_b - sl.seg_a)[ok]
    run = np.bincount(inv, norms(d - np.einsum("ij,ij->i", d, t)[:, None] * t), len(ukey))
    closed = w > _OPEN_SECTION * 2.0 * spread
    across = np.where(closed, 2.0 * spread, run)
    # each triangle counts in the row of its lock and the slab of its mean level; one inside
    # the root region (every corner at distance 0) sweeps no length
    lv = f.level[s.tris]
    mine = np.flatnonzero(
        (tri_lock >= 0) & (np.maximum(np.maximum(lv[:, 0], lv[:, 1]), lv[:, 2]) > 0)
    )
    tkey = tri_lock[mine] * stride + sl.slab[tri_node[mine]]
    # each triangle's row by a table over the keys (locks x slabs: small), not a search
    size = int(max(ukey.max(initial=-1), tkey.max(initial=-1))) + 1
    row_of = np.full(size, -1, dtype=np.int64)
    row_of[ukey] = row
    at = row_of[tkey]
    hit = at >= 0
    area = np.bincount(at[hit], _tri_areas(s, mine[hit]), len(ukey))
    return cen, spread, across, closed, area, on_cap, bounds, ukey % stride


def _bands(
    f: _Field,
    quads: QuadMesh,
    segs: np.ndarray,
    slabs: np.ndarray,
    n: int,
    head: Head,
    q: np.ndarray,
    passes: int,
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """A wide lock's ``n`` evenly spaced bands: (line, widths, quads) each, root first.

    Each of its cross-sections (of its iso-curve segments ``segs``, ascending) in ``slabs`` is
    cut into ``n`` parts of equal length in order across it (round the up axis, where hair
    wraps round the head; else along its widest direction); a band's line joins its parts'
    centroids. Quads ``q`` go to the nearest band.
    """
    sl = f.slabs
    sel = segs[np.isin(sl.slab[sl.seg_node[segs]], slabs)]
    mid, length = sl.seg_mid[sel], sl.seg_len[sel]
    slab = sl.slab[sl.seg_node[sel]]
    rel = mid - head.center
    flat = rel - np.outer(rel @ head.up, head.up) if head.up is not None else None
    toward = flat.sum(axis=0) if flat is not None else None
    if toward is not None and np.linalg.norm(toward) > 1e-12 * max(float(np.abs(rel).max()), 1.0):
        # angle round the up axis, from the lock's own mean direction: no seam inside the lock
        e1 = toward / np.linalg.norm(toward)
        e2 = np.cross(head.up, e1)
        across = np.arctan2(flat @ e2, flat @ e1)
    else:
        axis = np.linalg.svd(mid - mid.mean(axis=0), full_matrices=False)[2][0]
        across = mid @ axis
    order = np.lexsort((across, slab))
    slab, length, mid = slab[order], length[order], mid[order]
    total = np.bincount(slab, length)[slab]
    before = np.cumsum(length) - length
    first = np.searchsorted(slab, slab)  # each slab's first row
    frac = (before - (np.cumsum(length) - length)[first] + 0.5 * length) / np.maximum(total, 1e-300)
    band = np.minimum((frac * n).astype(int), n - 1)
    out = []
    lines = []
    for k in range(n):  # bands: a few
        m = band == k
        _, inv = np.unique(slab[m], return_inverse=True)
        w = np.maximum(np.bincount(inv, length[m]), 1e-300)
        c = group_sum(length[m][:, None] * mid[m], inv, len(w)) / w[:, None]
        if len(c) >= 2:
            lines.append((polyline.smooth(c, passes), w))
    if len(lines) < 2:
        return []
    qc = quads.points[quads.quads[q]]
    centre = (((qc[:, 0] + qc[:, 1]) + qc[:, 2]) + qc[:, 3]) / 4.0  # mean(axis=1), its order
    near = _nearest_line(centre, [ln for ln, _ in lines])
    for k, (ln, w) in enumerate(lines):
        if (near == k).any():
            out.append((ln, w, q[near == k]))
    return out


def _nearest_line(points: np.ndarray, lines: list[np.ndarray]) -> np.ndarray:
    """(n,) int: the line of ``lines`` (each (s, 3) float, s >= 2) nearest each point, the
    first of equals. Every segment of every line is tried at once, in blocks of points, by
    :func:`polyline.point_segment_distance`'s formulas (a call per line and its k-d tree cost
    more on a lock's few bands), by coordinate columns: (points, segments) planes are far
    quicker than rows of 3 (its einsum sums them otherwise: last-bit differences)."""
    a = np.concatenate([ln[:-1] for ln in lines])
    ab = np.concatenate([np.diff(ln, axis=0) for ln in lines])
    den = np.einsum("ij,ij->i", ab, ab)
    den = np.where(den > 0, den, 1.0)
    starts = np.cumsum([0] + [len(ln) - 1 for ln in lines[:-1]])
    a, ab, p = a.T, ab.T, np.ascontiguousarray(np.asarray(points, dtype=float).T)
    out = np.empty(len(points), dtype=np.int64)
    step = max(1, (1 << 16) // len(den))
    for lo in range(0, len(points), step):  # blocks of points: bounded memory
        ap = [p[k, lo : lo + step, None] - a[k] for k in range(3)]
        t = np.clip((ap[0] * ab[0] + ap[1] * ab[1] + ap[2] * ab[2]) / den, 0.0, 1.0)
        x = [ap[k] - t * ab[k] for k in range(3)]  # from the nearest point of each segment
        d2 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2]
        d2 = np.minimum.reduceat(d2, starts, axis=1)
        out[lo : lo + step] = np.argmin(np.sqrt(d2), axis=1)  # ties as among the distances
    return out


def _clean_strands(
    lock_quads: np.ndarray,
    strands: list[Strand],
    quad_strand: np.ndarray,
    strand_sheet: np.ndarray,
    strand_size: np.ndarray,
) -> list[Strand]:
    """The paper's strands a lock is exactly, or [].

    One strand (a pillar, a belt) when it and the lock share 90% of each other's quads; or the
    bands of one card (a sheet several chains wide) when together they cover 90% of the lock and
    each lies 90% inside it. ``strand_size`` (n_strands,) int: each strand's quad count.
    """
    own = quad_strand[lock_quads]
    own = own[own >= 0]
    if len(own) < 0.9 * len(lock_quads) or len(lock_quads) == 0:
        return []
    if own.min() == own.max():  # one strand (most locks): no unique
        ids, inside = own[:1], np.array([len(own)])
    else:
        ids, inside = np.unique(own, return_counts=True)  # a quad is one strand's: count = share
    if (inside < 0.9 * strand_size[ids]).any() or any(strands[i].bit for i in ids):
        return []
    if len(ids) == 1:
        return [strands[int(ids[0])]]
    sheet = strand_sheet[ids]
    if sheet[0] >= 0 and (sheet == sheet[0]).all():
        return [strands[int(i)] for i in ids]
    return []


def _width_axes(locks: list[Lock], quads: QuadMesh, samples: np.ndarray) -> np.ndarray:
    """(n, k, 3) float: the direction across each lock at each of its ``samples`` ((n, k, 3)
    float, along its line): the widest spread, square to the line, of the centres of its quads
    nearest that sample (any unit vector square to the line where a section is one point)."""
    n, k = samples.shape[:2]  # k >= 2
    tangent = np.gradient(samples, axis=1)
    tangent /= np.maximum(norms(tangent), 1e-300)[..., None]
    owner = np.repeat(np.arange(n), [len(lk.quads) for lk in locks])
    q = np.concatenate([lk.quads for lk in locks] + [np.zeros(0, np.int64)])
    centre = quads.points[quads.quads[q]].mean(axis=1)
    # each centre's nearest sample of its own lock, by coordinate planes (no (m, k, 3) array)
    d2 = sum((centre[:, None, c] - samples[owner, :, c]) ** 2 for c in range(3))
    at = owner * k + np.argmin(d2, axis=1)
    rel = centre - samples.reshape(-1, 3)[at]
    t = tangent.reshape(-1, 3)[at]
    rel -= np.einsum("ij,ij->i", rel, t)[:, None] * t
    vecs = np.linalg.eigh(group_scatter(rel, at, n * k))[1]  # eigenvalues ascend
    return vecs[:, :, 2].reshape(n, k, 3)  # the widest


def merge_layers(
    locks: list[Lock], quads: QuadMesh, closeness: float, depth: float | None = None
) -> list[Lock]:
    """Locks that lie on one another (layered sheets, an inner and an outer shell of one lock)
    as one.

    Two locks are layers of one when most (60%) of the points along one's line lie beside the
    other's line (projecting inside it, not past its ends), running the same way. A point is
    beside a line nearer than ``closeness`` x the narrower lock's width, or over it: across the
    other lock's width nearer than ``closeness`` x the narrower width and off its face (square
    to its width and line) nearer than ``depth`` x that (``closeness`` when None). Locks side
    by side are about a width apart across it, so a row of neighbours never chains together;
    cards stacked into one lock lie over each other, a gap or a few apart off their faces. A
    merged lock runs along its longest layer's line (or the mean of layers as long as each
    other) and owns all their quads.
    """
    n = len(locks)
    if n < 2:
        return locks
    depth = closeness if depth is None else depth
    f = np.linspace(0.0, 1.0, 12)
    samples = np.stack([polyline.at_fractions(lk.line, f) for lk in locks])  # (n, 12, 3)
    width = np.array(
        [max(short_median(lk.widths) if len(lk.widths) else 0.0, 1e-12) for lk in locks]
    )
    length = np.array([polyline.length(lk.line) for lk in locks])
    from scipy.spatial import cKDTree

    # candidates: locks with several points along their lines within either's merge distance;
    # the samples of two lines beside each other lie up to half a sample spacing apart along them
    reach = np.hypot(closeness, depth) * width + 0.5 * length / (len(f) - 1)
    flat = samples.reshape(-1, 3)
    near = cKDTree(flat).query_pairs(r=float(reach.max()), output_type="ndarray")
    who = near // len(f)
    gap = norms(flat[near[:, 0]] - flat[near[:, 1]])
    who = who[(who[:, 0] != who[:, 1]) & (gap <= np.maximum(reach[who[:, 0]], reach[who[:, 1]]))]
    lock_pairs, hits = _unique_rows(np.sort(who, axis=1), return_counts=True)
    pairs = lock_pairs[hits >= 4]
    blob = np.array([lk.kind == "blob" for lk in locks])
    pairs = pairs[~(blob[pairs[:, 0]] | blob[pairs[:, 1]])]
    if len(pairs) == 0:
        return locks
    # both directions of every pair, a's samples against b's line, all pairs at once
    ab = np.concatenate([pairs, pairs[:, ::-1]])
    a, b = ab[:, 0], ab[:, 1]
    d, at, off, tangent = _project_rows(samples[a], [lk.line for lk in locks], b)
    inside = (at > 0) & (at < length[b][:, None])
    # beside, against the narrower width: a narrow strip lying on a wide card, near its line, is
    # a lock of its own (artists bone such strips apart), not a layer of the card
    narrow = np.minimum(width[a], width[b])[:, None]
    beside = inside & (d <= closeness * narrow)
    # ... or over it: the offset split across b's width and off its face, at b's sample nearest
    # each foot, where only that can put most of a beside b
    could = inside & (d <= np.hypot(closeness, depth) * narrow)
    r = np.flatnonzero(((beside | could).mean(axis=1) >= 0.6) & (beside.mean(axis=1) < 0.6))
    if len(r):
        used = np.unique(b[r])
        axes = np.zeros_like(samples)
        axes[used] = _width_axes([locks[i] for i in used], quads, samples[used])
        frac = np.clip(at[r] / np.maximum(length[b[r]], 1e-300)[:, None], 0.0, 1.0)
        across = axes[b[r][:, None], np.rint(frac * (len(f) - 1)).astype(np.int64)]
        t = tangent[r]
        across -= np.einsum("rkc,rkc->rk", across, t)[..., None] * t
        across /= np.maximum(norms(across), 1e-300)[..., None]
        lateral = np.abs(np.einsum("rkc,rkc->rk", off[r], across))
        normal = np.sqrt(np.maximum(d[r] ** 2 - lateral**2, 0.0))
        over = (lateral <= closeness * narrow[r]) & (normal <= depth * narrow[r])
        beside[r] |= could[r] & over
    # the same way: the first and last points beside it run along it from root to tip
    first = np.argmax(beside, axis=1)
    last = beside.shape[1] - 1 - np.argmax(beside[:, ::-1], axis=1)
    k = np.arange(len(a))
    ok = (beside.mean(axis=1) >= 0.6) & (at[k, last] > at[k, first])
    good = pairs[ok[: len(pairs)] | ok[len(pairs) :]].tolist()
    if not good:
        return locks
    g = np.asarray(good)
    _, label = components(g[:, 0], g[:, 1], n)
    out = []
    for lab in np.unique(label):  # groups: as many as locks at most
        members = [locks[k] for k in np.flatnonzero(label == lab)]
        if len(members) == 1:
            out.append(members[0])
            continue
        longest = max(members, key=lambda lk: polyline.length(lk.line))
        lens = np.array([polyline.length(lk.line) for lk in members])
        line = longest.line
        if lens.min() >= 0.8 * lens.max():
            weights = np.array([len(lk.quads) for lk in members], float)
            line = polyline.mean_line([lk.line for lk in members], weights)
        q = np.concatenate([lk.quads for lk in members])
        widths = np.interp(
            np.linspace(0, 1, len(line)), np.linspace(0, 1, len(longest.widths)), longest.widths
        )
        edge = next((lk.cap_edge for lk in members if lk.cap_edge is not None), None)
        out.append(Lock("lock", longest.piece, line, widths, q, longest.root_method, edge))
    return out


def _project_rows(
    pts: np.ndarray, lines: list[np.ndarray], which: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Distance from every point of each row of ``pts`` ((r, k, 3) float) to the line
    ``lines[which[row]]`` and the arc-length position of its nearest point ((r, k) each), the
    offset from that nearest point to the point and the direction of the segment it lies on
    ((r, k, 3) each; zero for a line of one point), all rows at once: each point tries every
    segment of its row's line, the first of the nearest wins, by
    :func:`polyline.point_segment_distance`'s formulas (a call per line costs far more on the
    short lines here; its einsum sums the coordinates otherwise: last-bit differences)."""
    r, k = pts.shape[:2]
    dist, pos = np.zeros((r, k)), np.zeros((r, k))
    off, tangent = np.zeros((r, k, 3)), np.zeros((r, k, 3))
    if r == 0:
        return dist, pos, off, tangent
    used = np.unique(which)
    single = np.array([len(lines[i]) < 2 for i in used], dtype=bool)
    # each line's segments: start, direction, squared length (1 if none), start's arc length
    a, dr, den, cum0, seg_len, n_seg = [], [], [], [], [], np.zeros(len(lines), dtype=np.int64)
    for i in used[~single]:  # lines with a neighbour: tens to hundreds
        ln = np.asarray(lines[i], dtype=float)
        step = np.diff(ln, axis=0)
        sq = np.einsum("ij,ij->i", step, step)
        cum = polyline.arc_length(ln)
        a.append(ln[:-1])
        dr.append(step)
        den.append(np.where(sq > 0, sq, 1.0))
        cum0.append(cum[:-1])
        seg_len.append(np.diff(cum))
        n_seg[i] = len(step)
    rows = np.flatnonzero(n_seg[which] > 0)
    if len(rows):
        a, dr, den, cum0, seg_len = (np.concatenate(x) for x in (a, dr, den, cum0, seg_len))
        seg_start = np.cumsum(n_seg) - n_seg
        row_n = n_seg[which[rows]]
        row, seg = _ranges(seg_start[which[rows]], seg_start[which[rows]] + row_n - 1)
        # by coordinate columns, (row-segment, k) planes: far quicker than rows of 3
        at_row = rows[row]
        ap = [pts[at_row, :, c] - a[seg, c][:, None] for c in range(3)]
        d = [dr[seg, c][:, None] for c in range(3)]
        t = np.clip((ap[0] * d[0] + ap[1] * d[1] + ap[2] * d[2]) / den[seg][:, None], 0.0, 1.0)
        x = [ap[c] - t * d[c] for c in range(3)]  # from the nearest point of each segment
        d2 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2]
        start = np.cumsum(row_n) - row_n
        least = np.minimum.reduceat(d2, start, axis=0)
        at = np.where(d2 == least[row], np.arange(len(row))[:, None], len(row))
        best = np.minimum.reduceat(at, start, axis=0)  # (rows, k) the first nearest
        col = np.arange(k)
        dist[rows] = np.sqrt(least)
        pos[rows] = cum0[seg[best]] + t[best, col] * seg_len[seg[best]]
        step = dr[seg[best]]  # (rows, k, 3)
        tangent[rows] = step / np.maximum(norms(step), 1e-300)[..., None]
        for c in range(3):
            off[rows, :, c] = x[c][best, col]
    for i in used[single]:  # one point: the distance to it
        mine = np.flatnonzero(which == i)
        dist[mine] = np.linalg.norm(pts[mine] - np.asarray(lines[i], float)[0], axis=2)
    return dist, pos, off, tangent


def _hull_may_cut_head(head: Head, hair: np.ndarray) -> bool:
    """Whether the head estimate may sit too high because the hair's hull, inside which it is
    sought, ends above the head's centre: the hair reaches less than the estimate's empty ball
    (its distance to the nearest hair) below it, as a bare cap with a few tufts does. Longer
    hair reaches round the head and its estimate stands (and the bare-bowl search, a pass over
    every vertex, is spared). Up unknown: it may."""
    if head.up is None or not len(hair):
        return True
    up = np.asarray(head.up, dtype=float)
    up = up / np.linalg.norm(up)
    below = float(np.asarray(head.center, dtype=float) @ up - np.min(hair @ up))
    return below <= empty_radius(hair, head.center)


def refit_on_caps(
    head: Head, quads: list[QuadMesh], locks: list[Locks], diag: float
) -> Head | None:
    """A head estimated from the hair, refitted as the sphere through the bare scalp caps found
    under it, and the pieces that are a bowl over the head round the estimate whatever grows
    from them (:func:`~hairrig_usd.stages.roots.bowls_over`: a bare cap two tufts grow from);
    None when the head was not estimated or no cap was found."""
    if not head.method.startswith("estimated"):
        return None
    pts = [q.points[np.unique(q.quads[lk.cap_quads])] for q, lk in zip(quads, locks)]
    hair = np.concatenate([q.points for q in quads])
    if _hull_may_cut_head(head, hair):
        for q, lk in zip(quads, locks):
            piece = np.array(lk.quad_piece)
            piece[lk.cap_quads] = -1  # found already
            found = bowls_over(head.center, head.up, q.points, q.quads, piece, hair)
            pts += [q.points[v] for v in found]
    pts = np.concatenate(pts + [np.zeros((0, 3))])
    if len(pts) < 4:
        return None
    center, radius = fit_sphere(pts)
    if not (np.isfinite(center).all() and 0 < radius < diag):
        return None
    return Head(center, head.up, "estimated from the scalp cap")


def _strand_locks(
    quads: QuadMesh,
    q: np.ndarray,
    root: np.ndarray,
    paper: list[Strand],
    piece: int,
    method: str,
    cap_edge: np.ndarray | None = None,
) -> list[Lock]:
    """Locks along the paper's strands ``paper`` covering quads ``q``, each line rooted at its
    end nearer ``root``; quads of none of them go to the nearest one."""
    lines = []
    for st in paper:
        c = np.asarray(st.centerline, float)
        flip = point_distance(c[-1], root) < point_distance(c[0], root)
        lines.append(c[::-1] if flip else c)
    if len(paper) == 1 and len(q):  # one strand (most such locks): it has every quad
        st, c = paper[0], lines[0]
        return [Lock(st.kind, piece, c, np.full(len(c), st.width), q.copy(), method, cap_edge)]
    band = np.full(len(q), -1, dtype=np.int64)
    mine = np.zeros(quads.n_quads, dtype=bool)
    for j, st in enumerate(paper):  # membership by a mask over the quads: no sort
        if st.quads is None:
            continue
        mine[st.quads] = True
        band[mine[q]] = j
        mine[st.quads] = False
    if (band < 0).any():
        centre = quads.points[quads.quads[q[band < 0]]].mean(axis=1)
        dist = [polyline.point_segment_distance(centre, c)[0] for c in lines]
        band[band < 0] = np.argmin(np.stack(dist), axis=0)
    return [
        Lock(st.kind, piece, c, np.full(len(c), st.width), q[band == j], method, cap_edge)
        for j, (st, c) in enumerate(zip(paper, lines))
        if (band == j).any()
    ]


@dataclass(frozen=True)
class _Paper:
    """The paper's strands of one mesh, indexed for asking whether a lock is exactly some."""

    strands: list[Strand]
    quad_strand: np.ndarray  # (q,) int strand of each quad, -1 for none
    strand_sheet: np.ndarray  # (n,) int card (belt sheet) of each strand, -1 for none
    strand_size: np.ndarray  # (n,) int quads of each strand

    @classmethod
    def of(cls, n_quads: int, strands: list[Strand], sheets: tuple[tuple[int, ...], ...]):
        quad_strand = np.full(n_quads, -1, dtype=np.int64)
        for i, st in enumerate(strands):
            if st.quads is not None and len(st.quads):
                quad_strand[st.quads] = i
        belt_sheet = {b: k for k, group in enumerate(sheets) for b in group}
        sheet = [belt_sheet.get(st.belts[0], -1) if st.belts else -1 for st in strands]
        size = np.bincount(quad_strand[quad_strand >= 0], minlength=len(strands))
        return cls(strands, quad_strand, np.asarray(sheet, dtype=np.int64), size)

    def clean(self, q: np.ndarray) -> list[Strand]:
        """The strands quads ``q`` are exactly, with a line to follow (see _clean_strands)."""
        found = _clean_strands(
            q, self.strands, self.quad_strand, self.strand_sheet, self.strand_size
        )
        return [st for st in found if len(st.centerline) >= 2]


def _roots_and_caps(s: Surface, head: Head, params: LockParams, diag: float):
    """Each piece's root region and how it was found, and which pieces are scalp caps: a bowl
    other pieces grow from, which those pieces then start on (locks lying on it do not)."""
    sources, methods = root_sources(s, head, params.root_band)
    touch = params.touch * diag
    caps, growers = find_cap_pieces(s, sources, head, touch)
    if caps.any():
        sources, methods = root_sources(
            s, head, params.root_band, s.tris[caps[s.tri_piece]], touch, growers
        )
    return sources, methods, caps


def _sheet_bands(
    chords: np.ndarray,
    across: np.ndarray,
    closed: np.ndarray,
    area: np.ndarray,
    length: float,
    max_aspect: float,
    most: int,
) -> tuple[int, float]:
    """A lock's bands by the sheet rule (:func:`sheet_chain_count`) and its length, from its rows
    (chords, widths along the surface, closed, areas) and its line's ``length``.

    An open sheet is as wide as its rows run across it along its surface (their median) and as
    long as its area over that width: its line, through the rows' centroids, runs long where the
    rows are not square across it (level sets from part of its top edge meet its far edge
    aslant), and its chord cuts a sheet curving round the head short. Either reading of its size
    can fall short (its rows' run shrinks where they slant to a line wobbling over a cap), so it
    is banded by the one that finds it wider. A tube or a two-sided card (most rows closed) is its
    rows' chord wide and its line long.
    """
    n = sheet_chain_count(short_median(chords), length, max_aspect, most)
    if 2 * int(np.count_nonzero(closed)) >= len(closed):
        return n, length
    wide = short_median(across)
    long = float(area.sum()) / max(wide, 1e-300)
    return max(n, sheet_chain_count(wide, long, max_aspect, most)), min(length, long)


# per piece, each lock's (root method, centre line, widths, quads, cap edge, line length)
_Found = dict[int, list[tuple[str, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, float]]]


def _lock_lines(
    s: Surface,
    f: _Field,
    quads: QuadMesh,
    head: Head,
    params: LockParams,
    sheet_max_aspect: float,
    tip_nodes: np.ndarray,
    tri_lock: np.ndarray,
    lock_quads: np.ndarray,
    rows: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    methods: list[str],
    min_length: float,
) -> _Found:
    """Per piece, each lock's (root method, centre line, widths, quads, cap edge, line length),
    root first.

    ``rows``: the locks' cross-section stations (centroids, half widths, widths along the
    surface, closed, areas, on a cap, bounds per lock, slab). Below a cap a lock's line starts
    ``cap_lead`` lock widths above where it leaves it, as a rigger roots bangs at the hairline,
    not the crown, and a lock that hangs less than ``min_length`` below it is none (the cap's
    rim rides with the cap); a lock wider than ``sheet_max_aspect`` x its length (by
    :func:`_sheet_bands`) gives evenly spaced bands.
    """
    cen, spread, across, closed, area, on_cap, bounds, row_slab = rows
    # a lock whose own branch starts at its piece's root region, beside another, is split there
    start = np.full(f.slabs.n, np.iinfo(np.int64).max)
    owned = f.owner >= 0
    np.minimum.at(start, f.owner[owned], f.slabs.slab[owned])
    per_piece = np.bincount(f.node_piece[tip_nodes], minlength=s.n_pieces)
    # each lock's quads, ascending: one sort instead of a pass over all quads per lock
    by_lock = np.argsort(lock_quads, kind="stable")
    lock_start = np.searchsorted(lock_quads[by_lock], np.arange(len(tip_nodes) + 1))
    found: _Found = {}
    seg_start = seg_by_lock = None  # each lock's iso-curve segments, made for the first wide one
    for k, tip in enumerate(tip_nodes):  # locks: tens to hundreds
        a, b = bounds[k], bounds[k + 1]
        q = by_lock[lock_start[k] : lock_start[k + 1]]
        if b - a < 2 or len(q) == 0:
            continue
        piece = int(f.node_piece[tip])
        method = methods[piece]
        if per_piece[piece] >= 2 and start[tip] <= 1 and method == "head distance":
            method = "split at the scalp"
        free = np.flatnonzero(~on_cap[a:b])
        if len(free) == 0 or polyline.length(cen[a + free[0] : b]) < min_length:
            continue  # it does not hang from the cap (its rim): it rides with it
        lead = int(np.ceil(params.cap_lead * 2.0 * spread[a + free[0]] / f.step[piece]))
        edge = cen[a + free[0]].copy() if free[0] > 0 else None  # where it leaves the cap
        a = a + max(int(free[0]) - lead, 0)
        if b - a < 2:
            continue
        # centroids of coarse or irregular triangles wobble about the axis: smooth them
        line = polyline.smooth(cen[a:b], params.smooth)
        widths = 2.0 * spread[a:b]
        length = polyline.length(line)
        n, long = _sheet_bands(
            widths, across[a:b], closed[a:b], area[a:b], length, sheet_max_aspect, params.max_bands
        )
        if n == 1:
            found.setdefault(piece, []).append((method, line, widths, q, edge, length))
            continue
        if seg_by_lock is None:
            seg_lock = tri_lock[f.slabs.seg_tri]
            seg_by_lock = np.argsort(seg_lock, kind="stable")
            seg_start = np.searchsorted(seg_lock[seg_by_lock], np.arange(len(tip_nodes) + 1))
        segs = seg_by_lock[seg_start[k] : seg_start[k + 1]]
        for band_line, band_w, band_q in _bands(
            f, quads, segs, row_slab[a:b], n, head, q, params.smooth
        ):
            # a band's line sweeps along the tip edge where level sets cut the sheet aslant: it
            # runs no longer than its sheet
            band_len = min(polyline.length(band_line), long)
            band = (method, band_line, band_w, band_q, edge, band_len)
            found.setdefault(piece, []).append(band)
    return found


def _with_evidence(found, quads: QuadMesh, paper: _Paper | None) -> tuple[list[Lock], dict]:
    """The locks, each on the paper's exact strand lines where it is exactly some, else on its
    level-set line; and how many lines came from each."""
    locks: list[Lock] = []
    evidence: dict[str, int] = {}

    def add(new: list[Lock], how: str) -> None:
        evidence[how] = evidence.get(how, 0) + len(new)
        locks.extend(new)

    strand_len: dict[int, float] = {}  # each strand's line length, by id: asked per lock

    def clean(q: np.ndarray, length: float) -> list[Strand]:
        """The paper's strands quads ``q`` are exactly, when each runs the lock's ``length``
        (belts running across a strip make short strands: their lines are no lock's)."""
        found = paper.clean(q) if paper is not None else []
        for st in found:
            if id(st) not in strand_len:
                strand_len[id(st)] = polyline.length(st.centerline)
            if strand_len[id(st)] < 0.7 * length:
                return []
        return found

    for piece, items in found.items():
        # A piece that is exactly the paper's strands (one pillar, the bands of a card) and is
        # not split at its root takes their lines, however many free ends its level sets have
        # (the corners of a wide card's edge).
        whole = np.concatenate([it[3] for it in items])
        split = any(m == "split at the scalp" for m, *_ in items)
        lengths = [it[5] for it in items]
        strands = clean(whole, max(lengths)) if len(items) >= 2 and not split else []
        if strands:
            main = max(items, key=lambda it: len(it[3]))
            add(
                _strand_locks(quads, whole, main[1][0], strands, piece, items[0][0], main[4]),
                "strand lines",
            )
            continue
        for method, line, widths, q, edge, length in items:
            strands = clean(q, length)
            if strands:
                add(_strand_locks(quads, q, line[0], strands, piece, method, edge), "strand lines")
            else:
                add([Lock("lock", piece, line, widths, q, method, edge)], "level sets")
    return locks, evidence


def _report(params: LockParams, n_small: int, n_cap: int) -> tuple[Diagnostic, ...]:
    diags = []
    if n_small:
        diags.append(
            Diagnostic(
                "small-pieces",
                f"{n_small} piece(s) smaller than {params.min_piece:.0%} of the hair ride "
                "rigidly on the head",
                "info",
                count=n_small,
            )
        )
    if n_cap:
        diags.append(
            Diagnostic(
                "scalp-cap",
                f"{n_cap} quad(s) of a scalp cap ride rigidly on the head",
                "info",
                count=n_cap,
            )
        )
    return tuple(diags)


@dataclass(frozen=True)
class LockSurface:
    """What the lock phase makes of a mesh before it knows where the head is: its surface and
    the geodesic solver over it (None when it has no pieces). The heat method's factorisation is
    most of a small mesh's cost, so the cut round a refitted head reuses it."""

    surface: Surface
    geodesics: Geodesics | None


def lock_surface(
    quads: QuadMesh, params: LockParams, exclude: np.ndarray | None = None
) -> LockSurface:
    """The surface of ``quads`` less the ``exclude`` (q,) bool quads, and its solver."""
    keep = np.ones(quads.n_quads, dtype=bool) if exclude is None else ~np.asarray(exclude, bool)
    s = surface(quads, keep)
    if s.n_pieces == 0:
        return LockSurface(s, None)
    return LockSurface(s, Geodesics(s, params.geodesics, params.robust_heat, params.heat_limit))


def find_locks(
    quads: QuadMesh,
    strands: list[Strand],
    head: Head,
    params: LockParams,
    diag: float,
    *,
    exclude: np.ndarray | None = None,
    sheets: tuple[tuple[int, ...], ...] = (),
    sheet_max_aspect: float = 0.5,
    prepared: LockSurface | None = None,
) -> Locks:
    """The locks of one mesh (see the module notes).

    ``strands`` are the paper's strands of this mesh (clean evidence for centre lines) and
    ``sheets`` the groups of belts side by side in one card (``Belts.sheets``);
    ``exclude`` (q,) bool marks quads handled elsewhere (hair balls). A lock wider than
    ``sheet_max_aspect`` x its length gets evenly spaced chains, as a card does.

    ``prepared``: :func:`lock_surface` of these ``quads``, ``params`` and ``exclude``, made
    once for the cuts round each head the pipeline tries (built here when not given).
    """
    nq = quads.n_quads
    prepared = prepared or lock_surface(quads, params, exclude)
    s, geo = prepared.surface, prepared.geodesics
    if geo is None:
        none = np.full(nq, -1, np.int64)
        return Locks((), none, none, np.zeros(0, np.int64))
    if geo.fell_back:  # a heat solve went wrong in an earlier cut: a new solver may not
        geo = Geodesics(s, params.geodesics, params.robust_heat, params.heat_limit)
    sources, methods, caps = _roots_and_caps(s, head, params, diag)
    small = s.sizes < params.min_piece * diag
    f = _field(s, geo, sources, params, diag)
    again = _reroot(s, f, sources, head, params.split_margin)
    if not np.array_equal(again, sources):
        f = _field(s, geo, again, params, diag)
    # the scalp's radius: the root regions lie on it
    scalp = float(np.median(np.linalg.norm(s.points[again] - head.center, axis=1)))
    tri_node = _tri_nodes(s, f)
    cap_tri = wrapping(s, f, head, scalp)[tri_node]
    tri_lock = _territories(s, f, small, tri_node)
    cen, spread, across, closed, area, on_cap, bounds, row_slab = _stations(
        s, f, tri_lock, len(f.tips), cap_tri, tri_node
    )

    # a bare bowl under the hair rides rigidly, as do small pieces: their locks are dropped
    bowls = caps & _bowls(s, f, head, caps, cen, bounds)
    cap_q = np.zeros(nq, dtype=bool)
    cap_q[s.tri_quad[bowls[s.tri_piece]]] = True
    keep_tip = ~(small | bowls)[f.node_piece[f.tips]]
    renum = np.where(keep_tip, np.cumsum(keep_tip) - 1, -2)
    tri_lock = np.where(tri_lock >= 0, renum[np.maximum(tri_lock, 0)], tri_lock)
    kept = np.concatenate(
        [np.arange(bounds[k], bounds[k + 1]) for k in np.flatnonzero(keep_tip)] + [np.zeros(0, int)]
    )
    bounds = np.concatenate([[0], np.cumsum(np.diff(bounds)[keep_tip])])
    rows = (cen, spread, across, closed, area, on_cap)
    rows = (*(x[kept] for x in rows), bounds, row_slab[kept])
    # a cap the locks hang from rides rigidly; each lock owns its part below it
    lock_quads = np.full(nq, -1, dtype=np.int64)
    np.maximum.at(lock_quads, s.tri_quad, np.where(cap_tri, -2, tri_lock))  # 2 triangles a quad
    found = _lock_lines(
        s, f, quads, head, params, sheet_max_aspect, f.tips[keep_tip], tri_lock, lock_quads,
        rows, methods, params.min_length * diag,
    )  # fmt: skip
    paper = _Paper.of(nq, strands, sheets) if params.strand_lines else None
    locks, evidence = _with_evidence(found, quads, paper)
    layered = len(locks)
    if params.merge_layers:
        locks = merge_layers(locks, quads, params.layer_closeness, params.layer_depth)
    layered -= len(locks)
    quad_lock = np.full(nq, -1, dtype=np.int64)
    for k, lk in enumerate(locks):
        quad_lock[lk.quads] = k
    quad_piece = np.full(nq, -1, dtype=np.int64)
    quad_piece[s.tri_quad] = s.tri_piece
    stats = {
        "locks": len(locks),
        "pieces": s.n_pieces,
        "small_pieces": int(small.sum()),
        "cap_pieces": int(bowls.sum()),
        "caps_with_locks": int((caps & ~bowls).sum()),
        "cap_quads": int(cap_q.sum()),
        "slab_nodes": f.slabs.n,
        "layers_merged": layered,
        "rigid_quads": int((quad_lock < 0).sum()),
        "geodesics": geo.engine,
    }
    stats.update({f"line: {k}": v for k, v in evidence.items()})
    diags = _report(params, int(small.sum()), int(cap_q.sum()))
    return Locks(tuple(locks), quad_lock, quad_piece, np.flatnonzero(cap_q), stats, diags)
