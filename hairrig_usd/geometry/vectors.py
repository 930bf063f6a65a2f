"""Row-wise arithmetic on long arrays of 3-vectors, shared by the phases."""

from __future__ import annotations

import numpy as np


def norms(v: np.ndarray) -> np.ndarray:
    """``np.linalg.norm(v, axis=-1)`` of 3-vectors ``(..., 3) float``, bit for bit (the squares
    summed as numpy does, ``(x² + y²) + z²``), by coordinate: several times quicker on long
    arrays, without the reduction's per-row overhead."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return np.sqrt((x * x + y * y) + z * z)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross(a, b)`` of 3-vectors by the last axis (``(3,)`` or ``(..., 3)`` float), bit
    for bit (each term ``a1 b2 - a2 b1``, as numpy computes it), without its broadcasting
    set-up, which costs more than the products on one vector or a chain's joints."""
    terms = [
        a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
        a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
        a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
    ]
    return np.array(terms) if a.ndim == b.ndim == 1 else np.stack(terms, axis=-1)


def group_scatter(x: np.ndarray, group: np.ndarray, n: int) -> np.ndarray:
    """(n, 3, 3) float: each group's sum of the outer products of its rows of ``x`` ((m, 3)
    float, ``group`` (m,) int in [0, n)), added in row order: the scatter matrices behind a
    batch of small eigenproblems (how round a lock is, which way it is widest), in one
    ``bincount``."""
    bins = (np.asarray(group, dtype=np.int64)[:, None] * 9 + np.arange(9)).ravel()
    pairs = x[:, :, None] * x[:, None, :]
    return np.bincount(bins, pairs.ravel(), 9 * n).reshape(n, 3, 3)


def group_sum(x: np.ndarray, group: np.ndarray, n: int) -> np.ndarray:
    """(n, k) float: each group's sum of its rows of ``x`` ((m, k) float, ``group`` (m,) int in
    [0, n)), a ``bincount`` per column (each adds its group's values in row order)."""
    return np.stack([np.bincount(group, x[:, c], n) for c in range(x.shape[1])], axis=1)
