"""Outputs survive failures: atomic writes, killed runs, stale temp files, idempotent re-runs."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pxr import Sdf

import hairrig_usd
from hairrig_usd.atomic import temp_path
from hairrig_usd.errors import OutputError
from hairrig_usd.testing.synth import make_hair, scaled_hair
from hairrig_usd.testing.usdstage import write_stage
from hairrig_usd.usd import write


@pytest.fixture
def asset(tmp_path: Path) -> Path:
    return write_stage(tmp_path / "a.usda", make_hair(("ribbon",), n_strands=2, seed=1))


def test_failed_export_keeps_old_output_and_leaves_no_temp(asset, monkeypatch):
    out = hairrig_usd.rig(asset).output
    old = out.read_bytes()

    def broken_export(self, path, *a, **k):
        Path(path).write_text("#usda 1.0\\n(half a fi")  # a partial write, then failure
        return False

    monkeypatch.setattr(Sdf.Layer, "Export", broken_export)
    with pytest.raises(OutputError):
        hairrig_usd.rig(asset)
    assert out.read_bytes() == old
    assert sorted(p.name for p in asset.parent.iterdir()) == ["a.hairrig.usda", "a.usda"]


def test_stale_temp_of_a_dead_run_is_removed(asset):
    out = write.default_output(asset)
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = temp_path(out, dead.pid)
    stale.write_text("partial")
    usd_temp = out.with_name(f".{out.name}.tmp{dead.pid}.Ab12Cd")  # USD's own safe-output temp
    usd_temp.write_text("partial")
    hairrig_usd.rig(asset)
    assert not stale.exists() and not usd_temp.exists()


def test_killed_runs_leave_old_output_or_none(tmp_path):
    """SIGKILL a real run at several moments: the output is the previous one, complete."""
    src = write_stage(tmp_path / "big.usda", scaled_hair(12000, seed=2, n_strands=24))
    out = tmp_path / "big.hairrig.usda"
    cmd = [sys.executable, "-m", "hairrig_usd", str(src), "-q"]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True)
    full = time.perf_counter() - t0
    good = out.read_bytes()
    for frac in (0.5, 0.8, 0.95):
        p = subprocess.Popen(cmd)
        time.sleep(full * frac)
        p.send_signal(signal.SIGKILL)
        p.wait()
        assert out.read_bytes() == good  # same rig, whole or untouched
        assert Sdf.Layer.FindOrOpen(str(out)) is not None
    subprocess.run(cmd, check=True)
    hidden = [q.name for q in tmp_path.iterdir() if q.name.startswith(".")]
    assert hidden == []  # temps of killed runs are cleaned by the next run


def test_output_equal_to_input_refused_even_through_a_symlink(asset, tmp_path):
    link = tmp_path / "link.usda"
    os.symlink(asset, link)
    with pytest.raises(OutputError, match="over the input"):
        hairrig_usd.rig(asset, link)
