"""The command line: one clear line and a distinct exit code for every user error."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd, UsdGeom, Vt

from hairrig_usd.cli import main
from hairrig_usd.testing.synth import make_hair
from hairrig_usd.testing.usdstage import write_stage


def _err(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err
    return err


def test_success_prints_one_summary_line(asset, capsys):
    assert main([str(asset)]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1 and "3 chains" in out[0] and "char.hairrig.usda" in out[0]


def test_quiet_prints_nothing(asset, capsys):
    assert main([str(asset), "-q"]) == 0
    assert capsys.readouterr().out == ""


def test_missing_file(tmp_path, capsys):
    assert main([str(tmp_path / "nope.usda")]) == 2
    err = _err(capsys)
    assert err.count("\n") == 0 and "nope.usda" in err and "no such file" in err


def test_not_a_stage(tmp_path, capsys):
    bad = tmp_path / "bad.usda"
    bad.write_text("this is not usd {{{\n")
    before = bad.read_bytes()
    assert main([str(bad)]) == 2
    err = _err(capsys)
    assert "bad.usda" in err and "cannot be opened" in err and err.count("\n") == 0
    assert bad.read_bytes() == before
    assert not (tmp_path / "bad.hairrig.usda").exists()


def test_unknown_suffix(tmp_path, capsys):
    f = tmp_path / "hair.xyz"
    f.write_text("x")
    assert main([str(f)]) == 2
    assert "unknown file type" in _err(capsys)


def test_no_hair_lists_rules_and_meshes(tmp_path, capsys):
    stage = Usd.Stage.CreateNew(str(tmp_path / "body.usda"))
    UsdGeom.Xform.Define(stage, "/Char")
    m = UsdGeom.Mesh.Define(stage, "/Char/torso")
    m.CreatePointsAttr(Vt.Vec3fArray([(0, 0, 0), (1, 0, 0), (1, 1, 0)]))
    m.CreateFaceVertexCountsAttr([3])
    m.CreateFaceVertexIndicesAttr([0, 1, 2])
    stage.GetRootLayer().Save()
    assert main([str(tmp_path / "body.usda")]) == 3
    err = _err(capsys)
    assert "no hair prims found" in err and "/Char/torso" in err and "--all" in err
    assert "--match" in err and "HairRigAPI" in err


def test_nan_points_name_the_prim(tmp_path, capsys):
    hair = make_hair(("ribbon",), n_strands=2, seed=1)
    pts = hair.points.copy()
    pts[5] = np.nan
    from dataclasses import replace

    path = write_stage(tmp_path / "nan.usda", replace(hair, points=pts))
    assert main([str(path)]) == 4
    err = _err(capsys)
    assert "/Hair/hair" in err and "NaN" in err and "nan.usda" in err
    assert not (tmp_path / "nan.hairrig.usda").exists()


def test_hairstyles_side_by_side_are_refused_not_rigged_as_one(tmp_path, capsys):
    # a pack of four hairstyles two metres apart: one head and one size for all of them would
    # rig none (every lock shorter than the minimum); the run says so and writes nothing
    hair = make_hair(("ribbon", "card", "tube"), n_strands=12, seed=1)
    stage = Usd.Stage.CreateNew(str(tmp_path / "pack.usda"))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    for k in range(4):
        mesh = UsdGeom.Mesh.Define(stage, f"/Pack/Style{k}/hair")
        mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy((hair.points + [2.0 * k, 0, 0]).astype("f4")))
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(hair.face_counts.astype("i4")))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(hair.face_indices.astype("i4")))
    stage.GetRootLayer().Save()
    assert main([str(tmp_path / "pack.usda")]) == 4
    err = _err(capsys)
    assert len(err.splitlines()) == 1 and "pack.usda" in err and "4 groups far apart" in err
    assert "/Pack/Style0/hair, /Pack/Style1/hair, /Pack/Style2/hair and 1 more" in err
    assert "--prim" in err and not (tmp_path / "pack.hairrig.usda").exists()
    # one of them, named, rigs as it would alone
    assert main([str(tmp_path / "pack.usda"), "--prim", "/Pack/Style2/hair", "-q"]) == 0
    alone = write_stage(tmp_path / "alone.usda", hair)
    assert main([str(alone), "-q"]) == 0
    ours = Usd.Stage.Open(str(tmp_path / "pack.hairrig.usda"))
    ref = Usd.Stage.Open(str(tmp_path / "alone.hairrig.usda"))
    count = [
        len(next(p for p in st.Traverse() if p.GetTypeName() == "Skeleton")
            .GetAttribute("joints").Get())
        for st in (ours, ref)
    ]  # fmt: skip
    assert count[0] == count[1] > 12


def test_refuses_to_overwrite_input(asset, capsys):
    before = asset.read_bytes()
    assert main([str(asset), "-o", str(asset)]) == 5
    assert "refusing to write over the input" in _err(capsys)
    assert asset.read_bytes() == before


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root ignores permissions")
def test_read_only_folder(asset, tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert main([str(asset), "-o", str(ro / "x.usda")]) == 5
        assert "not writable" in _err(capsys)
    finally:
        ro.chmod(0o700)


def test_unwritable_folder_even_as_root(asset, capsys):
    """Root ignores permission bits, but not a read-only file system such as sysfs."""
    target = Path("/sys/hairrig_test.usda")
    if not Path("/sys").is_dir():
        pytest.skip("no read-only folder to try")
    code = main([str(asset), "-o", str(target)])
    assert code == 5
    err = _err(capsys)
    assert "/sys" in err and err.count("\n") == 0
    assert not target.exists()


def test_missing_output_folder(asset, tmp_path, capsys):
    assert main([str(asset), "-o", str(tmp_path / "no" / "x.usda")]) == 5
    assert "folder does not exist" in _err(capsys)


def test_bad_prim_and_bad_regex(asset, capsys):
    assert main([str(asset), "--prim", "/Nope"]) == 2
    assert "/Nope" in _err(capsys)
    assert main([str(asset), "--match", "("]) == 1  # a usage error, found before reading
    assert "regular expression" in _err(capsys)


def test_dry_run_writes_nothing_and_report(asset, tmp_path, capsys):
    report = tmp_path / "r.json"
    assert main([str(asset), "--dry-run", "--report", str(report)]) == 0
    assert not asset.with_name("char.hairrig.usda").exists()
    data = json.loads(report.read_text())
    (prim,) = data["prims"]
    assert prim["prim"] == "/Hair/hair" and prim["chains"] == 3
    assert set(prim["seconds"]) >= {"preprocess", "belts", "pillars", "chains", "weights"}
    assert prim["faces"] > 0 and prim["belts"] >= 3
    # loading the phases' libraries is reported apart from running them, inside the total
    assert set(data["phase_seconds"]) == {"open", "read", "load", "pipeline", "write"}
    assert data["seconds"] == pytest.approx(sum(data["phase_seconds"].values()))
    assert "dry run" in capsys.readouterr().out


def test_validate_flag_passes(asset):
    assert main([str(asset), "--validate"]) == 0


def test_bad_option_value_is_usage_error(asset, capsys):
    with pytest.raises(SystemExit) as e:
        main([str(asset), "--max-influences", "0"])
    assert e.value.code == 1  # usage; 2 is kept for bad input


def test_module_entry_point_and_console_script(asset):
    r = subprocess.run([sys.executable, "-m", "hairrig_usd", str(asset), "-q"], capture_output=True,
                       text=True, check=False)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert asset.with_name("char.hairrig.usda").exists()
    r = subprocess.run([sys.executable, "-m", "hairrig_usd", "--help"], capture_output=True,
                       text=True, check=False)  # fmt: skip
    assert r.returncode == 0 and "examples:" in r.stdout


def test_output_path_that_is_a_folder(asset, tmp_path, capsys):
    (tmp_path / "taken.usda").mkdir()
    assert main([str(asset), "-o", str(tmp_path / "taken.usda")]) == 5
    assert "cannot write" in _err(capsys)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


_REUSE = """
import resource, sys
from hairrig_usd.cli import keep_freed_memory
if sys.argv[1] == "keep":
    assert keep_freed_memory()
b = bytearray(48 << 20)
del b
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
b = bytearray(48 << 20)
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


@pytest.mark.skipif(
    not sys.platform.startswith("linux") or not hasattr(os, "confstr"), reason="glibc malloc"
)
def test_keep_freed_memory_reuses_freed_arrays():
    """After keep_freed_memory a freed 48 MB buffer is reused (no new pages), where glibc's
    default maps a new one (12k page faults): what spares a fresh usdrig its faults."""
    if not (os.confstr("CS_GNU_LIBC_VERSION") or "").startswith("glibc"):
        pytest.skip("not glibc")

    def faults(mode: str) -> int:
        out = subprocess.run([sys.executable, "-c", _REUSE, mode], capture_output=True,
                             text=True, check=True)  # fmt: skip
        return int(out.stdout.split()[-1])

    pages = (48 << 20) // 4096
    assert faults("default") > pages // 2
    assert faults("keep") < pages // 20


def test_keep_freed_memory_leaves_other_allocators(monkeypatch):
    from hairrig_usd import cli

    monkeypatch.setattr(os, "confstr", lambda name: "musl")
    assert cli.keep_freed_memory() is False


_MODULES = """
import sys
from hairrig_usd.cli import main
assert main(sys.argv[1:]) == 0
print(" ".join(sorted(m for m in sys.modules if m.startswith("hairrig_adapters"))))
"""


def test_a_usd_input_rigs_without_the_adapters(asset, tmp_path):
    """A USD file opens without the adapters, so a fresh usdrig does not import them; an OBJ
    file still goes through them (with the adapter options the command line gives)."""
    out = subprocess.run([sys.executable, "-c", _MODULES, str(asset), "-q"],
                         capture_output=True, text=True, check=True)  # fmt: skip
    assert out.stdout.strip() == ""
    hair = make_hair(("ribbon",), n_strands=2, seed=0)
    obj = tmp_path / "hair.obj"
    lines = [f"v {x} {y} {z}" for x, y, z in hair.points]
    at = np.cumsum(hair.face_counts) - hair.face_counts
    for a, n in zip(at, hair.face_counts):
        lines.append("f " + " ".join(str(i + 1) for i in hair.face_indices[a : a + n]))
    obj.write_text("\n".join(lines) + "\n")
    out = subprocess.run([sys.executable, "-c", _MODULES, str(obj), "--all", "-q"],
                         capture_output=True, text=True, check=True)  # fmt: skip
    assert "hairrig_adapters" in out.stdout.split()
