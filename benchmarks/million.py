"""A 1M-face hair asset end to end: wall time and peak memory of one ``usdrig`` run.

    python benchmarks/million.py [--faces 1000000] [--keep]

Prints a table and writes benchmarks/out/million.json. The asset is synthetic hair (cards,
ribbons and tubes, triangulated) made by hairrig_usd.testing.synth; the run is a subprocess so
its peak resident memory (ru_maxrss) is its own.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

if __package__ in (None, ""):  # run as a script: python benchmarks/million.py
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import exit_status

OUT = Path(__file__).with_name("out")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--faces", type=int, default=1_000_000)
    ap.add_argument("--smoke", action="store_true", help="20k faces, for the test suite")
    args = ap.parse_args()
    faces = 20_000 if args.smoke else args.faces

    from hairrig_usd.testing.synth import scaled_hair
    from hairrig_usd.testing.usdstage import write_stage

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        hair = scaled_hair(faces, seed=1, n_strands=120, triangulate=True,
                           kinds=("ribbon", "card", "tube", "tube_tip"))  # fmt: skip
        src = write_stage(Path(tmp) / "million.usdc", hair)
        made = time.perf_counter() - t0
        report = Path(tmp) / "report.json"
        t0 = time.perf_counter()
        run = subprocess.run([sys.executable, "-m", "hairrig_usd", str(src), "-q",
                              "--report", str(report)], capture_output=True, text=True)  # fmt: skip
        wall = time.perf_counter() - t0
        peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
        if run.returncode != 0:
            print(run.stderr, file=sys.stderr)
            return exit_status("million", [f"usdrig exit {run.returncode}"])
        rep = json.loads(report.read_text())
    phases = rep["prims"][0]["seconds"]
    row = {
        "faces": hair.n_faces,
        "points": len(hair.points),
        "chains": rep["chains"],
        "joints": rep["joints"],
        "wall_s": round(wall, 2),
        "peak_rss_mb": round(peak_mb, 1),
        "make_asset_s": round(made, 2),
        **{f"{k}_s": round(v, 2) for k, v in phases.items()},
        **{f"{k}_s": round(v, 2) for k, v in rep["phase_seconds"].items()},
    }
    OUT.mkdir(exist_ok=True)
    (OUT / "million.json").write_text(json.dumps(row, indent=2) + "\n")
    width = max(len(k) for k in row)
    print(f"{'measure':{width}s}  value")
    for k, v in row.items():
        print(f"{k:{width}s}  {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
