"""Strands: the paper's units of hair along belts and pillars, with their centre lines.

A strand is a pillar (its centre line joins node-face centroids), a sheet (a card several belts
wide: one strand along its middle while it is narrow for its length, else a few evenly spaced
ones, each along the middle of a band of neighbouring belts) or a lone belt (node-edge centres).
Pillars side by side along one flat bundle are treated like the belts of a card. Strands are
evidence for the locks (:mod:`.locks`): where a lock is exactly one strand, or the bands of one
card, their exact centre lines are its chains' lines. ``bit`` marks closed rings, strands
shorter than the length threshold and stubby ones, which are no lock's line.

Closed round pieces such as hair balls (:func:`round_pieces`) get a single bone each instead
(:func:`~hairrig_usd.stages.chains.blob_bones`) or ride rigidly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import sparse

from ..geometry import polyline
from ..types import Belts, Pillars, QuadMesh, StrandKind


@dataclass(frozen=True)
class Strand:
    kind: StrandKind
    belts: tuple[int, ...]
    centerline: np.ndarray  # (s, 3) float, in belt order (not yet root first)
    width: float  # across the strand (diameter of a tube, width of a card)
    quads: np.ndarray | None = None  # (k,) int quads it owns; None = its belts' quads
    end_widths: tuple[float, float] = (0.0, 0.0)  # across the strand at its first / last point
    bit: bool = False  # no chain of its own (ring, short or stubby)
    reason: str = ""  # why it is a bit

    @property
    def length(self) -> float:
        return polyline.length(self.centerline)


def _bands(widths: np.ndarray, n: int) -> list[np.ndarray]:
    """Split belts (widths in order across a card) into ``n`` contiguous bands of equal width."""
    if n == 1 and len(widths):  # widths are finite lengths: every belt is in band 0
        return [np.arange(len(widths))]
    edges = np.concatenate([[0.0], np.cumsum(widths)])
    mids = 0.5 * (edges[:-1] + edges[1:]) / max(edges[-1], 1e-300)
    band = np.minimum((mids * n).astype(int), n - 1)
    return [np.flatnonzero(band == k) for k in range(n) if (band == k).any()]


def sheet_chain_count(width: float, length: float, max_aspect: float, belts: int) -> int:
    """Chains for a card ``width`` wide and ``length`` long: one while width <= max_aspect x
    length, else as many as keep each band that narrow (never more than it has belts)."""
    if length <= 0 or max_aspect <= 0:
        return 1
    return int(min(belts, max(1, np.ceil(width / (max_aspect * length) - 1e-9))))


def _pillar_strands(
    quads: QuadMesh, belts: Belts, pillars: Pillars, max_aspect: float
) -> list[Strand]:
    """One strand per pillar, except that pillars side by side along one flat bundle (sharing a
    row of vertices over at least half their stations) are treated like the belts of a card:
    one strand along their middle while the bundle is narrow for its length, else evenly spaced
    bands of neighbouring pillars."""
    ps = pillars.pillars
    if not ps:
        return []
    lines = [np.asarray(p.centers, dtype=float) for p in ps]
    radii = [np.asarray(p.radii, dtype=float) for p in ps]
    widths = np.array([2 * float(np.mean(r)) if len(r) else 0.0 for r in radii])
    rows, cols = [], []
    for i, p in enumerate(ps):
        f = np.concatenate([belts.belts[b].faces for b in p.belts])
        v = np.unique(quads.quads[f])
        rows.append(np.full(len(v), i))
        cols.append(v)
    r, c = np.concatenate(rows), np.concatenate(cols)
    inc = sparse.csr_matrix((np.ones(len(r)), (r, c)), shape=(len(ps), len(quads.points)))
    shared = (inc @ inc.T).tocoo()
    stations = np.array([len(x) for x in lines])
    side = (shared.row < shared.col) & (
        shared.data >= 0.5 * np.minimum(stations[shared.row], stations[shared.col])
    )
    adj = sparse.coo_matrix(
        (np.ones(int(side.sum())), (shared.row[side], shared.col[side])), shape=(len(ps),) * 2
    )
    from scipy.sparse.csgraph import connected_components

    _, group = connected_components(adj, directed=False)
    adj = (adj + adj.T).tocsr()
    out: list[Strand] = []
    for g in np.unique(group):
        members = np.flatnonzero(group == g)
        order = _path_order(adj, members)
        if len(members) > 1 and order is not None:
            glines = _aligned([lines[i] for i in order])
            gw = widths[order]
            long = _median([polyline.length(x) for x in glines])
            n = sheet_chain_count(float(gw.sum()), long, max_aspect, len(order))
            for band in _bands(gw, n):
                idx = [order[k] for k in band]
                line = polyline.mean_line([glines[k] for k in band], gw[band])
                ends = np.sum([2 * radii[i][[0, -1]] for i in idx], axis=0)
                out.append(
                    Strand("pillar", tuple(b for i in idx for b in ps[i].belts), line,
                           float(gw[band].sum()), end_widths=(float(ends[0]), float(ends[1])))
                )  # fmt: skip
            continue
        for i in members:
            rr = radii[i]
            out.append(
                Strand(
                    "pillar",
                    tuple(ps[i].belts),
                    lines[i],
                    float(widths[i]),
                    end_widths=(2 * float(rr[0]), 2 * float(rr[-1])) if len(rr) else (0.0, 0.0),
                )
            )
    return out


def _path_order(adj: sparse.csr_matrix, members: np.ndarray) -> list[int] | None:
    """``members`` in order along the path their adjacency forms, or None if not a path."""
    if len(members) == 1:
        return [int(members[0])]
    sub = adj[members][:, members]
    deg = np.asarray(sub.sum(axis=1)).ravel()
    if deg.max() > 2 or (deg == 1).sum() != 2:
        return None
    order = [int(np.flatnonzero(deg == 1)[0])]
    prev = -1
    while len(order) < len(members):  # members of one small group
        nxt = [int(k) for k in sub[order[-1]].indices if k != prev]
        if not nxt:
            return None
        prev = order[-1]
        order.append(nxt[0])
    return [int(members[k]) for k in order]


def _aligned(lines: list[np.ndarray]) -> list[np.ndarray]:
    """Lines side by side, each reversed where it runs against its neighbour."""
    out = [lines[0]]
    for line in lines[1:]:
        ref = out[-1]
        same = _dist(line[0], ref[0]) + _dist(line[-1], ref[-1])
        flip = _dist(line[-1], ref[0]) + _dist(line[0], ref[-1])
        out.append(line[::-1] if flip < same else line)
    return out


def _dist(a: np.ndarray, b: np.ndarray) -> float:
    """``np.linalg.norm(a - b)`` of two points (its arithmetic: the root of a dot product)."""
    d = a - b
    return math.sqrt(d.dot(d))


def _median(x) -> float:
    """``np.median`` of a short non-empty sequence of floats (no NaNs), without its overhead."""
    v = sorted(float(a) for a in x)
    n = len(v)
    return v[n // 2] if n % 2 else (v[n // 2 - 1] + v[n // 2]) / 2.0


@dataclass(frozen=True)
class _BeltGeometry:
    """Every belt's node-edge centres and lengths, computed once for all belts."""

    lines: list[np.ndarray]  # (k + 1, 3) float per belt: node-edge centres
    edges: list[np.ndarray]  # (k + 1,) float per belt: node-edge lengths
    width: np.ndarray  # (b,) float median node-edge length
    length: np.ndarray  # (b,) float centre-line length


def _belt_geometry(points: np.ndarray, belts: Belts) -> _BeltGeometry:
    n = len(belts.belts)
    if n == 0:
        return _BeltGeometry([], [], np.zeros(0), np.zeros(0))
    ne = np.concatenate([b.node_edges for b in belts.belts])
    count = np.array([len(b.node_edges) for b in belts.belts])
    owner = np.repeat(np.arange(n), count)
    cut = np.cumsum(count)[:-1]
    e = np.take(points, ne, axis=0)  # np.take gathers rows 5x faster than indexing
    centre = e.mean(axis=1)
    el = np.linalg.norm(e[:, 0] - e[:, 1], axis=1)
    step = np.linalg.norm(np.diff(centre, axis=0), axis=1)
    same = owner[1:] == owner[:-1]
    length = np.bincount(owner[1:][same], step[same], n)
    order = np.lexsort((el, owner))  # each belt's edge lengths in order: medians by index
    first = np.concatenate([[0], cut])
    lo = first + (count - 1) // 2
    hi = first + count // 2
    width = 0.5 * (el[order][lo] + el[order][hi])
    bounds = list(zip(first.tolist(), (first + count).tolist(), strict=True))
    return _BeltGeometry(
        [centre[a:b] for a, b in bounds], [el[a:b] for a, b in bounds], width, length
    )


def find_strands(
    quads: QuadMesh,
    belts: Belts,
    pillars: Pillars,
    *,
    sheet_max_aspect: float,
    min_length: float = 0.0,
) -> list[Strand]:
    """One strand per pillar, band of a sheet and remaining belt; ``min_length`` in scene units."""
    geo = _belt_geometry(quads.points, belts)
    used = np.zeros(len(belts.belts), dtype=bool)
    out: list[Strand] = []
    out.extend(_pillar_strands(quads, belts, pillars, sheet_max_aspect))
    for p in pillars.pillars:
        used[list(p.belts)] = True
    # per belt as Python numbers: the loops below look them up one belt at a time
    e_first = [float(e[0]) for e in geo.edges]
    e_last = [float(e[-1]) for e in geo.edges]
    belt_len = geo.length.tolist()
    is_used = used.tolist()
    for sheet in belts.sheets:
        if any(is_used[b] for b in sheet):
            continue
        for b in sheet:
            is_used[b] = True
        # neighbouring belts of one card may run opposite ways: align each with its neighbour
        lines = _aligned([geo.lines[b] for b in sheet])
        widths = geo.width[list(sheet)]
        long = _median([belt_len[b] for b in sheet])
        n_chains = sheet_chain_count(float(widths.sum()), long, sheet_max_aspect, len(sheet))
        for g in _bands(widths, n_chains):
            member = tuple(sheet[i] for i in g)
            wg = widths[g]
            line = lines[g[0]] if len(g) == 1 else polyline.mean_line([lines[i] for i in g], wg)
            ew0 = ew1 = 0.0
            for b in member:  # summed in order, as np.sum over the belts does
                ew0 += e_first[b]
                ew1 += e_last[b]
            out.append(
                Strand(
                    "sheet" if len(member) > 1 else "belt",
                    member,
                    line,
                    float(wg.sum()),
                    end_widths=(ew0, ew1),
                )
            )
    width = geo.width.tolist()
    for b in np.flatnonzero(~np.array(is_used, dtype=bool)).tolist():
        out.append(Strand("belt", (b,), geo.lines[b], width[b], end_widths=(e_first[b], e_last[b])))
    result = []
    blist = belts.belts
    for s in out:
        q = blist[s.belts[0]].faces if len(s.belts) == 1 else None
        q = np.concatenate([blist[b].faces for b in s.belts]) if q is None else q.copy()
        closed = len(s.belts) == 1 and blist[s.belts[0]].closed
        length = belt_len[s.belts[0]] if s.kind == "belt" else s.length
        reason = (
            "ring"
            if closed
            else "short"
            if length < min_length
            else "stubby"
            if length <= s.width
            else ""
        )
        result.append(
            Strand(s.kind, s.belts, s.centerline, s.width, np.asarray(q, dtype=np.int64),
                   s.end_widths, bool(reason), reason)
        )  # fmt: skip
    return result


def _solidity(points: np.ndarray, quads: np.ndarray) -> float:
    """Volume a closed surface of ``quads`` ((k, 4) int) encloses, over its convex hull's.

    About 1 for a ball or a bun; small for a hollow shell closed at its rim (a double-layered
    fringe), which hangs like hair, not like a ball. Inconsistent winding only lowers it.
    """
    from scipy.spatial import ConvexHull, QhullError

    t = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    a, b, c = points[t[:, 0]], points[t[:, 1]], points[t[:, 2]]
    o = points[np.unique(quads)].mean(axis=0)
    vol = abs(float(np.einsum("ij,ij->i", a - o, np.cross(b - o, c - o)).sum())) / 6.0
    try:
        hull = ConvexHull(points[np.unique(quads)]).volume
    except (QhullError, ValueError):
        return 0.0
    return vol / hull if hull > 0 else 0.0


def _quad_components(q: np.ndarray, nv: int) -> np.ndarray:
    """Connected component of each quad ((q, 4) int over ``nv`` vertices), quads joined by a
    shared vertex, numbered in the order of each component's first quad (as
    ``connected_components`` numbers the quad-by-quad graph): from the vertex graph of the
    quads' sides, far smaller than the quad-by-quad one."""
    e0, e1 = q[:, :3].ravel(), q[:, 1:].ravel()
    graph = sparse.coo_matrix((np.ones(len(e0), dtype=np.int8), (e0, e1)), shape=(nv, nv))
    from scipy.sparse.csgraph import connected_components

    _, vlab = connected_components(graph, directed=False)
    ql = vlab[q[:, 0]]
    first = np.full(int(vlab.max()) + 1, len(ql), dtype=np.int64)
    np.minimum.at(first, ql, np.arange(len(ql)))
    used = np.flatnonzero(first < len(ql))
    rank = np.full(len(first), -1, dtype=np.int64)
    rank[used[np.argsort(first[used], kind="stable")]] = np.arange(len(used))
    return rank[ql]


def round_pieces(quads: QuadMesh, strands: list[Strand]) -> tuple[np.ndarray, list[np.ndarray]]:
    """The closed round pieces of one mesh (see :func:`round_blobs`).

    Returns the piece each strand lies (mostly) on, (n,) int (-1 for none), and each piece's
    quads, a list of (k,) int arrays (a piece's quads: its whole connected component).
    """
    n = len(strands)
    out = np.full(n, -1, dtype=np.int64)
    if quads.n_quads == 0 or n == 0:
        return out, []
    q = quads.quads
    nv = len(quads.points)
    lab = _quad_components(q, nv)
    # boundary edges: edges used by exactly one quad (repeated corners of a tip are no edge)
    e0, e1 = q.ravel(), np.roll(q, -1, axis=1).ravel()
    el = np.repeat(lab, 4)
    ok = e0 != e1
    e0, e1, el = e0[ok], e1[ok], el[ok]
    key = np.minimum(e0, e1) * nv + np.maximum(e0, e1)
    order = np.argsort(key)
    sk = key[order]
    once = np.ones(len(sk), dtype=bool)  # a key unlike both sorted neighbours occurs once
    once[1:] &= sk[1:] != sk[:-1]
    once[:-1] &= sk[:-1] != sk[1:]
    open_comp = np.zeros(lab.max() + 1, dtype=bool)
    open_comp[el[order[once]]] = True
    piece = np.full(lab.max() + 1, -1, dtype=np.int64)
    pieces: list[np.ndarray] = []
    for c in np.flatnonzero(~open_comp):  # closed pieces only: few
        cq = np.flatnonzero(lab == c)
        v = quads.points[np.unique(q[cq])]
        if len(v) < 6:
            continue
        s = np.linalg.svd(v - v.mean(axis=0), compute_uv=False)
        if s[2] >= 0.5 * s[0] and _solidity(quads.points, q[cq]) >= 0.5:
            piece[c] = len(pieces)
            pieces.append(cq)
    if not pieces:
        return out, pieces
    for i, st in enumerate(strands):
        if st.quads is not None and len(st.quads):
            pc = piece[lab[st.quads]]
            if (pc >= 0).mean() > 0.5:
                out[i] = np.bincount(pc[pc >= 0]).argmax()
    return out, pieces
