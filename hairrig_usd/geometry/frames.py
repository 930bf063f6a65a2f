"""Joint frames along a chain: +Y toward the child, roll carried by parallel transport."""

from __future__ import annotations

import numpy as np

from .vectors import cross, norms


def _unit(v: np.ndarray) -> np.ndarray:
    n = norms(v)[..., None]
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
    y = joints[1:] - joints[:-1]
    y = np.concatenate([y, y[-1:]], axis=0)
    ok = norms(y) > 1e-12 * max(1.0, float(np.abs(joints).max()))
    if not ok.any():
        return np.tile([0.0, 1.0, 0.0], (j, 1))
    idx = np.where(ok, np.arange(j), 0)
    np.maximum.accumulate(idx, out=idx)
    first = int(np.argmax(ok))
    idx[:first] = first
    return _unit(y[idx])


def _transport_all(x0: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Carry ``x0`` (normal to ``y[0]``) down unit directions ``y`` ((j, 3)) by parallel
    transport: each step turns it by the smallest rotation taking ``y[i-1]`` to ``y[i]``,
    ``x - (x . b) / (1 + a . b) (a + b)`` for ``x`` normal to ``a``. A half turn (``a . b``
    near -1) flips ``x``. Plain floats: the loop runs over the joints of one chain."""
    ys = y.tolist()
    x = x0.tolist()
    out = [x]
    for i in range(1, len(ys)):  # joints of one chain
        a, b = ys[i - 1], ys[i]
        ab = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
        if ab < -1.0 + 1e-12:
            x = [-x[0], -x[1], -x[2]]
        else:
            xb = (x[0] * b[0] + x[1] * b[1] + x[2] * b[2]) / (1.0 + ab)
            x = [x[k] - xb * (a[k] + b[k]) for k in range(3)]
        # re-orthogonalise against rounding and renormalise
        xb = x[0] * b[0] + x[1] * b[1] + x[2] * b[2]
        x = [x[k] - xb * b[k] for k in range(3)]
        n = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]) ** 0.5
        if n < 1e-12:  # degenerate: any normal to b
            alt = [1.0, 0.0, 0.0] if abs(b[0]) < 0.9 else [0.0, 1.0, 0.0]
            x = [b[1] * alt[2] - b[2] * alt[1], b[2] * alt[0] - b[0] * alt[2],
                 b[0] * alt[1] - b[1] * alt[0]]  # fmt: skip
            n = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]) ** 0.5
        x = [v / n for v in x]
        out.append(x)
    return np.asarray(out, dtype=float)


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
    x0 = cross(y[0], ref)
    for alt in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])):
        if np.linalg.norm(x0) >= 1e-6:
            break
        x0 = cross(y[0], alt)
    xs = _transport_all(_unit(x0), y)
    m = np.zeros((j, 4, 4))
    m[:, 0, :3] = xs
    m[:, 1, :3] = y
    m[:, 2, :3] = cross(xs, y)
    m[:, 3, :3] = joints
    m[:, 3, 3] = 1.0
    return m
