"""Joint frames along a chain: +Y toward the child, roll carried by parallel transport."""

from __future__ import annotations

import numpy as np


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def chain_frames(joints: np.ndarray, up_hint: np.ndarray | None = None) -> np.ndarray:
    """Row-vector world matrices for a chain's joints ((j, 3) float -> (j, 4, 4) float).

    Row 1 (+Y) points from each joint to its child (the end joint keeps its parent's axis), as
    Blender and Maya imports expect bones to point; row 0 (+X) starts perpendicular to Y and to
    ``up_hint`` and is parallel-transported down the chain, so the roll does not flip between
    joints. Rows are orthonormal with determinant +1.
    """
    joints = np.asarray(joints, dtype=float)
    j = len(joints)
    if j >= 2:
        y = np.diff(joints, axis=0)
        y = np.concatenate([y, y[-1:]], axis=0)
    else:
        y = np.array([[0.0, 1.0, 0.0]])
    # Zero-length bones inherit the previous direction.
    ok = np.linalg.norm(y, axis=1) > 1e-12
    if not ok.any():
        y[:] = (0.0, 1.0, 0.0)
    else:
        idx = np.where(ok, np.arange(j), 0)
        np.maximum.accumulate(idx, out=idx)
        first = int(np.argmax(ok))
        idx[:first] = first
        y = y[idx]
    y = _unit(y)

    ref = np.array([0.0, 0.0, 1.0]) if up_hint is None else np.asarray(up_hint, dtype=float)
    x0 = np.cross(y[0], ref)
    if np.linalg.norm(x0) < 1e-6:
        x0 = np.cross(y[0], [1.0, 0.0, 0.0])
    if np.linalg.norm(x0) < 1e-6:
        x0 = np.cross(y[0], [0.0, 1.0, 0.0])
    xs = np.empty_like(y)
    xs[0] = _unit(x0)
    for i in range(1, j):  # joints of one chain
        x = xs[i - 1] - np.dot(xs[i - 1], y[i]) * y[i]
        if np.linalg.norm(x) < 1e-9:
            x = np.cross(y[i], xs[i - 1])
        xs[i] = _unit(x)
    zs = np.cross(xs, y)
    m = np.zeros((j, 4, 4))
    m[:, 0, :3] = xs
    m[:, 1, :3] = y
    m[:, 2, :3] = zs
    m[:, 3, :3] = joints
    m[:, 3, 3] = 1.0
    return m
