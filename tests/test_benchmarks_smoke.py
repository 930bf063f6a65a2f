"""The benchmark instruments: metrics that can fail, posing that matches UsdSkel, quick runs."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # benchmarks/ is not an installed package
    sys.path.insert(0, str(ROOT))

from benchmarks import metrics, oracle, rigio  # noqa: E402
from hairrig_usd.testing.synth import KINDS, make_hair  # noqa: E402
from hairrig_usd.testing.usdstage import write_stage  # noqa: E402

ALL = tuple(k for k in KINDS if k != "cap")


@pytest.fixture(scope="module")
def dense(tmp_path_factory):
    """100 strands close together, with the honest oracle rig scored once.

    Bones of about 5 cm (not a joint per station): with joints at every station each vertex
    sits beside a joint of its own, and binding to the nearest joint could not go wrong.
    """
    tmp = tmp_path_factory.mktemp("dense")
    hair = make_hair(ALL, 100, seed=0)
    src = write_stage(tmp / "hair.usda", hair)
    layout = metrics.synth_layout(hair)

    def score(variant: str) -> dict:
        chains, w = oracle.oracle_rig(hair, variant, layout=layout, bone=0.05)
        out = rigio.write_rig(src, tmp / f"{variant}.usda", chains, w, hair.head_center)
        return metrics.score_synthetic(metrics.read_rig(out), hair, layout)["summary"]

    return score, score("honest")


def test_honest_oracle_scores_perfectly(dense):
    _, s = dense
    assert s["covered_share"] == 1.0 and s["chains_per_strand"] == 1.0
    assert s["chains_outside"] == 0
    assert s["root_first_share"] == 1.0
    assert s["leak_max"] == 0.0 and s["foreign_main_share"] == 0.0
    assert s["follow_mean"] == pytest.approx(1.0, abs=1e-6)
    assert s["unweighted"] == 0 and s["unbound"] == 0
    assert s["weight_sum_error_max"] < 1e-6
    assert s["axis_error_mean"] < 0.3  # joints on the axis; 5 cm bones cut the curves a little


def test_chains_on_the_skin_score_worse(dense):
    score, honest = dense
    s = score("skin")
    assert s["axis_error_mean"] > honest["axis_error_mean"] + 0.3


def test_reversed_chains_score_worse(dense):
    score, honest = dense
    s = score("reversed")
    assert s["root_first_share"] == 0.0 < honest["root_first_share"]
    assert s["covered_share"] < honest["covered_share"]


def test_nearest_joint_weights_leak(dense):
    score, honest = dense
    s = score("nearest")
    assert s["leak_max"] > 0.05 > honest["leak_max"]
    assert s["foreign_main_share"] > honest["foreign_main_share"]
    assert s["follow_mean"] < honest["follow_mean"]


def test_numpy_pose_matches_usdskel(tmp_path):
    hair = make_hair(ALL, 8, seed=2, scalp_cap=True)
    src = write_stage(tmp_path / "h.usda", hair, split=True)
    layout = metrics.synth_layout(hair, split=True)
    chains, w = oracle.oracle_rig(hair, layout=layout)
    out = rigio.write_rig(src, tmp_path / "rig.usda", chains, w, hair.head_center)
    reading = metrics.read_rig(out)
    assert len(reading.chains) == len(chains)
    s = metrics.score_synthetic(reading, hair, layout)["summary"]
    # chains that are the centre lines, one prim per strand, the cap on the hub
    assert s["axis_error_mean"] < 1e-9 and s["covered_share"] == 1.0 and s["leak_max"] == 0.0
    assert s["hub_main_share"] > 0.0
    for c in (0, 5):
        posed = metrics.posed_points_usd(out, reading, c, 40.0)
        pivot, axis = metrics.pose_of_chain(reading, c)
        moved = metrics.descendants(reading.parents, int(reading.chains[c][0]))
        rot = metrics.rotation(axis, 40.0)
        biggest = 0.0
        for m in reading.meshes:
            d = metrics.swing_displacements(m.points, m.indices, m.weights, moved, pivot, rot)
            assert np.allclose(posed[m.path], m.points + d, atol=1e-5)
            biggest = max(biggest, float(np.linalg.norm(d, axis=1).max()))
        assert biggest > 0.05  # the swing really moved something


def test_chains_from_parents_splits_branches():
    #   0 hub -> 1 -> 2 -> 3, 2 -> 4 (branch), 0 -> 5 -> 6
    parents = np.array([-1, 0, 1, 2, 2, 0, 5])
    chains = [c.tolist() for c in metrics.chains_from_parents(parents)]
    assert chains == [[1, 2, 3], [1, 2, 4], [5, 6]]


def test_project_and_sampling():
    poly = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0]])
    d, s = metrics.project(np.array([[0.5, 0.2, 0], [1.3, 0.5, 0], [-1, 0, 0]]), poly)
    assert np.allclose(d, [0.2, 0.3, 1.0]) and np.allclose(s, [0.5, 1.5, 0.0])
    pts = metrics.sample_polyline(poly, 0.1)
    assert len(pts) == 21 and np.allclose(pts[-1], poly[-1])


def test_authored_comparison_and_rignet():
    bones = {
        "hair_chains": [
            {
                "tree": {
                    "head": [0, 1, 0],
                    "children": [
                        {
                            "head": [0, 0.5, 0.1],
                            "children": [{"head": [0, 0, 0.2], "children": []}],
                        },
                        {"head": [0.3, 0.6, 0], "children": []},
                    ],
                }
            },
        ]
    }
    authored = metrics.authored_chains(bones)
    assert sorted(len(a) for a in authored) == [2, 3]
    mesh = np.array([[-0.5, 0, -0.5], [0.5, 1, 0.5]])  # unit box
    same = metrics.compare_chains(authored, authored, 1.0)
    assert same["recall_5"] == 1.0 and same["distance_mean"] == 0.0
    rev = metrics.compare_chains(authored, [a[::-1] for a in authored], 1.0)
    assert rev["recall_5"] == 0.0 and rev["recall_5_any_direction"] == 1.0
    assert metrics.rignet_distances(authored, authored, mesh)["cd_j2b"] == 0.0
    shift = [a + [0.01, 0, 0] for a in authored]
    cd = metrics.rignet_distances(authored, shift, mesh)
    assert cd["cd_j2j"] == pytest.approx(1.0, rel=1e-6)  # 0.01 in a unit box, x100
    far = metrics.compare_chains(authored, [a + [0.2, 0, 0] for a in authored], 1.0)
    assert far["recall_5"] == 0.0


def _run(module: str, *args: str) -> None:
    import importlib

    mod = importlib.import_module(f"benchmarks.{module}")
    assert mod.main(["--smoke", *args]) == 0


def test_quality_smoke(capsys):
    _run("quality", "--methods", "hairrig,oracle,skeletor-wavefront")
    out = capsys.readouterr().out
    assert "| mixed-small" in out
    data = json.loads((ROOT / "benchmarks" / "out" / "quality_smoke.json").read_text())
    by = {r["method"]: r for r in data["results"]}
    assert by["oracle"]["summary"]["covered_share"] == 1.0
    if "hairrig" in by:  # present when the rigger imports; then it must have run
        assert "summary" in by["hairrig"], by["hairrig"].get("error")


def test_speed_smoke(capsys):
    _run("speed", "--no-real")
    data = json.loads((ROOT / "benchmarks" / "out" / "speed_smoke.json").read_text())
    if "error" not in data:
        assert len(data["rows"]) == 2 and all(r["total"] > 0 for r in data["rows"])
        assert all(r["floor"] > 0 for r in data["rows"])
        assert data["real"] == []


@pytest.mark.real
def test_speed_smoke_real_hair(real_data, capsys):
    from benchmarks import real

    _run("speed", "--data", str(real_data))
    data = json.loads((ROOT / "benchmarks" / "out" / "speed_smoke.json").read_text())
    (model,) = real.models(real_data, real.SMOKE)
    (row,) = data["real"]
    assert row["model"] == model.name and "error" not in row
    faces = sum(1 for line in model.obj.read_text().splitlines() if line.startswith("f "))
    assert row["faces"] == faces and row["total"] > 0 and row["floor_weights"] > 0
    assert row["us_per_face"] == pytest.approx(1e6 * row["total"] / faces)
    assert "real hair" in capsys.readouterr().out


@pytest.mark.real
def test_real_smoke(real_data, capsys):
    from benchmarks import real

    _run("real", "--data", str(real_data))
    data = json.loads((ROOT / "benchmarks" / "out" / "real_smoke.json").read_text())
    (model,) = real.models(real_data, real.SMOKE)
    authored = len(metrics.authored_chains(model.bones))
    rows = [r for r in data["results"] if "skipped" not in r]
    assert rows and all(r["model"] == model.name and r["authored"] == authored for r in rows)
    assert all("error" not in r and 0.0 <= r["recall_5"] <= 1.0 for r in rows)


@pytest.mark.blender
def test_peers_smoke(capsys):
    from benchmarks import peers

    if peers.blender_available():
        pytest.skip("bpy not importable")
    _run("peers")
    data = json.loads((ROOT / "benchmarks" / "out" / "peers_smoke.json").read_text())
    assert any(r[1] == "blender bone heat" and r[2] != "" for r in data["rows"])


def test_rig_writer_survives_degenerate_chains(tmp_path):
    hair = make_hair(("ribbon",), 2, seed=3)
    src = write_stage(tmp_path / "h.usda", hair)
    c = hair.strands[0].centerline
    chains = [np.stack([c[0], c[0], c[5], c[5]]), c[:1].repeat(2, axis=0)]  # repeated joints
    weights = {"/Hair/hair": rigio.rigid_weights(len(hair.points), 1)}
    out = rigio.write_rig(src, tmp_path / "rig.usda", chains, weights, hair.head_center)
    reading = metrics.read_rig(out)
    assert np.allclose(reading.chain_points(0), chains[0])
    assert np.allclose(np.linalg.det(reading.bind[:, :3, :3]), 1.0)


@pytest.fixture(scope="module")
def locks_head(tmp_path_factory):
    """A fused character head (cap with bangs, twin tails with their band, an ahoge) and a
    function writing and scoring a rig of given chains with the oracle's per-lock weights."""
    from hairrig_usd.testing import realistic
    from hairrig_usd.testing.usdstage import write_realistic_stage

    tmp = tmp_path_factory.mktemp("locks")
    hair = realistic.make_head("twintail_girl", 3, space="zup_cm")
    src = write_realistic_stage(tmp / "head.usda", hair)
    layout = metrics.locks_layout(hair)

    def score(name: str, edit=None) -> dict:
        chains, w = oracle.oracle_locks(hair, layout)
        if edit is not None:
            chains, w = edit(chains, w)
        out = rigio.write_rig(src, tmp / f"{name}.usda", chains, w, hair.head_center)
        return metrics.score_locks(metrics.read_rig(out), hair, layout)

    return hair, score


def test_lock_oracle_scores_perfectly(locks_head):
    _hair, score = locks_head
    s = score("honest")
    table = metrics.lock_kind_table(s["locks"], s["truth"], s["chains"])
    for kind in ("bang", "side_lock", "twin_tail", "ahoge"):
        row = table[kind]
        assert row["chains_per_lock"] == 1.0 and row["locks_without_chain"] == 0, kind
        assert row["recall_2_5"] == 1.0 and row["root_first_share"] == 1.0, kind
        assert row["leak_max"] == 0.0, kind
    assert table["cap"]["chains_on"] == 0 and table["tail_patch"]["chains_on"] == 0
    assert table["outside"]["chains"] == 0


def test_lock_metrics_catch_reversed_split_and_shifted_chains(locks_head):
    hair, score = locks_head
    honest = score("honest2")["summary"]
    rev = score("reversed", lambda c, w: ([x[::-1].copy() for x in c], w))["summary"]
    assert rev["root_first_share"] == 0.0 and rev["recall_5"] == 0.0
    assert rev["recall_5_any_direction"] == 1.0

    def halves(chains, w):  # every chain cut in two at its middle joint: fragments
        out = []
        for c in chains:
            out += [c[:3].copy(), c[2:].copy()]
        return out, w

    # the weights index the old joint layout: bind everything to the hub instead
    def halves_rigid(chains, w):
        out, _ = halves(chains, w)
        return out, {p: rigio.rigid_weights(len(i), 0) for p, (i, _) in w.items()}

    frag = score("halves", halves_rigid)["summary"]
    assert frag["chains_per_lock"] == 2.0 > honest["chains_per_lock"]
    assert frag["recall_5"] < honest["recall_5"]
    far = 0.04 * hair.diag
    shifted = score("shifted", lambda c, w: ([x + [far, 0, 0] for x in c], w))["summary"]
    assert shifted["recall_2_5"] < 0.5 < honest["recall_2_5"]
    assert shifted["axis_error_mean"] > honest["axis_error_mean"]


def test_lock_metrics_give_chains_to_cards_with_no_vertex_inside(tmp_path):
    # low-poly fused cards are two columns wide: their middles are as near a neighbour's
    # border vertices as their own, so a chain's lock is the lock of its nearest face
    from hairrig_usd.testing import realistic
    from hairrig_usd.testing.usdstage import write_realistic_stage

    hair = realistic.make_head("fused_cards", 4, space="part", defects=realistic.LOW_POLY)
    layout = metrics.locks_layout(hair)
    chains, w = oracle.oracle_locks(hair, layout)
    src = write_realistic_stage(tmp_path / "head.usda", hair)
    out = rigio.write_rig(src, tmp_path / "oracle.usda", chains, w, hair.head_center)
    s = metrics.score_locks(metrics.read_rig(out), hair, layout)
    table = metrics.lock_kind_table(s["locks"], s["truth"], s["chains"])
    row = table["fused_card"]
    assert row["locks"] >= 5 and row["chains_per_lock"] == 1.0
    assert row["locks_without_chain"] == 0 and table["outside"]["chains"] == 0


@pytest.mark.xfail(
    strict=True,
    reason="known: a low-poly twin tails' band, two quads tall, hugs the scalp on one side of "
    "its root region only (the other side's cross-sections have 2 of 4 segments within 1.05 x "
    "the scalp's radius, the next at 1.052-1.058, and a band needs more than half), so one "
    "tail's lock takes half the band and turning its chain moves the band. Seeds 0-8 leak over "
    "1% on 6 of 9 heads: this one and part of seed 3 by the share above; seeds 3, 5, 6 and 8 "
    "by the band's last row, lifting off the scalp (1.2-1.4 x its radius) to the tie past "
    "where the band stops hugging, which no share of a cross-section reaches; seed 1 finds "
    "no band (its tails part 4 slabs from the root region, not 3 at most)",
)
def test_low_poly_twin_tails_leave_their_band_still(tmp_path):
    from hairrig_usd.cli import main as usdrig
    from hairrig_usd.testing import realistic
    from hairrig_usd.testing.usdstage import write_realistic_stage

    hair = realistic.make_head("twin_tails", 4, space="part", defects=realistic.LOW_POLY)
    src = write_realistic_stage(tmp_path / "tails.usda", hair)
    out = tmp_path / "tails.hairrig.usda"
    assert usdrig([str(src), "--all", "-o", str(out)]) == 0
    s = metrics.score_locks(metrics.read_rig(out), hair, metrics.locks_layout(hair))
    tails = [c for c in s["chains"] if c["kind"] == "twin_tail"]
    assert len(tails) == 2
    assert max(c["leak"] for c in tails) <= 0.01


def test_lock_metrics_see_leaks(locks_head):
    _hair, score = locks_head

    def one_bone_for_all(chains, w):  # every vertex on the first chain's first bone
        return chains, {p: rigio.rigid_weights(len(i), 1) for p, (i, _) in w.items()}

    s = score("leaky", one_bone_for_all)
    assert s["summary"]["leak_max"] > 0.1 and s["summary"]["leak_over_1pct"] > 0.0


def test_realistic_smoke(capsys):
    from benchmarks import realistic

    rc = realistic.main(["--smoke"])
    out = capsys.readouterr().out
    assert "| open_tube" in out and "per lock kind" in out
    data = json.loads((ROOT / "benchmarks" / "out" / "realistic_smoke.json").read_text())
    assert data["status"] == rc
    by = {(r["case"], r["method"]): r for r in data["results"]}
    for case in ("open_tube/vrm", "tails_only/zup_cm/obj"):
        assert "summary" in by[(case, "oracle")], by[(case, "oracle")].get("error")
        assert by[(case, "oracle")]["summary"]["recall_2_5"] == 1.0
    assert data["tables"]["oracle"]["failing"] == []
    if "hairrig" in data["tables"]:  # present when the rigger imports; then it must have run
        assert all("summary" in by[(c, "hairrig")] for c, _ in by)
        assert rc == (1 if data["tables"]["hairrig"]["failing"] else 0)
    else:
        assert rc == 0


@pytest.mark.real
def test_real_invariance_smoke(real_data, capsys):
    from benchmarks import real, real_invariance

    argv = ["--data", str(real_data), "--only", *real.SMOKE, "--no-realistic"]
    assert real_invariance.main(argv) == 0
    data = json.loads((ROOT / "benchmarks" / "out" / "real_invariance.json").read_text())
    rows = data["variants"]
    assert set(rows) == set(real_invariance.VARIANTS)
    for name in ("as read", "renumbered", "triangles", "centimetres"):
        assert [r["same"] for r in rows[name]] == [True]
    assert "same rig" in capsys.readouterr().out
