"""Every option is checked before anything is read or written, and none is quietly dropped.

Negative numbers reach the option that takes them; each ``*Params`` refuses a value out of range,
of the wrong type or not finite, naming the field and its option; an option meant for another
input format is a usage error before any output exists; the mesh is checked once, with one error
class.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from hairrig_usd import params as P
from hairrig_usd.cli import build_parser, main
from hairrig_usd.errors import GeometryError, HairRigError
from tests.test_cli import _err

# ---------------------------------------------------------------------------- negative numbers


@pytest.mark.parametrize("form", ["split", "joined", "abbreviated"])
def test_head_center_below_and_left_of_the_origin(asset, tmp_path, form):
    """Half of all heads are below or left of the origin (-0.21,11.4,0.37 was refused)."""
    report = tmp_path / "r.json"
    value = "-0.25,1.45,-0.05"
    opt = {"split": ["--head-center", value], "joined": [f"--head-center={value}"],
           "abbreviated": ["--head-c", value]}[form]  # fmt: skip
    assert main([str(asset), *opt, "--dry-run", "--report", str(report)]) == 0
    assert json.loads(report.read_text())["head_center"] == pytest.approx([-0.25, 1.45, -0.05])


def _numeric_options() -> list[str]:
    parser = build_parser()
    return sorted(
        max(a.option_strings, key=len) for a in parser._actions if a.type and a.option_strings
    )


def test_every_numeric_option_is_covered_below():
    assert set(_numeric_options()) == set(NEGATIVE)


# option -> (a negative value, what must happen: 0 = runs, or a message of its range check)
NEGATIVE = {
    "--time": ("-1e3", 0),
    "--head-center": ("-1,-2,-3", 0),
    "--head-near": ("-1,-2,-3", 0),
    "--tolerance": ("-0.5%", "must be positive"),
    "--bone-length": ("-.1", "must be positive"),
    "--max-bone-length": ("-2%", "must be positive"),
    "--max-joints": ("-3", "must be at least 2"),
    "--max-chains": ("-1", "must be at least 1"),
    "--smooth": ("-2", "must not be negative"),
    "--sheet-aspect": ("-0.5", "must be a positive number"),
    "--max-influences": ("-3", "must be at least 1"),
    "--weld-tolerance": ("-1e-4", "PreprocessParams.weld_tolerance (--weld-tolerance)"),
    "--units": ("-1", "metres per unit must be positive"),
    "--max-input-bytes": ("-1", "size must be positive"),
    "--stiffness": ("-50", "must not be negative"),
    "--damping": ("-1", "must not be negative"),
    "--gravity": ("-0.5", "must not be negative"),
    "--gravity-dir": ("0,-1,0", 0),
    "--collision-radius": ("-.01", "must not be negative"),
    "--fps": ("-24", "must be a positive number"),
    "--frames": ("-2", "must be at least 2"),
}


@pytest.mark.parametrize("option", sorted(NEGATIVE))
@pytest.mark.parametrize("joined", [False, True])
def test_negative_values_reach_their_option(asset, capsys, option, joined):
    value, outcome = NEGATIVE[option]
    args = [f"{option}={value}"] if joined else [option, value]
    if option == "--units":  # an OBJ/MQO option: the file must be one
        asset = asset.with_suffix(".obj")
        asset.write_text("v 0 0 0\n", encoding="utf-8")
    try:
        code = main([str(asset), *args, "--dry-run", "-q"])
    except SystemExit as e:  # argparse's own checks exit 1 with the usage line
        code = e.code
    err = _err(capsys)
    assert "expected one argument" not in err
    if outcome == 0:
        assert code == 0, err
    else:
        assert code == 1 and outcome in err, err


def test_a_negative_number_after_a_flag_is_not_taken_for_an_option(asset, capsys):
    with pytest.raises(SystemExit) as e:
        main([str(asset), "--all", "-5"])  # not attached to --all: argparse must still refuse
    assert e.value.code == 1
    assert "unrecognized arguments: -5" in _err(capsys)


# ----------------------------------------------------------------- parameters check themselves

BAD_PARAMS = [
    (P.WeightParams, {"max_influences": 0}, "max_influences (--max-influences)"),
    (P.WeightParams, {"max_influences": -3}, "max_influences"),
    (P.WeightParams, {"max_influences": 2.5}, "max_influences"),
    (P.WeightParams, {"max_influences": True}, "max_influences"),
    (P.WeightParams, {"blend": 0}, "blend"),
    (P.WeightParams, {"min_blend_widths": math.nan}, "min_blend_widths"),
    (P.ChainParams, {"max_chains": -1}, "max_chains (--max-chains)"),
    (P.ChainParams, {"max_chains": 0}, "max_chains"),
    (P.ChainParams, {"max_joints": 1}, "max_joints (--max-joints)"),
    (P.ChainParams, {"smooth": -1}, "smooth (--smooth)"),
    (P.ChainParams, {"tolerance": "abc"}, "tolerance (--tolerance)"),
    (P.ChainParams, {"tolerance": -0.1}, "tolerance"),
    (P.ChainParams, {"tolerance": "-1%"}, "tolerance"),
    (P.ChainParams, {"tolerance": math.inf}, "tolerance"),
    (P.ChainParams, {"bone_length": "nan%"}, "bone_length (--bone-length)"),
    (P.ChainParams, {"sheet_max_aspect": -0.5}, "sheet_max_aspect (--sheet-aspect)"),
    (P.ChainParams, {"sheet_max_aspect": 0}, "sheet_max_aspect"),
    (P.ChainParams, {"head_center": (math.nan, 1.0, 0.0)}, "head_center (--head-center)"),
    (P.ChainParams, {"head_center": (0.0, 1.0)}, "head_center"),
    (P.ChainParams, {"head_center": "0,1,0"}, "head_center"),
    (P.ChainParams, {"blobs": "sphere"}, "blobs (--blobs)"),
    (P.ChainParams, {"up": (0.0, 0.0, 0.0)}, "ChainParams.up"),
    (P.ChainParams, {"min_strand_length": -0.01}, "min_strand_length"),
    (P.PillarParams, {"engine": "delaunator"}, "engine (--pillar-engine)"),
    (P.PillarParams, {"enabled": "yes"}, "enabled (--no-pillars)"),
    (P.PillarParams, {"min_roundness": 2.0}, "min_roundness"),
    (P.PreprocessParams, {"weld_tolerance": -1e-4}, "weld_tolerance (--weld-tolerance)"),
    (P.PreprocessParams, {"pair_max_fold_deg": 270}, "pair_max_fold_deg"),
    (P.PreprocessParams, {"drop_duplicates": 1}, "drop_duplicates"),
    (P.BeltParams, {"split_min_faces": 0}, "split_min_faces"),
    (P.RigParams, {"chains": P.WeightParams()}, "RigParams.chains"),
    (P.SpringParams, {"overrides": P.SpringOverrides(stiffness=-1.0)}, "stiffness (--stiffness)"),
    (P.SpringParams, {"overrides": P.SpringOverrides(damping=math.nan)}, "damping (--damping)"),
    (P.SpringParams, {"overrides": P.SpringOverrides(gravity=math.inf)}, "gravity (--gravity)"),
    (P.SpringParams, {"overrides": P.SpringOverrides(gravity_dir=(0, 0, 0))}, "(--gravity-dir)"),
    (P.SpringParams, {"overrides": P.SpringOverrides(radius=-0.1)}, "(--collision-radius)"),
    (P.SpringParams, {"overrides": {"stiffness": 1.0}}, "SpringParams.overrides"),
    (P.SpringParams, {"meters_per_unit": 0.0}, "SpringParams.meters_per_unit"),
    (P.RigParams, {"springs": P.SpringOverrides()}, "RigParams.springs"),
]


_IDS = [f"{c.__name__}-{next(iter(k))}" for c, k, _ in BAD_PARAMS]


@pytest.mark.parametrize(("cls", "kw", "named"), BAD_PARAMS, ids=_IDS)
def test_params_refuse_bad_values_naming_the_option(cls, kw, named):
    from hairrig_usd.errors import UsageError

    with pytest.raises(UsageError) as e:
        cls(**kw)
    assert named in str(e.value) and e.value.exit_code == 1


def test_params_take_numpy_numbers_and_normalise_points():
    c = P.ChainParams(head_center=np.array([-1.0, 2.0, -3.0]), max_chains=np.int64(4),
                      sheet_max_aspect=np.float32(0.4))  # fmt: skip
    assert c.head_center == (-1.0, 2.0, -3.0) and isinstance(c.head_center[0], float)
    assert P.ChainParams(tolerance="0.5%").tolerance == "0.5%"
    assert P.WeightParams(max_influences=np.int32(2)).max_influences == 2


def test_an_engine_that_is_not_installed_is_refused(monkeypatch):
    """Was caught as a CDT geometry failure: a warning and a different rig (8 pillars -> 6)."""
    from hairrig_usd.errors import UsageError
    from hairrig_usd.geometry import triangulate

    monkeypatch.setattr(triangulate, "_triangle", False)  # as after pip uninstall triangle
    assert not triangulate.has_triangle()
    with pytest.raises(UsageError, match="not installed"):
        P.PillarParams(engine="triangle")
    assert P.PillarParams(engine="auto").engine == "auto"  # auto falls back to earclip
    assert P.PillarParams(engine="earclip").engine == "earclip"


@pytest.mark.parametrize(
    "args",
    [["--weld-tolerance", "-1"], ["--head-center", "nan,0,0"], ["--max-joints", "1"],
     ["--match", "("], ["--tolerance", "abc"], ["--gravity-dir", "0,0,0"], ["--fps", "24"],
     ["--vrm", "out.vrm"]],
)  # fmt: skip
def test_bad_options_are_usage_errors_before_the_input_is_read(tmp_path, capsys, args):
    """Exit 1 even though the input does not exist (that would be exit 2): nothing was read."""
    try:
        code = main([str(tmp_path / "missing.usda"), *args])
    except SystemExit as e:
        code = e.code
    assert code == 1
    assert "no such file" not in _err(capsys)


# -------------------------------------------------- options that do not apply to the input


@pytest.mark.parametrize(
    ("args", "flag"),
    [(["--mqx"], "--mqx"), (["--merge-groups"], "--merge-groups"),
     (["--include-hidden"], "--include-hidden"), (["--up-axis", "Z"], "--up-axis"),
     (["--units", "cm"], "--units")],
)  # fmt: skip
def test_format_options_on_usd_are_usage_errors_and_write_nothing(asset, capsys, args, flag):
    out = asset.with_name("char.hairrig.usda")
    assert main([str(asset), *args]) == 1
    assert flag in _err(capsys)
    assert not out.exists()


def test_mqx_on_usd_keeps_the_previous_output(asset, capsys):
    """Wrote x.hairrig.usda and only then exited 2."""
    assert main([str(asset), "-q"]) == 0
    out = asset.with_name("char.hairrig.usda")
    before, mtime = out.read_bytes(), out.stat().st_mtime_ns
    assert main([str(asset), "--mqx"]) == 1
    assert "--mqx" in _err(capsys)
    assert out.read_bytes() == before and out.stat().st_mtime_ns == mtime


def test_obj_options_on_mqo_and_back(tmp_path, capsys):
    obj = tmp_path / "h.obj"
    obj.write_text("v 0 0 0\n", encoding="utf-8")
    assert main([str(obj), "--include-hidden"]) == 1
    assert main([str(obj), "--mqx"]) == 1
    mqo = tmp_path / "h.mqo"
    mqo.write_text("Metasequoia Document\nFormat Text Ver 1.0\nEof\n", encoding="utf-8")
    assert main([str(mqo), "--merge-groups"]) == 1
    assert "--merge-groups" in _err(capsys)
    assert not list(tmp_path.glob("*.hairrig.usda"))


def test_report_over_the_output_is_refused(asset, capsys):
    out = asset.with_name("char.hairrig.usda")
    assert main([str(asset), "--report", str(out)]) == 1
    assert "--report" in _err(capsys)
    assert not out.exists()


# --------------------------------------------------------------------- one mesh check


@pytest.mark.parametrize(
    ("points", "counts", "indices", "what"),
    [
        (np.zeros((3, 3)), [3], [0, 1, 5], "outside"),
        (np.zeros((3, 3)), [4], [0, 1, 2], "sum to"),
        (np.zeros((3, 3)), [-1, 4], [0, 1, 2], "negative"),
        (np.full((3, 3), np.nan), [3], [0, 1, 2], "NaN"),
        (np.zeros((3, 2)), [3], [0, 1, 2], "(n, 3)"),
    ],
)
def test_one_mesh_check_one_error_class(points, counts, indices, what):
    from hairrig_usd import pipeline
    from hairrig_usd.stages import preprocess
    from hairrig_usd.testing.meshgen import hair_mesh

    mesh = hair_mesh(points, counts, indices)
    caught = []
    for run in (lambda: pipeline.run([mesh]), lambda: preprocess.preprocess(mesh)):
        with pytest.raises(HairRigError) as e:
            run()
        caught.append(e.value)
    assert [type(e) for e in caught] == [GeometryError, GeometryError]
    assert caught[0].message == caught[1].message and what in caught[0].message
