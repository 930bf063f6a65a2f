"""Start-up cost: ``usdrig --help`` and the package imports, in fresh processes.

``python -m benchmarks.startup [--runs N]`` prints the median and best wall time of each command
over N fresh processes (default 15), beside the floor of starting Python and of argparse alone,
and which heavy modules each import pulled in. The target is ``usdrig --help`` within 0.15 s
(it was 0.65 s when ``import hairrig_usd`` loaded pxr, scipy, every stage and Triangle).
Exits non-zero when a command fails. Writes ``benchmarks/out/startup.json``.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

from benchmarks.common import OUT, ROOT, exit_status, fmt_table, write_json

HEAVY = ("pxr", "numpy", "scipy", "triangle")
TARGET_S = 0.15


def _usdrig() -> list[str]:
    """The console script beside this Python (what users run), else the module."""
    script = Path(sys.executable).with_name("usdrig")
    if script.exists():
        return [str(script)]
    found = shutil.which("usdrig")
    return [found] if found else [sys.executable, "-m", "hairrig_usd"]


def _loads(module: str) -> str:
    """Heavy modules an import of ``module`` loads, measured in a fresh process."""
    code = f"import sys, {module}; print(','.join(m for m in {HEAVY!r} if m in sys.modules))"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    if r.returncode:
        raise RuntimeError((r.stderr.strip().splitlines() or ["failed"])[-1])
    return r.stdout.strip() or "none"


def _time(cmd: list[str], runs: int) -> list[float]:
    out = []
    for _ in range(runs):
        t0 = time.perf_counter()
        r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
        out.append(time.perf_counter() - t0)
        if r.returncode:
            last = (r.stderr.strip().splitlines() or [""])[-1]
            raise RuntimeError(f"exit {r.returncode}: {last}")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="start-up cost of usdrig and the package")
    ap.add_argument("--runs", type=int, default=15, help="fresh processes per command")
    args = ap.parse_args(argv)
    py = sys.executable
    cases = [
        ("python -c pass (floor)", [py, "-c", "pass"], None),
        ("python -c 'import argparse'", [py, "-c", "import argparse"], None),
        ("usdrig --help", [*_usdrig(), "--help"], "hairrig_usd.cli"),
        ("import hairrig_usd", [py, "-c", "import hairrig_usd"], "hairrig_usd"),
        ("import hairrig_usd.pipeline", [py, "-c", "import hairrig_usd.pipeline"],
         "hairrig_usd.pipeline"),
        ("import hairrig_usd.api (USD)", [py, "-c", "import hairrig_usd.api"], "hairrig_usd.api"),
    ]  # fmt: skip
    rows, results, failures = [], [], []
    for name, cmd, module in cases:
        try:
            times = _time(cmd, args.runs)
            loads = _loads(module) if module else ""
        except RuntimeError as exc:
            failures.append(f"{name}: {exc}")
            rows.append([name, f"FAILED: {exc}"])
            continue
        med, best = statistics.median(times), min(times)
        rows.append([name, med, best, loads])
        results.append({"case": name, "median_s": med, "best_s": best, "loads": loads})
    text = fmt_table(["command", "median s", "best s", "heavy modules loaded"], rows)
    help_row = next((r for r in results if r["case"] == "usdrig --help"), None)
    if help_row:
        met = "met" if help_row["median_s"] <= TARGET_S else "NOT met"
        text += f"\n\nusdrig --help median {help_row['median_s']:.3f} s: target {TARGET_S} s {met}"
    text += f"\n{args.runs} fresh processes per command"
    print(text)
    write_json(OUT / "startup.json", {"results": results, "table": text, "runs": args.runs})
    return exit_status("startup", failures)


if __name__ == "__main__":
    raise SystemExit(main())
