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
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import sparse

from ..geometry import polyline
from ..geometry.topology import components
from ..geometry.vectors import group_sum, norms
from ..types import Belts, Pillar, Pillars, QuadMesh, StrandKind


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
    # the belts of each non-empty band in order, from one stable sort (not a scan per band)
    order = np.argsort(band, kind="stable")
    return np.split(order, np.flatnonzero(np.diff(band[order])) + 1)


def _sheet_bands(
    widths: np.ndarray, sizes: list[int], n: list[int]
) -> list[tuple[list[int], list[int]]]:
    """:func:`_bands` of many sheets at once, as each band's first and end belt positions:
    ``widths`` holds the sheets' belt widths one sheet after another, ``sizes[i]`` and ``n[i]``
    are sheet ``i``'s belt and chain counts. The arithmetic is :func:`_bands`' per sheet (its
    running sums are each sheet's own); with finite non-negative widths the band numbers rise
    across a sheet, so its bands are runs of belts."""
    if not sizes:
        return []
    cnt = np.asarray(sizes, dtype=np.int64)
    nc = np.asarray(n, dtype=np.int64)
    w = np.asarray(widths, dtype=float)
    if not (np.isfinite(w).all() and (w >= 0).all()):  # _bands itself, sheet by sheet
        out, at = [], 0
        for k, m in zip(sizes, n, strict=True):
            g = _bands(w[at : at + k], m)
            out.append(([int(x[0]) for x in g], [int(x[-1]) + 1 for x in g]))
            at += k
        return out
    start = np.cumsum(cnt) - cnt
    cs = _seg_cumsum(w, start, cnt)  # edges[1:] of each sheet
    prev = np.empty_like(cs)  # edges[:-1]
    prev[1:] = cs[:-1]
    prev[start] = 0.0
    total = np.maximum(cs[start + cnt - 1], 1e-300)
    mids = 0.5 * (prev + cs) / np.repeat(total, cnt)
    nrep = np.repeat(nc, cnt)
    band = np.minimum((mids * nrep).astype(int), nrep - 1)
    new = np.ones(len(band), dtype=bool)
    new[1:] = band[1:] != band[:-1]
    new[start] = True
    firsts = np.flatnonzero(new)
    ends = np.r_[firsts[1:], len(band)]
    sheet_of = np.repeat(np.arange(len(cnt)), cnt)[firsts]
    local = (firsts - start[sheet_of]).tolist()
    local_end = (ends - start[sheet_of]).tolist()
    cuts = np.searchsorted(sheet_of, np.arange(len(cnt) + 1)).tolist()
    return [(local[a:b], local_end[a:b]) for a, b in zip(cuts[:-1], cuts[1:], strict=True)]


def sheet_chain_count(width: float, length: float, max_aspect: float, belts: int) -> int:
    """Chains for a card ``width`` wide and ``length`` long: one while width <= max_aspect x
    length, else as many as keep each band that narrow (never more than it has belts)."""
    if length <= 0 or max_aspect <= 0:
        return 1
    x = width / (max_aspect * length) - 1e-9
    if not math.isfinite(x):  # math.ceil refuses what np.ceil passes through
        return int(min(belts, max(1, np.ceil(x))))
    return int(min(belts, max(1, math.ceil(x))))  # per sheet: no numpy scalar on the way


def _pillar_vertices(
    quads: QuadMesh, belts: Belts, ps: Sequence[Pillar]
) -> tuple[np.ndarray, np.ndarray]:
    """Every distinct (pillar, vertex) of the pillars' quads, as (pillar, vertex) (k,) int
    arrays in no particular order, without a sort per pillar: each vertex's one pillar is
    stamped on it (any of its pillars), and only the corners of its other pillars (the few
    along rows two pillars share) are sorted."""
    nv = len(quads.points)
    bl = [b for p in ps for b in p.belts]
    faces = [belts.belts[b].faces for b in bl]
    per_belt = np.repeat(np.arange(len(ps)), [len(p.belts) for p in ps])
    corner_p = np.repeat(np.repeat(per_belt, [len(f) for f in faces]), 4)
    corner_v = quads.quads[np.concatenate(faces)].ravel()
    stamp = np.full(nv, -1, dtype=np.int64)
    stamp[corner_v] = corner_p
    other = corner_p != stamp[corner_v]
    key = np.unique(corner_p[other] * nv + corner_v[other])
    touched = np.flatnonzero(stamp >= 0)
    return np.concatenate([stamp[touched], key // nv]), np.concatenate([touched, key % nv])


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
    r, c = _pillar_vertices(quads, belts, ps)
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
    by_group = np.argsort(group, kind="stable")  # members of each group in order, group by group
    cuts = np.flatnonzero(np.diff(group[by_group])) + 1
    width_l = widths.tolist()
    # per group: (members, None) for lone pillars, else (path order, aligned lines, widths, bands)
    plan: list[tuple] = []
    for members in np.split(by_group, cuts):
        order = _path_order(adj, members) if len(members) > 1 else None
        if order is None:
            plan.append((members, None))
            continue
        glines = _aligned([lines[i] for i in order])
        gw = widths[order]
        long = short_median([polyline.length(x) for x in glines])
        n = sheet_chain_count(float(gw.sum()), long, max_aspect, len(order))
        plan.append((order, glines, gw, _bands(gw, n)))
    jobs = [([x[1][k] for k in b], x[2][b]) for x in plan if x[1] is not None for b in x[3]]
    means = iter(_mean_lines(jobs))
    out: list[Strand] = []
    for x in plan:
        if x[1] is None:
            for i in x[0].tolist():
                rr = radii[i]
                out.append(
                    Strand(
                        "pillar",
                        tuple(ps[i].belts),
                        lines[i],
                        width_l[i],
                        end_widths=(2 * float(rr[0]), 2 * float(rr[-1])) if len(rr) else (0.0, 0.0),
                    )
                )
            continue
        order, _, gw, bands = x
        for band in bands:
            idx = [order[k] for k in band]
            ends = np.sum([2 * radii[i][[0, -1]] for i in idx], axis=0)
            out.append(
                Strand("pillar", tuple(b for i in idx for b in ps[i].belts), next(means),
                       float(gw[band].sum()), end_widths=(float(ends[0]), float(ends[1])))
            )  # fmt: skip
    return out


def _path_order(adj: sparse.csr_matrix, members: np.ndarray) -> list[int] | None:
    """``members`` in order along the path their adjacency forms, or None if not a path."""
    if len(members) == 1:
        return [int(members[0])]
    # the members' rows of the adjacency, as Python lists (a small group; sparse slicing of
    # the whole matrix costs more than the group)
    mem = members.tolist()
    local = {m: i for i, m in enumerate(mem)}
    ip, ix, val = adj.indptr, adj.indices, adj.data
    nbrs, deg = [], []
    for m in mem:
        cols, vals = ix[ip[m] : ip[m + 1]].tolist(), val[ip[m] : ip[m + 1]].tolist()
        row = [(local[k], v) for k, v in zip(cols, vals, strict=True) if k in local]
        nbrs.append([k for k, _ in row])
        deg.append(sum(v for _, v in row))
    if max(deg) > 2 or deg.count(1) != 2:
        return None
    order = [deg.index(1)]
    prev = -1
    while len(order) < len(members):  # members of one small group
        nxt = [k for k in nbrs[order[-1]] if k != prev]
        if not nxt:
            return None
        prev = order[-1]
        order.append(nxt[0])
    return [mem[k] for k in order]


def _aligned(lines: list[np.ndarray]) -> list[np.ndarray]:
    """Lines side by side, each reversed where it runs against its neighbour."""
    out = [lines[0]]
    for line in lines[1:]:
        ref = out[-1]
        same = point_distance(line[0], ref[0]) + point_distance(line[-1], ref[-1])
        flip = point_distance(line[-1], ref[0]) + point_distance(line[0], ref[-1])
        out.append(line[::-1] if flip < same else line)
    return out


def point_distance(a: np.ndarray, b: np.ndarray) -> float:
    """``np.linalg.norm(a - b)`` of two points (its arithmetic: the root of a dot product)."""
    d = a - b
    return math.sqrt(d.dot(d))


def short_median(x) -> float:
    """``float(np.median(x))`` of a short sequence of floats, bit for bit (the middle value, or
    the mean of the middle two), without its overhead, which costs more than the sort on the
    short rows of lengths and widths here; np.median's own answer when empty or with a NaN."""
    # an array's floats by tolist and the NaN test by one sum (NaN when any is, or when
    # infinities cancel: np.median then) run in C, not a Python step per element
    fast = isinstance(x, np.ndarray) and x.ndim == 1 and x.dtype.kind == "f"
    v = sorted(x.tolist() if fast else map(float, x))
    n = len(v)
    if n == 0 or math.isnan(sum(v)):
        return float(np.median(np.asarray(x, dtype=float)))
    return v[n // 2] if n % 2 else (v[n // 2 - 1] + v[n // 2]) / 2.0


def _seg_cumsum(steps: np.ndarray, start: np.ndarray, count: np.ndarray) -> np.ndarray:
    """Running sums of ``steps`` within each run ``start[i] : start[i] + count[i]`` (left to
    right, as ``np.cumsum`` of each run alone), one vector step per position across all runs."""
    out = steps.copy()
    if len(count) == 0:
        return out
    longest = int(count.max())
    if len(count) < longest:  # few long runs: one cumsum each
        for a, n in zip(start.tolist(), count.tolist(), strict=True):
            np.cumsum(steps[a : a + n], out=out[a : a + n])
        return out
    order = np.argsort(-count, kind="stable")
    cs = count[order]
    for m in range(1, longest):
        at = start[order[: np.searchsorted(-cs, -m, side="left")]] + m
        out[at] += out[at - 1]
    return out


def _arc_lengths(pts: np.ndarray, start: np.ndarray, count: np.ndarray) -> np.ndarray:
    """:func:`polyline.arc_length` of many lines stored one after another in ``pts`` ((N, 3)
    float; line ``i`` is ``count[i] >= 1`` rows from ``start[i]``): (N,) float, 0 at each start.
    The same arithmetic: the root of the summed squared steps, summed along each line in order."""
    d = pts[1:] - pts[:-1]
    step = np.zeros(len(pts))
    step[1:] = np.sqrt(np.add.reduce(d * d, axis=1))
    step[start] = 0.0  # no step into a line's first point
    return _seg_cumsum(step, start, count)


def _mean_lines(jobs: list[tuple[list[np.ndarray], np.ndarray]]) -> list[np.ndarray]:
    """:func:`polyline.mean_line` ``(lines, weights)`` of every job, all lines at once.

    Each line is sampled at the job's fractions as ``np.interp`` does it (the last point at or
    below the position, then ``slope * (x - x_j) + y_j``; the point itself where the position
    is on one), and the weighted sum is accumulated line by line in order, so the numbers are
    the same as one call per job.
    """
    if not jobs:
        return []
    lines = [x for ls, _ in jobs for x in ls]
    count = np.fromiter(map(len, lines), dtype=np.int64, count=len(lines))
    pts = np.concatenate(lines).astype(float, copy=False) if lines else np.zeros((0, 3))
    if (count == 0).any() or not np.isfinite(pts).all():
        return [polyline.mean_line(ls, w) for ls, w in jobs]
    nl = len(lines)
    per = np.array([len(ls) for ls, _ in jobs])
    job = np.repeat(np.arange(len(jobs)), per)
    rank = np.arange(nl) - np.repeat(np.cumsum(per) - per, per)  # the line's place in its job
    k_job = np.maximum(np.maximum.reduceat(count, np.cumsum(per) - per), 2)
    start = np.zeros(nl, dtype=np.int64)
    np.cumsum(count[:-1], out=start[1:])
    cum = _arc_lengths(pts, start, count)
    total = np.where(count > 1, cum[start + count - 1], 0.0)
    # queries: k fractions of each line's length (np.linspace(0, 1, k)'s arithmetic)
    kq = k_job[job]
    q_line = np.repeat(np.arange(nl), kq)
    q_pos = np.arange(int(kq.sum())) - np.repeat(np.cumsum(kq) - kq, kq)
    f = q_pos * np.repeat(1.0 / (kq - 1), kq)
    f[np.cumsum(kq) - 1] = 1.0
    x = f * total[q_line]
    # the last point of the line at or below x (lexicographic search on (line, length))
    keys = np.empty(len(pts), dtype=complex)  # complex numbers sort by real, then imaginary
    keys.real, keys.imag = np.repeat(np.arange(nl), count), cum
    probe = np.empty(len(x), dtype=complex)
    probe.real, probe.imag = q_line, x
    j = np.searchsorted(keys, probe, side="right") - 1
    on = (j == (start + count - 1)[q_line]) | (cum[j] == x)
    j1 = np.minimum(j + 1, len(pts) - 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = (pts[j1] - pts[j]) / (cum[j1] - cum[j])[:, None]
        val = slope * (x - cum[j])[:, None] + pts[j]
    val = np.where(on[:, None], pts[j], val)
    flat = total[q_line] <= 0  # no length: the first point throughout
    val[flat] = pts[start[q_line[flat]]]
    # weighted sums, line by line in each job's order
    j_start = np.zeros(len(jobs), dtype=np.int64)
    np.cumsum(k_job[:-1], out=j_start[1:])
    row = j_start[job[q_line]] + q_pos
    w_line = np.concatenate([np.asarray(w, dtype=float) for _, w in jobs])
    acc = np.zeros((int(k_job.sum()), 3))
    q_rank = rank[q_line]
    for r in range(int(per.max())):
        m = q_rank == r
        acc[row[m]] += w_line[q_line[m]][:, None] * val[m]
    den = np.array([max(float(np.asarray(w, dtype=float).sum()), 1e-300) for _, w in jobs])
    acc /= np.repeat(den, k_job)[:, None]
    return [acc[a : a + k].copy() for a, k in zip(j_start.tolist(), k_job.tolist(), strict=True)]


def _flips(first: np.ndarray, last: np.ndarray, groups: list[list[int]]) -> np.ndarray:
    """Which lines :func:`_aligned` reverses, for many groups of lines at once: (n,) bool over
    the groups' lines in order; ``first``, ``last`` ((n, 3) float) are the lines' end points.

    A line is reversed when its ends lie nearer the other way round to its (aligned)
    predecessor's; the distances are :func:`point_distance`'s, decided group by group in lockstep.
    """
    size = np.array([len(g) for g in groups], dtype=np.int64)
    n = int(size.sum())
    flip = np.zeros(n, dtype=bool)
    if n == 0:
        return flip
    gstart = np.cumsum(size) - size

    c, p = np.arange(1, n), np.arange(n - 1)
    keep = np.ones(n - 1, dtype=bool)
    keep[gstart[1:] - 1] = False  # no predecessor across groups
    # with the predecessor as it is (a: kept, b: reversed), and reversed (the sums swap)
    a = norms(first[c] - first[p]) + norms(last[c] - last[p])
    b = norms(last[c] - first[p]) + norms(first[c] - last[p])
    if_kept = np.zeros(n, dtype=bool)
    if_flipped = np.zeros(n, dtype=bool)
    if_kept[1:] = keep & (b < a)
    if_flipped[1:] = keep & (a < b)
    order = np.argsort(-size, kind="stable")
    ss = size[order]
    for m in range(1, int(ss[0])):
        at = gstart[order[: np.searchsorted(-ss, -m, side="left")]] + m
        flip[at] = np.where(flip[at - 1], if_flipped[at], if_kept[at])
    return flip


@dataclass(frozen=True)
class _BeltGeometry:
    """Every belt's node-edge centres and lengths, computed once for all belts."""

    lines: list[np.ndarray]  # (k + 1, 3) float per belt: node-edge centres
    edges: list[np.ndarray]  # (k + 1,) float per belt: node-edge lengths
    width: np.ndarray  # (b,) float median node-edge length
    length: np.ndarray  # (b,) float centre-line length
    first: np.ndarray  # (b, 3) float first point of each line
    last: np.ndarray  # (b, 3) float last point of each line


def _run_medians(v: np.ndarray, first: np.ndarray, count: np.ndarray) -> np.ndarray:
    """Median of each run ``v[first[i] : first[i] + count[i]]`` (``count >= 1``): the mean of
    its two middle values in sorted order. Runs of similar length are sorted as rows of one
    padded array (a sort per bucket, not of all values by run and value)."""
    out = np.empty(len(count))
    if not np.isfinite(v).all():  # padding sorts as inf: exact only for finite values
        order = np.lexsort((v, np.repeat(np.arange(len(count)), count)))
        lo, hi = first + (count - 1) // 2, first + count // 2
        return 0.5 * (v[order][lo] + v[order][hi])
    bucket = np.ceil(np.log2(np.maximum(count, 1))).astype(np.int64)
    for bk in np.unique(bucket).tolist():
        ids = np.nonzero(bucket == bk)[0]
        cnt = count[ids]
        rows = np.repeat(np.arange(len(ids)), cnt)
        col = np.arange(len(rows)) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        m = np.full((len(ids), int(cnt.max())), np.inf)
        m[rows, col] = v[np.repeat(first[ids], cnt) + col]
        m.sort(axis=1)
        r = np.arange(len(ids))
        out[ids] = 0.5 * (m[r, (cnt - 1) // 2] + m[r, cnt // 2])
    return out


def _belt_geometry(points: np.ndarray, belts: Belts) -> _BeltGeometry:
    n = len(belts.belts)
    if n == 0:
        return _BeltGeometry([], [], np.zeros(0), np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)))
    ne = np.concatenate([b.node_edges for b in belts.belts])
    count = np.array([len(b.node_edges) for b in belts.belts])
    owner = np.repeat(np.arange(n), count)
    cut = np.cumsum(count)[:-1]
    e = np.take(points, ne, axis=0)  # np.take gathers rows 5x faster than indexing
    # e.mean(axis=1) and np.linalg.norm(axis=1), their arithmetic without their overhead
    centre = (e[:, 0] + e[:, 1]) / 2.0
    el = norms(e[:, 0] - e[:, 1])
    step = norms(centre[1:] - centre[:-1])
    same = owner[1:] == owner[:-1]
    length = np.bincount(owner[1:][same], step[same], n)
    first = np.concatenate([[0], cut])
    width = _run_medians(el, first, count)
    bounds = list(zip(first.tolist(), (first + count).tolist(), strict=True))
    return _BeltGeometry(
        [centre[a:b] for a, b in bounds],
        [el[a:b] for a, b in bounds],
        width,
        length,
        centre[first],
        centre[first + count - 1],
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
    # (kind, belts, centre line, width, end widths) of every strand, made Strands at the end
    out: list[tuple] = [
        (s.kind, s.belts, s.centerline, s.width, s.end_widths)
        for s in _pillar_strands(quads, belts, pillars, sheet_max_aspect)
    ]
    for p in pillars.pillars:
        used[list(p.belts)] = True
    # per belt as Python numbers: the loops below look them up one belt at a time
    e_first = [float(e[0]) for e in geo.edges]
    e_last = [float(e[-1]) for e in geo.edges]
    belt_len = geo.length.tolist()
    is_used = used.tolist()
    sheets = []
    for sheet in belts.sheets:
        if any(is_used[b] for b in sheet):
            continue
        for b in sheet:
            is_used[b] = True
        sheets.append(sheet)
    # neighbouring belts of one card may run opposite ways: align each with its neighbour
    flat = [b for sheet in sheets for b in sheet]
    flip = _flips(geo.first[flat], geo.last[flat], sheets).tolist()
    flat_w = geo.width[flat]
    sheet_lines = []  # (sheet, its aligned lines, widths, chain count)
    at = 0
    for sheet in sheets:
        k = len(sheet)
        lines = [
            geo.lines[b][::-1] if f else geo.lines[b]
            for b, f in zip(sheet, flip[at : at + k], strict=True)
        ]
        widths = flat_w[at : at + k]
        at += k
        long = short_median([belt_len[b] for b in sheet])
        n_chains = sheet_chain_count(float(widths.sum()), long, sheet_max_aspect, k)
        sheet_lines.append((sheet, lines, widths, n_chains))
    # (sheet, lines, widths, first and end belt position of one band, whole sheet?)
    bands = []
    for (sheet, lines, widths, _), (lo, hi) in zip(
        sheet_lines,
        _sheet_bands(flat_w, [len(x[0]) for x in sheet_lines], [x[3] for x in sheet_lines]),
        strict=True,
    ):
        if len(lo) == 1:  # one band of every belt
            bands.append((sheet, lines, widths, 0, len(sheet), True))
        else:
            bands.extend((sheet, lines, widths, a, b, False) for a, b in zip(lo, hi, strict=True))
    jobs = [([ln[i] for i in range(a, b)], w[a:b]) for _, ln, w, a, b, _ in bands if b - a > 1]
    means = iter(_mean_lines(jobs))
    for sheet, lines, widths, a, b, whole in bands:
        if whole:
            member, wg = tuple(sheet), widths
        else:
            member, wg = tuple(sheet[a:b]), widths[a:b]
        line = lines[a] if b - a == 1 else next(means)
        ew0 = ew1 = 0.0
        for m in member:  # summed in order, as np.sum over the belts does
            ew0 += e_first[m]
            ew1 += e_last[m]
        kind = "sheet" if len(member) > 1 else "belt"
        out.append((kind, member, line, float(wg.sum()), (ew0, ew1)))
    width = geo.width.tolist()
    for b in np.flatnonzero(~np.array(is_used, dtype=bool)).tolist():
        out.append(("belt", (b,), geo.lines[b], width[b], (e_first[b], e_last[b])))
    # centre-line lengths of the strands that are not one belt's, all at once
    other = [s[2] for s in out if s[0] != "belt"]
    count = np.fromiter(map(len, other), dtype=np.int64, count=len(other))
    other_len = []
    if len(other):
        start = np.cumsum(count) - count
        cum = _arc_lengths(np.concatenate(other).astype(float, copy=False), start, count)
        other_len = np.where(count > 1, cum[start + count - 1], 0.0).tolist()
    lengths = iter(other_len)
    result = []
    blist = belts.belts
    for kind, member, line, w, ew in out:
        q = blist[member[0]].faces if len(member) == 1 else None
        q = np.concatenate([blist[b].faces for b in member]) if q is None else q.copy()
        closed = len(member) == 1 and blist[member[0]].closed
        length = belt_len[member[0]] if kind == "belt" else next(lengths)
        reason = (
            "ring"
            if closed
            else "short"
            if length < min_length
            else "stubby"
            if length <= w
            else ""
        )
        result.append(
            Strand(kind, member, line, w, np.asarray(q, dtype=np.int64), ew, bool(reason), reason)
        )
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
    _, vlab = components(e0, e1, nv)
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
    ncomp = int(lab.max()) + 1
    # Only components that may be round are looked at closely: a cheap pass over all of them
    # (vertex count, principal spreads from each one's scatter matrix) rules out the flat and
    # thin ones (cards, strips) by a wide margin; the exact tests below then decide.
    vc = np.full(nv, -1, dtype=np.int64)
    vc[q.ravel()] = np.repeat(lab, 4)  # a quad's corners share its component
    used = np.flatnonzero(vc >= 0)
    cv = vc[used]
    nvert = np.bincount(cv, minlength=ncomp)
    pts = np.asarray(quads.points, dtype=float)[used]
    mean = group_sum(pts, cv, ncomp)
    d = pts - np.take(mean / np.maximum(nvert, 1)[:, None], cv, axis=0)
    scatter = np.empty((ncomp, 3, 3))
    for i in range(3):
        for j in range(i, 3):
            scatter[:, i, j] = scatter[:, j, i] = np.bincount(cv, d[:, i] * d[:, j], ncomp)
    lam = np.linalg.eigvalsh(scatter)  # ascending: spreads s_k = sqrt(lam)
    # s_min >= 0.5 s_max is tested exactly below; ruled out here only below 0.45
    cand = (nvert >= 6) & (lam[:, 0] >= 0.45**2 * lam[:, 2])
    # boundary edges of the candidates: edges used by exactly one quad (repeated corners of a
    # tip are no edge); a quad's edges are shared only within its component
    cq_all = np.flatnonzero(cand[lab])
    qc = q[cq_all]
    e0, e1 = qc.ravel(), np.roll(qc, -1, axis=1).ravel()
    el = np.repeat(lab[cq_all], 4)
    ok = e0 != e1
    e0, e1, el = e0[ok], e1[ok], el[ok]
    key = np.minimum(e0, e1) * nv + np.maximum(e0, e1)
    order = np.argsort(key)
    sk = key[order]
    once = np.ones(len(sk), dtype=bool)  # a key unlike both sorted neighbours occurs once
    once[1:] &= sk[1:] != sk[:-1]
    once[:-1] &= sk[:-1] != sk[1:]
    open_comp = ~cand
    open_comp[el[order[once]]] = True
    piece = np.full(ncomp, -1, dtype=np.int64)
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
