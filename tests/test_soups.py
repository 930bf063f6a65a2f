"""Polygon soups found by fuzzing (coincident vertices, degenerate and non-manifold faces): the
pillar phase returns valid Pillars and the whole rig either builds or raises a HairRigError."""

from __future__ import annotations

import numpy as np
import pytest

from hairrig_usd import pipeline
from hairrig_usd.errors import HairRigError
from hairrig_usd.geometry.triangulate import cdt, has_triangle
from hairrig_usd.params import BeltParams, PillarParams, PreprocessParams
from hairrig_usd.stages.belts import find_belts
from hairrig_usd.stages.pillars import find_pillars, partition_loop
from hairrig_usd.stages.preprocess import preprocess
from hairrig_usd.types import HairMesh, Pillars


def _mesh(points, faces) -> HairMesh:
    counts = np.array([len(f) for f in faces], dtype=np.int64)
    idx = np.array([i for f in faces for i in f], dtype=np.int64)
    return HairMesh("/Hair/soup", np.asarray(points, dtype=float).reshape(-1, 3), counts, idx)


# test_hard_geometry's random soup (n_points=9, n_faces=22, seed=1506): node loops form, but no
# belt runs from one loop to another, which crashed the loop linking with an IndexError.
SOUP_1506 = (
    [
        [1.2111722154397344, -0.423518542806443, -0.4987434230218494],
        [-0.1645011672462923, -0.1523741154100046, 0.08492255957497398],
        [-2.054955459425794, 0.44951169115683676, 1.3076151466279808],
        [0.0821555587504666, -0.5173988935012243, -0.5497465231766501],
        [1.2738070132417227, 1.106025571970887, 1.1378243332671265],
        [0.9280189093143366, 1.966728802275456, 2.148848072728545],
        [1.247946967632229, 0.3228104682787927, 0.9066640834905829],
        [-1.4886031038531695, 0.21844117699174, -1.5137854551457284],
        [0.38784361155967695, 0.08442367412887289, -0.30380675780576083],
    ],
    [
        [0, 3, 7, 6, 4], [0, 2, 7], [2, 3, 7, 6], [4, 3, 5, 1, 6], [2, 6, 0, 1], [6, 7, 5, 2],
        [7, 2, 5, 0], [1, 2, 8], [1, 0, 5, 8, 2], [0, 2, 4], [3, 0, 7], [2, 3, 5],
        [8, 3, 8, 0, 2], [2, 2, 2], [1, 4, 0, 7, 3], [6, 5, 8, 1, 4, 7], [0, 7, 4, 1],
        [6, 5, 4, 1, 3, 8], [0, 6, 2, 5], [1, 7, 8, 2, 4, 5], [7, 2, 6], [0, 2, 6, 5, 1],
    ],
)  # fmt: skip

SOUPS = {"soup-1506": SOUP_1506}


def _assert_valid_pillars(p: Pillars, n_belts: int) -> None:
    assert p.belt_pillar.shape == (n_belts,)
    assert ((p.belt_pillar >= -1) & (p.belt_pillar < len(p.pillars))).all()
    for i, pil in enumerate(p.pillars):
        assert len(pil.belts) > 0
        assert (p.belt_pillar[list(pil.belts)] == i).all()
        assert pil.centers.shape == (len(pil.radii), 3)
        assert np.isfinite(pil.centers).all() and (pil.radii >= 0).all()


@pytest.mark.parametrize("name", sorted(SOUPS))
def test_soup_pillars_are_valid(name):
    pts, faces = SOUPS[name]
    mesh = _mesh(pts, faces)
    diag = float(np.linalg.norm(np.ptp(mesh.points, axis=0)))
    quads = preprocess(mesh, PreprocessParams(), diag)
    belts = find_belts(quads, BeltParams())
    pillars = find_pillars(quads, belts, PillarParams())
    _assert_valid_pillars(pillars, len(belts.belts))


@pytest.mark.parametrize("name", sorted(SOUPS))
def test_soup_rigs_or_raises_a_hair_rig_error(name):
    pts, faces = SOUPS[name]
    mesh = _mesh(pts, faces)
    try:
        rig = pipeline.run([mesh])
    except HairRigError:
        return
    w = rig.meshes[0].weights
    assert w.indices.shape[0] == mesh.n_points
    assert np.allclose(w.weights.sum(axis=1), 1.0, atol=1e-5)


# A node loop folded flat by its projection repeats points; Triangle segfaulted on this one
# (partition_loop fuzzing, seed 17): repeated points and crossing edges.
FOLDED_LOOP = np.array(
    [
        [0, -1], [-1, -2], [0, -1], [-1, 0], [0, -2], [1, -2],
        [2, 1], [0, 1], [0, 1], [0, 1], [1, -1], [-1, 0],
    ],
    dtype=np.float64,
)  # fmt: skip


@pytest.mark.parametrize("engine", ["triangle", "earclip"])
@pytest.mark.parametrize("scale", [1.0, 1e9])
def test_folded_loop_is_refused_not_fatal(engine, scale):
    if engine == "triangle" and not has_triangle():
        pytest.skip("triangle not installed")
    with pytest.raises(ValueError, match="repeated"):
        partition_loop(FOLDED_LOOP * scale, engine=engine)


@pytest.mark.parametrize("engine", ["triangle", "earclip"])
def test_cdt_refuses_repeated_points(engine):
    if engine == "triangle" and not has_triangle():
        pytest.skip("triangle not installed")
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [1, 0]], dtype=np.float64)
    seg = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])
    if engine == "earclip":  # one closed loop through the repeated point
        seg = np.array([[0, 1], [1, 2], [2, 4], [4, 3], [3, 0]])
    with pytest.raises(ValueError, match="repeated"):
        cdt(square, seg, engine=engine)
