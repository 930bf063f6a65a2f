"""Quad-mesh kernels: edge slots, face cores and adjacency across quad edges (pure numpy).

A quad ``(v0, v1, v2, v3)`` has four *edge slots*: slot ``k`` is the edge ``v_k -> v_(k+1)``;
slot ``k + 2 (mod 4)`` is the opposite edge. A *state* is the flat index ``4 * quad + slot``, so
per-slot data is kept in ``(4 q,)`` arrays and the opposite slot of state ``st`` is ``st ^ 2``.
A trapezoid (a lone triangle stored ``a, b, t, t``) has the collapsed slot 2 (``t - t``); it is a
valid slot for cores (its midpoint is the apex) but never shared with another quad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

BOUNDARY = -1  # partner code: no other quad on this edge (or a collapsed edge)
NON_MANIFOLD = -2  # partner code: three or more quads on this edge
_TIE = 1e-9


def slot_edges(quads: np.ndarray) -> np.ndarray:
    """Directed edge of every slot.

    Parameters
    ----------
    quads : (q, 4) int

    Returns
    -------
    (q, 4, 2) int64, ``[f, k] = (quads[f, k], quads[f, (k + 1) % 4])``.
    """
    quads = np.asarray(quads, dtype=np.int64)
    return np.stack([quads, np.roll(quads, -1, axis=1)], axis=-1)


def slot_midpoints(points: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """Midpoint of every slot's edge, ``(q, 4, 3) float`` (a collapsed slot gives its vertex)."""
    p = np.asarray(points, dtype=np.float64)
    quads = np.asarray(quads, dtype=np.int64)
    return 0.5 * (p[quads] + p[np.roll(quads, -1, axis=1)])


def face_cores(points: np.ndarray, quads: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The two candidate cores of every quad (§3.2 (2)) and the longer one.

    Core ``a`` (``a`` in 0, 1) joins the midpoint of slot ``a`` to that of slot ``a + 2``; the face
    core is the longer of the two and its end slots are the node edges.

    Returns
    -------
    lengths : (q, 2) float, length of core 0 (slots 0-2) and core 1 (slots 1-3)
    axis : (q,) int64, the face core: 0 or 1, see :func:`core_axis`
    """
    mid = slot_midpoints(points, quads)
    lengths = np.linalg.norm(mid[:, 2:4] - mid[:, 0:2], axis=-1)
    return lengths, core_axis(lengths)


def core_axis(lengths: np.ndarray) -> np.ndarray:
    """The longer core of each quad from ``(q, 2) float`` core lengths, ``(q,) int64``.

    Ties (squares) go to core 0 whatever the rounding of the two lengths (relative 1e-9).
    """
    return (lengths[:, 1] > lengths[:, 0] * (1 + _TIE)).astype(np.int64)


def face_normals(points: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """Unit normal of every quad from its diagonals, ``(q, 3) float`` (zero when degenerate).

    For a trapezoid ``a, b, t, t`` this is the normal of the triangle ``a, b, t``.
    """
    p = np.asarray(points, dtype=np.float64)
    quads = np.asarray(quads, dtype=np.int64)
    n = np.cross(p[quads[:, 2]] - p[quads[:, 0]], p[quads[:, 3]] - p[quads[:, 1]])
    return unit_rows(n)


def unit_rows(v: np.ndarray) -> np.ndarray:
    """Rows of ``(..., 3) float`` scaled to unit length (zero rows stay zero)."""
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, norm, out=np.zeros_like(v), where=norm > 0)


@dataclass(frozen=True)
class QuadAdjacency:
    """Which quad lies across each edge slot.

    ``partner[st]`` is the state (``4 * quad + slot``) of the other quad's slot on the same edge,
    :data:`BOUNDARY` or :data:`NON_MANIFOLD`. For non-manifold edges, ``nm_states[nm_start[i]:
    nm_start[i + 1]]`` lists the states sharing the ``i``-th such edge, and ``nm_group[st]`` gives
    ``i`` (``-1`` elsewhere).
    """

    partner: np.ndarray  # (4 q,) int64
    nm_states: np.ndarray  # (r,) int64
    nm_start: np.ndarray  # (g + 1,) int64
    nm_group: np.ndarray  # (4 q,) int64

    @property
    def n_non_manifold(self) -> int:
        return int(self.nm_start.shape[0] - 1)

    def sharing(self, state: int) -> np.ndarray:
        """All other states on the edge of ``state`` (any manifoldness), ``(k,) int64``."""
        p = int(self.partner[state])
        if p >= 0:
            return np.array([p], dtype=np.int64)
        if p == BOUNDARY:
            return np.empty(0, dtype=np.int64)
        g = int(self.nm_group[state])
        s = self.nm_states[self.nm_start[g] : self.nm_start[g + 1]]
        return s[s != state]


def quad_adjacency(quads: np.ndarray, n_vertices: int | None = None) -> QuadAdjacency:
    """Adjacency of quads across their edge slots, from sorted undirected edge keys.

    Two slots of one quad on the same edge (a folded, degenerate quad) are not linked to each
    other; a collapsed slot (``v_k == v_(k+1)``) is always a boundary.

    Parameters
    ----------
    quads : (q, 4) int
    n_vertices : number of vertices (default: largest index + 1)
    """
    quads = np.asarray(quads, dtype=np.int64)
    nq = quads.shape[0]
    ns = 4 * nq
    if n_vertices is None:
        n_vertices = int(quads.max()) + 1 if nq else 0
    nv = np.int64(max(n_vertices, 1))
    first = quads.reshape(-1)
    # Undirected edge keys, built in place: few large temporaries (fresh pages are dear).
    hi = quads[:, [1, 2, 3, 0]].reshape(-1)
    keys = np.minimum(first, hi)
    np.maximum(first, hi, out=hi)
    slots = np.flatnonzero(keys != hi)  # a collapsed slot is in no group
    keys *= nv
    keys += hi
    n = slots.shape[0]
    # Sorted by (edge, slot): one value sort of edge * ns + slot is quicker than a stable
    # argsort of the edge keys, and gives the same order.
    if int(nv) ** 2 * max(ns, 1) < 2**63:
        order = keys[slots]
        order *= ns
        order += slots
        order.sort(kind="stable")
        sk = np.floor_divide(order, ns, out=keys[:n])
        order -= np.multiply(sk, ns, out=hi[:n])
    else:
        order = slots[np.argsort(keys[slots], kind="stable")]
        sk = keys[order]
    # same[i]: sorted slots i and i + 1 share an edge; a pair is a run of exactly two.
    same = np.zeros(n + 1, dtype=bool)
    np.equal(sk[1:], sk[:-1], out=same[1:n])
    pair = same[1:] & ~same[:-1]
    pair[:-1] &= ~same[2:]
    two = np.flatnonzero(pair)
    s0, s1 = order[two], order[two + 1]
    distinct = (s0 >> 2) != (s1 >> 2)
    partner = np.full(ns, BOUNDARY, dtype=np.int64)
    partner[s0[distinct]] = s1[distinct]
    partner[s1[distinct]] = s0[distinct]

    nm_group = np.full(ns, -1, dtype=np.int64)
    triple = same[1:-1] & same[2:]
    if not triple.any():
        return QuadAdjacency(partner, np.zeros(0, np.int64), np.zeros(1, np.int64), nm_group)
    starts = np.flatnonzero(~same[:n])
    counts = np.diff(np.r_[starts, n])
    many = counts >= 3
    g_start, g_count = starts[many], counts[many]
    nm_start = np.r_[0, np.cumsum(g_count)].astype(np.int64)
    pos = np.repeat(g_start - nm_start[:-1], g_count) + np.arange(nm_start[-1])
    nm_states = order[pos]
    nm_group[nm_states] = np.repeat(np.arange(len(g_count)), g_count)
    partner[nm_states] = NON_MANIFOLD
    return QuadAdjacency(partner, nm_states, nm_start, nm_group)
