from __future__ import annotations

from pathlib import Path

import pytest

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "real"


@pytest.fixture
def real_data() -> Path:
    if not REAL.is_dir():
        pytest.skip(f"real data folder absent: {REAL}")
    return REAL


def pytest_terminal_summary(terminalreporter):
    """Print how many fuzz and hard-geometry cases of each kind ran (the reliability report)."""
    import sys

    rows = []
    for mod in ("tests.test_fuzz_cli", "tests.test_hard_geometry"):
        summary = getattr(sys.modules.get(mod), "SUMMARY", None)
        if summary:
            rows.extend(sorted(summary.items()))
    if rows:
        terminalreporter.section("cases tried")
        for kind, n in rows:
            terminalreporter.write_line(f"{kind:32s} {n}")
