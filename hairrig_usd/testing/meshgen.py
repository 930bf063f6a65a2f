"""Small quad meshes and the damage real exports do to them, for preprocessing tests and benchmarks.

A generator returns ``(points (n, 3) float, quads (q, 4) int)``; the damage functions take and
return ``(points, face_counts, face_indices)`` so they compose: triangulate with random
diagonals, split vertices at seams, double every face with its own reversed copy.
"""

from __future__ import annotations

import numpy as np

from ..types import HairMesh, QuadMesh


def grid_strip(
    n_across: int,
    n_along: int,
    width: float = 1.0,
    length: float = 10.0,
    bend: float = 0.0,
    twist: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """An open card of ``n_across x n_along`` quads in the x-z plane, hanging along -y.

    ``bend`` curls it (radians over its length, about x); ``twist`` turns it about its axis.
    """
    u = np.linspace(-0.5, 0.5, n_across + 1) * width
    t = np.linspace(0.0, 1.0, n_along + 1)
    uu, tt = np.meshgrid(u, t)  # rows along the strip
    # centre line in the y-z plane and its in-plane normal; the cross direction turns about the
    # centre line's tangent, so twisting never shears the quads
    if bend:
        r = length / bend
        cy, cz = -r * np.sin(bend * tt), r * (1 - np.cos(bend * tt))
        ny, nz = np.sin(bend * tt), np.cos(bend * tt)
    else:
        cy, cz = -length * tt, np.zeros_like(tt)
        ny, nz = np.zeros_like(tt), np.ones_like(tt)
    ang = twist * tt
    x = uu * np.cos(ang)
    y = cy + uu * np.sin(ang) * ny
    z = cz + uu * np.sin(ang) * nz
    pts = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    quads = _grid_quads(n_across, n_along, n_across + 1)
    return pts, quads


def tube(
    n_around: int, n_along: int, radius: float = 0.5, length: float = 10.0, taper: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """A round open tube of ``n_around x n_along`` quads along -y; ``taper`` narrows the tip."""
    a = np.linspace(0.0, 2 * np.pi, n_around, endpoint=False)
    t = np.linspace(0.0, 1.0, n_along + 1)
    aa, tt = np.meshgrid(a, t)
    r = radius * (1 - taper * tt)
    pts = np.stack([r * np.cos(aa), -length * tt, r * np.sin(aa)], axis=-1).reshape(-1, 3)
    i = np.arange(n_along)[:, None]
    j = np.arange(n_around)[None, :]
    jn = (j + 1) % n_around
    quads = np.stack(
        [i * n_around + j, i * n_around + jn, (i + 1) * n_around + jn, (i + 1) * n_around + j],
        axis=-1,
    ).reshape(-1, 4)
    return pts, quads


def _grid_quads(n_across: int, n_along: int, row: int) -> np.ndarray:
    i = np.arange(n_along)[:, None]
    j = np.arange(n_across)[None, :]
    return np.stack(
        [i * row + j, i * row + j + 1, (i + 1) * row + j + 1, (i + 1) * row + j], axis=-1
    ).reshape(-1, 4)


def as_polygons(quads: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(face_counts, face_indices) of a (q, k) face array."""
    quads = np.asarray(quads, dtype=np.int64)
    return np.full(len(quads), quads.shape[1], dtype=np.int64), quads.ravel()


def triangulate(
    quads: np.ndarray, rng: np.random.Generator, shuffle: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split each quad along a random diagonal, in random face order when ``shuffle``.

    Returns
    -------
    face_counts : (2q,) int64, all 3
    face_indices : (6q,) int64
    tri_quad : (2q,) int64 quad each triangle comes from
    """
    quads = np.asarray(quads, dtype=np.int64)
    q = len(quads)
    flip = rng.random(q) < 0.5
    r = np.where(flip[:, None], np.roll(quads, 1, axis=1), quads)
    tris = np.concatenate([r[:, [0, 1, 2]], r[:, [0, 2, 3]]])
    tri_quad = np.r_[np.arange(q), np.arange(q)]
    if shuffle:
        o = rng.permutation(2 * q)
        tris, tri_quad = tris[o], tri_quad[o]
    return np.full(2 * q, 3, dtype=np.int64), tris.ravel(), tri_quad


def split_seams(
    points: np.ndarray,
    face_counts: np.ndarray,
    face_indices: np.ndarray,
    rng: np.random.Generator,
    share: float = 0.3,
    jitter: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Give a random ``share`` of face corners a private copy of their vertex (a UV-seam export).

    ``jitter`` moves each copy by up to that distance, as float round-off does.
    """
    points = np.asarray(points, dtype=np.float64)
    idx = np.asarray(face_indices, dtype=np.int64).copy()
    sel = np.flatnonzero(rng.random(len(idx)) < share)
    copies = points[idx[sel]] + rng.uniform(-jitter, jitter, (len(sel), 3))
    idx[sel] = len(points) + np.arange(len(sel))
    return np.vstack([points, copies]), np.asarray(face_counts, dtype=np.int64).copy(), idx


def double_sided(
    points: np.ndarray, face_counts: np.ndarray, face_indices: np.ndarray, offset: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Append a reversed copy of every face on its own copy of the vertices (a double-sided card).

    ``offset`` pushes the copies apart by that distance along y (0: exactly coincident).
    """
    points = np.asarray(points, dtype=np.float64)
    counts = np.asarray(face_counts, dtype=np.int64)
    idx = np.asarray(face_indices, dtype=np.int64)
    offs = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(counts, out=offs[1:])
    face = np.repeat(np.arange(len(counts)), counts)
    pos = np.arange(len(idx)) - offs[face]
    rev = idx[offs[face] + (counts[face] - 1 - pos)]  # each face's corners reversed
    copy = points + np.array([0.0, offset, 0.0])
    return (
        np.vstack([points, copy]),
        np.r_[counts, counts],
        np.r_[idx, rev + len(points)],
    )


def hair_mesh(
    points: np.ndarray, face_counts: np.ndarray, face_indices: np.ndarray, name: str = "/hair"
) -> HairMesh:
    """Wrap arrays as a HairMesh."""
    return HairMesh(
        name=name,
        points=np.asarray(points, dtype=np.float64),
        face_counts=np.asarray(face_counts, dtype=np.int64),
        face_indices=np.asarray(face_indices, dtype=np.int64),
    )


def read_obj_faces(path: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points and polygons of an OBJ file, faces as written (no triangulation).

    Handles ``v x y z``, ``f a b c ...`` with ``a``, ``a/t``, ``a//n``, ``a/t/n`` and negative
    (relative) indices; other records are ignored.
    """
    pts: list[list[float]] = []
    counts: list[int] = []
    idx: list[int] = []
    with open(path, encoding="utf-8", errors="replace") as fh:
        for line in fh:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "v":
                pts.append([float(x) for x in parts[1:4]])
            elif parts[0] == "f":
                corners = [int(c.split("/")[0]) for c in parts[1:]]
                n = len(pts)
                idx.extend(c - 1 if c > 0 else n + c for c in corners)
                counts.append(len(corners))
    return (
        np.asarray(pts, dtype=np.float64).reshape(-1, 3),
        np.asarray(counts, dtype=np.int64),
        np.asarray(idx, dtype=np.int64),
    )


def quad_mesh(points: np.ndarray, quads: np.ndarray) -> QuadMesh:
    """A QuadMesh straight from quads, every quad its own original face (no preprocessing)."""
    points = np.asarray(points, dtype=np.float64)
    quads = np.asarray(quads, dtype=np.int64)
    n = quads.shape[0]
    return QuadMesh(
        points=points,
        quads=quads,
        vertex_map=np.arange(points.shape[0]),
        quad_source=np.stack([np.arange(n), np.full(n, -1)], axis=1),
        face_quad=np.arange(n),
        face_twin=np.full(n, -1),
    )
