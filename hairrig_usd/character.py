"""Hanging a rig from a character's own skeleton, and weights for hair inside other meshes
(pure numpy and scipy).

The pipeline builds its own skeleton: a ``hair_root`` joint and the chains under it
(:class:`~hairrig_usd.types.Skeleton`, world space). On a character that already has one
(:class:`~hairrig_usd.types.CharacterSkeleton`), :func:`extend` appends the chains to it as
descendants of its head joint: the character's joints keep their order, tokens, bind and rest
transforms, ``hair_root`` is the head joint itself (what rides rigidly on ``hair_root`` rides on
the head), and each new joint's rest transform is its bind relative to its parent's bind, so a
joint no animation names holds its place on the head: at rest the hair follows the head rigidly.

:func:`merge_weights` gives every original vertex of a mesh whose hair is only some of its faces
its weights: hair vertices the rig's, every other vertex its own exactly, and the vertices where
the two meet (shared by hair and other faces, or lying on one another across a seam) their own,
blending into the rig's over the next :data:`BLEND_RINGS` rings of hair vertices, so the hair
cannot tear away from the face or scalp it grows from.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from .types import CharacterSkeleton, Skeleton

BLEND_RINGS = 2  # rings of hair vertices over which a border hands over to the rig's weights
SEAM_TOLERANCE = 1e-5  # x the mesh's size: vertices this close lie on one another (a UV seam)


@dataclass(frozen=True)
class Extended:
    """The character's skeleton with the rig's joints appended (skeleton space, row vectors).

    ``joint_of`` maps each joint of the rig's own skeleton to its index here (``hair_root``,
    rig joint 0, is the head joint); ``start`` is the first appended joint.
    """

    joints: tuple[str, ...]
    bind: np.ndarray  # (J, 4, 4)
    rest: np.ndarray  # (J, 4, 4)
    joint_of: np.ndarray  # (j_rig,) int64
    start: int
    head: int

    @property
    def head_path(self) -> str:
        return self.joints[self.head]


def affine_inverse(m: np.ndarray) -> np.ndarray:
    """Inverse of (..., 4, 4) row-vector affine transforms by cofactors: plain arithmetic, the
    same bits on every numpy build (LAPACK's last bits differ, and written layers must not)."""
    a = np.asarray(m, dtype=float)[..., :3, :3]
    c0 = np.cross(a[..., 1, :], a[..., 2, :])
    c1 = np.cross(a[..., 2, :], a[..., 0, :])
    c2 = np.cross(a[..., 0, :], a[..., 1, :])
    det = np.einsum("...i,...i->...", a[..., 0, :], c0)
    inv3 = np.stack([c0, c1, c2], axis=-1) / det[..., None, None]
    out = np.zeros(np.shape(m), dtype=float)
    out[..., :3, :3] = inv3
    out[..., 3, :3] = -np.einsum("...i,...ij->...j", np.asarray(m, float)[..., 3, :3], inv3)
    out[..., 3, 3] = 1.0
    return out


def orthonormal(m: np.ndarray) -> np.ndarray:
    """(k, 4, 4) transforms with their rotation rows made orthonormal again, +Y (the bone)
    kept, +Z next: joint frames in a scaled skeleton space."""
    out = np.array(m, dtype=float)
    y = out[:, 1, :3] / np.linalg.norm(out[:, 1, :3], axis=1, keepdims=True)
    z = out[:, 2, :3] - np.einsum("ki,ki->k", out[:, 2, :3], y)[:, None] * y
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    out[:, 0, :3], out[:, 1, :3], out[:, 2, :3] = np.cross(y, z), y, z
    return out


def _is_rigid(m: np.ndarray) -> bool:
    r = m[:3, :3]
    return bool(np.abs(r @ r.T - np.eye(3)).max() < 1e-9)


def to_skeleton_space(bind_world: np.ndarray, skel_to_world: np.ndarray) -> np.ndarray:
    """World bind frames of new joints in a skeleton's space, orthonormal there (a skeleton
    under a scaled SkelRoot gets unscaled joint frames, as DCCs expect)."""
    world_to_skel = affine_inverse(skel_to_world)
    out = np.einsum("kij,jl->kil", bind_world, world_to_skel)
    return out if _is_rigid(world_to_skel) else orthonormal(out)


def avoid_names(skeleton: Skeleton, taken: Iterable[str]) -> Skeleton:
    """``skeleton`` with the leaf names of its joints after the root renamed where they repeat
    one of ``taken`` (a character's own joints: Blender names bones by the leaf alone):
    ``<leaf>_<k>`` with the smallest free k. The same skeleton when nothing clashes."""
    taken = set(taken)
    leaves = list(skeleton.names)
    if not taken.intersection(leaves[1:]):
        return skeleton
    used = taken | set(leaves)
    for j in range(1, len(leaves)):
        if leaves[j] in taken:
            k = 2
            while f"{leaves[j]}_{k}" in used:
                k += 1
            leaves[j] = f"{leaves[j]}_{k}"
            used.add(leaves[j])
    paths: list[str] = []
    for j, p in enumerate(skeleton.parents):
        paths.append(leaves[j] if p < 0 else f"{paths[int(p)]}/{leaves[j]}")
    return Skeleton(tuple(paths), skeleton.parents, skeleton.bind)


def extend(character: CharacterSkeleton, skeleton: Skeleton) -> Extended:
    """The character's skeleton with the rig's chains under its head joint (module notes)."""
    n = len(character.joints)
    head = character.head
    rig_parents = np.asarray(skeleton.parents, dtype=np.int64)
    joint_of = np.empty(len(skeleton.joints), dtype=np.int64)
    joint_of[0] = head
    joint_of[1:] = n + np.arange(len(skeleton.joints) - 1)
    prefix = skeleton.joints[0] + "/"
    new = []
    for token in skeleton.joints[1:]:
        if not token.startswith(prefix):
            raise ValueError(f"rig joint {token!r} is not below {skeleton.joints[0]!r}")
        new.append(f"{character.head_path}/{token[len(prefix) :]}")
    bind_new = to_skeleton_space(skeleton.bind[1:], character.skel_to_world)
    bind = np.concatenate([character.bind, bind_new])
    parents = joint_of[rig_parents[1:]]
    rest_new = np.einsum("kij,kjl->kil", bind_new, affine_inverse(bind[parents]))
    rest = np.concatenate([character.rest, rest_new])
    return Extended(tuple(character.joints) + tuple(new), bind, rest, joint_of, n, head)


def _pad(idx: np.ndarray, w: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    extra = k - idx.shape[1]
    if extra <= 0:
        return idx, w
    return (np.pad(idx, ((0, 0), (0, extra))), np.pad(w, ((0, 0), (0, extra))))


def _rings(n: int, counts: np.ndarray, indices: np.ndarray, faces: np.ndarray,
           start: np.ndarray, rings: int) -> np.ndarray:  # fmt: skip
    """(n,) int: rings from ``start`` vertices over the edges of the faces ``faces`` (m,) bool
    marks (0 on ``start``, ``rings + 1`` beyond)."""
    from scipy.sparse import coo_matrix

    offsets = np.r_[0, np.cumsum(counts)]
    nxt = np.arange(len(indices)) + 1
    nxt[offsets[1:][counts > 0] - 1] = offsets[:-1][counts > 0]  # last corner -> first
    sel = faces[np.repeat(np.arange(len(counts)), counts)]
    a, b = indices[sel], indices[nxt[sel]]
    adj = coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n)).tocsr()
    adj = adj + adj.T
    dist = np.full(n, rings + 1, dtype=np.int64)
    front = start.copy()
    dist[front] = 0
    for r in range(1, rings + 1):
        reach = (adj @ front.astype(float)) > 0
        front = reach & (dist > r)
        dist[front] = r
    return dist


def blend_factors(
    points: np.ndarray,
    counts: np.ndarray,
    indices: np.ndarray,
    hair_faces: np.ndarray,
    rings: int = BLEND_RINGS,
) -> tuple[np.ndarray, np.ndarray]:
    """``(alpha, in_hair)`` (n,) each: how much of a vertex's weights are the rig's (0 where
    hair meets other faces, rising ring by ring to 1) and whether a hair face uses it."""
    n = len(points)
    counts = np.asarray(counts, np.int64)
    indices = np.asarray(indices, np.int64)
    hair_faces = np.asarray(hair_faces, bool)
    corner_face = np.repeat(np.arange(len(counts)), counts)
    in_hair = np.zeros(n, dtype=bool)
    in_hair[indices[hair_faces[corner_face]]] = True
    in_other = np.zeros(n, dtype=bool)
    in_other[indices[~hair_faces[corner_face]]] = True
    border = in_hair & in_other
    if in_other.any() and in_hair.any():  # across a seam: hair vertices on other vertices
        from scipy.spatial import cKDTree

        size = float(np.linalg.norm(np.ptp(points, axis=0))) or 1.0
        tree = cKDTree(points[in_other])
        cand = np.flatnonzero(in_hair & ~border)
        d, _ = tree.query(points[cand], k=1, distance_upper_bound=SEAM_TOLERANCE * size)
        border[cand[np.isfinite(d)]] = True
    dist = _rings(n, counts, indices, hair_faces, border, rings)
    return np.clip(dist / (rings + 1.0), 0.0, 1.0), in_hair


def merge_weights(
    new_indices: np.ndarray,
    new_weights: np.ndarray,
    vertices: np.ndarray,
    hair_faces: np.ndarray,
    counts: np.ndarray,
    indices: np.ndarray,
    points: np.ndarray,
    old_indices: np.ndarray,
    old_weights: np.ndarray,
    rings: int = BLEND_RINGS,
) -> tuple[np.ndarray, np.ndarray]:
    """Weights of every original vertex of a mesh whose hair is ``hair_faces`` (module notes).

    Parameters
    ----------
    new_indices, new_weights : (p, k) the rig's weights of the hair's vertices, joint indices
        already in the output skeleton's order
    vertices : (p,) int the original vertex of each hair vertex
    hair_faces : (m,) bool
    counts, indices, points : the whole mesh (face-vertex counts (m,), indices, (n, 3) points)
    old_indices, old_weights : (n, k_old) the mesh's own weights, in the output skeleton's order

    Returns
    -------
    (indices, weights) : (n, K) with K the larger influence count, heaviest first where they
        changed, rows summing to 1; vertices of no hair face keep theirs exactly (zero-padded).
    """
    k = max(new_indices.shape[1], old_indices.shape[1])
    out_i, out_w = _pad(np.asarray(old_indices, np.int64), np.asarray(old_weights, np.float64), k)
    out_i, out_w = out_i.copy(), out_w.copy()
    alpha, in_hair = blend_factors(points, counts, indices, hair_faces, rings)
    ni, nw = _pad(np.asarray(new_indices, np.int64), np.asarray(new_weights, np.float64), k)
    a = alpha[vertices]
    take = (a >= 1.0) & in_hair[vertices]
    out_i[vertices[take]] = ni[take]
    out_w[vertices[take]] = nw[take]
    mix = (a > 0.0) & (a < 1.0) & in_hair[vertices]
    if mix.any():
        v = vertices[mix]
        am = a[mix][:, None]
        bi, bw = _blend(np.concatenate([out_i[v], ni[mix]], axis=1),
                        np.concatenate([(1 - am) * out_w[v], am * nw[mix]], axis=1), k)  # fmt: skip
        out_i[v], out_w[v] = bi, bw
    return out_i, out_w.astype(np.float32)


def _blend(idx: np.ndarray, w: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows of (index, weight) pairs with repeats summed, the ``k`` heaviest kept, heaviest
    first, renormalised to 1."""
    rows = np.repeat(np.arange(len(idx)), idx.shape[1])
    span = int(idx.max(initial=0)) + 1
    keys, inv = np.unique(rows * span + idx.ravel(), return_inverse=True)
    sums = np.bincount(inv.ravel(), weights=w.ravel())
    r, j = keys // span, keys % span
    order = np.lexsort((j, -sums, r))
    r, j, s = r[order], j[order], sums[order]
    first = np.r_[0, np.flatnonzero(np.diff(r)) + 1]
    rank = np.arange(len(r)) - np.repeat(first, np.diff(np.r_[first, len(r)]))
    keep = (rank < k) & (s > 0)
    out_i = np.zeros((len(idx), k), np.int64)
    out_w = np.zeros((len(idx), k))
    out_i[r[keep], rank[keep]] = j[keep]
    out_w[r[keep], rank[keep]] = s[keep]
    out_w /= np.maximum(out_w.sum(axis=1, keepdims=True), 1e-12)
    return out_i, out_w
