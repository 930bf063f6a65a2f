from __future__ import annotations

from pathlib import Path

import pytest

import hairrig_usd
from hairrig_usd.testing import data

REAL = data.REAL
CHARACTERS = data.CHARACTERS

# Like a DCC start-up script: this process creates stages before any hairrig_usd code opens
# one, and USD's schema registry only learns plug-ins registered before its first stage.
hairrig_usd.register_schema()


@pytest.fixture
def asset(tmp_path: Path) -> Path:
    """A small stage of three ribbons, for the command-line tests (a module may define its
    own ``asset``)."""
    from hairrig_usd.testing.synth import make_hair
    from hairrig_usd.testing.usdstage import write_stage

    return write_stage(tmp_path / "char.usda", make_hair(("ribbon",), n_strands=3, seed=7))


@pytest.fixture
def real_data() -> Path:
    return data.need(REAL)


@pytest.fixture
def characters() -> Path:
    return data.need(CHARACTERS)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Under HAIRRIG_REQUIRE_DATA a real-data test that skips, for whatever reason, fails (an
    expected failure, ``xfail``, ran: it stays one)."""
    outcome = yield
    rep = outcome.get_result()
    ran = hasattr(rep, "wasxfail")
    if rep.skipped and not ran and data.required() and item.get_closest_marker("real") is not None:
        rep.outcome = "failed"
        reason = rep.longrepr[2] if isinstance(rep.longrepr, tuple) else rep.longrepr
        rep.longrepr = f"real-data test skipped while {data.REQUIRE_ENV} is set: {reason}"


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
