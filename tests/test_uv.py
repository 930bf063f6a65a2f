"""UV layouts as evidence: islands from per-corner UVs, reading ``st``, and the lock phase
parting cards side by side that a weld fused (each its own island, growing along v)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from hairrig_usd.geometry.uv import corner_uvs, face_islands, face_mean_uv
from hairrig_usd.params import ChainParams, PreprocessParams, RigParams
from hairrig_usd.pipeline import run
from hairrig_usd.stages.preprocess import preprocess
from hairrig_usd.testing import realistic as R
from hairrig_usd.testing.meshgen import grid_strip
from hairrig_usd.types import HairMesh

# ----------------------------------------------------------------------------- islands


def test_faces_sharing_an_edge_with_the_same_uvs_are_one_island():
    # two triangles on edge 1-2, then the same with the second's uv at corner 2 moved (a seam)
    counts = np.array([3, 3])
    corners = np.array([0, 1, 2, 2, 1, 3])
    uv = np.array([[0, 0], [1, 0], [0, 1], [0, 1], [1, 0], [1, 1]], float)
    assert face_islands(counts, corners, uv).tolist() == [0, 0]
    cut = uv.copy()
    cut[3] = [5, 5]
    assert face_islands(counts, corners, cut).tolist() == [0, 1]
    # sharing one corner only (same vertex and uv) is no edge: two islands
    assert face_islands(counts, np.array([0, 1, 2, 2, 3, 4]), uv).tolist() == [0, 1]


def test_islands_numbered_by_first_face_and_mean_uv_per_face():
    counts = np.array([3, 4, 3])
    corners = np.array([10, 11, 12, 0, 1, 2, 3, 12, 11, 13])
    uv = np.array(
        [[0, 0], [1, 0], [0, 1], [5, 5], [6, 5], [6, 6], [5, 6], [0, 1], [1, 0], [1, 1]], float
    )
    assert face_islands(counts, corners, uv).tolist() == [0, 1, 0]
    assert np.allclose(face_mean_uv(counts, uv)[1], [5.5, 5.5])


def test_unusable_uvs_are_none():
    assert corner_uvs(None, 3) is None
    assert corner_uvs(np.zeros((2, 2)), 3) is None
    assert corner_uvs(np.array([[0, 0], [np.nan, 0], [1, 1]]), 3) is None
    assert corner_uvs(np.zeros((3, 2)), 3).shape == (3, 2)


# ----------------------------------------------------------------------------- reading st


def test_read_mesh_reads_st_per_corner(tmp_path):
    from pxr import Sdf, Usd, UsdGeom, Vt

    from hairrig_usd.usd.read import read_mesh

    stage = Usd.Stage.CreateNew(str(tmp_path / "a.usda"))
    m = UsdGeom.Mesh.Define(stage, "/Hair")
    m.GetPointsAttr().Set([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)])
    m.GetFaceVertexCountsAttr().Set([3, 3])
    m.GetFaceVertexIndicesAttr().Set([0, 1, 2, 0, 2, 3])
    pv = UsdGeom.PrimvarsAPI(m).CreatePrimvar(
        "st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying
    )
    pv.Set(Vt.Vec2fArray([(0, 0), (1, 0), (1, 1), (0, 1)]))
    pv.SetIndices(Vt.IntArray([0, 1, 2, 0, 2, 3]))
    t = Usd.TimeCode.Default()
    uv = read_mesh(m.GetPrim(), t, "a").mesh.uv
    assert uv.shape == (6, 2) and np.allclose(uv[5], [0, 1])
    pv.SetInterpolation(UsdGeom.Tokens.vertex)
    pv.BlockIndices()
    assert np.allclose(read_mesh(m.GetPrim(), t, "a").mesh.uv[5], [0, 1])
    pv.SetInterpolation(UsdGeom.Tokens.uniform)  # one per face: no corner to read
    assert read_mesh(m.GetPrim(), t, "a").mesh.uv is None


# ----------------------------------------------------------------------------- seams


def _card(island_of, v_of=None, split: bool = True, n_across: int = 4, n_along: int = 20):
    """A card (width 1, length 10) of quads as a HairMesh, each quad's island from
    ``island_of(centres)`` and v from ``v_of`` (default its height), u its x plus 10 x its
    island. ``split``: vertices split where the UVs jump, as exports do (else one vertex
    with two UVs, as an OBJ's shared ``v`` with two ``vt``)."""
    pts, quads = grid_strip(n_across, n_along, width=1.0, length=10.0)
    c = pts[quads].mean(axis=1)
    isl = np.asarray(island_of(c), np.int64)
    corner = quads.reshape(-1)
    v = (-pts[corner, 1] if v_of is None else v_of(pts[corner])).astype(float)
    uv = np.c_[pts[corner, 0] + 10.0 * np.repeat(isl, 4), v]
    if split:  # one vertex per (vertex, island)
        _, corner = np.unique(np.c_[corner, np.repeat(isl, 4)], axis=0, return_inverse=True)
        corner = corner.reshape(-1)
        p = np.zeros((corner.max() + 1, 3))
        p[corner] = pts[quads.reshape(-1)]
        pts = p
    return HairMesh("card", pts, np.full(len(quads), 4), corner, uv=uv)


def _pieces(mesh: HairMesh, **kw) -> int:
    qm = preprocess(mesh, PreprocessParams(**kw))
    q = qm.quads
    e = np.c_[q[:, 0], q[:, 1], q[:, 1], q[:, 2], q[:, 2], q[:, 3]].reshape(-1, 2)
    g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(len(qm.points),) * 2)
    used = np.unique(q)
    lab = connected_components(g, directed=False)[1]
    return len(np.unique(lab[used]))


def test_cards_side_by_side_stay_apart_at_their_seam():
    # two islands side by side, the seam along the growth (v): the weld leaves them two
    mesh = _card(lambda c: (c[:, 0] > 0).astype(int))
    assert _pieces(mesh) == 2
    assert _pieces(mesh, uv_seams=False) == 1
    assert _pieces(replace(mesh, uv=None)) == 1
    qm = preprocess(mesh)
    assert len(qm.points) == mesh.n_points  # the seam's two columns stay two
    # one vertex with two UVs cannot go two ways: it stays welded
    assert _pieces(_card(lambda c: (c[:, 0] > 0).astype(int), split=False)) == 1


@pytest.mark.parametrize(
    "island_of, v_of",
    [
        (lambda c: np.zeros(len(c)), None),  # one island (a lock, or bangs sharing the cap's)
        (lambda c: (c[:, 1] < -5).astype(int), None),  # root and tip islands: a seam across
        (lambda c: np.arange(len(c)), None),  # an island per face: none as long as a lock
        # side by side, but v runs across: the seam does not follow the growth
        (lambda c: (c[:, 0] > 0).astype(int), lambda p: p[:, 0]),
    ],
)
def test_seams_that_are_not_cards_side_by_side_part_nothing(island_of, v_of):
    assert _pieces(_card(island_of, v_of)) == 1


def test_islands_over_each_other_stay_one():
    """The outer and inner island of one lock (a double-sided card) are welded at its rim:
    their centroids lie together, so they stay one piece."""
    pts, quads = grid_strip(2, 20, width=1.0, length=10.0)
    n = len(pts)
    back = quads[:, ::-1] + n  # the same card again, reversed, on its own vertices
    shift = np.r_[pts, pts + [0, 0, 0.01]]
    both = np.r_[quads, back]
    isl = np.repeat([0, 1], len(quads))
    corner = both.reshape(-1)
    uv = np.c_[shift[corner, 0] + 10.0 * np.repeat(isl, 4), -shift[corner, 1]]
    # welded at its rim: the two sides' edge vertices are one
    rim = np.abs(pts[:, 0]) > 0.49
    shift[n:][rim] = pts[rim]
    mesh = HairMesh("shell", shift, np.full(len(both), 4), corner, uv=uv)
    assert _pieces(mesh) == 1


def test_fused_cards_get_a_chain_each_only_with_uvs():
    """The realistic head of cards fused along their length: one lock per card where each is
    its own island; without UVs (or with the seams welded) they stay one piece and get few."""
    hair = R.make_head("fused_cards", 0)
    cards = [lk for lk in hair.rigged_locks if lk.kind == "fused_card"]
    params = RigParams(chains=ChainParams(up=tuple(hair.up)))

    def locks(meshes, p=params) -> int:
        got = run(meshes, p)
        return len(next(m for m in got.meshes if m.mesh.name.endswith("cards")).locks.locks)

    assert locks(hair.meshes()) == len(cards)
    assert locks([replace(m, uv=None) for m in hair.meshes()]) < 4
    welded = replace(params, preprocess=PreprocessParams(uv_seams=False))
    assert locks(hair.meshes(), welded) < 4


def test_usdrig_reads_st_and_no_uv_seams_welds_them(tmp_path):
    """As a user runs it: ``usdrig`` on a stage whose ``primvars:st`` lays each fused card out
    as its own island gives a chain a card; ``--no-uv-seams`` welds the seams, fewer chains."""
    import json

    from hairrig_usd.cli import main
    from hairrig_usd.testing.usdstage import write_realistic_stage

    hair = R.make_head("fused_cards", 0)
    src = write_realistic_stage(tmp_path / "fused.usda", hair)
    cards = sum(lk.kind == "fused_card" for lk in hair.rigged_locks)

    def chains(*extra: str) -> int:
        report = tmp_path / "r.json"
        assert main([str(src), "--all", "-q", "--dry-run", "--report", str(report), *extra]) == 0
        return json.loads(report.read_text())["chains"]

    seamed, welded = chains(), chains("--no-uv-seams")
    assert seamed - welded >= cards - 4 > 0
