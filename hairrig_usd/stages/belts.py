"""Belt division (§3.2 (2)): cut the quad mesh into strips of quads linked across node edges.

Rules, as implemented here:

* **Face core.** Of the two segments joining the midpoints of opposite edges of a quad, the
  longer; its end edges are the quad's node edges, the other two its side edges
  (:func:`hairrig_usd.geometry.quads.face_cores`).
* **Seeds.** The unassigned quad with the longest face core seeds the next belt, which grows
  from it in both directions, normally along that core (see *Which way a seed grows*).
* **Growth.** Across a node edge the next quad is the one neighbour sharing that edge (on a
  non-manifold edge: the one neighbour not yet in a belt, if there is exactly one); its far node
  edge is the edge opposite the shared one. The step is taken when it is smooth: the turn between
  the two cores (each oriented along the strip) is at most ``max_turn_deg`` and the fold between
  the two normals (oriented by the strip, so independent of winding) at most ``max_fold_deg``.
  Growth stops at a boundary, a rough step or a quad already in a belt; coming back into the seed
  through its other node edge closes a ring.
* **Entering across a "side" edge.** The next quad's core is forced to run from the shared edge
  to the opposite one, even when that is the shorter of its two cores: the strip, not the single
  quad, decides the direction (only the seed uses its own longer core). A strict rule would
  break strips of near-square quads wherever the aspect ratio flips, and on a tube of short, wide
  quads it would stop every step along the tube. ``BeltParams.min_core_ratio`` (default 0, i.e.
  always allowed) can require the entered core to be at least that fraction of the quad's longer
  core. Where a strip runs head-on into the side of another strip (a T), the entered quad is
  taken out again by the split rule, so the result does not depend on which strip grew first.
* **Which way a seed grows.** The paper takes the seed's face core. That fails where quads are
  wider than long: a dense ribbon becomes a stack of one-quad belts across it, and on a tube of
  short, wide quads the cores run around it into rings (or arcs broken where a flat bundle
  turns sharply), which no bone chain can follow. So each quad's two maximal smooth strips (one
  per core, computed for all quads at once as connected components) are compared: a seed takes
  its other core when that strip is open, two quads or more, and its own strip is a ring, or is
  *enclosed* (rough at both ends, not reaching the mesh boundary) while the other reaches the
  boundary and is longer, or the other is ``other_core_ratio`` (default 3) times longer. A
  one-row band stays a ring; a one-row fringe of six long tabs stays six belts; ``0`` for
  ``other_core_ratio`` keeps the paper's rule except for rings and enclosed strips.
* **Lone seeds.** A seed whose belt is its own quad because both ways are blocked (a rough
  step or a quad already taken, e.g. a quad jittered crosswise in a card) is grown along its
  other core when that gives a strip of two or more. A seed stopped by the mesh boundary keeps
  its core.
* **Split rule** (``split_rule``). If an end node edge of belt B1 is a side edge of a quad ``f``
  of another belt B2 (longer than one quad), ``f`` becomes a belt of its own and B2 is split
  there; a ring B2 is left whole. Repeated to a fixed point (at most ``_MAX_SPLIT_PASSES``).
  Unlike the paper, B1 must have ``split_min_faces`` quads (default 2): a one-quad belt's
  direction is only its own aspect ratio, and letting it split its neighbours fragments
  whole regions of near-square quads.
* **Sheets.** Belts whose quads share side edges with a neighbouring belt's quads, station by
  station (the shared edges keep one offset between the two belts' positions, over at least half
  of the shorter belt), are side neighbours; each belt keeps its best neighbour on each side, and
  mutual neighbours chain into groups. A group that is an open chain is a sheet (in order across
  it); a group that closes into a ring is a tube and left to the pillars phase. Rings are never
  sheet members (stacked latitude rings of a hair ball are no card).

Growth is sequential in seed order, but a strip that no other walkable strip crosses is always
taken whole by its first seed, so those belts are ranked at once by pointer jumping along the
"next quad across the opposite edge" chains. Only the seeds on crossed strips walk quad by quad
(a handful of list look-ups per quad over precomputed next states). Everything else is
vectorised.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..errors import GeometryError
from ..geometry.quads import (
    BOUNDARY,
    NON_MANIFOLD,
    QuadAdjacency,
    core_axis,
    quad_adjacency,
)
from ..geometry.topology import components
from ..params import BeltParams
from ..types import Belt, Belts, Diagnostic, QuadMesh

_MAX_SPLIT_PASSES = 16
_ROUGH = -3  # next-state code: a quad lies across, but the step is not smooth
_OPEN, _BLOCKED, _RING = 0, 1, 2  # how a walk (or both ends of a belt) stopped
_ANGLE_EPS = 1e-9  # cosine slack so that a turn of exactly max_turn_deg is still smooth
_SHORT_BELT_SHARE = 0.5  # below this share of quads in belts of >= 3 quads, warn


def find_belts(quads: QuadMesh, params: BeltParams) -> Belts:
    """Divide a quad mesh into belts (a partition of its quads) and group side-by-side sheets.

    Parameters
    ----------
    quads : the preprocessed mesh; ``quads.quads`` is ``(q, 4) int``
    params : thresholds and switches, see :class:`hairrig_usd.params.BeltParams`

    Returns
    -------
    Belts with ``face_belt`` ``(q,) int64``; see the module docstring for the rules.
    """
    qd = np.asarray(quads.quads, dtype=np.int64)
    pts = np.asarray(quads.points, dtype=np.float64)
    if qd.ndim != 2 or qd.shape[1] != 4 or pts.ndim != 2 or pts.shape[1] != 3:
        raise GeometryError(f"quads must be (q, 4) and points (p, 3), got {qd.shape}, {pts.shape}")
    nq = qd.shape[0]
    if nq and (qd.min() < 0 or qd.max() >= pts.shape[0]):
        raise GeometryError(f"quad corners out of range 0..{pts.shape[0] - 1}")
    if nq == 0:
        return Belts((), np.zeros(0, dtype=np.int64), (), _stats([], 0, 0, 0, 0, 0), ())

    adj = quad_adjacency(qd, pts.shape[0])
    nxt, nm_cands, lengths, links = _transitions(pts, qd, adj, params)
    axis = core_axis(lengths)
    core_len = lengths[np.arange(nq), axis]
    grow_axis, strips = _preferred_axis(lengths, axis, links, adj.partner, params.other_core_ratio)

    seeds = np.argsort(-core_len, kind="stable")
    flat_f, flat_s, starts, closed, seeds_used, n_turned = _grow_all(
        nq, nxt, nm_cands, seeds, grow_axis, strips, adj
    )
    n_other = int((grow_axis[seeds_used] != axis[seeds_used]).sum())

    n_split = 0
    if params.split_rule:
        flat_f, flat_s, starts, closed, n_split = _apply_split_rule(
            flat_f, flat_s, starts, closed, adj, nq, params.split_min_faces
        )

    lens = np.diff(starts)
    nb = lens.shape[0]
    belt_of_pos = np.repeat(np.arange(nb, dtype=np.int64), lens)
    parity, node_edges = _node_edges(qd, flat_f, flat_s, starts, belt_of_pos)

    face_belt = np.empty(nq, dtype=np.int64)
    face_belt[flat_f] = belt_of_pos
    face_pos = np.empty(nq, dtype=np.int64)
    face_pos[flat_f] = np.arange(nq) - starts[belt_of_pos]
    face_entry = np.empty(nq, dtype=np.int64)
    face_entry[flat_f] = flat_s
    face_parity = np.empty(nq, dtype=np.int64)
    face_parity[flat_f] = parity

    sheets = _find_sheets(qd, adj, face_belt, face_pos, face_entry, face_parity, lens, closed)

    st = starts.tolist()
    cl = closed.tolist()
    # read-only once here, so each belt's slices are read-only views and need no freezing
    flat_f.flags.writeable = False
    node_edges.flags.writeable = False
    belts = tuple(
        Belt(flat_f[st[b] : st[b + 1]], node_edges[st[b] + b : st[b + 1] + b + 1], cl[b])
        for b in range(nb)
    )
    stats = _stats(lens.tolist(), len(sheets), n_split, n_other, n_turned, int(closed.sum()))
    return Belts(belts, face_belt, sheets, stats, _diagnostics(stats, adj))


# --- transitions -----------------------------------------------------------------------------


_BLOCK = 8192  # quads or steps per vectorised block: the temporaries stay in L2


def _transitions(
    pts: np.ndarray,
    qd: np.ndarray,
    adj: QuadAdjacency,
    params: BeltParams,
) -> tuple[np.ndarray, dict[int, list[tuple[int, bool]]], np.ndarray, np.ndarray]:
    """Next state across every slot when the step is smooth, else a code: ``BOUNDARY``,
    ``NON_MANIFOLD`` or ``_ROUGH``; the candidates of every non-manifold slot; the ``(q, 2)``
    core lengths (as :func:`hairrig_usd.geometry.quads.face_cores`); and the smooth steps
    across manifold edges as ``(2, k)`` state pairs, each once."""
    nq = qd.shape[0]
    cols = np.ascontiguousarray(pts.T)
    lengths = np.empty((nq, 2))
    # Unit cores (row 2 f + a) and unit normals as one contiguous array per coordinate, made
    # in blocks of quads: every temporary is a short 1-d array (fresh pages are dear). The
    # sums keep einsum's and np.linalg.norm's orders of the terms, so the bits are theirs.
    ucore = np.empty((3, nq, 2))
    normal = np.empty((3, nq))
    for lo in range(0, nq, _BLOCK):
        hi = min(lo + _BLOCK, nq)
        q = qd[lo:hi]
        c = [[cols[d][q[:, i]] for d in range(3)] for i in range(4)]  # c[corner][coordinate]
        mid = [[(c[i][d] + c[(i + 1) % 4][d]) * 0.5 for d in range(3)] for i in range(4)]
        # Core a (0, 1) leaves through slot a + 2 and, negated, through slot a.
        for a in range(2):
            v = [mid[a + 2][d] - mid[a][d] for d in range(3)]
            ln = np.sqrt((v[0] * v[0] + v[2] * v[2]) + v[1] * v[1])  # einsum's order
            lengths[lo:hi, a] = ln
            pos = ln > 0
            for d in range(3):
                np.divide(v[d], ln, out=v[d], where=pos)
                v[d][~pos] = 0.0
                ucore[d, lo:hi, a] = v[d]
        # the normal: the cross product of the diagonals
        d1 = [c[2][d] - c[0][d] for d in range(3)]
        d2 = [c[3][d] - c[1][d] for d in range(3)]
        n = [d1[j] * d2[k] - d1[k] * d2[j] for j, k in ((1, 2), (2, 0), (0, 1))]
        ln = np.sqrt((n[0] * n[0] + n[1] * n[1]) + n[2] * n[2])  # np.linalg.norm's order
        pos = ln > 0
        for d in range(3):
            unit = np.zeros(hi - lo)
            np.divide(n[d], ln, out=unit, where=pos)
            normal[d, lo:hi] = unit
    ucore = ucore.reshape(3, 2 * nq)
    flat_len = lengths.reshape(-1)
    # A quad may be crossed along a core of at least min_core_ratio of its longer one.
    enterable = flat_len > 0
    if params.min_core_ratio > 0:
        enterable &= flat_len >= params.min_core_ratio * np.repeat(lengths.max(axis=1), 2)
    flat = qd.reshape(-1)
    cos_turn = math.cos(math.radians(params.max_turn_deg)) - _ANGLE_EPS
    cos_fold = math.cos(math.radians(params.max_fold_deg)) - _ANGLE_EPS

    def dot(u: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """Dot products of the rows ``i`` and ``j`` of ``(3, k)`` columns, in einsum's order."""
        return (u[0][i] * u[0][j] + u[2][i] * u[2][j]) + u[1][i] * u[1][j]

    def smooth(sa: np.ndarray, sb: np.ndarray) -> np.ndarray:
        """Is the step between slots ``sa`` and ``sb`` (on one edge) smooth (either way: it is
        symmetric)?"""
        out = np.empty(len(sa), dtype=bool)
        for lo in range(0, len(sa), _BLOCK):
            a, b = sa[lo : lo + _BLOCK], sb[lo : lo + _BLOCK]
            fa, fb = a >> 2, b >> 2
            na, nb = 2 * fa + (a & 1), 2 * fb + (b & 1)  # core rows
            # Both leave along +core or both along -core: the turn is minus the cores' dot.
            turn = dot(ucore, na, nb)
            turn = np.where((a & 2) == (b & 2), -turn, turn)
            fold = dot(normal, fa, fb)
            # Shared edge walked in opposite directions (its first vertices differ) =
            # consistent winding; else flip a normal.
            fold = np.where(flat[a] != flat[b], fold, -fold)
            ok = enterable[na] & enterable[nb] & (turn >= cos_turn) & (fold >= cos_fold)
            out[lo : lo + _BLOCK] = ok
        return out

    partner = adj.partner
    sa = np.flatnonzero(partner > np.arange(4 * nq))  # each manifold edge once
    sb = partner[sa]
    good = smooth(sa, sb)
    nxt = partner.copy()
    nxt[sa] = np.where(good, sb, _ROUGH)
    nxt[sb] = np.where(good, sa, _ROUGH)

    nm_cands: dict[int, list[tuple[int, bool]]] = {}
    if adj.n_non_manifold:
        g = adj.nm_group[adj.nm_states]
        size = np.diff(adj.nm_start)[g]
        # All ordered pairs within each group, other quads only.
        a = np.repeat(adj.nm_states, size)
        rank = np.arange(a.shape[0]) - np.repeat(np.cumsum(size) - size, size)
        b = adj.nm_states[np.repeat(adj.nm_start[g], size) + rank]
        keep = (a >> 2) != (b >> 2)
        a, b = a[keep], b[keep]
        ok = smooth(a, b)
        for x, y, z in zip(a.tolist(), b.tolist(), ok.tolist(), strict=True):
            nm_cands.setdefault(x, []).append((y, z))
    return nxt, nm_cands, lengths, np.stack([sa[good], sb[good]])


def _preferred_axis(
    lengths: np.ndarray,
    axis: np.ndarray,
    links: np.ndarray,
    partner: np.ndarray,
    ratio: float,
) -> tuple[np.ndarray, _Strips]:
    """The core each quad grows along when it seeds a belt, ``(q,) int64``, and the strips.

    Every quad lies on two maximal smooth strips (chains of smooth steps), one along each of its
    cores: the connected components of the graph whose nodes are (quad, core) and whose edges
    are the smooth steps (every node has at most two, so a component is a path or a ring). A
    quad keeps its face core unless the strip along its other core is open and at least two
    quads long, and

    * its own strip is a ring (no chain can follow a ring around a tube), or
    * its own strip is *enclosed* (both ends are rough steps, not the mesh boundary, as the
      arcs around a flat bundle), the other reaches the boundary and is longer, or
    * the other strip is ``ratio`` times longer (lengths are sums of cores along the strip).
    """
    nq = axis.shape[0]
    node_a = 2 * (links[0] >> 2) + (links[0] & 1)
    node_b = 2 * (links[1] >> 2) + (links[1] & 1)
    n_comp, label = components(node_a, node_b, 2 * nq)
    n_nodes = np.bincount(label, minlength=n_comp)
    n_edges = np.bincount(label[node_a], minlength=n_comp)
    length = np.bincount(label, weights=lengths.reshape(-1), minlength=n_comp)
    ring = n_edges >= n_nodes
    # Strip ends on the mesh boundary: node (f, a) owns slots a and a + 2.
    bnd = (partner == BOUNDARY).reshape(nq, 2, 2)
    free = (bnd[:, 0].astype(np.int64) + bnd[:, 1]).reshape(-1)  # [f, a]
    to_boundary = np.bincount(label, weights=free, minlength=n_comp) > 0
    own = label[2 * np.arange(nq) + axis]
    other = label[2 * np.arange(nq) + (axis ^ 1)]
    usable = ~ring[other] & (n_nodes[other] >= 2)
    enclosed = ~ring[own] & ~to_boundary[own]
    flip = ring[own] | (enclosed & to_boundary[other] & (length[other] > length[own]))
    if ratio > 0:
        flip |= length[other] > ratio * length[own]
    return np.where(usable & flip, axis ^ 1, axis), _Strips(label, n_nodes, ring)


# --- growth ----------------------------------------------------------------------------------


class _Strips(NamedTuple):
    """The maximal smooth strips: the strip of node ``2 f + a`` (quad ``f``, core ``a``), and per
    strip its number of nodes and whether it is a ring."""

    label: np.ndarray  # (2 q,) int
    n_nodes: np.ndarray  # (s,) int64
    ring: np.ndarray  # (s,) bool


def _free_strips(
    nxt: np.ndarray, grow_axis: np.ndarray, strips: _Strips, adj: QuadAdjacency
) -> np.ndarray:
    """Strips that growth takes whole, from their first seed, whatever the order: ``(s,) bool``.

    A strip can be walked when a quad grows along it (a seed), when a walk leaves a non-manifold
    edge into it, or when a lone seed turns to its other core. A lone seed needs both next quads
    along its core blocked: a rough step, a non-manifold edge, or a quad that two walkable
    strips cross (only those can be taken first by another belt); so the walkable strips are a
    fixed point. A walkable strip that no other walkable strip crosses (nor itself), with no
    non-manifold end, is free: only a walk along it ever enters its quads, and the first seed
    on it meets no taken quad, so its belt is all of it.
    """
    label = strips.label
    nq = grow_axis.shape[0]
    n_strips = strips.n_nodes.shape[0]
    q = np.arange(nq)
    entry = 4 * q + grow_axis
    walked = np.zeros(n_strips, dtype=bool)
    walked[label[2 * q + grow_axis]] = True
    nm_strip = np.zeros(n_strips, dtype=bool)
    nm = adj.nm_states
    nm_strip[label[2 * (nm >> 2) + (nm & 1)]] = True
    walked |= nm_strip
    ahead, behind = nxt[entry ^ 2], nxt[entry]
    stuck = [(e == _ROUGH) | (e == NON_MANIFOLD) for e in (ahead, behind)]
    node_walked = walked[label].reshape(nq, 2)
    while True:
        crossed = node_walked[:, 0] & node_walked[:, 1]
        lone = (stuck[0] | ((ahead >= 0) & crossed[ahead >> 2])) & (
            stuck[1] | ((behind >= 0) & crossed[behind >> 2])
        )
        turn = label[2 * q[lone] + (grow_axis[lone] ^ 1)]
        if walked[turn].all():
            break
        walked[turn] = True
        node_walked = walked[label].reshape(nq, 2)
    busy = nm_strip.copy()
    busy[label.reshape(nq, 2)[crossed]] = True
    return walked & ~busy


def _grow_all(
    nq: int,
    nxt: np.ndarray,
    nm_cands: dict[int, list[tuple[int, bool]]],
    seeds: np.ndarray,
    grow_axis: np.ndarray,
    strips: _Strips,
    adj: QuadAdjacency,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """Grow belts from seeds in order (each along ``grow_axis[seed]``) until every quad is in
    one.

    Free strips (see :func:`_free_strips`) are taken whole at once: each orientation of a strip
    is a chain of entry states (next quad across the opposite edge), ranked by pointer jumping.
    The other seeds grow one by one (:func:`_grow_walks`). Returns flat quads and entry slots of
    all belts in strip order, belt starts ``(b + 1,)``, ``closed`` ``(b,) bool``, the seeds of
    the belts grown along ``grow_axis`` and the number of lone seeds turned to their other core.
    """
    label, n_nodes = strips.label, strips.n_nodes
    free = _free_strips(nxt, grow_axis, strips, adj)
    rank = np.empty(nq, dtype=np.int64)
    rank[seeds] = np.arange(nq)
    grow_strip = label[2 * np.arange(nq) + grow_axis]
    on_free = free[grow_strip]
    # The first seed of every free strip (all its quads grow along it).
    first = np.full(free.shape[0], nq, dtype=np.int64)
    np.minimum.at(first, grow_strip[on_free], rank[on_free])
    free_ids = np.flatnonzero(free)
    f_seed = seeds[first[free_ids]]
    f_entry = 4 * f_seed + grow_axis[f_seed]

    # Both orientations of every free strip's nodes; a ring is cut before its seed's entry
    # (and the mirror one), so each orientation is a path.
    nodes = np.flatnonzero(free[label])
    st = 4 * (nodes >> 1) + (nodes & 1)
    st = np.concatenate([st, st + 2])
    m = st.shape[0]
    local = np.empty(4 * nq, dtype=np.int64)
    local[st] = np.arange(m)
    succ = nxt[st ^ 2]
    ends = succ < 0
    nx = local[np.where(ends, 0, succ)]
    nx[ends] = np.flatnonzero(ends)
    ring_entry = f_entry[strips.ring[free_ids]]
    for cut in (nxt[ring_entry] ^ 2, nxt[ring_entry ^ 2] ^ 2):
        nx[local[cut]] = local[cut]
    dist = (nx != np.arange(m)).astype(np.int64)  # to the next state; the tails stay
    longest = int(n_nodes[free_ids].max()) if free_ids.shape[0] else 1
    for _ in range(max(longest - 1, 0).bit_length()):
        dist += dist[nx]
        nx = nx[nx]
    # Keep the seed's orientation: the states ending where its entry state ends.
    strip_of = np.concatenate([label[nodes], label[nodes]])
    tail = np.full(free.shape[0], -1, dtype=np.int64)
    tail[free_ids] = nx[local[f_entry]]
    keep = nx == tail[strip_of]
    k_states, k_strip, k_dist = st[keep], strip_of[keep], dist[keep]

    w_states, w_starts, w_closed, w_seeds, w_kept, n_turned = _grow_walks(
        nq, nxt, nm_cands, seeds[~on_free[seeds]], grow_axis, ~on_free
    )
    # All belts in seed order: the free ones and the walked ones.
    b_rank = np.concatenate([first[free_ids], rank[w_seeds]])
    b_len = np.concatenate([n_nodes[free_ids], np.diff(w_starts)])
    b_closed = np.concatenate([strips.ring[free_ids], w_closed])
    order = np.argsort(b_rank)
    starts = np.zeros(order.shape[0] + 1, dtype=np.int64)
    np.cumsum(b_len[order], out=starts[1:])
    b_start = np.empty(order.shape[0], dtype=np.int64)
    b_start[order] = starts[:-1]
    states = np.empty(nq, dtype=np.int64)
    n_free = free_ids.shape[0]
    strip_start = np.zeros(free.shape[0], dtype=np.int64)
    strip_start[free_ids] = b_start[:n_free]
    states[strip_start[k_strip] + n_nodes[k_strip] - 1 - k_dist] = k_states
    w_len = np.diff(w_starts)
    w_pos = np.repeat(b_start[n_free:] - w_starts[:-1], w_len) + np.arange(w_states.shape[0])
    states[w_pos] = w_states
    kept = np.concatenate([f_seed, w_kept])
    return states >> 2, states & 3, starts, b_closed[order], kept, n_turned


def _grow_walks(
    nq: int,
    nxt_arr: np.ndarray,
    nm_cands: dict[int, list[tuple[int, bool]]],
    seed_arr: np.ndarray,
    axis_arr: np.ndarray,
    mine: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """Grow belts from ``seed_arr`` in order, walking quad by quad; the quads not ``mine`` are
    never entered (the free strips').

    Returns the entry states of all belts in strip order, belt starts ``(b + 1,)``, ``closed``
    ``(b,) bool``, every belt's seed, the seeds of the belts grown along ``axis_arr`` and the
    number of lone seeds turned to their other core.
    """
    assigned = bytearray((~mine).astype(np.uint8).tobytes())
    # A list is quicker to index from Python; for a few walks the conversion costs more.
    nxt = nxt_arr.tolist() if seed_arr.shape[0] > nq // 8 else nxt_arr
    seeds = seed_arr.tolist()
    axis = axis_arr.tolist()

    def walk(st: int, ring_state: int, flip: int) -> tuple[list[int], int]:
        """Walk out of state ``st``: the entry states of the quads entered (``^ flip``), and how
        it stopped (``_RING``, ``_OPEN`` at a mesh boundary, ``_BLOCKED`` by a rough step or a
        taken quad)."""
        out: list[int] = []
        append = out.append
        taken = assigned
        step = nxt
        while True:
            e = step[st]
            if e < 0:
                if e == BOUNDARY:
                    return out, _OPEN
                if e == NON_MANIFOLD:
                    free = [(y, ok) for y, ok in nm_cands.get(st, ()) if not taken[y >> 2]]
                    e = free[0][0] if len(free) == 1 and free[0][1] else -1
                if e < 0:
                    return out, _BLOCKED
            g = e >> 2
            if taken[g]:
                return out, _RING if e == ring_state else _BLOCKED
            taken[g] = 1
            append(e ^ flip)
            st = e ^ 2

    def grow(seed: int, a: int) -> tuple[list[int], int]:
        """Entry states of the belt through ``seed`` entered by slot ``a``, in strip order, and
        how its ends stopped: ``_RING``, ``_BLOCKED`` (both ends) or ``_OPEN``."""
        assigned[seed] = 1
        entry = 4 * seed + a
        fwd, how_f = walk(entry ^ 2, entry, 0)
        if how_f == _RING:
            return [entry, *fwd], _RING
        # Walking backwards a quad is entered by the slot it is left by in strip order.
        back, how_b = walk(entry, -1, 2)
        back.reverse()
        back.append(entry)
        back.extend(fwd)
        return back, _BLOCKED if how_f == how_b == _BLOCKED else _OPEN

    out: list[int] = []
    starts = [0]
    closed: list[bool] = []
    n_turned = 0
    kept: list[int] = []
    seeded: list[int] = []

    def emit(states: list[int], ring: bool) -> None:
        seeded.append(seed)
        out.extend(states)
        starts.append(len(out))
        closed.append(ring)

    def release(states: list[int]) -> None:
        for e in states:
            assigned[e >> 2] = 0

    for seed in seeds:
        if assigned[seed]:
            continue
        a = axis[seed]
        belt, how = grow(seed, a)
        if how == _BLOCKED and len(belt) == 1:
            # Its core leads nowhere (rough or taken both ways, e.g. around a box-like tube of
            # short quads): take the seed along its other core when that makes a strip.
            across, _ = grow(seed, a ^ 1)
            if len(across) >= 2:
                n_turned += 1
                emit(across, False)
                continue
            release(across)
            assigned[seed] = 1
        kept.append(seed)
        emit(belt, how == _RING)

    return (
        np.asarray(out, dtype=np.int64),
        np.asarray(starts, dtype=np.int64),
        np.asarray(closed, dtype=bool),
        np.asarray(seeded, dtype=np.int64),
        np.asarray(kept, dtype=np.int64),
        n_turned,
    )


# --- split rule ------------------------------------------------------------------------------


def _apply_split_rule(
    flat_f: np.ndarray,
    flat_s: np.ndarray,
    starts: np.ndarray,
    closed: np.ndarray,
    adj: QuadAdjacency,
    nq: int,
    min_faces: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """The paper's rule, to a fixed point; returns the new belts and the quads split out.

    Rings are not split: no chain follows a ring, and cutting one only leaves scraps (the pole
    caps of a low-poly hair ball end on the side of its latitude rings).
    """
    n_split = 0
    for _ in range(_MAX_SPLIT_PASSES):
        lens = np.diff(starts)
        nb = lens.shape[0]
        belt_of_pos = np.repeat(np.arange(nb, dtype=np.int64), lens)
        face_belt = np.empty(nq, dtype=np.int64)
        face_belt[flat_f] = belt_of_pos
        face_entry = np.empty(nq, dtype=np.int64)
        face_entry[flat_f] = flat_s

        ob = np.flatnonzero(~closed & (lens >= min_faces))
        first = starts[ob]
        last = starts[ob + 1] - 1
        ends = np.r_[4 * flat_f[first] + flat_s[first], 4 * flat_f[last] + (flat_s[last] ^ 2)]
        end_belt = np.r_[ob, ob]
        p = adj.partner[ends]
        cand = [p[p >= 0]]
        cand_belt = [end_belt[p >= 0]]
        for i in np.flatnonzero(p == NON_MANIFOLD).tolist():
            others = adj.sharing(int(ends[i]))
            cand.append(others)
            cand_belt.append(np.full(others.shape[0], end_belt[i]))
        c = np.concatenate(cand)
        cb = np.concatenate(cand_belt)
        g = c >> 2
        b2 = face_belt[g]
        hit = (b2 != cb) & (lens[b2] > 1) & ~closed[b2] & (((c & 3) & 1) != (face_entry[g] & 1))
        flagged = np.unique(g[hit])
        if flagged.shape[0] == 0:
            break
        n_split += int(flagged.shape[0])

        face_pos = np.empty(nq, dtype=np.int64)
        face_pos[flat_f] = np.arange(nq)
        fpos = face_pos[flagged]
        # Cut before and after every flagged quad (rings are never cut, so stay as they are).
        ring_starts = starts[:-1][closed]
        starts = np.unique(np.r_[starts, fpos, fpos + 1])
        closed = np.isin(starts[:-1], ring_starts)
    return flat_f, flat_s, starts, closed, n_split


# --- node edges ------------------------------------------------------------------------------


def _node_edges(
    qd: np.ndarray,
    flat_f: np.ndarray,
    flat_s: np.ndarray,
    starts: np.ndarray,
    belt_of_pos: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Node edges of all belts, oriented so that first vertices run along one side rail.

    Returns the parity of every position (1 = its entry edge is stored against the quad's own
    winding) and the ``(q + b, 2)`` node edges, belt ``b``'s at rows ``starts[b] + b`` to
    ``starts[b + 1] + b`` inclusive.
    """
    nq = flat_f.shape[0]
    nb = starts.shape[0] - 1
    q = np.take(qd, flat_f, axis=0)
    s = flat_s
    ent0 = q[np.arange(nq), s]
    ent1 = q[np.arange(nq), (s + 1) & 3]
    ex1 = q[np.arange(nq), (s + 2) & 3]
    ex0 = q[np.arange(nq), (s + 3) & 3]
    # Going into the next quad, does its own winding reverse the rails?
    flip = np.zeros(nq, dtype=np.int64)
    flip[1:] = ex0[:-1] != ent0[1:]
    flip[starts[:-1]] = 0
    c = np.cumsum(flip)
    parity = (c - c[starts[belt_of_pos]]) & 1
    rev = parity.astype(bool)
    edges = np.empty((nq + nb, 2), dtype=np.int64)
    rows = np.arange(nq) + belt_of_pos
    edges[rows, 0] = np.where(rev, ent1, ent0)
    edges[rows, 1] = np.where(rev, ent0, ent1)
    last = starts[1:] - 1
    tail = starts[1:] + np.arange(nb)
    edges[tail, 0] = np.where(rev[last], ex1[last], ex0[last])
    edges[tail, 1] = np.where(rev[last], ex0[last], ex1[last])
    return parity, edges


# --- sheets ----------------------------------------------------------------------------------


def _find_sheets(
    qd: np.ndarray,
    adj: QuadAdjacency,
    face_belt: np.ndarray,
    face_pos: np.ndarray,
    face_entry: np.ndarray,
    face_parity: np.ndarray,
    lens: np.ndarray,
    closed: np.ndarray,
) -> tuple[tuple[int, ...], ...]:
    """Open groups of side-by-side open belts, each in order across the card (rings stacked
    side by side, as on a hair ball, are no card)."""
    nb = lens.shape[0]
    if nb < 2:
        return ()
    nq = face_belt.shape[0]
    state = np.arange(4 * nq)
    partner = adj.partner
    # Side slots of every quad in its belt (slot parity other than the entry's, by broadcasting
    # over the (q, 4) slots); pairs of them across manifold edges, once each.
    slot_odd = np.array([0, 1, 0, 1])
    is_side = (slot_odd[None, :] != (face_entry & 1)[:, None]).reshape(-1) & (partner >= 0)
    sa = np.flatnonzero(is_side & (partner > state))
    sb = partner[sa]
    ba_, bb_ = face_belt[sa >> 2], face_belt[sb >> 2]
    keep = is_side[sb] & (ba_ != bb_) & ~closed[ba_] & ~closed[bb_]
    if not keep.any():
        return ()
    sa, sb = sa[keep], sb[keep]
    flat = qd.reshape(-1)

    def features(s: np.ndarray) -> tuple[np.ndarray, ...]:
        """Belt, position, the side edge's vertex on the entry node edge, and rail (0/1)."""
        f, k = s >> 2, s & 3
        e = face_entry[f]
        # Side slot e+1 starts on the entry edge; side slot e+3 ends on it.
        on_entry = np.where(k == ((e + 1) & 3), flat[s], flat[4 * f + ((k + 1) & 3)])
        # Rail 0 carries the node edges' first vertices.
        rail = ((k == ((e + 3) & 3)) != (face_parity[f] == 0)).astype(np.int64)
        return face_belt[f], face_pos[f], on_entry, rail

    b0, p0, v0, r0 = features(sa)
    b1, p1, v1, r1 = features(sb)
    same0 = v0 == v1
    # Station offset of the neighbour: constant along two belts that run side by side.
    off0 = np.where(same0, p1 - p0, p1 + p0)
    off1 = np.where(same0, -off0, off0)
    ba, side_a, bb = np.r_[b0, b1], np.r_[r0, r1], np.r_[b1, b0]
    same, offset = np.r_[same0, same0], np.r_[off0, off1]

    # Pairs sharing one alignment (direction, offset) per (belt, side, neighbour).
    k1 = (ba * 2 + side_a) * nb + bb
    k2 = offset * 2 + same
    lo2 = int(k2.min())
    span2 = int(k2.max()) - lo2 + 1
    if (int(k1.max()) + 1) * span2 < 2**62:  # one sorted key for the (k1, k2) runs
        key = np.sort(k1 * span2 + (k2 - lo2))
        run = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
        run_k1 = key[run] // span2
    else:
        order = np.lexsort((k2, k1))
        k1s, k2s = k1[order], k2[order]
        run = np.flatnonzero(np.r_[True, (k1s[1:] != k1s[:-1]) | (k2s[1:] != k2s[:-1])])
        run_k1 = k1s[run]
    run_n = np.diff(np.r_[run, k1.shape[0]])
    grp = np.flatnonzero(np.r_[True, run_k1[1:] != run_k1[:-1]])
    aligned = np.maximum.reduceat(run_n, grp)
    gk1 = run_k1[grp]
    nbr = gk1 % nb
    owner_side = gk1 // nb  # belt * 2 + side
    owner = owner_side // 2
    need = np.maximum(1, (np.minimum(lens[owner], lens[nbr]) + 1) // 2)
    ok = aligned >= need
    owner_side, nbr, aligned = owner_side[ok], nbr[ok], aligned[ok]
    # Best neighbour per (belt, side): most aligned pairs, then lowest index.
    o = np.lexsort((nbr, -aligned, owner_side))
    owner_side, nbr = owner_side[o], nbr[o]
    top = np.r_[True, owner_side[1:] != owner_side[:-1]]
    best = np.full(2 * nb, -1, dtype=np.int64)
    best[owner_side[top]] = nbr[top]

    a_side = np.flatnonzero(best >= 0)
    a = a_side // 2
    b = best[a_side]
    mutual = (best[2 * b] == a) | (best[2 * b + 1] == a)
    link = mutual & (a < b)
    ea_, eb_ = a[link], b[link]
    if ea_.shape[0] == 0:
        return ()
    _, label = components(ea_, eb_, nb)
    n_nodes = np.bincount(label, minlength=label.max() + 1)
    n_links = np.bincount(label[ea_], minlength=label.max() + 1)
    neighbours: dict[int, list[int]] = {}
    for x, y in zip(ea_.tolist(), eb_.tolist(), strict=True):
        neighbours.setdefault(x, []).append(y)
        neighbours.setdefault(y, []).append(x)
    # the members of every component, ascending, from one stable sort
    by_label = np.argsort(label, kind="stable")
    first = np.searchsorted(label[by_label], np.arange(label.max() + 2)).tolist()
    by_label = by_label.tolist()
    paths = []
    for comp in np.flatnonzero((n_nodes >= 2) & (n_links == n_nodes - 1)).tolist():
        members = by_label[first[comp] : first[comp + 1]]
        ends = [m for m in members if len(neighbours[m]) == 1]
        start = min(ends)
        path = [start]
        prev, cur = -1, start
        while len(path) < len(members):
            nbrs = neighbours[cur]  # one or two: each side links to its best neighbour only
            nxt = nbrs[0] if nbrs[0] != prev else nbrs[1]
            path.append(nxt)
            prev, cur = cur, nxt
        paths.append(path)
    # Any side contact at all between two belts (to spot a tube closed by a weak link): the
    # ends of a path of three or more touching make a tube, not a card.
    ends_key = np.array(
        [min(p[0], p[-1]) * nb + max(p[0], p[-1]) if len(p) > 2 else -1 for p in paths],
        dtype=np.int64,
    )
    tube = np.zeros(len(paths), dtype=bool)
    if (ends_key >= 0).any():  # look the few end pairs up among the contacts, not all of them
        want = np.unique(ends_key[ends_key >= 0])
        touching = np.minimum(b0, b1) * nb + np.maximum(b0, b1)
        at = np.minimum(np.searchsorted(want, touching), len(want) - 1)
        found = np.zeros(len(want), dtype=bool)
        found[at[want[at] == touching]] = True
        at = np.minimum(np.searchsorted(want, ends_key), len(want) - 1)
        tube = (want[at] == ends_key) & found[at]
    sheets = [tuple(p) for p, t in zip(paths, tube.tolist(), strict=True) if not t]
    sheets.sort()
    return tuple(sheets)


# --- report ----------------------------------------------------------------------------------


def _stats(
    lens: list[int], n_sheets: int, n_split: int, n_other: int, n_turned: int, n_closed: int
) -> dict[str, float]:
    arr = np.asarray(lens, dtype=np.int64)
    total = int(arr.sum())
    return {
        "n_belts": float(arr.shape[0]),
        "belts_len1": float((arr == 1).sum()),
        "belts_len2": float((arr == 2).sum()),
        "belts_len3plus": float((arr >= 3).sum()),
        "share_faces_in_belts_ge3": float(arr[arr >= 3].sum() / total) if total else 0.0,
        "n_closed": float(n_closed),
        "n_sheets": float(n_sheets),
        "faces_split_out": float(n_split),
        "seeds_other_core": float(n_other),
        "seeds_turned": float(n_turned),
    }


def _diagnostics(stats: dict, adj: QuadAdjacency) -> tuple[Diagnostic, ...]:
    out = []
    if adj.n_non_manifold:
        out.append(
            Diagnostic(
                "non-manifold-edges",
                f"{adj.n_non_manifold} edges are shared by three or more quads; belts do not "
                "grow across them unless only one of those quads is still free",
                count=adj.n_non_manifold,
            )
        )
    if stats["faces_split_out"]:
        n = int(stats["faces_split_out"])
        out.append(
            Diagnostic(
                "belts-split",
                f"{n} quads were split out of their belts where another belt ends on their side",
                severity="info",
                count=n,
            )
        )
    if stats["seeds_other_core"]:
        n = int(stats["seeds_other_core"])
        out.append(
            Diagnostic(
                "seeds-other-core",
                f"{n} belts grew along their seed's shorter core, where the strip that way is "
                "much longer or the other way closes into a ring",
                severity="info",
                count=n,
            )
        )
    if stats["n_belts"] and stats["share_faces_in_belts_ge3"] < _SHORT_BELT_SHARE:
        share = stats["share_faces_in_belts_ge3"]
        out.append(
            Diagnostic(
                "short-belts",
                f"only {share:.0%} of the quads lie in belts of three or more quads; the mesh is "
                "far from strips of quads",
            )
        )
    return tuple(out)
