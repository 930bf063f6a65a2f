"""Hostile and oversized inputs are refused before they cost memory, with one line naming the
limit; honest files still pass. Also: what a written layer records of its making."""

from __future__ import annotations

import subprocess
import sys
import zipfile

import pytest
from pxr import Sdf, UsdUtils

import hairrig_usd
from hairrig_usd import api
from hairrig_usd.cli import main
from hairrig_usd.errors import InputError, LimitError
from hairrig_usd.limits import format_bytes, parse_bytes
from hairrig_usd.testing import bombs
from hairrig_usd.testing.synth import make_hair
from hairrig_usd.testing.usdstage import write_stage
from hairrig_usd.usd.guard import check_usd_file


def _err(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and err.count("\n") == 0, err
    return err


@pytest.mark.parametrize(
    "make, needle",
    [
        (lambda d: bombs.mqoz_bomb(d / "bomb.mqoz", 100), "inflate-ratio limit"),
        (lambda d: bombs.usdz_lying(d / "specs.usdz"), "element count against the bytes"),
        (lambda d: bombs.usdz_lying(d / "array.usdz", "array"), "--max-input-bytes limit"),
        (lambda d: bombs.usdc_lying(d / "specs.usdc"), "element count against the bytes"),
        (lambda d: bombs.usdc_lying(d / "small.usdc", "array", 30_000_000), "element count"),
        (lambda d: bombs.glb_lying(d / "count.glb"), "--max-input-bytes limit"),
    ],
)
def test_single_run_refuses_a_bomb_naming_the_limit(tmp_path, capsys, make, needle):
    path = make(tmp_path)
    before = path.read_bytes()
    assert main([str(path)]) == LimitError.exit_code == 2
    err = _err(capsys)
    assert path.name in err and needle in err
    assert path.read_bytes() == before
    assert not list(tmp_path.glob("*.hairrig.usda"))


def test_glb_with_overlapping_strides_is_malformed(tmp_path, capsys):
    path = bombs.glb_lying(tmp_path / "stride.glb", "stride")
    assert main([str(path)]) == 2
    assert "byteStride 4 is smaller than its 12-byte elements" in _err(capsys)


def test_mqoz_whose_headers_lie_small_is_refused_not_inflated(tmp_path, capsys):
    path = bombs.mqoz_bomb(tmp_path / "lie.mqoz", 100, lie=True)
    assert main([str(path)]) == 2
    assert "not a readable .mqoz" in _err(capsys)


def test_bomb_refused_in_a_few_hundred_mb(tmp_path):
    """The .mqoz inflating to 150 MB, in a fresh process: peak memory stays near an empty run's
    (the guard refuses it from its headers; nothing is inflated)."""
    path = bombs.mqoz_bomb(tmp_path / "bomb.mqoz", 150)
    # VmHWM: this process's own peak (ru_maxrss would carry the forking pytest's over exec)
    code = (
        "import re, sys; from hairrig_usd.cli import main; rc = main([sys.argv[1]]); "
        "print(re.search(r'VmHWM:\\s*(\\d+)', open('/proc/self/status').read())[1]); "
        "sys.exit(rc)"
    )
    run = subprocess.run(
        [sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 2 and "inflate-ratio limit" in run.stderr
    peak_kb = int(run.stdout.split()[-1])
    assert peak_kb < 400 * 1024, f"peak {peak_kb} KB"


def test_max_input_bytes_applies_to_every_format(tmp_path, capsys):
    hair = make_hair(("ribbon",), n_strands=3, seed=1)
    usda = write_stage(tmp_path / "a.usda", hair)
    assert main([str(usda), "--max-input-bytes", "1KB", "-q"]) == 2
    err = _err(capsys)
    assert "the file is" in err and "over the --max-input-bytes limit of 1000 bytes" in err
    obj = tmp_path / "h.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n" * 100)
    assert main([str(obj), "--max-input-bytes", "2000", "-q"]) == 2
    assert "--max-input-bytes" in _err(capsys)
    assert main([str(usda), "--max-input-bytes", "1MB", "-q"]) == 0
    with pytest.raises(SystemExit) as usage:
        main([str(usda), "--max-input-bytes", "lots"])
    assert usage.value.code == 1


def test_honest_crate_and_usdz_pass_the_guard_and_rig(tmp_path):
    hair = make_hair(("ribbon", "tube"), n_strands=6, seed=2)
    usdc = write_stage(tmp_path / "h.usdc", hair, split=True)
    check_usd_file(usdc, 1 << 30)
    usdz = tmp_path / "h.usdz"
    assert UsdUtils.CreateNewUsdzPackage(Sdf.AssetPath(str(usdc)), str(usdz))
    check_usd_file(usdz, 1 << 30)
    a = hairrig_usd.rig(usdc, tmp_path / "c.hairrig.usda")
    b = hairrig_usd.rig(usdz, tmp_path / "z.hairrig.usda")
    assert a.report["chains"] == b.report["chains"] == 6
    with pytest.raises(LimitError, match="the file is"):
        check_usd_file(usdz, 1000)


def test_usdz_with_a_compressed_member_is_refused(tmp_path):
    usdc = write_stage(tmp_path / "h.usdc", make_hair(("ribbon",), n_strands=2, seed=3))
    z = tmp_path / "h.usdz"
    with zipfile.ZipFile(z, "w", zipfile.ZIP_DEFLATED) as f:
        f.write(usdc, "h.usdc")
    with pytest.raises(InputError, match="must be stored"):
        check_usd_file(z, 1 << 30)


def test_sizes_parse_and_print():
    assert parse_bytes("512MB") == 512_000_000
    assert parse_bytes("2GiB") == 2 << 30
    assert parse_bytes("1e6") == 1_000_000
    assert parse_bytes("100") == 100
    for bad in ("", "0", "-5", "12 parsecs"):
        with pytest.raises(ValueError):
            parse_bytes(bad)
    assert format_bytes(1 << 30) == "1 GiB"
    assert format_bytes(1536) == "1.5 KiB"


def test_layer_records_input_and_option_hashes(tmp_path):
    src = write_stage(tmp_path / "a.usda", make_hair(("ribbon",), n_strands=3, seed=4))
    out = hairrig_usd.rig(src).output
    data = dict(Sdf.Layer.OpenAsAnonymous(str(out)).customLayerData)
    assert data[api.INPUT_KEY] == api.file_sha256(src)
    assert data[api.VERSION_KEY] == hairrig_usd.__version__
    assert api.DEPENDENCIES_KEY not in data
    params = hairrig_usd.RigParams()
    assert data[api.OPTIONS_KEY] == api.options_digest(src, params=params)
    other = hairrig_usd.RigParams(chains=hairrig_usd.ChainParams(max_chains=2))
    assert api.options_digest(src, params=other) != data[api.OPTIONS_KEY]
    assert api.options_digest(src, params=params, sublayer=False) != data[api.OPTIONS_KEY]
    # limits change nothing in the layer, so they are not part of its options
    again = hairrig_usd.rig(src, tmp_path / "b.hairrig.usda", max_input_bytes=10**7)
    assert (
        Sdf.Layer.OpenAsAnonymous(str(again.output)).customLayerData[api.OPTIONS_KEY]
        == (data[api.OPTIONS_KEY])
    )


def test_layer_records_the_files_a_stage_composes(tmp_path):
    inner = write_stage(tmp_path / "hair_geo.usda", make_hair(("ribbon",), n_strands=2, seed=5))
    top = tmp_path / "char.usda"
    top.write_text(f"#usda 1.0\n(\n    subLayers = [@./{inner.name}@]\n)\n")
    out = hairrig_usd.rig(top).output
    data = dict(Sdf.Layer.OpenAsAnonymous(str(out)).customLayerData)
    assert list(data[api.DEPENDENCY_FILES_KEY]) == ["hair_geo.usda"]
    assert data[api.DEPENDENCIES_KEY] == api.files_digest(top, ["hair_geo.usda"])
