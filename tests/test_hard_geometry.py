"""Geometry a production week throws at the rigger: no crash, a sensible rig or a clear error,
and every original vertex weighted."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from hairrig_usd import pipeline
from hairrig_usd.errors import GeometryError, HairRigError
from hairrig_usd.types import HairMesh

SUMMARY: Counter = Counter()


def _mesh(points, faces, name="/Hair/hair") -> HairMesh:
    counts = np.array([len(f) for f in faces], dtype=np.int64)
    idx = np.array([i for f in faces for i in f], dtype=np.int64)
    return HairMesh(name, np.asarray(points, dtype=float).reshape(-1, 3), counts, idx)


def _strip(n: int, scale: float = 1.0, offset=(0.0, 0.0, 0.0)) -> tuple[np.ndarray, list]:
    pts = np.array([(x, -float(i), 0.0) for i in range(n + 1) for x in (0.0, 0.3)]) * scale
    faces = [(2 * i, 2 * i + 1, 2 * i + 3, 2 * i + 2) for i in range(n)]
    return pts + np.asarray(offset) * scale, faces


def _check(rig, meshes) -> None:
    for mr, m in zip(rig.meshes, meshes, strict=False):
        w = mr.weights
        assert w.indices.shape[0] == m.n_points
        assert np.allclose(w.weights.sum(axis=1), 1.0, atol=1e-5)
        assert (w.indices >= 0).all() and (w.indices < len(rig.skeleton.joints)).all()
    assert np.isfinite(rig.skeleton.bind).all()
    dets = np.linalg.det(rig.skeleton.bind[:, :3, :3])
    assert np.allclose(dets, 1.0, atol=1e-6)


def _run(kind: str, meshes):
    SUMMARY[f"geometry:{kind}"] += 1
    rig = pipeline.run(meshes)
    _check(rig, meshes)
    return rig


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_points_name_the_prim(bad):
    pts, faces = _strip(3)
    pts[2, 1] = bad
    SUMMARY["geometry:non-finite"] += 1
    with pytest.raises(GeometryError) as e:
        pipeline.run([_mesh(pts, faces, "/Char/bangs")])
    assert "/Char/bangs" in e.value.one_line()


def test_zero_area_faces():
    pts, faces = _strip(4)
    pts = np.vstack([pts, [[5, 5, 5]] * 3])
    faces = [*faces, (10, 11, 12), (0, 1, 1, 0)]
    _run("zero-area", [_mesh(pts, faces)])


def test_non_manifold_fan():
    # Five quads sharing one edge: no belt may cross it twice.
    pts = [(0, 0, 0), (0, 1, 0)]
    faces = []
    for k in range(5):
        a = np.deg2rad(72 * k)
        pts += [(np.cos(a), 0, np.sin(a)), (np.cos(a), 1, np.sin(a))]
        faces.append((0, 1, 3 + 2 * k, 2 + 2 * k))
    _run("non-manifold", [_mesh(pts, faces)])


def test_isolated_vertices_get_weighted():
    pts, faces = _strip(5)
    pts = np.vstack([pts, [[0.1, -2.5, 0.2], [9, 9, 9]]])
    rig = _run("isolated-vertices", [_mesh(pts, faces)])
    assert rig.meshes[0].weights.indices.shape[0] == len(pts)


def test_single_triangle():
    _run("single-triangle", [_mesh([(0, 0, 0), (1, 0, 0), (0, -1, 0)], [(0, 1, 2)])])


def test_one_quad_strand():
    pts, faces = _strip(1)
    rig = _run("one-quad", [_mesh(pts, faces)])
    assert len(rig.chains) <= 1


def test_mesh_with_no_faces_is_reported_not_fatal_beside_hair():
    pts, faces = _strip(4)
    empty = _mesh(np.zeros((3, 3)), [], "/Hair/empty")
    SUMMARY["geometry:no-faces"] += 1
    rig = pipeline.run([_mesh(pts, faces), empty])
    assert any(d.code == "no-faces" and d.prim == "/Hair/empty" for d in rig.diagnostics)


def test_only_meshes_with_no_faces_is_an_error():
    SUMMARY["geometry:no-faces"] += 1
    with pytest.raises(GeometryError):
        pipeline.run([_mesh(np.zeros((3, 3)), [])])


@pytest.mark.parametrize("scale", [1e6, 1e-6])
def test_extreme_coordinates(scale):
    pts, faces = _strip(6, scale=scale, offset=(3.0, 100.0, -7.0))
    rig = _run(f"scale-{scale:g}", [_mesh(pts, faces)])
    assert len(rig.chains) == 1
    joints = rig.chains[0].joints
    assert np.linalg.norm(joints[0] - joints[-1]) > 4 * scale  # the chain spans the strip


def test_indices_out_of_range_and_count_mismatch():
    pts, faces = _strip(2)
    SUMMARY["geometry:bad-topology"] += 2
    with pytest.raises(GeometryError, match="outside"):
        pipeline.run([_mesh(pts, [*faces, (0, 1, 99)])])
    m = _mesh(pts, faces)
    bad = HairMesh(m.name, m.points, m.face_counts + 1, m.face_indices)
    with pytest.raises(GeometryError, match="faceVertexCounts"):
        pipeline.run([bad])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n_points=st.integers(3, 40),
    n_faces=st.integers(1, 40),
    seed=st.integers(0, 2**31 - 1),
)
@example(n_points=4, n_faces=2, seed=102260)  # a chain whose first bone runs along +Z (found in CI)
def test_random_meshes_never_crash_and_weight_everything(n_points, n_faces, seed):
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(n_points, 3)) * rng.choice([1e-3, 1.0, 1e3])
    if rng.random() < 0.3:
        pts = np.round(pts, 1)  # coincident vertices and degenerate faces
    sizes = rng.integers(3, 7, size=n_faces)
    faces = [
        tuple(rng.choice(n_points, size=k, replace=k > n_points or rng.random() < 0.2))
        for k in sizes
    ]
    SUMMARY["geometry:random-soup"] += 1
    try:
        rig = pipeline.run([_mesh(pts, faces)])
    except HairRigError:
        return  # a clear error is an allowed outcome
    _check(rig, [_mesh(pts, faces)])
