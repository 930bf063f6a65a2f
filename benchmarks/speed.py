"""Speed and scaling: seconds per phase, peak memory and the floor, against the face count.

Synthetic hair (``scaled_hair``: 96 mixed strands, ribbons to flat bundles) at each size is
rigged by ``usdrig`` in a fresh process, ``--runs`` times; reported are medians of the rigger's
own per-phase ``seconds`` (from ``--report``), its total (open + read + pipeline + write), the
process's peak resident memory, the floor (a fresh process opening the stage and writing an
override layer with nothing in it, also a median) and total / floor; the floor with weights (a
fresh process opening the stage, reading the hair meshes and writing a layer with the same
skeleton and the same weights as the rig: what any rigger must spend) and total / that; and the
exponent ``b`` of a least-squares fit ``total = a * faces^b``.

Real hair (every model in ``../shared/data/real``, turned into a ``.usda`` through the OBJ
adapter as :mod:`benchmarks.real` does) is measured the same way, ``usdrig --all``, with its
cost per face against the synthetic size nearest it in faces: real hair should cost what
synthetic hair of its size costs (``--no-real`` leaves it out; absent data is said and skipped).

    python -m benchmarks.speed                       # 25k .. 400k faces, 3 runs each, real hair
    python -m benchmarks.speed --sizes 25000,50000 --runs 5 --no-real
    python -m benchmarks.speed --smoke               # two tiny sizes and one small model, 1 run

Writes ``benchmarks/out/speed.json`` and the README's ``benchmarks/results/speed.png``
(``--smoke``: ``benchmarks/out/speed_smoke.png``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from benchmarks.common import (
    OUT,
    REAL,
    RESULTS,
    exit_status,
    fmt_table,
    rigger_available,
    run_floor,
    run_rigger,
    write_json,
)
from hairrig_usd.testing.synth import scaled_hair
from hairrig_usd.testing.usdstage import write_stage

PHASES = ("preprocess", "belts", "pillars", "locks", "chains", "weights")
DEFAULT_SIZES = (25_000, 50_000, 100_000, 200_000, 400_000)


def measure(size: int, runs: int, work: Path, seed: int = 0) -> dict:
    hair = scaled_hair(size, seed=seed)
    src = write_stage(work / f"hair_{size}.usda", hair)
    out = measure_stage(src, runs, work, f"hair_{size}")
    out.update(target=size, faces=hair.n_faces, points=len(hair.points), strands=len(hair.strands))
    return out


def measure_stage(src: Path, runs: int, work: Path, stem: str, extra: tuple = ()) -> dict:
    """Medians of ``runs`` fresh-process rigs of ``src`` and of the floors beside each."""
    rig_runs, floor_runs = [], []
    for _ in range(runs):
        rep = run_rigger(src, work / f"{stem}.rig.usda", work / f"{stem}.report.json", extra)
        phases = {p: sum(m["seconds"].get(p, 0.0) for m in rep["prims"]) for p in PHASES}
        rig_runs.append(
            {
                "phases": phases,
                "top": dict(rep["phase_seconds"]),  # open / read / pipeline / write
                "total": rep["seconds"],
                "maxrss_mb": rep["maxrss_kb"] / 1024.0,
                "chains": rep["chains"],
                "faces": rep["faces"],
            }
        )
        fl = run_floor(src, str(work / f"{stem}.floor.usda"))
        fw = run_floor(src, str(work / f"{stem}.floorw.usda"), work / f"{stem}.rig.usda")
        floor_runs.append(
            {"total": fl["wall"], "weights": fw["wall"], "maxrss_mb": fl["maxrss_kb"] / 1024.0}
        )

    def med(vals):
        return float(np.median(vals))

    out = {
        "faces": rig_runs[0]["faces"],
        "runs": runs,
        "phases": {p: med([r["phases"][p] for r in rig_runs]) for p in PHASES},
        "top": {k: med([r["top"][k] for r in rig_runs]) for k in rig_runs[0]["top"]},
        "total": med([r["total"] for r in rig_runs]),
        "maxrss_mb": max(r["maxrss_mb"] for r in rig_runs),
        "floor": med([r["total"] for r in floor_runs]),
        "floor_weights": med([r["weights"] for r in floor_runs]),
        "floor_maxrss_mb": max(r["maxrss_mb"] for r in floor_runs),
        "chains": rig_runs[0]["chains"],
        "all_runs": rig_runs,
    }
    out["ratio"] = out["total"] / out["floor"] if out["floor"] > 0 else float("nan")
    fw = out["floor_weights"]
    out["ratio_weights"] = out["total"] / fw if fw > 0 else float("nan")
    return out


def exponent(faces: list[int], seconds: list[float]) -> float:
    """Slope of log(seconds) against log(faces) (nan with fewer than two sizes)."""
    if len(faces) < 2:
        return float("nan")
    return float(np.polyfit(np.log(faces), np.log(np.maximum(seconds, 1e-9)), 1)[0])


def plot(rows: list[dict], path: Path) -> Path | None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    f = [r["faces"] for r in rows]
    fig, ax = plt.subplots(figsize=(7, 5))
    ax.loglog(f, [r["total"] for r in rows], "o-", lw=2, label="total")
    for p in PHASES:
        ax.loglog(f, [max(r["phases"][p], 1e-5) for r in rows], ".--", label=p)
    ax.loglog(f, [r["floor"] for r in rows], "k:", lw=2, label="floor (open + empty layer)")
    ax.set_xlabel("faces")
    ax.set_ylabel("seconds (median)")
    ax.set_title(f"usdrig scaling (total ~ faces^{exponent(f, [r['total'] for r in rows]):.2f})")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="rigger speed and scaling")
    ap.add_argument("--smoke", action="store_true", help="two tiny sizes, one run")
    ap.add_argument("--sizes", default=",".join(map(str, DEFAULT_SIZES)), help="target faces")
    ap.add_argument("--runs", type=int, default=3, help="runs per size (medians)")
    ap.add_argument("--no-real", action="store_true", help="leave out the real models")
    ap.add_argument("--data", type=Path, default=REAL, help="folder of real models")
    args = ap.parse_args(argv)
    why = rigger_available()
    if why:
        print(f"speed: not run: {why}")
        write_json(OUT / ("speed_smoke.json" if args.smoke else "speed.json"), {"error": why})
        return exit_status("speed", [why])
    sizes = [1000, 2000] if args.smoke else [int(s) for s in args.sizes.split(",") if s]
    runs = 1 if args.smoke else args.runs
    work = OUT / ("speed_smoke" if args.smoke else "speed")
    work.mkdir(parents=True, exist_ok=True)
    rows = []
    for size in sizes:
        try:
            rows.append(measure(size, runs, work))
        except RuntimeError as exc:
            rows.append({"target": size, "error": str(exc)[:300]})
            break  # larger sizes will not do better
    ok = [r for r in rows if "error" not in r]
    head = [
        "faces", "strands", *PHASES, "total s", "floor s", "total/floor", "floor+weights s",
        "total/(floor+weights)", "peak MB", "floor MB",
    ]  # fmt: skip
    text = _table(
        head,
        rows,
        "target",
        lambda r: [
            r["faces"], r["strands"], *[r["phases"][p] for p in PHASES], r["total"], r["floor"],
            r["ratio"], r["floor_weights"], r["ratio_weights"], r["maxrss_mb"],
            r["floor_maxrss_mb"],
        ],
    )  # fmt: skip
    f = [r["faces"] for r in ok]
    b_total = exponent(f, [r["total"] for r in ok])
    b_phase = {p: exponent(f, [r["phases"][p] for r in ok]) for p in PHASES}
    text += f"\n\nfitted exponent (total ~ faces^b): b = {b_total:.2f}; per phase: " + ", ".join(
        f"{p} {b:.2f}" for p, b in b_phase.items()
    )
    text += f"\nmedians of {runs} run(s) per size"
    real_rows: list[dict] = []
    if not args.no_real:
        real_rows = measure_real(args.data, runs, work, ok, smoke=args.smoke)
        if real_rows:
            text += "\n\n" + real_table(real_rows)
    print(text)
    stem = "speed_smoke" if args.smoke else "speed"
    # the full run draws the README's picture; a smoke run stays in out/
    png = plot(ok, (OUT if args.smoke else RESULTS) / f"{stem}.png") if ok else None
    write_json(
        OUT / f"{stem}.json",
        {
            "rows": rows,
            "real": real_rows,
            "exponent": b_total,
            "phase_exponents": b_phase,
            "table": text,
            "plot": str(png) if png else None,
        },
    )
    failed = [f"{r['target']} faces: {r['error']}" for r in rows if "error" in r]
    failed += [f"{r['model']}: {r['error']}" for r in real_rows if "error" in r]
    return exit_status("speed", failed)


def measure_real(data: Path, runs: int, work: Path, synthetic: list[dict], smoke: bool):
    """Each real model rigged like the synthetic sizes, its cost per face against theirs."""
    from benchmarks import real

    if not Path(data).is_dir():
        print(f"real data folder absent ({data}): real hair skipped")
        return []
    out = []
    for model in real.models(Path(data), real.SMOKE if smoke else ()):
        try:
            usda = work / f"real_{model.name}.usda"
            real.obj_to_usda(model.obj, usda, model.up, model.mpu)
            row = measure_stage(usda, runs, work, f"real_{model.name}", ("--all",))
        except RuntimeError as exc:
            out.append({"model": model.name, "error": str(exc)[:300]})
            continue
        row["model"] = model.name
        row["us_per_face"] = 1e6 * row["total"] / max(row["faces"], 1)
        if synthetic:  # the synthetic size nearest in faces (on a log scale)
            near = min(synthetic, key=lambda r: abs(np.log(r["faces"] / max(row["faces"], 1))))
            row["synthetic_faces"] = near["faces"]
            row["synthetic_us_per_face"] = 1e6 * near["total"] / near["faces"]
        out.append(row)
    return out


def real_table(rows: list[dict]) -> str:
    head = [
        "model", "faces", *PHASES, "total s", "floor+weights s", "total/(floor+weights)",
        "us/face", "synthetic faces", "synthetic us/face",
    ]  # fmt: skip
    return "real hair (usdrig --all)\n\n" + _table(
        head,
        rows,
        "model",
        lambda r: [
            r["model"], r["faces"], *[r["phases"][p] for p in PHASES], r["total"],
            r["floor_weights"], r["ratio_weights"], r["us_per_face"],
            r.get("synthetic_faces", "-"), r.get("synthetic_us_per_face", float("nan")),
        ],
    )  # fmt: skip


def _table(head: list[str], rows: list[dict], label: str, cells) -> str:
    """A Markdown table of measured ``rows`` (``cells(row)`` each); a failed row shows its
    ``label`` and the error."""
    body = [[r[label], f"FAILED: {r['error'][:100]}"] if "error" in r else cells(r) for r in rows]
    return fmt_table(head, body)


if __name__ == "__main__":
    raise SystemExit(main())
