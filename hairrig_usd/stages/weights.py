"""Skin weights: every vertex follows its own strand's chain only.

Ownership comes from belts and pillars (the quads a chain owns, ``Chains.quad_chain``), never
from distance, so a strand cannot pick up a neighbour's bone however close the two hang. Weights
are computed per welded vertex, so the twins of duplicate or back faces and both sides of a
welded seam get identical weights and no crack opens when posed; a vertex shared by quads of
two chains (the seam between two bands of a wide card) blends both, in proportion to its quads.

Along its chain a vertex at arc position ``t`` (its projection onto the strand's own centre
line) is weighted by a telescoping partition of unity: with ``R_0 = 1`` and, for every joint
``k >= 1`` at ``a_k``, a smooth ramp ``R_k(t)`` rising from 0 at ``a_k`` to 1 at ``a_k + W_k``,
bone ``k`` gets ``R_k - R_(k+1)``. Only bones ``k`` and beyond have ``t > a_k``, so turning a
joint never moves the skin on its root side; and the hand-over spans ``W_k`` = ``blend`` of the
child bone. A tube's skin lies off its chain all round, and a joint turning within a short span
stretches that skin by about (radius x angle / span); so a tube's hand-over is widened to
``min_blend_widths`` thicknesses (its diameter, or a curl's when the chain runs straight
through curls) where the chain runs straight after the joint. A vertex may then blend three or
more bones; the heaviest ``K`` are kept, renormalised. Cards and ribbons swing out of their
plane, where they have no thickness, and keep the plain hand-over.

Measured through UsdSkel on synthetic hair (a middle joint turned 30 degrees, joints at every
node edge): the longest edge stretch is under 2% for ribbons and cards swung out of their plane,
under 9% for round tubes either way, 6-10% for flat bundles. Bending a card within its plane
stretches its edges 20-35%, and curls, whose coils run across the chain, 22-25%: linear blend
skinning about a joint that keeps the root side still cannot do much better there.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.spatial import cKDTree

from ..geometry import polyline
from ..geometry.vectors import norms
from ..params import WeightParams
from ..types import Chain, Chains, QuadMesh, Weights

RIGID_JOINT = 0  # the hair root joint


def vertex_owners(quads: QuadMesh, quad_chain: np.ndarray) -> np.ndarray:
    """Owning chain of each welded vertex (-1 = rigid): the chain most of its quads belong to."""
    n = len(quads.points)
    if quads.n_quads == 0:
        return np.full(n, -1, dtype=np.int64)
    counts = _incidence(quads, quad_chain)
    owner = np.asarray(counts.argmax(axis=1)).ravel() - 1
    return owner


def _incidence(quads: QuadMesh, quad_chain: np.ndarray) -> sparse.csr_matrix:
    """(vertices, chains + 1) quad counts; column 0 counts rigid quads."""
    n = len(quads.points)
    rows = quads.quads.ravel()
    cols = np.repeat(np.asarray(quad_chain) + 1, 4)
    return sparse.csr_matrix(
        (np.ones(len(rows)), (rows, cols)), shape=(n, int(np.max(quad_chain, initial=-1)) + 2)
    )


def _ramp(u: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """0 below 0, 1 above 1; between, rising fast then levelling off (ease-out, 1 - (1-u)^2).
    ``out``: where to write it (``u`` itself may be, for no temporaries).

    Skinning blends positions turned about the joint with unturned ones; the farther a blended
    vertex is from the joint, the more a change of weight swings it sideways, so the weight
    should change most near the joint. Against a linear ramp (24% stretch along the strand at a
    30-degree bend) or smoothstep (15%), the ease-out stretches it about 6%.
    """
    r = np.maximum(u, 0.0, out=out)
    np.minimum(r, 1.0, out=r)
    np.subtract(1.0, r, out=r)
    r **= 2
    return np.subtract(1.0, r, out=r)


def straight_run(joints: np.ndarray, at: np.ndarray, tol: float, limit: float) -> np.ndarray:
    """How far past each joint the chain runs nearly straight, in the units of ``at``.

    joints (j, 3) float, at (j,) their positions along the strand. For joint ``k``: the arc to
    the last later joint ``m`` (at most ``limit`` away) before the chain first bends away from
    the chord ``k -> m`` by more than ``tol``, the bend estimated from the chord's shortfall on
    the arc (a circular arc of length s whose chord is short by a fraction e sags by
    s sqrt(24 e) / 8). Vectorised over (joint, later joint) pairs: (j - 1,) float.
    """
    at = np.asarray(at, dtype=float)
    j = len(at)
    if j < 2:
        return np.zeros(0)
    reach = np.searchsorted(at, at[:-1] + limit, side="right") - 1  # last joint within limit
    width = int(min(max(int((reach - np.arange(j - 1)).max()), 1), 512))
    k = np.arange(j - 1)[:, None]
    m = k + np.arange(1, width + 1)[None, :]
    valid = m <= reach[:, None]
    mc = np.minimum(m, j - 1)
    arc = np.maximum(at[mc] - at[k], 1e-300)
    chord = norms(joints[mc] - joints[k])
    sag = arc * np.sqrt(24.0 * np.maximum(1.0 - chord / arc, 0.0)) / 8.0
    bent = (sag > tol) & valid
    first_bent = np.where(bent.any(axis=1), np.argmax(bent, axis=1), width)
    run = np.full(j - 1, float(limit))
    stop = first_bent < width  # bends within the limit: straight up to the joint before
    last_ok = np.maximum(first_bent - 1, 0)
    idx = np.minimum(k[:, 0] + 1 + last_ok, j - 1)
    run[stop] = at[idx[stop]] - at[:-1][stop]
    # never less than the joint's own bone
    return np.maximum(run, at[1:] - at[:-1]) if np.isfinite(limit) else run


BAND = 8  # a joint's hand-over ends within this many joints: at most BAND bones per vertex


def _spans(
    chain: Chain, params: WeightParams, offset: float | None
) -> tuple[np.ndarray, np.ndarray]:
    """Joint positions along the strand (j,) and the hand-over span of each bone (j - 1,)."""
    at = np.asarray(
        chain.joint_at if chain.joint_at is not None else polyline.arc_length(chain.joints),
        dtype=float,
    )
    bones = len(at) - 1
    bone_len = np.maximum(at[1:] - at[:-1], 1e-30)
    span = np.maximum(max(float(params.blend), 1e-6) * bone_len, 1e-30)
    # A tube's skin lies all round its chain; a card or ribbon swings out of its plane, where
    # it has no thickness, so it keeps the plain hand-over.
    thick = 0.0
    if chain.shape == "pillar":
        thick = 2.0 * (0.5 * float(chain.width) if offset is None else float(offset))
    wide = float(params.min_blend_widths) * thick
    if wide > 0 and bones > 1:
        # Spread a joint's hand-over over several thicknesses where the chain runs straight
        # after it (off-axis skin then stretches little); where the chain bends, a long
        # hand-over would swing skin far from the pivot through the blend: stay on the straight.
        run = straight_run(chain.joints, at, 0.25 * thick, wide)
        # ... but never under three bones: on a chain that follows curls, a one-bone hand-over
        # creases the coil (40% stretch at 30 degrees), three bones about halve that.
        three = at[np.minimum(np.arange(bones) + 3, bones)] - at[:-1]
        span = np.maximum(span, np.minimum(wide, np.maximum(run, three)))
    # ... and within BAND joints, so a vertex blends a bounded number of bones
    cap = at[np.minimum(np.arange(bones) + BAND - 1, bones)] - at[:-1]
    return at, np.minimum(span, np.maximum(cap, bone_len))


def banded_weights(
    chain: Chain, t: np.ndarray, params: WeightParams, offset: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Bones and weights of ``chain`` for positions ``t`` (n,) along its line.

    Returns bone indices (n, BAND) int and weights (n, BAND) float (rows sum to 1; bone ``k``
    runs from joint ``k`` to ``k + 1``, the end joint carries none). Only the ramps that can be
    part-way at ``t`` are evaluated: those of the BAND - 1 joints up to the one before ``t``.
    ``offset``: how far the strand's skin lies from the chain (a tube's radius, or a curl's
    radius plus it when the chain runs straight through curls); default half the width.
    """
    t = np.asarray(t, dtype=float)
    at, span = _spans(chain, params, offset)
    bones = len(at) - 1
    n = len(t)
    if bones < 1:
        return np.zeros((n, 1), dtype=np.int64), np.ones((n, 1))
    last = np.searchsorted(at, t, side="right") - 1  # bone holding t
    np.clip(last, 0, bones - 1, out=last)
    # Window row j holds joint last - (BAND - 2) + j, looked up at last + j in joint arrays
    # padded in front: joints before the first one past the root carry R = 1, a ramp whose
    # argument is +inf (the same 1.0). Rows by window slot, (BAND - 1, n): long rows for the
    # element-wise passes; the results are their transposes.
    pad = BAND - 1
    at_p = np.concatenate([np.full(pad, -np.inf), at[1:bones]])
    span_p = np.concatenate([np.ones(pad), span[1:bones]])
    slot = last[None, :] + np.arange(BAND - 1)[:, None]  # (BAND - 1, n)
    r = (t - at_p[slot]) / span_p[slot]
    _ramp(r, out=r)
    for j in range(1, BAND - 1):  # nested ramps: no weight goes negative (a running minimum,
        np.minimum(r[j - 1], r[j], out=r[j])  # row by row: 4x quicker than accumulate's)
    w = np.empty((BAND, n))
    np.subtract(1.0, r[0], out=w[0])  # the bone before the window, its ramp complete
    np.subtract(r[:-1], r[1:], out=w[1:-1])
    w[-1] = r[-1]
    idx = last[None, :] + np.arange(-(BAND - 1), 1)[:, None]  # (BAND, n)
    w[idx < 0] = 0.0
    np.maximum(idx, 0, out=idx)
    return idx.T, w.T


def chain_weights(
    chain: Chain, t: np.ndarray, params: WeightParams, offset: float | None = None
) -> np.ndarray:
    """Weights of each bone of ``chain`` for positions ``t`` along its line: (n, bones) float
    (the dense view of :func:`banded_weights`)."""
    idx, w = banded_weights(chain, t, params, offset)
    bones = max(len(chain.joints) - 1, 1)
    out = np.zeros((len(idx), bones))
    np.add.at(out, (np.repeat(np.arange(len(idx)), idx.shape[1]), idx.ravel()), w.ravel())
    return out


def _positions(chain: Chain, pts: np.ndarray, far: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """Arc position along the chain's line (its own units, where the joints' positions are)
    of each point in ``pts``, and, when ``far``, its distance from the chain (else None).

    A line with many stations is projected onto every few of them (spaced at most a quarter of
    the strand's width, so the coarse line stays well inside the strand), positions mapped back
    to the full line's arc length through the kept stations.
    """
    line = np.asarray(chain.line if chain.line is not None else chain.joints, dtype=float)
    cum = polyline.arc_length(line)
    if len(line) > 64:
        step = float(cum[-1]) / (len(line) - 1)
        stride = max(1, int(0.25 * float(chain.width) / max(step, 1e-300)))
        keep = np.arange(0, len(line), stride)
        if keep[-1] != len(line) - 1:  # and the last station
            keep = np.append(keep, len(line) - 1)
        coarse = line[keep]
        d, tc = polyline.point_segment_distance(pts, coarse)
        t = np.interp(tc, polyline.arc_length(coarse), cum[keep])
    else:
        d, t = polyline.point_segment_distance(pts, line)
    if len(chain.joints) <= 64:
        return t, polyline.distance_to(pts, chain.joints) if far else None
    return t, d


def _quantile(x: np.ndarray, q: float) -> float:
    """``np.quantile(x, q)`` (linear method, same arithmetic) of a non-empty (n,) float array
    without NaNs, from a partition: ``np.quantile`` costs 20 times more on a small array."""
    n = len(x)
    vi = (n - 1) * q
    lo = min(int(np.floor(vi)), n - 1)
    hi = min(lo + 1, n - 1)
    part = np.partition(x, (lo, hi))
    a, b = float(part[lo]), float(part[hi])
    g = vi - lo if lo < n - 1 else 1.0  # numpy's weight when the index is the last one
    diff = b - a
    return b - diff * (1.0 - g) if g >= 0.5 else a + diff * g


def cap_hold(
    chain: Chain, t: np.ndarray, pts: np.ndarray, rim: np.ndarray, params: WeightParams
) -> np.ndarray | None:
    """How much of each of a chain's vertices (positions ``t`` along it, points ``pts``) stays
    with the rigid cap its lock hangs from, (v,) float in [0, 1]; None when it hangs from none.

    A chain below a cap starts up on the cap (where a rigger roots a bang), so turning its first
    joint would swing the cap's rim with it. The rim, ``rim`` (v,) bool (its vertices shared
    with the cap's quads, near where the lock leaves it), is held; below it the skin passes to
    the chain over ``cap_blend`` lock widths, measured from the nearest rim vertex, so a rim
    cut across the lock at a slant is held all along it.
    """
    if chain.hold_at is None or params.cap_blend <= 0 or len(t) == 0:
        return None
    span = float(params.cap_blend) * max(float(chain.width), 1e-30)
    rim = rim & (t <= chain.hold_at + span)
    if rim.any():
        _, near = cKDTree(pts[rim]).query(pts)
        start = t[rim][near]
    else:
        start = np.full(len(t), float(chain.hold_at))
    return 1.0 - _ramp((t - start) / span)


def compute_weights(
    quads: QuadMesh, chains: Chains, starts: list[int], params: WeightParams
) -> Weights:
    """Weights per original vertex: (n, k) joint indices into the skeleton and weights."""
    n = len(quads.points)
    k = max(1, int(params.max_influences))
    quad_chain = np.asarray(chains.quad_chain, dtype=np.int64)
    rows_all: list[np.ndarray] = []
    cols_all: list[np.ndarray] = []
    vals_all: list[np.ndarray] = []
    referenced = np.zeros(n, dtype=bool)
    if quads.n_quads:
        counts = _incidence(quads, quad_chain).tocsc()
        total = np.asarray(counts.sum(axis=1)).ravel()
        referenced = total > 0
        # each vertex's quad counts over its quads, (n, chains + 1): the entries scaled in
        # place (what multiplying by a diagonal matrix computes, without its conversions)
        scale = 1.0 / np.maximum(total, 1.0)
        share = sparse.csc_matrix(
            (scale[counts.indices] * counts.data, counts.indices, counts.indptr), counts.shape
        )
        # Columns straight from the CSC arrays (rows in stored order, as slicing gives them):
        # slicing one column out of a sparse matrix costs a millisecond each.
        ptr, rows_of, frac_of = share.indptr, share.indices, share.data
        rows_all.append(rows_of[ptr[0] : ptr[1]])
        cols_all.append(np.full(ptr[1] - ptr[0], RIGID_JOINT))
        vals_all.append(frac_of[ptr[0] : ptr[1]])
        on_rigid = np.zeros(n, dtype=bool)
        on_rigid[rows_of[ptr[0] : ptr[1]]] = True
        for c, chain in enumerate(chains.chains):  # one vectorised block per chain
            verts, frac = rows_of[ptr[c + 1] : ptr[c + 2]], frac_of[ptr[c + 1] : ptr[c + 2]]
            if len(verts) == 0:
                continue
            pts = np.take(quads.points, verts, axis=0)
            # only a tube's hand-over depends on how far its skin lies from the chain
            pillar = chain.shape == "pillar"
            t, off = _positions(chain, pts, pillar)
            offset = max(0.5 * float(chain.width), _quantile(off, 0.9)) if pillar else None
            bi, w = banded_weights(chain, t, params, offset)  # (v, BAND) each
            hold = cap_hold(chain, t, pts, on_rigid[verts], params)
            if hold is not None:
                w = w * (1.0 - hold)[:, None]
                rows_all.append(verts)
                cols_all.append(np.full(len(verts), RIGID_JOINT))
                vals_all.append(hold * frac)
            vi, col = np.nonzero(w > 1e-7)  # a trace of a far joint is no influence
            rows_all.append(verts[vi])
            cols_all.append(starts[c] + bi[vi, col])
            vals_all.append(w[vi, col] * frac[vi])
    if rows_all:
        mat = sparse.coo_matrix(
            (np.concatenate(vals_all), (np.concatenate(rows_all), np.concatenate(cols_all))),
            shape=(n, max(int(max((c.max() for c in cols_all if len(c)), default=0)) + 1, 1)),
        ).tocsr()  # duplicates (one joint reached through two chains' shares) are summed
        mat.eliminate_zeros()
    else:
        mat = sparse.csr_matrix((n, 1))
    idx, w = _top_k(mat, k)
    total = w.sum(axis=1)
    unweighted = total <= 0
    if unweighted.any():
        # Vertices no quad uses (isolated, or only on set-aside faces) copy their nearest
        # weighted neighbour; with none at all, the hair root joint.
        good = ~unweighted & referenced
        if good.any():
            _, near = cKDTree(quads.points[good]).query(quads.points[unweighted])
            src = np.flatnonzero(good)[near]
            idx[unweighted], w[unweighted] = idx[src], w[src]
        else:
            idx[unweighted], w[unweighted] = RIGID_JOINT, 0.0
            w[unweighted, 0] = 1.0
        total[unweighted] = w[unweighted].sum(axis=1)  # the rows changed, summed alike
    w /= total[:, None]
    # As many influences per vertex as any vertex uses (at most K): no padding of zeros.
    used = max(1, int((w > 0).sum(axis=1).max(initial=1)))
    idx, w = idx[:, :used], w[:, :used]
    # Zero weights keep a valid joint index but point at the vertex's main joint, so a
    # consumer that ignores weights below a threshold sees a single clean influence.
    idx = np.where(w > 0, idx, idx[:, :1])
    # In float32 (what USD stores) the heaviest weight takes up the rounding, so every row sums
    # to exactly 1 there and a vertex no turned joint drives is skinned back onto itself.
    w32 = w.astype(np.float32)
    if w32.shape[1] > 1:
        w32[:, 0] = np.float32(1.0) - w32[:, 1:].sum(axis=1, dtype=np.float32)
    else:
        w32[:, 0] = 1.0
    vm = quads.vertex_map
    return Weights(indices=idx.astype(np.int32)[vm], weights=w32[vm])


def _top_k(mat: sparse.csr_matrix, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` heaviest entries of every row, heaviest first: (n, k) int and (n, k) float."""
    n = mat.shape[0]
    idx = np.full((n, k), RIGID_JOINT, dtype=np.int64)
    w = np.zeros((n, k))
    mat = mat.tocsr()
    mat.sum_duplicates()
    mat.sort_indices()
    coo = mat.tocoo()
    if coo.nnz == 0:
        return idx, w
    # one float key: row, then heavier first (weights lie in [0, 1]); a stable sort keeps
    # equal weights in joint order
    key = coo.row.astype(np.float64) + 0.5 * (1.0 - np.clip(coo.data, 0.0, 1.0))
    order = np.argsort(key, kind="stable")
    # the rows stay in the CSR's order (the key sorts by row first): each row's entries start
    # at its indptr
    r = coo.row
    rank = np.arange(len(r)) - mat.indptr[r]
    ok = rank < k
    flat = r[ok] * k + rank[ok]  # into the (n, k) outputs' C-order storage
    idx.reshape(-1)[flat] = coo.col[order[ok]]
    w.reshape(-1)[flat] = coo.data[order[ok]]
    return idx, w
