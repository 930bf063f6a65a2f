"""Guards that cannot quietly disappear: the real-data tests and the benchmarks' exit status.

With ``HAIRRIG_REQUIRE_DATA=1`` (``.ci/run`` sets it) a missing ``../shared/data/real`` fails the
real-data tests instead of skipping them; a benchmark with a failed row exits non-zero.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # benchmarks/ is not an installed package
    sys.path.insert(0, str(ROOT))

REAL_TEST = "tests/test_adapter_obj.py::test_real_objs_load"


def _pytest(tmp_path: Path, **env: str) -> subprocess.CompletedProcess:
    """Run one real-data test in a fresh pytest with the data folder pointed at nothing."""
    full = {k: v for k, v in os.environ.items() if k not in ("HAIRRIG_REQUIRE_DATA",)}
    full.update(HAIRRIG_DATA=str(tmp_path / "no-data"), **env)
    return subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", REAL_TEST],
        capture_output=True, text=True, cwd=ROOT, env=full, timeout=300, check=False,
    )  # fmt: skip


def test_missing_real_data_skips_on_a_developer_machine(tmp_path):
    r = _pytest(tmp_path)
    assert r.returncode == 0 and "2 skipped" in r.stdout, r.stdout[-2000:]


def test_missing_real_data_fails_when_required(tmp_path):
    r = _pytest(tmp_path, HAIRRIG_REQUIRE_DATA="1")
    assert r.returncode != 0 and ("2 failed" in r.stdout or "2 errors" in r.stdout), r.stdout
    assert "real data absent" in r.stdout


def test_ci_requires_the_real_data_and_runs_without_triangle():
    ci = (ROOT / ".ci" / "run").read_text()
    assert "export HAIRRIG_REQUIRE_DATA=1" in ci
    assert "pip uninstall -q -y triangle" in ci
    assert ci.count("python -m pytest") == 2


def test_the_data_path_is_defined_once():
    """Spelled in hairrig_usd/testing/data.py only (it was in five files)."""
    needle = '"shared" / ' + '"data"'
    spelled = [
        str(p.relative_to(ROOT))
        for folder in ("tests", "benchmarks", "hairrig_usd", "adapters")
        for p in (ROOT / folder).rglob("*.py")
        if needle in p.read_text(encoding="utf-8")
    ]
    assert spelled == ["hairrig_usd/testing/data.py"]


def test_benchmark_status_counts_failed_rows(capsys):
    from benchmarks.common import exit_status, finish

    assert exit_status("b", []) == 0
    assert finish("b", [{"method": "hairrig", "seconds": 1.0}]) == 0
    assert finish("b", [{"model": "seedsan", "method": "hairrig", "error": "boom"}]) == 1
    assert "b: FAILED: seedsan hairrig: boom" in capsys.readouterr().err
    # a peer that is not installed here is "not run", not a failure
    rows = [{"method": "skeletor-teasar", "error": "skeletor does not import"}]
    assert finish("b", rows, unavailable=["skeletor-teasar"]) == 0


@pytest.mark.parametrize("module", ["real", "real_budget"])
def test_real_benchmarks_fail_without_data_when_required(module, tmp_path, monkeypatch, capsys):
    import importlib

    mod = importlib.import_module(f"benchmarks.{module}")
    absent = ["--data", str(tmp_path / "none")]
    monkeypatch.delenv("HAIRRIG_REQUIRE_DATA", raising=False)
    assert mod.main(absent) == 0
    assert "skipped" in capsys.readouterr().out
    monkeypatch.setenv("HAIRRIG_REQUIRE_DATA", "1")
    assert mod.main(absent) == 1
    assert "HAIRRIG_REQUIRE_DATA" in capsys.readouterr().err


def test_a_failing_row_makes_the_real_benchmark_exit_non_zero(real_data, tmp_path, monkeypatch):
    """A row that fails (here: the rigger cannot run) is a non-zero exit, not a table cell."""
    from benchmarks import real

    monkeypatch.setattr(real, "rigger_available", lambda: "rigger broken for this test")
    assert real.main(["--smoke", "--data", str(real_data)]) == 1
