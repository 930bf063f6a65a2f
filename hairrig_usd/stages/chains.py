"""Bone chains (paper §3.2 (4)): one unbranched chain per strand, root at the scalp end.

Joints sit at node-edge centres (belts), node-face centroids (pillars) or the middle line of a
card, root first, and end in an end joint at the tip. The level of detail answers the paper's
future-work item: fewer joints where the hair is straight.
"""

from __future__ import annotations

import numpy as np

from ..geometry import polyline
from ..params import ChainParams, resolve_length
from ..types import Belts, Chain, Chains, Diagnostic, QuadMesh
from .roots import orient_root_first
from .strands import Strand


def chain_joints(line: np.ndarray, params: ChainParams, diag: float) -> np.ndarray:
    """Joint positions for one root-first centre line under the level-of-detail settings."""
    line = polyline.drop_repeats(np.asarray(line, dtype=float), 1e-9 * diag)
    bone_length = resolve_length(params.bone_length, diag)
    tolerance = resolve_length(params.tolerance, diag)
    if bone_length:
        line = polyline.resample(line, bone_length)
    if tolerance is not None:
        line = line[polyline.simplify(line, tolerance)]
    if params.max_joints is not None:
        line = line[polyline.simplify_to_count(line, max(2, params.max_joints))]
    if params.smooth:
        line = polyline.smooth(line, params.smooth)
    if len(line) == 1:  # a one-station strand still needs a bone with a direction
        line = np.vstack([line, line + [0.0, -1e-3 * diag, 0.0]])
    return line


def place_chains(
    mesh_index: int,
    quads: QuadMesh,
    belts: Belts,
    strands: list[Strand],
    head_center: np.ndarray,
    params: ChainParams,
    diag: float,
    label: str,
) -> Chains:
    """Chains of one mesh and which chain owns each quad (-1: rigid on the hair root joint)."""
    chains: list[Chain] = []
    belt_chain = np.full(len(belts.belts), -1, dtype=np.int64)
    rigid = 0
    for strand in strands:
        line = np.asarray(strand.centerline, dtype=float)
        closed = len(strand.belts) == 1 and belts.belts[strand.belts[0]].closed
        if closed or polyline.length(line) < params.min_strand_length * diag:
            rigid += 1
            continue
        line = orient_root_first(line, head_center)
        joints = chain_joints(line, params, diag)
        belt_chain[list(strand.belts)] = len(chains)
        chains.append(
            Chain(
                mesh=mesh_index,
                kind=strand.kind,
                belts=strand.belts,
                joints=joints,
                label=f"{label}_{len(chains)}",
            )
        )
    quad_chain = belt_chain[belts.face_belt] if len(belts.face_belt) else belts.face_belt
    diags: tuple[Diagnostic, ...] = ()
    if rigid:
        diags = (
            Diagnostic(
                "rigid-strands",
                f"{rigid} short or closed strand(s) ride rigidly on the hair root joint",
                "info",
                count=rigid,
            ),
        )
    return Chains(
        chains=tuple(chains),
        quad_chain=np.asarray(quad_chain, dtype=np.int64),
        root_method="",
        stats={"chains": len(chains), "rigid_strands": rigid},
        diagnostics=diags,
    )
