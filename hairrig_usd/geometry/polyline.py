"""Polyline kernels: arc length, projection of points, simplification and resampling.

A polyline is an ``(s, 3) float`` array of points. Everything here works on one line at a time
(a strand's centre line: tens to a few hundred points); the point sets projected onto a line are
whole strands' vertices and are processed in bounded-memory blocks.
"""

from __future__ import annotations

import numpy as np

from .vectors import norms

_SMALL_BLOCK = 1 << 15  # largest (points x segments) block projected at once


def arc_length(line: np.ndarray) -> np.ndarray:
    """Cumulative length along ``line`` ((s, 3) float), starting at 0: (s,) float."""
    line = np.asarray(line)
    d = line[1:] - line[:-1]
    if d.dtype.kind != "f":
        d = d.astype(float)
    out = np.zeros(max(len(line), 1))
    if len(d):
        # np.linalg.norm(d, axis=1)'s own arithmetic without its Python overhead (this runs on
        # thousands of short lines); summed in d's precision, as before
        out[1:] = np.cumsum(np.sqrt(np.add.reduce(d * d, axis=1)))
    return out


def length(line: np.ndarray) -> float:
    return float(arc_length(line)[-1]) if len(line) > 1 else 0.0


def drop_repeats(line: np.ndarray, eps: float = 0.0) -> np.ndarray:
    """Remove consecutive points closer than ``eps`` (keeps the first and last point)."""
    if len(line) < 2:
        return line
    d = line[1:] - line[:-1]
    if d.dtype.kind != "f":
        d = d.astype(float)
    step = norms(d)  # np.linalg.norm(d, axis=1)'s arithmetic, without its overhead
    keep = np.empty(len(line), dtype=bool)
    keep[0] = True
    np.greater(step, eps, out=keep[1:])
    out = line[keep]
    if not keep[-1] and len(out) > 1:
        out[-1] = line[-1]
    return out


def _project_brute(points, a, ab, denom, cum, seg_len):
    """Nearest point on any segment, by trying them all: (segments, points) blocks of
    :func:`_segment_d2` (the first nearest of equals, as an argmin over the segments)."""
    n = len(points)
    dist = np.empty(n)
    pos = np.empty(n)
    a_c = [a[:, j : j + 1] for j in range(3)]
    ab_c = [ab[:, j : j + 1] for j in range(3)]
    den = denom[:, None]
    points_t = np.ascontiguousarray(points.T)
    step = max(1, _SMALL_BLOCK // len(a))
    for lo in range(0, n, step):  # blocks of points that stay in cache
        d2, t = _segment_d2(points_t[:, lo : lo + step], a_c, ab_c, den)
        seg = np.argmin(d2, axis=0)
        cols = np.arange(d2.shape[1])
        dist[lo : lo + step] = np.sqrt(d2[seg, cols])
        pos[lo : lo + step] = cum[seg] + t[seg, cols] * seg_len[seg]
    return dist, pos


def _nearest_of(points, cand, a, ab, denom):
    """Of the segments ``cand`` ((n, k) int) of each point, the nearest: distance, its
    parameter along that segment and the segment ((n,) each)."""
    cand_t = np.ascontiguousarray(cand.T)  # (k, n): long rows for numpy's inner loops
    d2, t = _segment_d2(
        np.ascontiguousarray(points.T),
        [np.take(a[:, j], cand_t) for j in range(3)],
        [np.take(ab[:, j], cand_t) for j in range(3)],
        np.take(denom, cand_t),
    )
    # argmin over the k rows (the first of equals), a row at a time
    best = np.zeros(len(points), dtype=np.intp)
    low = d2[0].copy()
    for r in range(1, len(d2)):
        nearer = d2[r] < low
        best[nearer] = r
        np.copyto(low, d2[r], where=nearer)
    rows = np.arange(len(points))
    return np.sqrt(low), t[best, rows], cand_t[best, rows]


def point_segment_distance(points: np.ndarray, line: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance from each point to ``line`` and the arc-length position of its nearest point.

    points (n, 3) float, line (s, 3) float with s >= 1. Returns ((n,) distance, (n,) position).
    Exact. A long line is searched through a k-d tree of its segment midpoints: the nearest few
    segments are tried, and a point whose answer those cannot guarantee (another segment might
    be nearer) is tried against all of them.
    """
    from scipy.spatial import cKDTree

    points = np.asarray(points, dtype=float)
    line = np.asarray(line, dtype=float)
    n = len(points)
    if len(line) == 1 or n == 0:
        return np.linalg.norm(points - line[0], axis=1), np.zeros(n)
    a, ab = line[:-1], np.diff(line, axis=0)
    denom = np.einsum("ij,ij->i", ab, ab)
    denom = np.where(denom > 0, denom, 1.0)
    cum = arc_length(line)
    seg_len = np.diff(cum)
    segs = len(a)
    if segs <= 32 or n * segs <= 4096:
        return _project_brute(points, a, ab, denom, cum, seg_len)
    mid = a + 0.5 * ab
    half = 0.5 * float(seg_len.max())
    tree = cKDTree(mid)
    dist = np.empty(n)
    pos = np.empty(n)
    # A first look at the four segments with the nearest midpoints settles most points: the
    # others' midpoints are beyond the fifth nearest, so at least (that - half) away. A point
    # nearer than that by a margin far above rounding has its answer among the four, the same
    # one the wider searches below give (they try these four first, in this order).
    md, cand = tree.query(points, k=5)
    d, t, sg = _nearest_of(points, cand[:, :4], a, ab, denom)
    sure = d < (md[:, 4] - half) * (1.0 - 1e-9)
    dist[sure] = d[sure]
    pos[sure] = cum[sg[sure]] + t[sure] * seg_len[sg[sure]]
    todo = np.flatnonzero(~sure)
    for k in (8, 64, 512):  # widen the search only for the points that need it
        if k >= segs or len(todo) == 0:
            break
        pt = points[todo]
        md, cand = tree.query(pt, k=k)  # (m, k)
        d, t, sg = _nearest_of(pt, cand, a, ab, denom)
        # a segment not tried has its midpoint beyond the k-th, so it is at least (that
        # distance - half the longest segment) away
        sure = d <= md[:, -1] - half
        dist[todo[sure]] = d[sure]
        pos[todo[sure]] = cum[sg[sure]] + t[sure] * seg_len[sg[sure]]
        todo = todo[~sure]
    if len(todo):
        dist[todo], pos[todo] = _project_brute(points[todo], a, ab, denom, cum, seg_len)
    return dist, pos


def _segment_d2(
    points_t: np.ndarray, a: list[np.ndarray], ab: list[np.ndarray], denom: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Squared distances and parameters ((k, n) each) of points ``points_t`` ((3, n), by
    coordinate) to segments given by coordinate: ``a``, ``ab`` three arrays each and ``denom``,
    all broadcasting to (k, n).

    The arithmetic of the ``einsum`` kernels above, bit for bit (``einsum`` sums three terms as
    (x + z) + y), one coordinate at a time: no (n, k, 3) temporaries, and rows of n.
    """
    ap = [points_t[j] - a[j] for j in range(3)]
    t = ap[0] * ab[0]
    t += ap[2] * ab[2]
    t += ap[1] * ab[1]
    t /= denom
    np.clip(t, 0.0, 1.0, out=t)
    d2 = None
    for j in (0, 2, 1):
        diff = t * ab[j]
        np.subtract(ap[j], diff, out=diff)
        diff *= diff
        if d2 is None:
            d2 = diff
        else:
            d2 += diff
    return d2, t


def distance_to(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """The distances of :func:`point_segment_distance` alone, (n,) float, for a short line
    (every segment is tried; no positions)."""
    points = np.asarray(points, dtype=float)
    line = np.asarray(line, dtype=float)
    n = len(points)
    if len(line) == 1 or n == 0:
        return np.linalg.norm(points - line[0], axis=1)
    a, ab = line[:-1], np.diff(line, axis=0)
    denom = np.einsum("ij,ij->i", ab, ab)
    denom = np.where(denom > 0, denom, 1.0)[:, None]
    a_c = [a[:, j : j + 1] for j in range(3)]
    ab_c = [ab[:, j : j + 1] for j in range(3)]
    points_t = np.ascontiguousarray(points.T)
    out = np.empty(n)
    step = max(1, _SMALL_BLOCK // len(a))
    for lo in range(0, n, step):  # blocks of points that stay in cache
        d2, _ = _segment_d2(points_t[:, lo : lo + step], a_c, ab_c, denom)
        np.sqrt(np.minimum.reduce(d2, axis=0), out=out[lo : lo + step])
    return out


def point_at(line: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Points at arc-length positions ``at`` ((k,) float) along ``line``: (k, 3) float."""
    return _point_at(line, arc_length(line), np.asarray(at, dtype=float))


def _point_at(line: np.ndarray, cum: np.ndarray, at: np.ndarray) -> np.ndarray:
    out = np.empty((len(at), 3))
    for k in range(3):
        out[:, k] = np.interp(at, cum, line[:, k])
    return out


def at_fractions(line: np.ndarray, fractions: np.ndarray) -> np.ndarray:
    """Points at fractions (0 = first point, 1 = last) of ``line``'s length: (k, 3) float."""
    cum = arc_length(line)
    total = float(cum[-1]) if len(line) > 1 else 0.0
    if total <= 0:
        return np.repeat(np.asarray(line[:1], dtype=float), len(fractions), axis=0)
    return _point_at(line, cum, np.asarray(fractions, dtype=float) * total)


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``p`` (n, 3) to the segment ``a``-``b``: (n,) float."""
    ab = b - a
    den = float(ab @ ab)
    ap = p - a
    t = np.clip(ap @ ab / den, 0.0, 1.0) if den > 0 else np.zeros(len(p))
    diff = ap - t[:, None] * ab
    return np.sqrt(np.einsum("ij,ij->i", diff, diff))


def importance(line: np.ndarray, floor: float = 0.0) -> np.ndarray:
    """Douglas-Peucker significance of every point: (s,) float, the ends ``inf``.

    A point's significance is the deviation at which Douglas-Peucker first keeps it, capped by
    its parent span's, so ``importance(line) > tol`` is exactly the set Douglas-Peucker keeps at
    ``tol`` and shrinks as ``tol`` grows: the joint count is monotone in the tolerance. Spans
    whose largest deviation is at most ``floor`` are not split further (their points get that
    deviation): exact wherever the significance exceeds ``floor``, and far fewer spans to visit
    on long, smooth lines.
    """
    n = len(line)
    out = np.full(n, np.inf)
    if n <= 2:
        return out
    stack = [(0, n - 1, np.inf)]
    while stack:  # over spans of one line, not over mesh faces
        i, j, cap = stack.pop()
        if j <= i + 1:
            continue
        d = _segment_distance(line[i + 1 : j], line[i], line[j])
        k = int(np.argmax(d))
        m = i + 1 + k
        out[m] = min(float(d[k]), cap)
        if out[m] <= floor:
            out[i + 1 : j] = out[m]
            continue
        stack.extend([(i, m, out[m]), (m, j, out[m])])
    return out


def simplify(line: np.ndarray, tolerance: float) -> np.ndarray:
    """Indices of the points Douglas-Peucker keeps so no dropped point is farther than
    ``tolerance`` from the simplified line (first and last always kept)."""
    return np.flatnonzero(importance(line) > tolerance)


def simplify_to_count(line: np.ndarray, count: int) -> np.ndarray:
    """Indices of the ``count`` (>= 2) most significant points, in order along the line."""
    n = len(line)
    if n <= count:
        return np.arange(n)
    imp = importance(line)
    keep = np.argsort(-imp, kind="stable")[: max(2, count)]
    return np.sort(keep)


def resample(line: np.ndarray, spacing: float) -> np.ndarray:
    """Points every ``spacing`` along ``line`` (ends kept; spacing rounded to fit evenly)."""
    cum = arc_length(line)
    total = cum[-1]
    if total <= 0 or spacing <= 0:
        return line
    n = max(1, int(round(total / spacing)))
    return point_at(line, np.linspace(0.0, total, n + 1))


def smooth(line: np.ndarray, passes: int) -> np.ndarray:
    """Laplacian smoothing of interior points; the ends stay where they are."""
    out = np.array(line, dtype=float)
    for _ in range(passes):
        out[1:-1] = 0.5 * out[1:-1] + 0.25 * (out[:-2] + out[2:])
    return out


def deviation(line: np.ndarray, chain: np.ndarray, samples_per_segment: int = 4) -> np.ndarray:
    """Distances from ``line`` (densified) to the polyline ``chain``: (k,) float.

    Each segment of ``line`` is sampled ``samples_per_segment`` times, so the result bounds the
    one-sided Hausdorff distance from the line to the chain closely.
    """
    line = np.asarray(line, dtype=float)
    if len(line) > 1 and samples_per_segment > 1:
        f = np.linspace(0.0, 1.0, samples_per_segment, endpoint=False)
        seg = line[:-1, None] + f[None, :, None] * np.diff(line, axis=0)[:, None]
        line = np.concatenate([seg.reshape(-1, 3), line[-1:]])
    d, _ = point_segment_distance(line, np.asarray(chain, dtype=float))
    return d


def mean_line(lines: list[np.ndarray], weights: np.ndarray | None = None, samples: int = 0):
    """Weighted mean of polylines sampled at the same fractions of their lengths: (k, 3) float.

    ``samples`` defaults to the most points any of the lines has.
    """
    k = max(samples or max(len(x) for x in lines), 2)
    f = np.arange(k, dtype=float) * (1.0 / (k - 1))  # np.linspace(0, 1, k), its arithmetic
    f[-1] = 1.0
    w = np.ones(len(lines)) if weights is None else np.asarray(weights, dtype=float)
    acc = np.zeros((len(f), 3))
    for wi, line in zip(w, lines):
        acc += wi * at_fractions(line, f)
    return acc / max(float(w.sum()), 1e-300)
