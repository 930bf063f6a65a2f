"""A library of assets: one ``usdrig`` process per file (a shell loop) against ``usdrig batch``.

    python -m benchmarks.batch                  # 40 assets, --workers 2
    python -m benchmarks.batch --assets 20 --workers 2 --bombs

Both write the same outputs (checked byte for byte); wall time includes everything a TD waits
for: Python and USD start-up per file in the loop, cluster start-up and shut-down in the batch.
``--bombs`` also times the refusal of each hostile file of ``hairrig_usd.testing.bombs`` in a
fresh ``usdrig`` process (wall and the process's peak memory, VmHWM).
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hairrig_usd.testing.synth import make_hair
from hairrig_usd.testing.usdstage import write_stage

KINDS = (("ribbon", "card"), ("tube", "tube_tip"), ("ribbon", "tube"), ("card", "flat_bundle"))


def make_library(root: Path, n: int) -> list[Path]:
    """``n`` assets of 12-36 strands (0.1-1 s of rigging each), in four folders."""
    out = []
    for i in range(n):
        p = root / f"set{i % 4}" / f"char{i:03d}.usda"
        p.parent.mkdir(parents=True, exist_ok=True)
        out.append(write_stage(p, make_hair(KINDS[i % 4], n_strands=12 + 6 * (i % 5), seed=i)))
    return out


def run_loop(files: list[Path], lib: Path, out: Path) -> float:
    t0 = time.perf_counter()
    for f in files:
        target = out / f.relative_to(lib).parent / f"{f.stem}.hairrig.usda"
        target.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run(
            [sys.executable, "-m", "hairrig_usd", str(f), "-o", str(target), "-q"], check=True
        )
    return time.perf_counter() - t0


def run_batch(lib: Path, out: Path, workers: int) -> float:
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "hairrig_usd", "batch", str(lib), "--out-dir", str(out),
         "--workers", str(workers), "-q"],
        check=True, stdout=subprocess.DEVNULL,
    )  # fmt: skip
    return time.perf_counter() - t0


def bomb_table(tmp: Path) -> list[tuple[str, str, float, float, float]]:
    from hairrig_usd.testing import bombs

    cases = {
        ".mqoz, 2 MB inflating to 2 GB": lambda: bombs.mqoz_bomb(tmp / "bomb.mqoz", 2048),
        ".mqoz, headers claiming 1 MB": lambda: bombs.mqoz_bomb(tmp / "lie.mqoz", 200, True),
        ".usdz, crate claiming 3e8 specs": lambda: bombs.usdz_lying(tmp / "specs.usdz"),
        ".usdz, array claiming 3e8 ints": lambda: bombs.usdz_lying(tmp / "arr.usdz", "array"),
        ".glb, accessor claiming 2^31 points": lambda: bombs.glb_lying(tmp / "count.glb"),
        ".glb, 4-byte stride for 12-byte points": lambda: bombs.glb_lying(tmp / "s.glb", "stride"),
    }
    code = (
        "import re, sys, time; from hairrig_usd.cli import main; t = time.perf_counter(); "
        "rc = main([sys.argv[1], '-q']); w = time.perf_counter() - t; "
        "hwm = re.search(r'VmHWM:\\s*(\\d+)', open('/proc/self/status').read())[1]; "
        "print(w, hwm, file=sys.stderr); sys.exit(rc)"
    )
    rows = []
    for name, make in cases.items():
        path = make()
        t0 = time.perf_counter()
        run = subprocess.run(
            [sys.executable, "-c", code, str(path)], capture_output=True, text=True
        )
        wall = time.perf_counter() - t0
        inside, hwm = run.stderr.strip().splitlines()[-1].split()
        message = run.stderr.strip().splitlines()[0]
        limit = re.sub(r"^usdrig: error: [^:]+(\[[^]]*\])?: ", "", message)
        size = path.stat().st_size
        rows.append((f"{name} ({size / 1e6:.2f} MB)", limit, float(inside), wall, int(hwm) / 1024))
        print(f"  {name}: exit {run.returncode} in {float(inside):.3f}s", file=sys.stderr)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--assets", type=int, default=40)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--bombs", action="store_true", help="also time the bomb refusals")
    ap.add_argument("--only-bombs", action="store_true", help="skip the library runs")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        if args.only_bombs:
            _print_bombs(bomb_table(tmp))
            return 0
        lib = tmp / "lib"
        files = make_library(lib, args.assets)
        loop = run_loop(files, lib, tmp / "loop")
        batch = run_batch(lib, tmp / "batch", args.workers)
        for f in files:
            rel = f.relative_to(lib).parent / f"{f.stem}.hairrig.usda"
            same = (tmp / "loop" / rel).read_bytes() == (tmp / "batch" / rel).read_bytes()
            assert same, f"outputs differ: {rel}"
        n = len(files)
        print(f"\n{n} assets, {args.workers} workers (outputs identical byte for byte)\n")
        print("| run | wall s | assets/min | speed-up |")
        print("|---|---|---|---|")
        print(f"| one `usdrig` per file (loop) | {loop:.1f} | {60 * n / loop:.1f} | 1.00x |")
        print(
            f"| `usdrig batch --workers {args.workers}` | {batch:.1f} | {60 * n / batch:.1f} | "
            f"{loop / batch:.2f}x |"
        )
        if args.bombs:
            _print_bombs(bomb_table(tmp))
    return 0


def _print_bombs(rows) -> None:
    print("\n| hostile file | refused with | refusal s | process wall s | peak MB |")
    print("|---|---|---|---|---|")
    for name, limit, inside, wall, mb in rows:
        print(f"| {name} | {limit} | {inside:.3f} | {wall:.2f} | {mb:.0f} |")
    print("\n(peak MB is the whole process's VmHWM: Python, USD and numpy loaded take ~150)")


if __name__ == "__main__":
    sys.exit(main())
