"""Where the head is: the point chain roots hang from (paper §3.2 (4), root at the scalp end)."""

from __future__ import annotations

import numpy as np


def estimate_head_center(ends: np.ndarray, points: np.ndarray, iterations: int = 5) -> np.ndarray:
    """Estimate the head centre from the strands' two ends and all hair points.

    ends (s, 2, 3) float: both ends of every strand. Hair grows from a scalp and falls away from
    it, so the scalp ends of the strands lie nearer each other than their free ends do. Start from
    the centre of the hair's bounding box and alternate: pick each strand's end nearer the
    current centre, then move the centre to the middle of the picked ends, pulled back to the
    bounding-box centre along the up-down spread so it stays inside the head, not on the scalp.
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    center = 0.5 * (lo + hi)
    if len(ends) == 0:
        return center
    for _ in range(iterations):
        d = np.linalg.norm(ends - center[None, None], axis=2)
        roots = ends[np.arange(len(ends)), np.argmin(d, axis=1)]
        new = 0.5 * (roots.mean(axis=0) + 0.5 * (lo + hi))
        if np.allclose(new, center):
            break
        center = new
    return center


def orient_root_first(line: np.ndarray, head_center: np.ndarray) -> np.ndarray:
    """Return ``line`` reversed if its last point is nearer the head centre than its first."""
    d0 = np.linalg.norm(line[0] - head_center)
    d1 = np.linalg.norm(line[-1] - head_center)
    return line[::-1].copy() if d1 < d0 else line
