"""Shared plumbing of the benchmarks: running the rigger, tables, JSON, the machine."""

from __future__ import annotations

import functools
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
from collections.abc import Collection, Mapping, Sequence
from pathlib import Path

# The data paths are defined once, in hairrig_usd.testing.data; re-exported for the benchmarks.
from hairrig_usd.testing.data import CHARACTERS as CHARACTERS
from hairrig_usd.testing.data import REAL as REAL
from hairrig_usd.testing.data import REQUIRE_ENV, required

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"  # committed pictures the README shows
OUT = ROOT / "benchmarks" / "out"
CHILD = Path(__file__).resolve().parent / "_child.py"


def exit_status(name: str, failures: Sequence[str]) -> int:
    """What every benchmark's ``main`` returns: 0 when each row ran, else 1, with one line per
    failed row on stderr, so no figure in the README rests on a row that quietly failed."""
    for f in failures:
        print(f"{name}: FAILED: {f}", file=sys.stderr)
    return 1 if failures else 0


def finish(name: str, results: Sequence[Mapping], *, unavailable: Collection[str] = ()) -> int:
    """:func:`exit_status` over result rows: a row with an ``"error"`` failed, unless its
    ``"method"`` is in ``unavailable`` (an optional peer not installed here: not run)."""
    failures = []
    for r in results:
        if "error" in r and r.get("method") not in unavailable:
            label = " ".join(str(r[k]) for k in ("model", "case", "method", "budget") if k in r)
            failures.append(f"{label or 'row'}: {r['error']}")
    return exit_status(name, failures)


def data_absent(name: str, folder: Path) -> int | None:
    """None when ``folder`` exists; else say so and return the exit status: 0 (skipped) on a
    developer's machine, 1 when real data is required (``HAIRRIG_REQUIRE_DATA``, as in CI)."""
    if Path(folder).is_dir():
        return None
    if required():
        return exit_status(name, [f"real data folder absent ({folder}) and {REQUIRE_ENV} is set"])
    print(f"real data folder absent ({folder}): skipped")
    return 0


def real_models_args(
    name: str, description: str, argv: list[str] | None, extra: Sequence[tuple[str, str]] = ()
):
    """The options of a benchmark over the real models (``--data``, ``--only``, and ``extra``
    switches as (flag, help)): the parsed arguments, or the exit status when the data folder is
    absent (:func:`data_absent`)."""
    import argparse

    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--data", type=Path, default=REAL)
    ap.add_argument("--only", nargs="*", default=(), help="these models only")
    for flag, text in extra:
        ap.add_argument(flag, action="store_true", help=text)
    args = ap.parse_args(argv)
    absent = data_absent(name, args.data)
    return args if absent is None else absent


def rigger_available() -> str | None:
    """``None`` when ``hairrig_usd``'s pipeline imports, else why not."""
    r = subprocess.run(
        [sys.executable, "-c", "import hairrig_usd.api, hairrig_usd.cli"],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    if r.returncode:
        return "rigger does not import: " + (r.stderr.strip().splitlines() or ["?"])[-1]
    return None


@functools.cache
def _compiled() -> None:
    """Byte-compile the rigger once, as ``pip install`` does: a child run from a source tree
    under ``PYTHONDONTWRITEBYTECODE`` would otherwise compile every module on every start
    (about 0.1 s, which no installed copy pays)."""
    import compileall

    for pkg in ("hairrig_usd", "adapters"):
        compileall.compile_dir(ROOT / pkg, quiet=2)


def _child(args: Sequence[str]) -> dict:
    _compiled()
    with tempfile.TemporaryDirectory() as tmp:
        res = Path(tmp) / "res.json"
        r = subprocess.run(
            [sys.executable, str(CHILD), str(res), *args],
            capture_output=True,
            text=True,
            cwd=ROOT,
        )
        if not res.exists():
            last = (r.stderr.strip().splitlines() or ["no output"])[-1]
            raise RuntimeError(f"crashed ({r.returncode}): {last}")
        out = json.loads(res.read_text())
        out["stderr"] = r.stderr[-3000:]
        out["stdout"] = r.stdout[-3000:]
        return out


def run_rigger(src: Path, out: Path, report: Path, extra: Sequence[str] = ()) -> dict:
    """Rig ``src`` with ``usdrig`` in a fresh process; the ``--report`` JSON plus wall/peak.

    Raises ``RuntimeError`` with the rigger's message when it fails.
    """
    res = _child(["rig", "--", str(src), "-o", str(out), "--report", str(report), "-q", *extra])
    if res["rc"] != 0 or not report.exists():
        last = (res["stderr"].strip().splitlines() or ["no message"])[-1]
        raise RuntimeError(f"usdrig exit {res['rc']}: {last}")
    rep = json.loads(report.read_text())
    rep["wall"] = res["wall"]
    rep["maxrss_kb"] = res["maxrss_kb"]
    return rep


def run_floor(src: Path, out: Path, rig: Path | None = None) -> dict:
    """Open ``src`` and write an override layer, in a fresh process: empty, or with the same
    skeleton and weights as the layer ``rig`` (read before the clock starts)."""
    if rig is None:
        return _child(["floor", str(src), str(out)])
    return _child(["floor-weights", str(src), str(rig), str(out)])


def fmt(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "-"
        if v == 0:
            return "0"
        if abs(v) >= 100:
            return f"{v:.0f}"
        if abs(v) >= 1:
            return f"{v:.2f}"
        return f"{v:.3f}" if abs(v) >= 0.001 else f"{v:.1e}"
    return str(v)


def fmt_table(head: Sequence[str], rows: Sequence[Sequence]) -> str:
    """A Markdown table."""
    cells = [([fmt(c) for c in r] + [""] * len(head))[: len(head)] for r in rows]
    width = [
        max(len(h), *(len(r[i]) for r in cells)) if cells else len(h) for i, h in enumerate(head)
    ]
    line = "| " + " | ".join(h.ljust(w) for h, w in zip(head, width)) + " |"
    sep = "|" + "|".join("-" * (w + 2) for w in width) + "|"
    body = ["| " + " | ".join(c.ljust(w) for c, w in zip(r, width)) + " |" for r in cells]
    return "\n".join([line, sep, *body])


def machine() -> dict:
    """Where the numbers came from."""
    info = {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpus": os.cpu_count(),
    }
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                info["cpu"] = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        from pxr import Usd

        info["usd"] = ".".join(map(str, Usd.GetVersion()))
    except ImportError:
        pass
    return info


def write_json(path: Path, data: dict) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    data = dict(data, machine=machine())
    path.write_text(json.dumps(data, indent=2, default=_default) + "\n", encoding="utf-8")
    return path


def _default(o):
    try:
        import numpy as np

        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
    except ImportError:
        pass
    return str(o)
