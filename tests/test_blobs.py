"""Closed round pieces (hair balls, buns): one bone each, swinging rigidly (through UsdSkel)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import hairrig_usd
from hairrig_usd.params import ChainParams, RigParams
from hairrig_usd.testing.data import need
from hairrig_usd.testing.pose import open_rig, pose, rigid_turn
from hairrig_usd.testing.shapes import HEAD_CENTER, Hair, Piece, head_of_hair, write_usd

MESH = "/Hair/hair"
BUN_CENTER = HEAD_CENTER + np.array([0.0, 0.06, -0.125])  # on the back of the head
BUN_RADIUS = 0.04


def cube_sphere(center: np.ndarray, radius: float, n: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """A closed, welded all-quad sphere: a cube of n x n quads a side pushed onto the sphere."""
    u = np.linspace(-1.0, 1.0, n + 1)
    a, b = np.meshgrid(u, u, indexing="ij")
    pts, quads = [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            p = np.zeros((n + 1, n + 1, 3))
            p[..., axis] = sign
            p[..., (axis + 1) % 3] = a
            p[..., (axis + 2) % 3] = b
            i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
            k = (i * (n + 1) + j).ravel() + sum(len(x) for x in pts)
            q = np.stack([k, k + n + 1, k + n + 2, k + 1], axis=1)
            quads.append(q if sign > 0 else q[:, ::-1])
            pts.append(p.reshape(-1, 3))
    p = np.concatenate(pts)
    key = np.round(p * 1e6).astype(np.int64)
    uniq, inv = np.unique(key, axis=0, return_inverse=True)
    inv = inv.ravel()
    welded = np.zeros((len(uniq), 3))
    welded[inv] = p
    welded /= np.linalg.norm(welded, axis=1, keepdims=True)
    return center + radius * welded, inv[np.concatenate(quads)]


def _with_bun(hair: Hair) -> tuple[Hair, tuple[int, int]]:
    pts, quads = cube_sphere(BUN_CENTER, BUN_RADIUS)
    n0 = len(hair.points)
    bun = Piece("bun", np.zeros((0, 3)), (n0, n0 + len(pts)))
    return (
        replace(
            hair,
            points=np.concatenate([hair.points, pts]),
            face_counts=np.concatenate([hair.face_counts, np.full(len(quads), 4)]),
            face_indices=np.concatenate([hair.face_indices, quads.ravel() + n0]),
            pieces=(*hair.pieces, bun),
        ),
        bun.vertices,
    )


def _params(blobs: str = "bone") -> RigParams:
    # lengths in scene units, not shares of the hair's size: a bun must not move other chains
    return RigParams(
        chains=ChainParams(
            head_center=tuple(HEAD_CENTER), blobs=blobs, tolerance=0.002, max_bone_length=0.04
        )
    )


def _ribbons() -> Hair:
    return head_of_hair(bangs=3, twin_tails=False, ahoge=False, back=2)


def test_a_bun_gets_one_bone_and_swings_rigidly_alone(tmp_path: Path):
    ribbons = _ribbons()
    hair, (lo, hi) = _with_bun(ribbons)
    result = hairrig_usd.rig(write_usd(tmp_path / "h.usda", hair), params=_params())
    chains = result.rig.chains
    blobs = [c for c in chains if c.kind == "blob"]
    assert len(blobs) == 1
    bone = blobs[0]
    assert bone.n_joints == 2
    # from the bun's point nearest the head centre, through its centre, to its far side
    bun = hair.points[lo:hi]
    near = bun[np.argmin(np.linalg.norm(bun - HEAD_CENTER, axis=1))]
    assert np.allclose(bone.joints[0], near, atol=1e-6)
    axis = (bone.joints[1] - bone.joints[0]) / np.linalg.norm(bone.joints[1] - bone.joints[0])
    off = BUN_CENTER - bone.joints[0]
    assert np.linalg.norm(off - (off @ axis) * axis) < 1e-3 * BUN_RADIUS
    assert abs(np.linalg.norm(BUN_CENTER - bone.joints[1]) - BUN_RADIUS) < 0.05 * BUN_RADIUS

    # the ribbons' chains are those of the ribbons rigged alone
    alone = hairrig_usd.rig(write_usd(tmp_path / "r.usda", ribbons), params=_params()).rig
    others = [c for c in chains if c.kind != "blob"]
    assert len(others) == len(alone.chains)
    for a, b in zip(others, alone.chains):
        assert a.label == b.label and np.allclose(a.joints, b.joints, atol=1e-9)

    view = open_rig(result.output)
    leaf = [j.rsplit("/", 1)[-1] for j in view.joints]
    first = leaf.index(f"{bone.label}_0")
    assert view.parents[first] == 0  # hangs from the hair root joint
    rest = view.rest_world[MESH]
    still = pose(view, {})[MESH]
    for axis_ in ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)):
        posed = pose(view, {first: (axis_, 30.0)})[MESH]
        want = rigid_turn(rest[lo:hi], view.bind_world[first], axis_, 30.0)
        assert np.abs(posed[lo:hi] - want).max() < 1e-5
        assert np.linalg.norm(posed[lo:hi] - rest[lo:hi], axis=1).max() > 0.3 * BUN_RADIUS
        ribbon = np.ones(len(rest), dtype=bool)
        ribbon[lo:hi] = False
        assert np.abs(posed[ribbon] - still[ribbon]).max() == 0.0  # bit for bit


def test_blobs_rigid_rides_the_root_joint(tmp_path: Path):
    hair, (lo, hi) = _with_bun(_ribbons())
    path = write_usd(tmp_path / "h.usda", hair)
    bone = hairrig_usd.rig(path, params=_params("bone")).rig
    rigid = hairrig_usd.rig(path, params=_params("rigid")).rig
    assert not [c for c in rigid.chains if c.kind == "blob"]
    assert len(rigid.chains) == len(bone.chains) - 1
    w = rigid.meshes[0].weights
    assert (w.indices[lo:hi, 0] == 0).all() and (w.weights[lo:hi, 0] == 1.0).all()
    b = bone.meshes[0].weights
    assert (b.weights[lo:hi, 0] == 1.0).all() and len(np.unique(b.indices[lo:hi, 0])) == 1
    with pytest.raises(hairrig_usd.HairRigError, match="blobs"):
        hairrig_usd.rig(path, params=_params("wobbly"), dry_run=True)


def test_a_small_bead_still_rides_rigidly(tmp_path: Path):
    ribbons = _ribbons()
    pts, quads = cube_sphere(BUN_CENTER, 0.002)  # far under min_strand_length across
    n0 = len(ribbons.points)
    hair = replace(
        ribbons,
        points=np.concatenate([ribbons.points, pts]),
        face_counts=np.concatenate([ribbons.face_counts, np.full(len(quads), 4)]),
        face_indices=np.concatenate([ribbons.face_indices, quads.ravel() + n0]),
    )
    params = replace(_params(), preprocess=replace(_params().preprocess, weld_tolerance=1e-6))
    rig = hairrig_usd.rig(write_usd(tmp_path / "h.usda", hair), params=params).rig
    assert not [c for c in rig.chains if c.kind == "blob"]


@pytest.mark.real
def test_godette_three_balls_three_bones(real_data):
    import hairrig_adapters

    stage = hairrig_adapters.load(
        need(real_data / "godette.hair.obj"), hairrig_adapters.AdapterOptions(up_axis="Y")
    )
    rig = hairrig_usd.rig(stage, all_meshes=True, dry_run=True).rig
    chains = rig.chains
    assert len(chains) == 3 and all(c.kind == "blob" and c.n_joints == 2 for c in chains)
    (mr,) = rig.meshes
    q = mr.quads
    for c, chain in enumerate(chains):
        v = q.points[np.unique(q.quads[mr.chains.quad_chain == c])]
        centre = v.mean(axis=0)
        radius = np.linalg.norm(v - centre, axis=1).mean()
        # both joints on its ball's surface, the bone through its centre
        for j in chain.joints:
            assert abs(np.linalg.norm(j - centre) - radius) < 0.15 * radius
        a, b = chain.joints
        t = np.clip((centre - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
        assert np.linalg.norm(a + t * (b - a) - centre) < 0.05 * radius
    # every vertex of a ball on its one bone, weight 1
    w = mr.weights
    assert (w.weights[:, 0] == 1.0).all()
    owner = mr.chains.quad_chain[q.face_quad[q.face_quad >= 0]]
    assert set(np.unique(owner)) == {0, 1, 2}
