"""Skin weights, checked on the written USD and posed through UsdSkel."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pxr import Usd, UsdGeom, UsdSkel

import hairrig_usd
from hairrig_usd.params import RigParams, WeightParams
from hairrig_usd.stages.weights import chain_weights
from hairrig_usd.testing.pose import open_rig, pose, rigid_turn
from hairrig_usd.testing.synth import make_hair
from hairrig_usd.testing.usdstage import write_stage
from hairrig_usd.types import Chain

MESH = "/Hair/hair"


def _rig(tmp_path: Path, hair, params=None):
    path = write_stage(tmp_path / "h.usda", hair)
    result = hairrig_usd.rig(path, params=params)
    return result, open_rig(result.output)


def _chains(view) -> list[list[int]]:
    """Joint indices of each chain, root first (the children of the hair root joint)."""
    parents = view.parents
    children: dict[int, list[int]] = {}
    for j, p in enumerate(parents):
        children.setdefault(int(p), []).append(j)
    out = []
    for first in children.get(0, []):
        chain = [first]
        while children.get(chain[-1]):
            chain.append(children[chain[-1]][0])
        out.append(chain)
    return out


def _strand_of(view, hair, chain: list[int]) -> int:
    mesh = view.stage.GetPrimAtPath(MESH)
    binding = UsdSkel.BindingAPI(mesh)
    idx = np.asarray(binding.GetJointIndicesPrimvar().Get())
    k = binding.GetJointIndicesPrimvar().GetElementSize()
    w = np.asarray(binding.GetJointWeightsPrimvar().Get()).reshape(-1, k)
    main = idx.reshape(-1, k)[np.arange(len(w)), np.argmax(w, axis=1)]
    owner = hair.vertex_strand()[np.isin(main, chain)]
    return int(np.bincount(owner).argmax())


def _edges(hair) -> np.ndarray:
    off = np.concatenate([[0], np.cumsum(hair.face_counts)])
    out = []
    for n in np.unique(hair.face_counts):
        sel = np.flatnonzero(hair.face_counts == n)
        f = hair.face_indices[off[sel][:, None] + np.arange(n)]
        out.append(np.stack([f, np.roll(f, -1, axis=1)], -1).reshape(-1, 2))
    return np.unique(np.sort(np.concatenate(out), axis=1), axis=0)


@pytest.mark.parametrize(
    "kinds, damage",
    [
        (("ribbon", "card", "tube"), {}),
        (("tube_tip", "flat_bundle", "curly"), {}),
        (("card", "tube"), dict(triangulate=True, split_seams=True, double_sided=True)),
    ],
)
def test_turning_a_first_joint_moves_its_strand_only(tmp_path: Path, kinds, damage):
    hair = make_hair(kinds, n_strands=6, seed=11, **damage)
    _, view = _rig(tmp_path, hair)
    rest = view.rest_world[MESH]
    # Skinned in float32, a vertex blending several unturned joints can land an ulp off its
    # rest point; against the skinned rest pose, a vertex no turned joint drives is exact.
    still = pose(view, {})[MESH]
    assert np.abs(still - rest).max() < 4e-7
    owner = hair.vertex_strand()
    chains = _chains(view)
    assert len(chains) == len(hair.strands)
    for chain in chains:
        s = _strand_of(view, hair, chain)
        strand = hair.strands[s]
        posed = pose(view, {chain[0]: ((1.0, 0.0, 0.0), 40.0)})[MESH]
        moved = np.linalg.norm(posed - rest, axis=1)
        leak = np.linalg.norm(posed - still, axis=1)[owner != s].max()
        assert leak < 1e-6 * strand.length  # other strands do not move (bit for bit)
        mine = np.flatnonzero(owner == s)
        tip = mine[np.argmax(np.linalg.norm(rest[mine] - strand.centerline[0], axis=1))]
        rigid = rigid_turn(rest[tip : tip + 1], view.bind_world[chain[0]], (1, 0, 0), 40.0)[0]
        assert moved[tip] >= 0.9 * np.linalg.norm(rigid - rest[tip])


@pytest.mark.parametrize(
    "kinds, axes",
    [
        (("tube", "tube_tip"), [(1.0, 0.0, 0.0), (0.0, 0.0, 1.0)]),  # round: either way
        (("ribbon", "card", "flat_bundle"), [(1.0, 0.0, 0.0)]),  # swung out of their plane
    ],
)
def test_bending_a_middle_joint_keeps_the_root_side_and_stretches_little(tmp_path, kinds, axes):
    hair = make_hair(kinds, n_strands=6, seed=12)
    result, view = _rig(tmp_path, hair)
    rest = view.rest_world[MESH]
    edges = _edges(hair)
    rest_len = np.linalg.norm(rest[edges[:, 0]] - rest[edges[:, 1]], axis=1)
    chains = {c.label: c for c in result.rig.chains}
    names = [j.rsplit("/", 1)[-1] for j in view.joints]
    for chain in _chains(view):
        assert len(chain) >= 4
        mid = chain[len(chain) // 2]
        c = chains[names[chain[0]].rsplit("_", 1)[0]]
        k = chain.index(mid)
        s = _strand_of(view, hair, chain)
        mine = np.flatnonzero(hair.vertex_strand() == s)
        # root side: vertices whose position along the strand is before the bent joint
        from hairrig_usd.geometry import polyline

        _, t = polyline.point_segment_distance(rest[mine], c.line)
        before = mine[t < c.joint_at[k] - 1e-9]
        assert len(before) > 0
        still = pose(view, {})[MESH]
        for axis in axes:
            posed = pose(view, {mid: (axis, 30.0)})[MESH]
            assert np.abs(posed[before] - still[before]).max() < 1e-6 * hair.strands[s].length
            new_len = np.linalg.norm(posed[edges[:, 0]] - posed[edges[:, 1]], axis=1)
            assert (new_len / rest_len).max() <= 1.10
            assert np.linalg.norm(posed[mine] - rest[mine], axis=1).max() > 0.01  # it bent


def _binding(stage: Usd.Stage, path: str = MESH):
    b = UsdSkel.BindingAPI(stage.GetPrimAtPath(path))
    k = b.GetJointWeightsPrimvar().GetElementSize()
    idx = np.asarray(b.GetJointIndicesPrimvar().Get()).reshape(-1, k)
    w = np.asarray(b.GetJointWeightsPrimvar().Get()).reshape(-1, k)
    return idx, w, b


@pytest.mark.parametrize("k", [1, 2, 4])
def test_every_vertex_weighted_sorted_normalised_own_chain_only(tmp_path: Path, k):
    hair = make_hair(("tube", "card", "flat_bundle"), n_strands=6, seed=13)
    params = RigParams(weights=WeightParams(max_influences=k))
    _, view = _rig(tmp_path, hair, params)
    idx, w, b = _binding(view.stage)
    assert b.GetJointWeightsPrimvar().GetInterpolation() == UsdGeom.Tokens.vertex
    assert idx.shape[0] == len(hair.points) and 1 <= idx.shape[1] <= k
    assert np.allclose(w.sum(axis=1), 1.0, atol=1e-6)
    assert (w >= 0).all() and (np.diff(w, axis=1) <= 1e-7).all()
    assert (idx >= 0).all() and (idx < len(view.joints)).all()
    # a vertex's influences all lie on its own strand's chain
    owner = hair.vertex_strand()
    for chain in _chains(view):
        s = _strand_of(view, hair, chain)
        uses = np.isin(idx, chain) & (w > 0)
        assert (owner[uses.any(axis=1)] == s).all()


def test_twins_and_welded_seams_share_weights(tmp_path: Path):
    """Back faces on their own coincident vertices and vertices split at UV seams are welded,
    so every copy of a point gets the same influences: no crack opens when posed."""
    hair = make_hair(
        ("card", "tube", "ribbon"), n_strands=6, seed=14, split_seams=True, double_sided=True
    )
    _, view = _rig(tmp_path, hair)
    idx, w, _ = _binding(view.stage)
    key = np.round(hair.points / 1e-7).astype(np.int64)
    _, group, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    group = group.ravel()
    shared = counts[group] > 1
    assert shared.sum() > len(hair.points) // 3  # back faces: every point has a twin
    first = np.full(len(counts), -1)
    first[group[::-1]] = np.arange(len(group))[::-1]
    ref = first[group]
    assert (idx[shared] == idx[ref[shared]]).all()
    assert np.array_equal(w[shared], w[ref[shared]])
    # posed, the copies stay together
    chain = _chains(view)[0]
    posed = pose(view, {chain[1]: ((0.0, 0.0, 1.0), 30.0)})[MESH]
    assert np.abs(posed[shared] - posed[ref[shared]]).max() < 1e-6


def test_hand_over_keeps_the_root_side_at_any_width():
    """The telescoping ramps give bone k weight only past joint k, for any blend span."""
    at = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    joints = np.stack([0 * at, -at, 0 * at], axis=1)
    t = np.linspace(-0.05, 0.45, 501)
    for blend, widths, kind in [(0.3, 0, "belt"), (1.0, 5, "pillar"), (3.0, 0, "belt")]:
        chain = Chain(0, kind, (0,), joints, "c", line=joints, joint_at=at, width=0.02)
        w = chain_weights(chain, t, WeightParams(blend=blend, min_blend_widths=widths))
        assert np.allclose(w.sum(axis=1), 1.0) and (w >= -1e-12).all()
        for k in range(1, 4):
            assert np.abs(w[t <= at[k], k:]).max() == 0.0  # nothing past joint k moves it
        # weights change continuously along the strand (no jump at a joint)
        assert np.abs(np.diff(w, axis=0)).max() < 0.1


def _rigid_swings(
    tmp_path: Path, style: str, rigid_kind: str, params: RigParams | None = None
) -> tuple[list[float], list[float]]:
    """A realistic head of ``style`` (one surface, as a VRM exports it), rigged and posed
    through UsdSkel: for every chain turned 40 degrees at its first joint, the largest move of a
    vertex of the rigid part (``rigid_kind``: the scalp cap, the twin tails' band) and of its
    own lock's tip, over its lock's length."""
    from hairrig_usd.testing import realistic as R
    from hairrig_usd.testing.usdstage import write_realistic_stage

    hair = R.make_head(style, 0, space="vrm", defects=R.EXPORT, n_locks=8)
    src = write_realistic_stage(tmp_path / "h.usda", hair)
    out = hairrig_usd.rig(src, tmp_path / "h.hairrig.usda", params=params, all_meshes=True)
    view = open_rig(out.output)
    prims = {m: next(p for p in hair.prims if m.endswith("/" + p.name)) for m in view.meshes}
    vlock = np.concatenate([hair.vertex_lock()[slice(*p.vertices)] for p in prims.values()])
    rest = np.concatenate([view.rest_world[m] for m in prims])
    rigid = np.isin(vlock, [i for i, lk in enumerate(hair.locks) if lk.kind == rigid_kind])
    assert rigid.sum() > 100
    rigid_moves, tip_moves = [], []
    for chain in _chains(view):
        moved = {}
        for axis in ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)):
            posed = pose(view, {chain[0]: (axis, 40.0)})
            d = np.linalg.norm(np.concatenate([posed[m] for m in prims]) - rest, axis=1)
            if d.max() > moved.get("max", -1):
                moved = {"max": d.max(), "d": d}
        d = moved["d"]
        own = np.bincount(vlock[~rigid], weights=d[~rigid], minlength=len(hair.locks)).argmax()
        length = hair.locks[own].length
        rigid_moves.append(float(d[rigid].max()) / length)
        tip_moves.append(float(d[vlock == own].max()) / length)
    return rigid_moves, tip_moves


def test_a_lock_below_a_scalp_cap_swings_without_pulling_the_cap(tmp_path):
    """Chains below a cap start up on it (bangs rooted at the hairline); the cap's rim is held
    and the skin passes to the chain a lock width below it, so turning a bang moves no cap
    vertex by 1% of the bang, while the bang itself swings. Without the hand-over
    (``cap_blend=0``) the rim is shared half and half and follows the bang."""
    held, tips = _rigid_swings(tmp_path / "held", "cap_bangs", "cap")
    assert len(held) >= 4
    assert max(held) < 0.01, held
    assert min(tips) > 0.3, tips
    no_blend = RigParams(weights=WeightParams(cap_blend=0.0))
    shared, _ = _rigid_swings(tmp_path / "shared", "cap_bangs", "cap", no_blend)
    assert max(shared) > 0.05, shared


def test_twin_tails_swing_without_the_band_over_the_head(tmp_path):
    """Twin tails swept as one surface with the band joining them over the head: the band lies
    on the scalp and rides with the head, each tail's chain starts where it leaves the scalp,
    so turning a tail moves no band vertex by 1% of the tail."""
    band, tips = _rigid_swings(tmp_path, "twin_tails", "tail_patch")
    assert len(band) == 2
    assert max(band) < 0.01, band
    assert min(tips) > 0.3, tips


def test_hand_over_of_uneven_bones_stays_a_partition():
    """A long bone's slow ramp followed by a short bone's quick one: the ramps are nested (a
    running minimum), so no weight goes negative and each row still sums to one."""
    at = np.array([0.0, 0.1, 0.11, 0.3, 0.31, 0.6])
    joints = np.stack([0 * at, -at, 0 * at], axis=1)
    t = np.linspace(-0.05, 0.65, 701)
    chain = Chain(0, "belt", (0,), joints, "c", line=joints, joint_at=at, width=0.02)
    w = chain_weights(chain, t, WeightParams(blend=3.0, min_blend_widths=0))
    assert np.allclose(w.sum(axis=1), 1.0)
    assert w.min() >= 0.0
    assert (w[:, 2] > 0.3).any()  # the long bone's hand-over is not cut short


def test_a_vertex_shared_with_rigid_quads_splits_by_its_quads():
    """A 2 x 2 grid of quads, one a chain's and three rigid: the middle vertex follows the
    chain by a quarter (one of its four quads) and the hair root by three quarters; the
    corners of the chain's quad alone follow the chain only."""
    from hairrig_usd.stages.weights import compute_weights
    from hairrig_usd.types import Chains, QuadMesh

    x, y = np.meshgrid([0.0, 0.01, 0.02], [1.6, 1.59, 1.58])
    points = np.stack([x.ravel(), y.ravel(), 0 * x.ravel()], axis=1)
    quads = np.array([[0, 1, 4, 3], [1, 2, 5, 4], [3, 4, 7, 6], [4, 5, 8, 7]])
    n = len(points)
    mesh = QuadMesh(points, quads, np.arange(n), np.stack([np.arange(4), -np.ones(4, int)], 1),
                    np.arange(4), np.full(4, -1))  # fmt: skip
    joints = np.array([[0.005, 1.6, 0.0], [0.005, 1.59, 0.0], [0.005, 1.58, 0.0]])
    chain = Chain(0, "belt", (0,), joints, "c", line=joints, joint_at=np.array([0, 0.01, 0.02]),
                  width=0.01)  # fmt: skip
    chains = Chains((chain,), np.array([0, -1, -1, -1]), "test")
    w = compute_weights(mesh, chains, [1], WeightParams(cap_blend=0.0))
    dense = np.zeros((n, 3))
    np.add.at(dense, (np.repeat(np.arange(n), w.indices.shape[1]), w.indices.ravel()),
              w.weights.ravel())  # fmt: skip
    assert np.allclose(dense.sum(axis=1), 1.0)
    assert np.isclose(dense[4, 0], 0.75) and np.isclose(dense[4, 1:].sum(), 0.25)
    assert np.isclose(dense[0, 1:].sum(), 1.0)  # the chain's own corner
    assert np.isclose(dense[8, 0], 1.0)  # a rigid quad's own corner
