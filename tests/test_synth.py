"""The synthetic hair generator keeps the promises the metrics rely on."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from hairrig_usd.testing.synth import KINDS, make_hair, scaled_hair

ALL = tuple(k for k in KINDS if k != "cap")


def _face_rows(h):
    """(m, 4) vertex indices, a triangle's last entry repeated."""
    off = np.concatenate([[0], np.cumsum(h.face_counts)])
    idx = off[:-1, None] + np.minimum(np.arange(4)[None], h.face_counts[:, None] - 1)
    return h.face_indices[idx]


def test_seeded_and_deterministic():
    a = make_hair(ALL, 20, seed=4, triangulate=True)
    b = make_hair(ALL, 20, seed=4, triangulate=True)
    c = make_hair(ALL, 20, seed=5, triangulate=True)
    assert np.array_equal(a.points, b.points) and np.array_equal(a.face_indices, b.face_indices)
    assert not np.array_equal(a.points[: len(c.points)], c.points[: len(a.points)])


@pytest.mark.parametrize(
    "opts",
    [
        {},
        {"triangulate": True},
        {"split_seams": True},
        {"double_sided": True},
        {"scalp_cap": True, "split_seams": True, "triangulate": True, "double_sided": True},
    ],
)
def test_ranges_own_their_faces(opts):
    h = make_hair(ALL, 24, seed=1, **opts)
    vs, fs = h.vertex_strand(), h.face_strand()
    assert (vs >= 0).all() and (fs >= 0).all()
    face_of_corner = np.repeat(np.arange(h.n_faces), h.face_counts)
    # every corner of a strand's face is one of that strand's vertices
    assert np.array_equal(vs[h.face_indices], fs[face_of_corner])
    assert sorted(s.kind for s in h.strands).count("cap") == int(bool(opts.get("scalp_cap")))


def test_roots_on_scalp_apart_and_strands_hang_down():
    h = make_hair(ALL, 60, seed=2)
    roots = np.array([s.centerline[0] for s in h.strands])
    tips = np.array([s.centerline[-1] for s in h.strands])
    r = np.linalg.norm(roots - h.head_center, axis=1)
    assert np.allclose(r, h.head_radius, atol=1e-9)
    d = cKDTree(roots).query(roots, k=2)[0][:, 1]
    assert d.min() >= 0.0199
    assert (tips[:, 1] < roots[:, 1] - 0.01).all()
    # every station outside the head
    cl = np.concatenate([s.centerline for s in h.strands])
    assert (np.linalg.norm(cl - h.head_center, axis=1) >= h.head_radius - 1e-9).all()


@pytest.mark.parametrize("n", [12, 130])
def test_strands_keep_apart(n):
    h = make_hair(ALL, n, seed=3)
    vs = h.vertex_strand()
    pairs = cKDTree(h.points).query_pairs(0.004, output_type="ndarray")
    assert (vs[pairs[:, 0]] == vs[pairs[:, 1]]).all()


def test_kinds_have_their_shapes():
    h = make_hair(ALL, len(ALL) * 3, seed=6)
    rows = _face_rows(h)
    for i, s in enumerate(h.strands):
        pts = h.points[s.vertices[0] : s.vertices[1]]
        counts, _ = h.faces_of(i)
        c = s.centerline
        if s.kind == "ribbon":
            assert s.sides == 1 and len(pts) == 2 * len(c)
        elif s.kind == "card":
            assert 2 <= s.sides <= 5 and len(pts) == (s.sides + 1) * len(c)
        elif s.kind in ("tube", "tube_tip", "flat_bundle", "curly"):
            assert 4 <= s.sides <= 12
            tip = s.kind == "tube_tip"
            assert (counts == 3).sum() == (s.sides if tip else 0)
            # ring vertices sit at their semi-axes from the centre line
            d = cKDTree(c).query(pts)[0]
            if tip:
                assert d.min() < 1e-12  # the apex is the last station
            if s.kind in ("tube", "curly"):
                assert np.allclose(d, s.radius, rtol=0.02)
            # outward winding: normals point away from the centre line
            fr = rows[s.faces[0] : s.faces[1]][counts == 4]
            p = h.points[fr]
            nrm = np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1]) + np.cross(
                p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
            )
            mid = p.mean(axis=1)
            _, k = cKDTree(c).query(mid)
            assert (np.sum(nrm * (mid - c[k]), axis=1) > 0).all()
        if s.kind == "flat_bundle":
            assert s.radius / s.thickness >= 3.0 - 1e-9
        if s.kind == "curly":
            # the centre line winds: much longer than its chord
            chord = np.linalg.norm(c[-1] - c[0])
            assert s.length > 1.15 * chord


def test_triangulate_double_sided_and_seams():
    q = make_hair(ALL, 16, seed=7)
    t = make_hair(ALL, 16, seed=7, triangulate=True)
    assert (t.face_counts == 3).all()
    assert t.n_faces == 2 * (q.face_counts == 4).sum() + (q.face_counts == 3).sum()
    assert np.array_equal(q.points, t.points)

    d = make_hair(ALL, 16, seed=7, double_sided=True)
    assert d.n_faces == 2 * q.n_faces and len(d.points) == 2 * len(q.points)
    for s in d.strands:
        n = s.n_vertices // 2
        a, b = s.vertices[0], s.vertices[0] + n
        assert np.array_equal(d.points[a:b], d.points[b : b + n])

    s_ = make_hair(ALL, 16, seed=7, split_seams=True)
    assert len(s_.points) > len(q.points)
    # welding the split copies gives back the unsplit vertex count
    uniq = np.unique(np.round(s_.points, 9), axis=0)
    assert len(uniq) == len(np.unique(np.round(q.points, 9), axis=0))


def test_up_axis_and_units():
    y = make_hair(seed=8)
    z = make_hair(seed=8, up_axis="Z", meters_per_unit=0.01)
    assert np.allclose(z.points[:, 2], y.points[:, 1] * 100)
    assert np.allclose(z.points[:, 1], -y.points[:, 2] * 100)
    assert np.allclose(z.head_center, [0, 0, 160])
    assert np.isclose(z.strands[0].radius, y.strands[0].radius * 100)


def test_scaled_hair_hits_target():
    for target in (5000, 20000):
        h = scaled_hair(target, seed=0)
        assert abs(h.n_faces - target) / target < 0.1


def test_write_stage_round_trip(tmp_path):
    from pxr import Usd, UsdGeom

    from hairrig_usd.testing.usdstage import write_stage

    h = make_hair(ALL, 10, seed=9, scalp_cap=True, up_axis="Z", meters_per_unit=0.01)
    merged = Usd.Stage.Open(str(write_stage(tmp_path / "m.usda", h, with_head=True)))
    assert UsdGeom.GetStageUpAxis(merged) == "Z"
    assert UsdGeom.GetStageMetersPerUnit(merged) == 0.01
    assert merged.GetDefaultPrim().GetPath() == "/Hair"
    mesh = UsdGeom.Mesh(merged.GetPrimAtPath("/Hair/hair"))
    assert np.allclose(np.asarray(mesh.GetPointsAttr().Get()), h.points, atol=1e-4)
    assert np.array_equal(np.asarray(mesh.GetFaceVertexIndicesAttr().Get()), h.face_indices)
    assert merged.GetPrimAtPath("/Body/head").IsA(UsdGeom.Mesh)

    split = Usd.Stage.Open(str(write_stage(tmp_path / "s.usda", h, split=True)))
    meshes = [p for p in split.Traverse() if p.IsA(UsdGeom.Mesh)]
    assert [p.GetName() for p in meshes] == [f"strand_{i:03d}" for i in range(len(h.strands))]
    total = sum(len(UsdGeom.Mesh(p).GetFaceVertexCountsAttr().Get()) for p in meshes)
    assert total == h.n_faces
