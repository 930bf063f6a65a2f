"""Built-in head motions, as rigid transforms of the head about its centre over time.

Every motion starts from the rest pose with zero velocity (eased in over ``RAMP`` seconds) so
the first frame is the rest pose. Transforms are row-vector 4x4 (Gf's convention): a point
``p`` attached to the head goes to ``p @ m[:3, :3] + m[3, :3]``.
"""

from __future__ import annotations

import numpy as np

MOTIONS = ("turn", "nod", "walk", "shake", "still")
RAMP = 0.3  # seconds over which a periodic motion eases in
TURN_DEGREES, TURN_SECONDS = 70.0, 0.6  # turn: yaw to this angle over this time, then hold
NOD_DEGREES, NOD_HZ = 20.0, 1.0
SHAKE_DEGREES, SHAKE_HZ = 35.0, 2.0
WALK_STRIDE_HZ = 1.0  # one stride (two steps) a second
WALK_BOB, WALK_SWAY = 0.02, 0.02  # metres


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def axis_angle(axis: np.ndarray, radians: np.ndarray) -> np.ndarray:
    """(t, 3, 3) column-vector rotations about unit ``axis`` by ``radians`` ((t,) float)."""
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    s, c = np.sin(radians)[:, None, None], np.cos(radians)[:, None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def side_axis(up: np.ndarray) -> np.ndarray:
    """A unit axis across the head (the nodding axis): skeleton-space x made square to ``up``."""
    up = np.asarray(up, float) / np.linalg.norm(up)
    for guess in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])):
        s = guess - (guess @ up) * up
        if np.linalg.norm(s) > 1e-6:
            return s / np.linalg.norm(s)
    raise ValueError("up axis is zero")


def about(pivot: np.ndarray, rot: np.ndarray, shift: np.ndarray | None = None) -> np.ndarray:
    """(t, 4, 4) row-vector transforms turning by ``rot`` ((t, 3, 3) column) about ``pivot``
    and then moving by ``shift`` ((t, 3) or None)."""
    pivot = np.asarray(pivot, float)
    out = np.zeros((len(rot), 4, 4))
    rt = np.swapaxes(rot, 1, 2)
    out[:, :3, :3] = rt
    out[:, 3, :3] = pivot - pivot @ rt
    if shift is not None:
        out[:, 3, :3] += shift
    out[:, 3, 3] = 1.0
    return out


def head_motion(
    name: str,
    times: np.ndarray,
    pivot: np.ndarray,
    up: np.ndarray,
    meters_per_unit: float = 1.0,
) -> np.ndarray:
    """(t, 4, 4) row-vector head transforms (relative to rest) of motion ``name`` at ``times``
    (seconds), turning about ``pivot`` with ``up`` the head's up axis (skeleton space)."""
    t = np.asarray(times, float)
    up = np.asarray(up, float) / np.linalg.norm(up)
    side = side_axis(up)
    ease = _smoothstep(t / RAMP)
    zero = np.zeros_like(t)
    if name == "still":
        return about(pivot, axis_angle(up, zero))
    if name == "turn":
        yaw = np.radians(TURN_DEGREES) * _smoothstep(t / TURN_SECONDS)
        return about(pivot, axis_angle(up, yaw))
    if name == "nod":
        pitch = np.radians(NOD_DEGREES) * ease * np.sin(2 * np.pi * NOD_HZ * t)
        return about(pivot, axis_angle(side, pitch))
    if name == "shake":
        yaw = np.radians(SHAKE_DEGREES) * ease * np.sin(2 * np.pi * SHAKE_HZ * t)
        return about(pivot, axis_angle(up, yaw))
    if name == "walk":
        w = 2 * np.pi * WALK_STRIDE_HZ * t
        scale = 1.0 / meters_per_unit
        bob = -WALK_BOB * scale * ease * (1.0 - np.cos(2 * w)) / 2.0
        sway = WALK_SWAY * scale * ease * np.sin(w)
        shift = bob[:, None] * up + sway[:, None] * side
        yaw = axis_angle(up, np.radians(4.0) * ease * np.sin(w))
        pitch = axis_angle(side, np.radians(3.0) * ease * np.sin(2 * w))
        return about(pivot, yaw @ pitch, shift)
    raise ValueError(f"unknown motion {name!r}; choose from {', '.join(MOTIONS)}")
