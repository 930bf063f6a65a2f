"""Rig quality on synthetic hair with known centre lines: the rigger beside its peers.

Every method writes a UsdSkel layer and the same code (``benchmarks.metrics``) reads it back and
scores it: ``hairrig`` (``usdrig``), ``oracle`` (chains on the true centre lines, weights by
strand: the best a rig can do, a check on the metrics), ``skeletor-wavefront`` and
``skeletor-teasar``.

    python -m benchmarks.quality            # all cases (a minute or two)
    python -m benchmarks.quality --smoke    # one small case, seconds

Writes ``benchmarks/out/quality.json`` and the README's ``benchmarks/results/quality.png``
(``--smoke``: ``benchmarks/out/quality_smoke.png``).
"""

from __future__ import annotations

import argparse
import time
import traceback
from pathlib import Path

from benchmarks import metrics, oracle, peers, rigio
from benchmarks.common import (
    OUT,
    RESULTS,
    finish,
    fmt_table,
    rigger_available,
    run_rigger,
    write_json,
)
from hairrig_usd.testing.synth import make_hair
from hairrig_usd.testing.usdstage import write_stage

MIXED = ("ribbon", "card", "tube", "tube_tip", "flat_bundle", "curly")


def cases(smoke: bool) -> list[tuple[str, dict, bool]]:
    """(name, make_hair keywords, split into one prim per strand)."""
    if smoke:
        return [("mixed-small", dict(kinds=MIXED, n_strands=6, seed=0), False)]
    one = [(k, dict(kinds=(k,), n_strands=12, seed=1), False) for k in MIXED]
    mix = dict(kinds=MIXED, n_strands=24, seed=2)
    return [
        *one,
        ("mixed", mix, False),
        ("mixed triangulated", dict(mix, triangulate=True), False),
        ("mixed split seams", dict(mix, split_seams=True), False),
        ("mixed double-sided", dict(mix, double_sided=True), False),
        ("mixed scalp cap", dict(mix, scalp_cap=True), False),
        ("mixed prim/strand", mix, True),
        (
            "mixed all defects",
            dict(mix, triangulate=True, split_seams=True, double_sided=True, scalp_cap=True),
            False,
        ),
        ("dense 120 strands", dict(kinds=MIXED, n_strands=120, seed=3), False),
    ]


COLUMNS = [
    ("covered", "covered_share"),
    ("ch/strand", "chains_per_strand"),
    ("outside", "chains_outside"),
    ("axis err", "axis_error_mean"),
    ("root first", "root_first_share"),
    ("leak max", "leak_max"),
    ("leak mean", "leak_mean"),
    ("follow", "follow_mean"),
    ("unweighted", "unweighted"),
    ("infl max", "influences_max"),
    ("foreign", "foreign_main_share"),
]


def run_case(name: str, kw: dict, split: bool, methods: list[str], work: Path) -> list[dict]:
    hair = make_hair(**kw)
    stem = name.replace(" ", "_").replace("/", "_")
    src = write_stage(work / f"{stem}.usda", hair, split=split)
    layout = metrics.synth_layout(hair, split=split)
    out = []
    for method in methods:
        rig_path = work / f"{stem}.{method}.usda"
        entry = {
            "case": name,
            "method": method,
            "faces": hair.n_faces,
            "strands": len(hair.hair_strands),
        }
        try:
            t0 = time.perf_counter()
            if method == "hairrig":
                rep = run_rigger(src, rig_path, work / f"{stem}.report.json")
                entry["seconds"] = rep["seconds"]
                entry["phase_seconds"] = {
                    k: sum(p["seconds"].get(k, 0.0) for p in rep["prims"])
                    for k in rep["prims"][0]["seconds"]
                }
            elif method == "oracle":
                chains, w = oracle.oracle_rig(hair, layout=layout)
                rigio.write_rig(src, rig_path, chains, w, hair.head_center)
                entry["seconds"] = time.perf_counter() - t0
            elif method.startswith("skeletor-"):
                why = peers.skeletor_available()
                if why:
                    raise RuntimeError(why)
                res = peers.rig_with_skeletor(
                    src,
                    rig_path,
                    hair.points,
                    hair.face_counts,
                    hair.face_indices,
                    layout,
                    hair.head_center,
                    method.split("-", 1)[1],
                )
                entry["seconds"] = res["seconds"]
            else:
                raise ValueError(method)
            scored = metrics.score_synthetic(metrics.read_rig(rig_path), hair, layout)
            entry["summary"] = scored["summary"]
            entry["per_kind"] = scored["per_kind"]
        except Exception as exc:  # a failing method is a row, not a crash
            entry["error"] = f"{type(exc).__name__}: {exc}"[:300]
            entry["trace"] = traceback.format_exc()[-3000:]
        out.append(entry)
    return out


def table(results: list[dict]) -> str:
    head = ["case", "method", *[c for c, _ in COLUMNS], "seconds"]
    rows = []
    for r in results:
        if "error" in r:
            rows.append(
                [r["case"], r["method"], f"FAILED: {r['error'][:90]}", *[""] * (len(COLUMNS))]
            )
            continue
        s = r["summary"]
        rows.append([r["case"], r["method"], *[s[k] for _, k in COLUMNS], r.get("seconds", "")])
    return fmt_table(head, rows)


def plot(results: list[dict], path: Path) -> Path | None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    names = list(dict.fromkeys(r["case"] for r in results))
    methods = list(dict.fromkeys(r["method"] for r in results))
    fig, axes = plt.subplots(1, 3, figsize=(15, 0.45 * len(names) + 2), sharey=True)
    for ax, key, title in zip(
        axes,
        ("covered_share", "axis_error_mean", "leak_max"),
        ("strands covered (share)", "axis error (x radius)", "leak max (x strand length)"),
    ):
        h = 0.8 / len(methods)
        for k, m in enumerate(methods):
            vals = []
            for n in names:
                r = next((r for r in results if r["case"] == n and r["method"] == m), None)
                vals.append(r["summary"][key] if r and "summary" in r else float("nan"))
            ax.barh([i + k * h for i in range(len(names))], vals, height=h, label=m)
        ax.set_title(title)
        ax.grid(axis="x", alpha=0.3)
    axes[0].set_yticks([i + 0.4 - 0.4 / len(methods) for i in range(len(names))], names)
    axes[0].invert_yaxis()
    axes[-1].legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="rig quality on synthetic hair")
    ap.add_argument("--smoke", action="store_true", help="one small case")
    ap.add_argument("--methods", default="hairrig,oracle,skeletor-wavefront,skeletor-teasar")
    args = ap.parse_args(argv)
    methods = [m for m in args.methods.split(",") if m]
    notes = {}
    why = rigger_available()
    if "hairrig" in methods and why:
        notes["hairrig"] = why
        methods.remove("hairrig")
    work = OUT / ("quality_smoke" if args.smoke else "quality")
    work.mkdir(parents=True, exist_ok=True)
    results = []
    for name, kw, split in cases(args.smoke):
        results += run_case(name, kw, split, methods, work)
    text = table(results)
    print(text)
    for k, v in notes.items():
        print(f"\n{k}: not run: {v}")
    stem = "quality_smoke" if args.smoke else "quality"
    # the full run draws the README's picture; a smoke run stays in out/
    png = plot(results, (OUT if args.smoke else RESULTS) / f"{stem}.png")
    write_json(
        OUT / f"{stem}.json",
        {"results": results, "table": text, "notes": notes, "plot": str(png) if png else None},
    )
    # skeletor is an optional peer (the bench extra); the rigger not importing is a failure
    missing = [m for m in methods if m.startswith("skeletor")] if peers.skeletor_available() else []
    not_run = [{"method": "hairrig", "error": notes["hairrig"]}] if "hairrig" in notes else []
    return finish("quality", results + not_run, unavailable=missing)


if __name__ == "__main__":
    raise SystemExit(main())
