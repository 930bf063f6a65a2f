"""What must not change the rig: the scene's unit, the order of the points and faces, a mirror.

A rig is measured in fractions of the hair's size, so scaling the hair scales the rig and
nothing else. Renumbering the points and faces (another exporter, another DCC) gives the same
chains, as does storing the quads as triangles or mirroring the hair (then the chains are
mirrored). The real-data cases are skipped when ``../shared/data/real`` is absent.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hairrig_usd import pipeline
from hairrig_usd.params import ChainParams, RigParams
from hairrig_usd.testing.realistic import make_head
from hairrig_usd.testing.variants import renumbered, same_chains, transformed, triangulated
from hairrig_usd.types import HairMesh

MIRROR = np.diag([-1.0, 1.0, 1.0])


def _chains(meshes: list[HairMesh], up, back: np.ndarray | None = None) -> list[np.ndarray]:
    rig = pipeline.run(meshes, RigParams(chains=ChainParams(up=tuple(map(float, up)))))
    out = [c.joints for c in rig.chains]
    return out if back is None else [j @ back.T for j in out]


def _size(meshes: list[HairMesh]) -> float:
    return float(np.linalg.norm(np.ptp(np.concatenate([m.points for m in meshes]), axis=0)))


STYLES = ["twin_tails", "layered", "ahoge", "cape"]


@pytest.mark.parametrize("style", STYLES)
def test_realistic_heads_rig_the_same_at_any_unit(style):
    head = make_head(style, seed=3)
    meshes = head.meshes()
    base = _chains(meshes, head.up)
    tol = 1e-6 * _size(meshes)
    for k in (100.0, 0.01):
        got = _chains([transformed(m, k * np.eye(3)) for m in meshes], head.up, np.eye(3) / k)
        assert same_chains(base, got, tol), k


@pytest.mark.parametrize("style", STYLES)
def test_realistic_heads_rig_the_same_renumbered(style):
    head = make_head(style, seed=4)
    meshes = head.meshes()
    base = _chains(meshes, head.up)
    got = _chains([renumbered(m, seed=9) for m in meshes], head.up)
    assert same_chains(base, got, 1e-6 * _size(meshes))


def _real(real_data, name: str) -> tuple[list[HairMesh], np.ndarray]:
    from benchmarks.real import hair_meshes, models

    return hair_meshes(models(real_data, (name,))[0])


@pytest.mark.real
@pytest.mark.parametrize("name", ["uka", "seedsan"])
def test_real_hair_rigs_the_same_in_centimetres(real_data, name):
    # A lock is its own when it hangs min_length (5 slabs of the default spacing) past where it
    # parts: that exact tie was once settled by rounding, which differs at another scale (Uka
    # in centimetres lost 7 of its 69 chains, Seed-san 1 of 27).
    meshes, up = _real(real_data, name)
    base = _chains(meshes, up)
    got = _chains([transformed(m, 100.0 * np.eye(3)) for m in meshes], up, np.eye(3) / 100.0)
    assert same_chains(base, got, 1e-6 * _size(meshes))


@pytest.mark.real
@pytest.mark.parametrize("name", ["uka", "gene"])
def test_real_hair_rigs_the_same_renumbered_and_triangulated(real_data, name):
    # Triangle pairing, welds and branch choices break ties by index: once, renumbering Uka's
    # points and faces gave it 80 chains for 69, and Gene 36 for 32.
    meshes, up = _real(real_data, name)
    base = _chains(meshes, up)
    tol = 1e-6 * _size(meshes)
    for seed in (5, 6):
        assert same_chains(base, _chains([renumbered(m, seed) for m in meshes], up), tol), seed
    assert same_chains(base, _chains([triangulated(m) for m in meshes], up), tol)


@pytest.mark.real
@pytest.mark.parametrize(
    "name",
    [
        "gene",
        pytest.param(
            "uka",
            marks=pytest.mark.xfail(
                strict=True,
                reason="known: a mirror orders Uka's points another way, the ties fall "
                "otherwise, the head estimate moves 1% and its crown is a rigid cap or not "
                "(69 chains or 84)",
            ),
        ),
    ],
)
def test_real_hair_mirrored_gets_as_many_chains(real_data, name):
    meshes, up = _real(real_data, name)
    mirrored = _chains([transformed(m, MIRROR) for m in meshes], up, MIRROR)
    assert len(mirrored) == len(_chains(meshes, up))


def test_canonical_order_is_the_same_for_any_numbering():
    from hairrig_usd.geometry.topology import canonical_faces, canonical_points

    head = make_head("layered", seed=2)
    mesh = head.meshes()[0]
    pts, inv = np.unique(mesh.points, axis=0, return_inverse=True)  # no two at one place
    idx = len(pts) - 1 - inv.ravel()[mesh.face_indices]
    mesh = HairMesh("/m", pts[::-1], mesh.face_counts, idx)
    # a quad among the triangles
    a, b = mesh.face_indices[:3], mesh.face_indices[3:6]
    quad = np.r_[a, np.setdiff1d(b, a)[:1]]
    mesh = HairMesh("/m", mesh.points, np.r_[mesh.face_counts, 4], np.r_[mesh.face_indices, quad])

    def canonical(m: HairMesh):
        vo = canonical_points(m.points)
        rank = np.empty(len(vo), dtype=np.int64)
        rank[vo] = np.arange(len(vo))
        fo, co = canonical_faces(m.face_counts, rank[m.face_indices])
        return m.points[vo], m.face_counts[fo], rank[m.face_indices][co]

    a = canonical(mesh)
    for seed in range(3):
        b = canonical(renumbered(mesh, seed))
        for x, y in zip(a, b):
            np.testing.assert_array_equal(x, y)
    # each face starts at its least point and keeps its winding
    starts = np.r_[0, np.cumsum(a[1])[:-1]]
    assert all(a[2][s] == a[2][s : s + c].min() for s, c in zip(starts, a[1]))


@pytest.mark.parametrize(
    ("counts", "indices"),
    [([0, 0], []), ([1, 1, 1], [0, 0, 0]), ([2, 2], [0, 1, 1, 0]), ([0, 3, 0], [0, 1, 2])],
)
def test_faces_of_fewer_than_three_corners_are_numbered_and_dropped(counts, indices):
    from hairrig_usd.geometry.topology import canonical_faces

    pts = np.random.default_rng(0).normal(size=(4, 3))
    fo, co = canonical_faces(np.array(counts), np.array(indices, dtype=np.int64), pts)
    assert sorted(fo.tolist()) == list(range(len(counts)))
    assert sorted(co.tolist()) == list(range(len(indices)))
    rig = pipeline.run([HairMesh("/m", pts, np.array(counts), np.array(indices, np.int64))])
    assert len(rig.meshes[0].weights.indices) == len(pts)  # every vertex weighted


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), rounded=st.booleans())
def test_random_soups_give_the_same_quads_renumbered(seed, rounded):
    from hairrig_usd.stages.preprocess import preprocess

    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 40))
    pts = rng.normal(size=(n, 3))
    if rounded:
        pts = np.round(pts, 1)  # points at one place, degenerate faces
    counts = rng.integers(3, 6, size=int(rng.integers(1, 40)))
    idx = rng.integers(0, n, size=int(counts.sum()))
    mesh = HairMesh("/soup", pts, counts, idx)

    def quads(m: HairMesh) -> list:
        q = preprocess(m)
        return sorted(tuple(sorted(map(tuple, q.points[row].round(12)))) for row in q.quads)

    assert quads(mesh) == quads(renumbered(mesh, seed))
