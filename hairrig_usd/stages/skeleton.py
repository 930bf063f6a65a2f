"""The skeleton: one hair root joint at the head centre, every chain hanging from it."""

from __future__ import annotations

import numpy as np

from ..geometry.frames import chain_frames
from ..types import Chain, Skeleton

ROOT_JOINT = "hair_root"


def build_skeleton(
    chains: tuple[Chain, ...], head_center: np.ndarray
) -> tuple[Skeleton, list[int]]:
    """Joint paths, parents and world bind matrices; also the first joint index of each chain.

    Leaf names are ``<chain label>_<i>`` and must be unique across the skeleton: Blender names
    bones and vertex groups by the last path element only.
    """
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
            leaf, k = f"{chain.label}_{i}", 1
            while leaf in seen:  # labels are unique; this only guards odd prim names
                k += 1
                leaf = f"{chain.label}_{i}x{k}"
            seen.add(leaf)
            path = f"{path}/{leaf}"
            names.append(path)
            parents.append(parent)
            parent = len(names) - 1
        binds.append(chain_frames(chain.joints))
    bind = np.concatenate(binds, axis=0)
    return Skeleton(tuple(names), np.asarray(parents, dtype=np.int64), bind), starts
