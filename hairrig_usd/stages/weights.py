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
child bone, widened to at least ``min_blend_widths`` strand widths so a thick strand bends
smoothly instead of creasing (then a vertex may blend three or more bones; the heaviest ``K``
are kept, renormalised).
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.spatial import cKDTree

from ..geometry import polyline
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


def _ramp(u: np.ndarray) -> np.ndarray:
    """Smoothstep on [0, 1]: 0 below, 1 above, zero slope at both ends."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def chain_weights(chain: Chain, t: np.ndarray, params: WeightParams) -> np.ndarray:
    """Weights of each bone of ``chain`` for positions ``t`` along its line: (n, bones) float.

    Bone ``k`` is the one from joint ``k`` to joint ``k + 1``; the end joint carries none.
    """
    at = np.asarray(
        chain.joint_at if chain.joint_at is not None else polyline.arc_length(chain.joints),
        dtype=float,
    )
    bones = len(at) - 1
    if bones < 1:
        return np.ones((len(t), 1))
    bone_len = np.maximum(np.diff(at), 1e-30)
    width = max(float(params.min_blend_widths) * float(chain.width), 0.0)
    span = np.maximum(max(float(params.blend), 1e-6) * bone_len, width)
    r = np.ones((len(t), bones + 1))
    r[:, bones] = 0.0
    if bones > 1:
        r[:, 1:bones] = _ramp((t[:, None] - at[None, 1:bones]) / span[None, 1:bones])
        # keep the ramps nested (R_k >= R_(k+1)) so no weight goes negative
        np.minimum.accumulate(r, axis=1, out=r)
    return r[:, :-1] - r[:, 1:]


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
        share = sparse.diags(1.0 / np.maximum(total, 1.0)) @ counts  # (n, chains + 1)
        share = share.tocsc()
        rig = share[:, 0].tocoo()
        rows_all.append(rig.row)
        cols_all.append(np.full(len(rig.row), RIGID_JOINT))
        vals_all.append(rig.data)
        for c, chain in enumerate(chains.chains):  # one vectorised block per chain
            col = share[:, c + 1].tocoo()
            verts, frac = col.row, col.data
            if len(verts) == 0:
                continue
            line = chain.line if chain.line is not None else chain.joints
            _, t = polyline.point_segment_distance(quads.points[verts], line)
            w = chain_weights(chain, t, params)  # (v, bones)
            nz = w > 0
            vi, bi = np.nonzero(nz)
            rows_all.append(verts[vi])
            cols_all.append(starts[c] + bi)
            vals_all.append(w[vi, bi] * frac[vi])
    if rows_all:
        mat = sparse.coo_matrix(
            (np.concatenate(vals_all), (np.concatenate(rows_all), np.concatenate(cols_all))),
            shape=(n, max(int(max((c.max() for c in cols_all if len(c)), default=0)) + 1, 1)),
        ).tocsr()  # duplicates (one joint reached through two chains' shares) are summed
        mat.eliminate_zeros()
    else:
        mat = sparse.csr_matrix((n, 1))
    idx, w = _top_k(mat, k)
    unweighted = w.sum(axis=1) <= 0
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
    w /= w.sum(axis=1, keepdims=True)
    # Zero weights keep a valid joint index but point at the vertex's main joint, so a
    # consumer that ignores weights below a threshold sees a single clean influence.
    idx = np.where(w > 0, idx, idx[:, :1])
    vm = quads.vertex_map
    return Weights(indices=idx[vm].astype(np.int32), weights=w[vm].astype(np.float32))


def _top_k(mat: sparse.csr_matrix, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` heaviest entries of every row, heaviest first: (n, k) int and (n, k) float."""
    n = mat.shape[0]
    idx = np.full((n, k), RIGID_JOINT, dtype=np.int64)
    w = np.zeros((n, k))
    coo = mat.tocoo()
    if coo.nnz == 0:
        return idx, w
    order = np.lexsort((coo.col, -coo.data, coo.row))
    r, c, v = coo.row[order], coo.col[order], coo.data[order]
    start = np.searchsorted(r, np.arange(n))
    rank = np.arange(len(r)) - start[r]
    ok = rank < k
    idx[r[ok], rank[ok]] = c[ok]
    w[r[ok], rank[ok]] = v[ok]
    return idx, w
