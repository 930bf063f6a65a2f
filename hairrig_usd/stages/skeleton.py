"""The skeleton: one hair root joint at the head centre, every chain hanging from it.

Joint frames (:func:`~hairrig_usd.geometry.frames.chain_frames`): +Y along the bone toward the
child, as Blender and Maya imports expect; the first joint's +Z faces away from the head centre
(so +X runs along the scalp and the roll of neighbouring chains agrees), then the roll is carried
down the chain by parallel transport. Bind matrices are orthonormal with determinant +1.
"""

from __future__ import annotations

import numpy as np

from ..geometry.frames import chain_frames
from ..types import Chain, Skeleton

ROOT_JOINT = "hair_root"


def joint_leaf(label: str, i: int) -> str:
    """Leaf name of joint ``i`` of the chain labelled ``label`` (``bangs_2_0``, ...)."""
    return f"{label}_{i}"


def build_skeleton(
    chains: tuple[Chain, ...], head_center: np.ndarray
) -> tuple[Skeleton, list[int]]:
    """Joint paths, parents and world bind matrices; also the first joint index of each chain.

    Leaf names are ``<chain label>_<i>`` and must be unique across the skeleton: Blender names
    bones and vertex groups by the last path element only.
    """
    head_center = np.asarray(head_center, dtype=float)
    names = [ROOT_JOINT]
    parents = [-1]
    root = np.eye(4)
    root[3, :3] = head_center
    binds = [root[None]]
    starts: list[int] = []
    seen = {ROOT_JOINT}
    for chain in chains:
        starts.append(len(names))
        path = ROOT_JOINT
        parent = 0
        for i in range(chain.n_joints):
            leaf, k = joint_leaf(chain.label, i), 1
            while leaf in seen:  # labels are unique; this only guards odd prim names
                k += 1
                leaf = f"{joint_leaf(chain.label, i)}x{k}"
            seen.add(leaf)
            path = f"{path}/{leaf}"
            names.append(path)
            parents.append(parent)
            parent = len(names) - 1
        outward = chain.joints[0] - head_center
        binds.append(chain_frames(chain.joints, outward if np.any(outward) else None))
    bind = np.concatenate(binds, axis=0)
    return Skeleton(tuple(names), np.asarray(parents, dtype=np.int64), bind), starts
