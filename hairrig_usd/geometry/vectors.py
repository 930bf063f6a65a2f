"""Row-wise arithmetic on long arrays of 3-vectors, shared by the phases."""

from __future__ import annotations

import numpy as np


def norms(v: np.ndarray) -> np.ndarray:
    """``np.linalg.norm(v, axis=-1)`` of 3-vectors ``(..., 3) float``, bit for bit (the squares
    summed as numpy does, ``(x² + y²) + z²``), by coordinate: several times quicker on long
    arrays, without the reduction's per-row overhead."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return np.sqrt((x * x + y * y) + z * z)
