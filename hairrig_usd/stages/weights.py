"""Skin weights: every vertex follows its own strand's chain only.

Ownership comes from belts and pillars (the quads a chain owns), never from distance, so a
strand cannot pick up a neighbour's bone however close the two hang. Along its chain a vertex
hands over from one bone to the next in the first ``blend`` of the child bone: the root side of a
joint never moves when that joint turns, and the skin bends smoothly across it.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.spatial import cKDTree

from ..geometry import polyline
from ..params import WeightParams
from ..types import Chains, QuadMesh, Weights

RIGID_JOINT = 0  # the hair root joint


def vertex_owners(quads: QuadMesh, quad_chain: np.ndarray) -> np.ndarray:
    """Owning chain of each welded vertex (-1 = rigid): the chain most of its quads belong to."""
    n = len(quads.points)
    if quads.n_quads == 0:
        return np.full(n, -1, dtype=np.int64)
    rows = quads.quads.ravel()
    cols = np.repeat(quad_chain + 1, 4)
    counts = sparse.csr_matrix(
        (np.ones(len(rows)), (rows, cols)), shape=(n, int(quad_chain.max(initial=-1)) + 2)
    )
    owner = np.asarray(counts.argmax(axis=1)).ravel() - 1
    referenced = np.zeros(n, dtype=bool)
    referenced[rows] = True
    if not referenced.all() and referenced.any():
        # Vertices no quad uses (isolated, or only on set-aside faces) follow their nearest
        # used neighbour.
        tree = cKDTree(quads.points[referenced])
        _, near = tree.query(quads.points[~referenced])
        owner[~referenced] = owner[np.flatnonzero(referenced)[near]]
    return owner


def compute_weights(
    quads: QuadMesh, chains: Chains, starts: list[int], params: WeightParams
) -> Weights:
    """Weights per original vertex: (n, k) joint indices into the skeleton and weights."""
    n = len(quads.points)
    idx = np.full((n, 2), RIGID_JOINT, dtype=np.int64)
    w = np.zeros((n, 2))
    w[:, 0] = 1.0
    owner = vertex_owners(quads, chains.quad_chain)
    blend = max(float(params.blend), 1e-6)
    for c, chain in enumerate(chains.chains):  # one vectorised block per chain
        verts = np.flatnonzero(owner == c)
        if len(verts) == 0:
            continue
        joints = chain.joints
        _, pos = polyline.point_segment_distance(quads.points[verts], joints)
        cum = polyline.arc_length(joints)
        m = len(joints) - 1  # bones; the end joint carries no weight
        seg = np.clip(np.searchsorted(cum, pos, side="right") - 1, 0, m - 1)
        seg_len = np.maximum(np.diff(cum)[seg], 1e-30)
        f = np.clip((pos - cum[seg]) / seg_len, 0.0, 1.0)
        child = np.where(seg > 0, np.clip(f / blend, 0.0, 1.0), 1.0)
        idx[verts, 0] = starts[c] + seg
        w[verts, 0] = child
        idx[verts, 1] = starts[c] + np.maximum(seg - 1, 0)
        w[verts, 1] = 1.0 - child
    k = max(1, min(int(params.max_influences), 2))
    order = np.argsort(-w, axis=1, kind="stable")
    idx = np.take_along_axis(idx, order, axis=1)[:, :k]
    w = np.take_along_axis(w, order, axis=1)[:, :k]
    w /= w.sum(axis=1, keepdims=True)
    # Zero weights keep a valid joint index but point at the vertex's main joint, so a
    # consumer that ignores weights below a threshold sees a single clean influence.
    idx = np.where(w > 0, idx, idx[:, :1])
    vm = quads.vertex_map
    return Weights(indices=idx[vm].astype(np.int32), weights=w[vm].astype(np.float32))
