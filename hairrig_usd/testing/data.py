"""Where the real data lives, defined once for the tests, the benchmarks and CI.

The data sits beside the checkout, never inside it: ``../shared/data/real`` (hair OBJs with the
artists' bones) and ``../shared/data/characters`` (whole characters), relative to the repo root.
``HAIRRIG_DATA`` points elsewhere (the folder holding ``real/`` and ``characters/``).

Missing data makes the real-data tests skip on a developer's machine; with
``HAIRRIG_REQUIRE_DATA=1`` (set by ``.ci/run``) it is an error instead, so the README's real-hair
figures keep a guard that cannot quietly disappear.
"""

from __future__ import annotations

import os
from pathlib import Path

REQUIRE_ENV = "HAIRRIG_REQUIRE_DATA"
DATA_ENV = "HAIRRIG_DATA"

REPO = Path(__file__).resolve().parents[2]
DATA = Path(os.environ.get(DATA_ENV) or REPO.parent / "shared" / "data")
REAL = DATA / "real"
CHARACTERS = DATA / "characters"


def required() -> bool:
    """Whether missing real data is an error here (``HAIRRIG_REQUIRE_DATA`` set, not 0)."""
    return os.environ.get(REQUIRE_ENV, "").strip() not in ("", "0")


def missing(path: Path) -> str | None:
    """None when ``path`` exists, else the line to skip or fail with."""
    if Path(path).exists():
        return None
    return f"real data absent: {path} (set {DATA_ENV}, or get ../shared/data beside the checkout)"


def need(path: Path) -> Path:
    """``path`` if it exists; else skip the calling test, or fail it when real data is required
    (for pytest tests only)."""
    import pytest

    why = missing(path)
    if why is None:
        return Path(path)
    if required():
        pytest.fail(f"{why}; {REQUIRE_ENV} is set", pytrace=False)
    pytest.skip(why)
