"""The same hair written another way: what an exporter, a unit or a mirror may change and the
rig should not notice (``tests/test_invariance.py``, ``benchmarks/real_invariance.py``).

Each function returns a new :class:`~hairrig_usd.types.HairMesh`; a variant that moves the
points comes with the matrix that takes them back, so chains found on it can be compared with
the original's.
"""

from __future__ import annotations

import numpy as np

from ..geometry.topology import face_corners, fan_triangles
from ..types import HairMesh


def renumbered(mesh: HairMesh, seed: int = 0) -> HairMesh:
    """The same surface with its points and faces in another order, each face starting at
    another corner (its cyclic order, so its winding, kept)."""
    rng = np.random.default_rng(seed)
    n = len(mesh.points)
    perm = rng.permutation(n)  # new point i is old point perm[i]
    new_of = np.empty(n, dtype=np.int64)
    new_of[perm] = np.arange(n)
    counts = np.asarray(mesh.face_counts, dtype=np.int64)
    order = rng.permutation(len(counts))
    corner = face_corners(counts, order, rng.integers(0, np.maximum(counts, 1)))
    uv = None if mesh.uv is None else mesh.uv[corner]
    return HairMesh(
        mesh.name, mesh.points[perm], counts[order], new_of[mesh.face_indices[corner]],
        mesh.settings, mesh.display_name, uv,
    )  # fmt: skip


def triangulated(mesh: HairMesh) -> HairMesh:
    """Every polygon as a fan of triangles from its first corner (how most exporters and game
    engines store a quad); UVs follow their corners."""
    # the fan of the corners themselves, so the UVs can follow
    tris, _ = fan_triangles(mesh.face_counts, np.arange(len(mesh.face_indices)))
    corner = tris.ravel()
    uv = None if mesh.uv is None else mesh.uv[corner]
    return HairMesh(
        mesh.name, mesh.points, np.full(len(tris), 3), mesh.face_indices[corner],
        mesh.settings, mesh.display_name, uv,
    )  # fmt: skip


def transformed(mesh: HairMesh, matrix: np.ndarray) -> HairMesh:
    """Points through the (3, 3) ``matrix``; a mirror (negative determinant) also reverses
    every face, so the surface keeps facing the same way."""
    m = np.asarray(matrix, dtype=float)
    counts = np.asarray(mesh.face_counts, dtype=np.int64)
    idx, uv = mesh.face_indices, mesh.uv
    if np.linalg.det(m) < 0:
        n = len(counts)
        corner = face_corners(counts, np.arange(n), np.zeros(n, np.int64), reverse=True)
        idx = idx[corner]
        uv = None if uv is None else uv[corner]
    return HairMesh(
        mesh.name, np.asarray(mesh.points) @ m.T, counts, idx, mesh.settings,
        mesh.display_name, uv,
    )  # fmt: skip


def turn_about(up: np.ndarray, degrees: float) -> np.ndarray:
    """(3, 3) rotation by ``degrees`` about the axis ``up`` (Rodrigues)."""
    u = np.asarray(up, dtype=float)
    u = u / np.linalg.norm(u)
    k = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
    a = np.radians(degrees)
    return np.eye(3) + np.sin(a) * k + (1.0 - np.cos(a)) * (k @ k)


def same_chains(a: list[np.ndarray], b: list[np.ndarray], tol: float) -> bool:
    """Whether two lists of chains (joint positions each) are the same chains, in any order,
    joint for joint within ``tol``."""
    if len(a) != len(b):
        return False
    if not a:
        return True
    roots = np.array([np.asarray(y)[0] for y in b])
    free = np.ones(len(b), dtype=bool)
    for x in a:
        gap = np.where(free, np.linalg.norm(roots - np.asarray(x)[0], axis=1), np.inf)
        k = int(np.argmin(gap))
        y = np.asarray(b[k])
        if len(x) != len(y) or not np.allclose(x, y, rtol=0.0, atol=tol):
            return False
        free[k] = False
    return True
