"""Joint frames along a chain: +Y toward the child, roll carried by parallel transport."""

from __future__ import annotations

import numpy as np


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def bone_directions(joints: np.ndarray) -> np.ndarray:
    """Unit direction of each joint's bone ((j, 3) float -> (j, 3) float).

    A joint's bone points to its child; the end joint keeps its parent's direction, and a
    zero-length bone the direction of the nearest bone before it (or after it, at the root).
    """
    joints = np.asarray(joints, dtype=float)
    j = len(joints)
    if j < 2:
        return np.array([[0.0, 1.0, 0.0]])
    y = np.diff(joints, axis=0)
    y = np.concatenate([y, y[-1:]], axis=0)
    ok = np.linalg.norm(y, axis=1) > 1e-12 * max(1.0, float(np.abs(joints).max()))
    if not ok.any():
        return np.tile([0.0, 1.0, 0.0], (j, 1))
    idx = np.where(ok, np.arange(j), 0)
    np.maximum.accumulate(idx, out=idx)
    first = int(np.argmax(ok))
    idx[:first] = first
    return _unit(y[idx])


def _transport(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Turn ``x`` by the smallest rotation that takes unit ``a`` to unit ``b`` (Rodrigues)."""
    axis = np.cross(a, b)
    s = float(np.linalg.norm(axis))
    c = float(np.dot(a, b))
    if s < 1e-12:
        if c > 0:
            return x
        # Half turn: about any axis normal to a; x (normal to a) then just flips.
        return -x
    k = axis / s
    return x * c + np.cross(k, x) * s + k * np.dot(k, x) * (1.0 - c)


def chain_frames(joints: np.ndarray, up_hint: np.ndarray | None = None) -> np.ndarray:
    """Row-vector world matrices for a chain's joints ((j, 3) float -> (j, 4, 4) float).

    Row 1 (+Y) points from each joint to its child (the end joint keeps its parent's axis), as
    Blender and Maya imports expect bones to point. Row 0 (+X) of the first joint is normal to
    its bone and to ``up_hint`` (default +Z; another axis where they are parallel), then carried
    down the chain by parallel transport (the smallest rotation from one bone to the next), so
    the roll never flips between joints. Rows are orthonormal with determinant +1.
    """
    joints = np.asarray(joints, dtype=float)
    j = len(joints)
    y = bone_directions(joints)
    ref = np.array([0.0, 0.0, 1.0]) if up_hint is None else _unit(np.asarray(up_hint, float))
    x0 = np.cross(y[0], ref)
    for alt in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)):
        if np.linalg.norm(x0) >= 1e-6:
            break
        x0 = np.cross(y[0], alt)
    xs = np.empty_like(y)
    xs[0] = _unit(x0)
    for i in range(1, j):  # joints of one chain
        x = _transport(xs[i - 1], y[i - 1], y[i])
        x = x - np.dot(x, y[i]) * y[i]  # re-orthogonalise against rounding
        xs[i] = _unit(x)
    zs = np.cross(xs, y)
    m = np.zeros((j, 4, 4))
    m[:, 0, :3] = xs
    m[:, 1, :3] = y
    m[:, 2, :3] = zs
    m[:, 3, :3] = joints[:j] if j else joints
    m[:, 3, 3] = 1.0
    return m
