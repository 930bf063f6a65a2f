"""The row-wise 3-vector kernels the phases share give numpy's answers bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from hairrig_usd.geometry.vectors import cross, norms


@pytest.mark.parametrize("shape", [(3,), (7, 3), (2, 5, 3), (10_000, 3)])
def test_norms_and_cross_are_numpys(shape):
    rng = np.random.default_rng(len(shape))
    a = rng.normal(size=shape) * 10.0 ** rng.integers(-6, 6, size=shape)
    b = rng.normal(size=shape)
    assert np.array_equal(norms(a), np.linalg.norm(a, axis=-1))
    assert np.array_equal(cross(a, b), np.cross(a, b))


def test_cross_broadcasts_one_vector_against_rows():
    rows = np.random.default_rng(0).normal(size=(6, 3))
    up = np.array([0.0, 0.0, 1.0])
    assert np.array_equal(cross(rows, up), np.cross(rows, up))
    assert np.array_equal(cross(up, rows), np.cross(up, rows))
