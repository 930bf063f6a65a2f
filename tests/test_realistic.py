"""The realistic hair generator: seeded, its truth consistent, its files readable by the project."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from hairrig_usd.testing import realistic as R

ALL_STYLES = R.STYLES


def _welded_components(points: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Component label per face after welding coincident vertices."""
    _, weld = np.unique(np.round(points, 9), axis=0, return_inverse=True)
    t = weld.reshape(-1)[tris]
    n = int(weld.max()) + 1
    e = np.r_[t[:, [0, 1]], t[:, [1, 2]]]
    g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    _, lab = connected_components(g, directed=False)
    return lab[t[:, 0]]


@pytest.fixture(scope="module")
def heads():
    """Every style in every space, with export damage; a few with heavy damage."""
    out = {}
    for i, style in enumerate(ALL_STYLES):
        space = tuple(R.SPACES)[i % len(R.SPACES)]
        out[style] = R.make_head(style, seed=i, space=space)
    out["bob/heavy"] = R.make_head("bob", 3, space="mmd", defects=R.HEAVY)
    out["twintail_girl/heavy"] = R.make_head("twintail_girl", 4, defects=R.HEAVY)
    return out


def test_same_seed_same_head_other_seed_other_head():
    a = R.make_head("twintail_girl", 5, space="zup_cm")
    b = R.make_head("twintail_girl", 5, space="zup_cm")
    assert np.array_equal(a.points, b.points) and np.array_equal(a.face_indices, b.face_indices)
    assert np.array_equal(a.st, b.st)
    assert [lk.vertices for lk in a.locks] == [lk.vertices for lk in b.locks]
    for la, lb in zip(a.locks, b.locks):
        assert all(np.array_equal(x, y) for x, y in zip(la.chains, lb.chains))
    c = R.make_head("twintail_girl", 6, space="zup_cm")
    assert len(c.points) != len(a.points) or not np.allclose(c.points, a.points)


def test_every_style_has_the_kinds_it_promises(heads):
    kinds = {s: {lk.kind for lk in h.locks} for s, h in heads.items()}
    for k in R.SHAPE_KINDS:
        assert kinds[k] == {k, "cap"}
    assert kinds["cap_bangs"] == {"cap", "bang", "side_lock"}
    assert kinds["twin_tails"] == {"cap", "twin_tail", "tail_patch"}
    assert kinds["ahoge"] == {"cap", "ahoge"}
    assert kinds["cape"] == {"cap", "cape"}
    assert kinds["clean"] == set(R.CLEAN_KINDS)
    assert {"bang", "side_lock", "twin_tail", "tail_patch", "ahoge"} <= kinds["twintail_girl"]
    assert kinds["tails_only"] <= {"twin_tail", "open_tube", "layered"}
    assert kinds["fused_cards"] == {"cap", "fused_card"}
    for h in heads.values():
        assert h.triangles().shape == (h.n_faces, 3) and np.all(h.face_counts == 3)
        for lk in h.locks:
            assert lk.rigged == (lk.kind in R.RIGGED_KINDS)
            assert (len(lk.chains) > 0) == lk.rigged


def test_every_face_and_vertex_owned_by_exactly_one_lock(heads):
    for name, h in heads.items():
        for ranges, total in (
            ([lk.faces for lk in h.locks], h.n_faces),
            ([lk.vertices for lk in h.locks], len(h.points)),
        ):
            cover = np.zeros(total, int)
            for lo, hi in ranges:
                cover[lo:hi] += 1
            assert np.all(cover == 1), name
        assert np.all(h.face_lock() >= 0) and np.all(h.vertex_lock() >= 0)
        # a lock's faces use its own vertices (a cap may share its rim with bangs of its island)
        vl, fl = h.vertex_lock(), h.face_lock()
        tri = h.triangles()
        for i, lk in enumerate(h.locks):
            own = vl[tri[fl == i]] == i
            assert own.mean() > (0.9 if lk.kind == "cap" else 0.999), (name, lk.name)
        # every vertex is used by a face, and a prim's faces stay in its vertex range
        assert np.array_equal(np.unique(tri), np.arange(len(h.points))), name
        for p in h.prims:
            t = tri[p.faces[0] : p.faces[1]]
            assert t.min() >= p.vertices[0] and t.max() < p.vertices[1], (name, p.name)


def test_centre_lines_inside_their_locks(heads):
    for name, h in heads.items():
        vl = h.vertex_lock()
        tree_all = cKDTree(h.points)
        for i, lk in enumerate(h.locks):
            if not lk.rigged:
                continue
            own = cKDTree(h.points[vl == i])
            for c in lk.chains:
                assert len(c) >= 4 and lk.length > 4 * lk.radius, (name, lk.name)
                d, _ = own.query(c)
                assert d.max() < 1.3 * lk.radius, (name, lk.name, d.max() / lk.radius)
                # the nearest hair is mostly the lock's own (a wide band of a cape curves round
                # the head: its centroid line sags toward the cap under it)
                _, k = tree_all.query(c)
                assert lk.kind == "cape" or np.mean(vl[k] == i) > 0.8, (name, lk.name)


def test_roots_are_at_the_scalp_end(heads):
    for name, h in heads.items():
        up = h.up
        for lk in h.rigged_locks:
            for c in lk.chains:
                rise = float((c[-1] - c[0]) @ up)
                if lk.kind == "ahoge":  # grows up: the root is lower than the tip
                    assert rise > 0.1 * lk.length, name
                elif lk.kind in ("bang", "side_lock", "cape", "twin_tail", "fingers"):
                    assert rise < 0, (name, lk.name)


def test_uv_islands_per_lock_with_growth_along_v(heads):
    for name, h in heads.items():
        if h.st is None:
            continue
        fl = np.repeat(h.face_lock(), 3)
        fi = np.repeat(h.face_island, 3)
        assert np.all((h.st >= 0) & (h.st <= 1)), name
        boxes, owner = [], []
        for isl in np.unique(fi):
            uv = h.st[fi == isl]
            boxes.append((uv.min(axis=0), uv.max(axis=0)))
            locks = np.unique(fl[fi == isl])
            kinds = {h.locks[k].kind for k in locks}
            # one lock an island, except bangs unwrapped with their cap
            assert len(locks) == 1 or kinds <= {"cap", "bang", "side_lock"}, (name, kinds)
            owner.append(locks[0])
        for i in range(len(boxes)):  # islands do not overlap
            for j in range(i + 1, len(boxes)):
                (a0, a1), (b0, b1) = boxes[i], boxes[j]
                assert np.any(np.minimum(a1, b1) - np.maximum(a0, b0) <= 1e-9), name
        # v follows the growth: along a one-island lock, v is monotone with the arc length
        tri = h.triangles().reshape(-1)
        for i, lk in enumerate(h.locks):
            if not lk.rigged or len(lk.islands) != 1 or len(lk.chains) != 1:
                continue
            sel = fl == i
            p = h.points[tri[sel]]
            c = lk.chains[0]
            k = cKDTree(c).query(p)[1]
            r = np.corrcoef(k, h.st[sel, 1])[0, 1]
            assert abs(r) > 0.9, (name, lk.name, r)
            u_span = np.ptp(h.st[sel, 0])
            assert u_span > 0, (name, lk.name)


def test_fingers_share_their_root_and_end_apart(heads):
    seen = 0
    for h in (heads["fingers"], heads["bob"], heads["bob/heavy"]):
        for lk in h.locks:
            if lk.kind != "fingers":
                continue
            seen += 1
            assert 2 <= len(lk.chains) <= 4
            roots = np.array([c[0] for c in lk.chains])
            tips = np.array([c[-1] for c in lk.chains])
            assert np.ptp(roots, axis=0).max() < 1e-9
            d = np.linalg.norm(tips[:, None] - tips[None], axis=-1)
            assert d[~np.eye(len(tips), dtype=bool)].min() > lk.radius / len(tips)  # a finger apart
    assert seen >= 8


def test_cape_gets_evenly_spaced_chains_as_usdrig_spaces_a_wide_sheet(heads):
    from hairrig_usd.stages.strands import sheet_chain_count

    (cape,) = [lk for lk in heads["cape"].locks if lk.kind == "cape"]
    width = 2 * cape.radius * len(cape.chains)
    assert len(cape.chains) == sheet_chain_count(width, cape.length, 0.5, 8) >= 2
    roots = np.array([c[0] for c in cape.chains])
    gaps = np.linalg.norm(np.diff(roots, axis=0), axis=1)
    assert gaps.max() < 1.5 * gaps.min()


def test_fused_pieces_are_one_surface_after_welding(heads):
    h = heads["twintail_girl"]
    comp = _welded_components(h.points, h.triangles())
    fl = h.face_lock()
    kinds = np.array([lk.kind for lk in h.locks])
    for group in (("twin_tail", "tail_patch"), ("cap", "bang", "side_lock")):
        faces = np.isin(kinds[fl], group)
        assert len(np.unique(comp[faces])) == 1, group
    # ...but split at the UV seams when nothing is welded: more vertices than positions
    assert len(np.unique(np.round(h.points, 9), axis=0)) < len(h.points)


def test_fused_cards_are_one_surface_of_islands_side_by_side(heads):
    """Cards sharing the edges between them: a weld makes each curtain one surface, but every
    card is its own UV island, and their truth lines lie a card's width apart."""
    h = heads["fused_cards"]
    comp = _welded_components(h.points, h.triangles())
    fl = h.face_lock()
    cards = [k for k, lk in enumerate(h.locks) if lk.kind == "fused_card"]
    assert 6 <= len(cards) <= 8
    curtains = {int(np.unique(comp[fl == k])[0]) for k in cards}
    assert len(curtains) == 2  # two curtains of three or four cards
    for k in cards:
        lk = h.locks[k]
        assert len(lk.islands) == 1 and set(h.face_island[fl == k]) == set(lk.islands)
    for a, b in zip(cards[:-1], cards[1:]):
        ca, cb = h.locks[a].chains[0], h.locks[b].chains[0]
        if np.unique(comp[fl == a])[0] == np.unique(comp[fl == b])[0]:  # neighbours
            apart = np.linalg.norm(ca[0] - cb[0])
            assert 1.5 * h.locks[a].radius < apart < 2.5 * h.locks[a].radius


def test_tails_only_cut_leaves_the_head_out():
    for seed in range(4):
        h = R.make_head("tails_only", seed, space="vrm")
        assert not h.head_inside
        assert all(lk.rigged for lk in h.locks)
        assert not {lk.kind for lk in h.locks} & {"cap", "bang", "tail_patch"}
        d = np.linalg.norm(h.points - h.head_center, axis=1)
        assert d.min() > h.head_radius  # no hair inside (or over) the head
        assert R.make_head("twin_tails", seed).head_inside


def test_spaces_place_and_scale_the_head():
    for space, (up_axis, mpu, pos, _) in R.SPACES.items():
        h = R.make_head("cap_bangs", 1, space=space, tilt_deg=0.0)
        assert h.up_axis == up_axis and h.meters_per_unit == mpu
        assert np.allclose(h.head_center, pos)
        assert h.head_radius == pytest.approx(R.HEAD_RADIUS / mpu)
        axis = 2 if up_axis == "Z" else 1
        assert h.up[axis] == pytest.approx(1.0)
        # the cap is over the head: its highest point is along +up from the centre
        top = h.points[np.argmax(h.points @ h.up)]
        assert (top - h.head_center) @ h.up == pytest.approx(h.head_radius, rel=0.15)
    tilted = R.make_head("cap_bangs", 1, tilt_deg=8.0)
    assert np.allclose(tilted.up, [0.0, 1.0, 0.0])  # a tilted head: up stays the space's up


def test_defects_do_what_they_say():
    clean = R.make_head("open_tube", 2, defects=R.CLEAN)
    rough = R.make_head("open_tube", 2, defects=R.EXPORT)
    heavy = R.make_head("open_tube", 2, defects=replace(R.EXPORT, double_sided=1.0))

    def valence_spread(h):
        _, weld = np.unique(np.round(h.points, 9), axis=0, return_inverse=True)
        val = np.bincount(weld.reshape(-1)[h.triangles()].ravel())
        return float(np.std(val[val > 0]))

    assert valence_spread(rough) > valence_spread(clean)  # irregular triangles
    assert len(np.unique(np.round(clean.points, 9), axis=0)) == len(clean.points)  # no seams
    assert len(np.unique(np.round(rough.points, 9), axis=0)) < len(rough.points)
    # every rigged lock doubled: each face has a reversed twin on coincident copies
    tube = next(lk for lk in heavy.locks if lk.rigged)
    t = heavy.triangles()[tube.faces[0] : tube.faces[1]]
    _, weld = np.unique(np.round(heavy.points, 9), axis=0, return_inverse=True)
    keys = np.sort(weld.reshape(-1)[t], axis=1)
    _, counts = np.unique(keys, axis=0, return_counts=True)
    assert np.mean(counts == 2) > 0.95
    assert R.make_head("open_tube", 2, defects=replace(R.EXPORT, uv="none")).st is None
    planar = R.make_head("open_tube", 2, defects=replace(R.EXPORT, uv="planar"))
    assert planar.st.shape == (3 * planar.n_faces, 2)
    with pytest.raises(ValueError, match="uv mode"):
        R.make_head("open_tube", 2, defects=replace(R.EXPORT, uv="bogus"))
    with pytest.raises(ValueError, match="unknown style"):
        R.make_head("bogus")


def _median_edge_share(h) -> float:
    t = h.triangles()
    e = np.linalg.norm(h.points[t] - h.points[np.roll(t, -1, axis=1)], axis=2)
    return float(np.median(e)) / float(h.diag)


@pytest.mark.parametrize("style", ["cap_bangs", "open_tube", "twintail_girl", "fused_cards"])
def test_low_poly_heads_are_as_coarse_as_a_parts_kit(style):
    # the PMCA parts and Godette: 180-260 triangles, median edge 0.08-0.095 of the diagonal
    low = R.make_head(style, 4, space="part", defects=R.LOW_POLY)
    full = R.make_head(style, 4, space="part", defects=R.EXPORT)
    assert 60 <= low.n_faces <= 600 and low.n_faces < 0.4 * full.n_faces
    assert 0.04 <= _median_edge_share(low) <= 0.13
    assert _median_edge_share(low) > 2.0 * _median_edge_share(full)
    kinds = {lk.kind for lk in full.locks}
    assert {lk.kind for lk in low.locks} == kinds  # a coarse hairline still holds its bangs
    # every lock still has faces, and a cap's hairline has room for 2+ columns a bang
    assert all(lk.faces[1] > lk.faces[0] for lk in low.locks)


def test_written_stage_reads_back_with_the_same_counts(tmp_path, heads):
    from pxr import Usd, UsdGeom

    from hairrig_usd.testing.usdstage import write_realistic_stage
    from hairrig_usd.usd.read import Selection, open_stage, read_hair

    for name in ("twintail_girl", "long_hair", "clean"):
        h = heads[name]
        path = write_realistic_stage(tmp_path / f"{name}.usda", h)
        stage = open_stage(path)
        got = {
            p.path: p.mesh
            for p in read_hair(stage, Selection(all_meshes=True), Usd.TimeCode.Default(), str(path))
        }
        assert sorted(got) == sorted(f"/Hair/{p.name}" for p in h.prims)
        for p in h.prims:
            m = got[f"/Hair/{p.name}"]
            v0, v1 = p.vertices
            assert m.n_points == v1 - v0 and m.n_faces == p.faces[1] - p.faces[0]
            assert np.allclose(m.points, h.points[v0:v1], atol=1e-5 * h.diag)
            pv = UsdGeom.PrimvarsAPI(stage.GetPrimAtPath(f"/Hair/{p.name}")).GetPrimvar("st")
            assert pv.GetInterpolation() == UsdGeom.Tokens.faceVarying
            st = np.asarray(pv.ComputeFlattened())
            assert np.allclose(st, h.st[3 * p.faces[0] : 3 * p.faces[1]], atol=1e-6)
        assert UsdGeom.GetStageUpAxis(stage) == h.up_axis
        assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(h.meters_per_unit)


def test_written_obj_reads_back_through_the_adapter(tmp_path, heads):
    import hairrig_adapters
    from pxr import Usd, UsdGeom

    from hairrig_usd.usd.read import Selection, read_hair

    for name in ("twintail_girl", "bob/heavy", "tails_only"):
        h = heads[name]
        obj = R.write_obj(tmp_path / f"{name.replace('/', '_')}.obj", h)
        stage = hairrig_adapters.load(
            obj, hairrig_adapters.AdapterOptions(h.up_axis, h.meters_per_unit)
        )
        prims = read_hair(stage, Selection(all_meshes=True), Usd.TimeCode.Default(), obj)
        by_name = {p.path.rsplit("/", 1)[-1]: p for p in prims}
        assert sorted(by_name) == sorted(p.name for p in h.prims)
        for p in h.prims:
            m = by_name[p.name].mesh
            v0, v1 = p.vertices
            assert m.n_points == v1 - v0 and m.n_faces == p.faces[1] - p.faces[0]
            assert np.allclose(m.points, h.points[v0:v1], atol=1e-6 * h.diag)
            tri = h.triangles()[p.faces[0] : p.faces[1]] - v0
            assert np.array_equal(np.asarray(m.face_indices).reshape(-1, 3), tri)
            st = UsdGeom.PrimvarsAPI(stage.GetPrimAtPath(by_name[p.name].path)).GetPrimvar("st")
            if h.st is None:
                assert not st
            else:
                flat = np.asarray(st.ComputeFlattened())
                assert np.allclose(flat, h.st[3 * p.faces[0] : 3 * p.faces[1]], atol=1e-6)
        assert UsdGeom.GetStageUpAxis(stage) == h.up_axis
