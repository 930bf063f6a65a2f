"""Level of detail: ``--tolerance`` against joints and accuracy, on synthetic hair.

For each tolerance the hair is rigged through ``hairrig_usd.rig`` (the written USD is read back
with :func:`benchmarks.metrics.read_rig`), each true strand is matched to the generated chain
nearest its centre line, and the deviation of the true centre line from that chain (sampled
every 1 mm) is reported as mean and max over strands, in mm and as a fraction of the strand's
radius. Curly strands show the trade best: at a small tolerance their chains follow the curls,
at a large one they run straight down the helix axis.

    python -m benchmarks.lod_table [--smoke] [--kinds curly,tube,card] [--strands 24]

Writes ``benchmarks/out/lod_table.json``.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from benchmarks import metrics
from benchmarks.common import OUT, exit_status, fmt_table, write_json

TOLERANCES = (None, "0.1%", "0.25%", "0.5%", "1%", "2%", "4%")


def _deviation(centerline: np.ndarray, chain: np.ndarray, step: float) -> np.ndarray:
    pts = metrics.sample_polyline(centerline, step)
    d, _ = metrics.project(pts, chain)
    return d


def measure(kinds: tuple[str, ...], strands: int, seed: int, tolerances=TOLERANCES) -> list:
    import hairrig_usd
    from hairrig_usd.params import ChainParams, RigParams
    from hairrig_usd.testing.synth import make_hair
    from hairrig_usd.testing.usdstage import write_stage

    hair = make_hair(kinds, n_strands=strands, seed=seed)
    diag = float(np.linalg.norm(np.ptp(hair.points, axis=0)))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        src = write_stage(Path(tmp) / "hair.usda", hair)
        for tol in tolerances:
            out = Path(tmp) / f"rig_{len(rows)}.usda"
            params = RigParams(chains=ChainParams(tolerance=tol))
            hairrig_usd.rig(src, out, params=params)
            reading = metrics.read_rig(out)
            chains = [reading.chain_points(i) for i in range(len(reading.chains))]
            means, maxes, rel = [], [], []
            for s in hair.hair_strands:
                best = min(chains, key=lambda c, s=s: _deviation(s.centerline, c, 0.004).mean())
                d = _deviation(s.centerline, best, 0.001)
                means.append(d.mean())
                maxes.append(d.max())
                rel.append(d.mean() / max(s.radius, 1e-12))
            joints = sum(len(c) for c in chains)
            rows.append(
                {
                    "tolerance": tol or "none",
                    "tolerance_mm": (float(tol[:-1]) / 100 * diag * 1e3) if tol else 0.0,
                    "chains": len(chains),
                    "joints": joints,
                    "joints_per_chain": joints / max(len(chains), 1),
                    "mean_dev_mm": 1e3 * float(np.mean(means)),
                    "max_dev_mm": 1e3 * float(np.max(maxes)),
                    "mean_dev_per_radius": float(np.mean(rel)),
                }
            )
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="tolerance vs joints vs deviation")
    ap.add_argument("--smoke", action="store_true", help="few strands, three tolerances")
    ap.add_argument("--kinds", default="curly", help="comma-separated synth strand kinds")
    ap.add_argument("--strands", type=int, default=24)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    kinds = tuple(k.strip() for k in args.kinds.split(",") if k.strip())
    tols = (None, "0.5%", "2%") if args.smoke else TOLERANCES
    strands = 4 if args.smoke else args.strands
    rows = measure(kinds, strands, args.seed, tols)
    head = [
        "tolerance",
        "tol (mm)",
        "chains",
        "joints",
        "joints/chain",
        "mean dev (mm)",
        "max dev (mm)",
        "mean dev / radius",
    ]
    table = fmt_table(
        head,
        [
            [
                r["tolerance"],
                r["tolerance_mm"],
                r["chains"],
                r["joints"],
                r["joints_per_chain"],
                r["mean_dev_mm"],
                r["max_dev_mm"],
                r["mean_dev_per_radius"],
            ]
            for r in rows
        ],
    )
    print(f"synthetic hair: kinds {','.join(kinds)}, {strands} strands, seed {args.seed}")
    print(table)
    monotone = all(a["joints"] >= b["joints"] for a, b in zip(rows, rows[1:]))
    print(f"joints never increase with the tolerance: {monotone}")
    name = "lod_table_smoke.json" if args.smoke else "lod_table.json"
    write_json(OUT / name, {"kinds": kinds, "strands": strands, "rows": rows, "table": table})
    return exit_status("lod_table", [] if monotone else ["joints increase with the tolerance"])


if __name__ == "__main__":
    raise SystemExit(main())
