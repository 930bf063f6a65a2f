"""Polyline kernels: arc length, simplification, resampling and projection of points."""

from __future__ import annotations

import numpy as np


def arc_length(line: np.ndarray) -> np.ndarray:
    """Cumulative length along ``line`` ((s, 3) float), starting at 0: (s,) float."""
    seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def length(line: np.ndarray) -> float:
    return float(arc_length(line)[-1]) if len(line) > 1 else 0.0


def drop_repeats(line: np.ndarray, eps: float = 0.0) -> np.ndarray:
    """Remove consecutive points closer than ``eps`` (keeps the first and last point)."""
    if len(line) < 2:
        return line
    step = np.linalg.norm(np.diff(line, axis=0), axis=1)
    keep = np.concatenate([[True], step > eps])
    out = line[keep]
    if not keep[-1] and len(out) > 1:
        out[-1] = line[-1]
    return out


def point_segment_distance(points: np.ndarray, line: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance from each point to ``line`` and the arc-length position of its nearest point.

    points (n, 3) float, line (s, 3) float with s >= 1. Returns ((n,) distance, (n,) position).
    Memory is (n, s - 1); callers project one strand's vertices onto its own chain.
    """
    points = np.asarray(points, dtype=float)
    if len(line) == 1:
        return np.linalg.norm(points - line[0], axis=1), np.zeros(len(points))
    a, b = line[:-1], line[1:]
    ab = b - a
    denom = np.einsum("ij,ij->i", ab, ab)
    denom = np.where(denom > 0, denom, 1.0)
    ap = points[:, None, :] - a[None, :, :]
    t = np.clip(np.einsum("nsj,sj->ns", ap, ab) / denom, 0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    d2 = np.einsum("nsj,nsj->ns", points[:, None] - nearest, points[:, None] - nearest)
    seg = np.argmin(d2, axis=1)
    rows = np.arange(len(points))
    cum = arc_length(line)
    seg_len = np.diff(cum)
    pos = cum[seg] + t[rows, seg] * seg_len[seg]
    return np.sqrt(d2[rows, seg]), pos


def simplify(line: np.ndarray, tolerance: float) -> np.ndarray:
    """Indices of the points Douglas-Peucker keeps so no dropped point is farther than
    ``tolerance`` from the simplified line (first and last always kept)."""
    n = len(line)
    if n <= 2:
        return np.arange(n)
    keep = np.zeros(n, dtype=bool)
    keep[[0, n - 1]] = True
    stack = [(0, n - 1)]
    while stack:  # over spans of one chain (tens of points), not over mesh faces
        i, j = stack.pop()
        if j <= i + 1:
            continue
        d, _ = point_segment_distance(line[i + 1 : j], line[[i, j]])
        k = int(np.argmax(d))
        if d[k] > tolerance:
            m = i + 1 + k
            keep[m] = True
            stack.extend([(i, m), (m, j)])
    return np.flatnonzero(keep)


def simplify_to_count(line: np.ndarray, count: int) -> np.ndarray:
    """Indices of at most ``count`` points (>= 2) chosen greedily by largest deviation."""
    n = len(line)
    if n <= count:
        return np.arange(n)
    keep = [0, n - 1]
    while len(keep) < count:
        ks = sorted(keep)
        best, best_d = None, -1.0
        for i, j in zip(ks[:-1], ks[1:]):
            if j > i + 1:
                d, _ = point_segment_distance(line[i + 1 : j], line[[i, j]])
                k = int(np.argmax(d))
                if d[k] > best_d:
                    best, best_d = i + 1 + k, float(d[k])
        if best is None:
            break
        keep.append(best)
    return np.array(sorted(keep))


def resample(line: np.ndarray, spacing: float) -> np.ndarray:
    """Points every ``spacing`` along ``line`` (ends kept; spacing rounded to fit evenly)."""
    cum = arc_length(line)
    total = cum[-1]
    if total <= 0 or spacing <= 0:
        return line
    n = max(1, int(round(total / spacing)))
    at = np.linspace(0.0, total, n + 1)
    return np.stack([np.interp(at, cum, line[:, k]) for k in range(3)], axis=1)


def smooth(line: np.ndarray, passes: int) -> np.ndarray:
    """Laplacian smoothing of interior points; the ends stay where they are."""
    out = np.array(line, dtype=float)
    for _ in range(passes):
        out[1:-1] = 0.5 * out[1:-1] + 0.25 * (out[:-2] + out[2:])
    return out
