"""Real hair with authored bones, with and without a chain budget.

The same scoring as :mod:`benchmarks.real` (recall of authored chains at 5% / 2.5% of the
hair's diagonal, root to tip the right way), for ``usdrig --all`` unbudgeted and with
``--max-chains`` set to the number of authored chains (and, for the curve, half and twice it):
how well the budget keeps the chains an artist would keep.

    python -m benchmarks.real_budget

Skips (exit 0) when ``../shared/data/real`` is absent (exit 1 under ``HAIRRIG_REQUIRE_DATA=1``).
Writes ``benchmarks/out/real_budget.json``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from benchmarks import metrics
from benchmarks.common import OUT, REAL, data_absent, finish, fmt_table, run_rigger, write_json
from benchmarks.real import MODELS, obj_to_usda, score, stage_meshes


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="authored-chain recall under a chain budget")
    ap.add_argument("--data", type=Path, default=REAL)
    args = ap.parse_args(argv)
    if (absent := data_absent("real_budget", args.data)) is not None:
        return absent
    work = OUT / "real_budget"
    work.mkdir(parents=True, exist_ok=True)
    rows, results = [], []
    for name, (up, mpu) in MODELS.items():
        authored = metrics.authored_chains(
            json.loads((args.data / f"{name}.hair_bones.json").read_text())
        )
        usda = obj_to_usda(args.data / f"{name}.hair.obj", work / f"{name}.usda", up, mpu)
        pts = np.concatenate([m[1] for m in stage_meshes(usda)])
        n = len(authored)
        for budget in (None, max(1, n // 2), n, 2 * n):
            extra = ["--all"] + ([] if budget is None else ["--max-chains", str(budget)])
            tag = "none" if budget is None else str(budget)
            out = work / f"{name}.b{tag}.usda"
            rep = run_rigger(usda, out, work / f"{name}.b{tag}.json", extra)
            res = score(out, authored, pts)
            res.update(model=name, budget=tag, authored=n, seconds=rep["seconds"])
            results.append(res)
            rows.append(
                [
                    name,
                    tag,
                    n,
                    res["generated"],
                    res["joints"],
                    res["recall_5"],
                    res["recall_2_5"],
                    res["recall_5_any_direction"],
                    res["distance_mean"],
                ]
            )
    head = [
        "model",
        "max chains",
        "authored",
        "generated",
        "joints",
        "recall 5%",
        "recall 2.5%",
        "recall 5% any dir",
        "mean dist/diag",
    ]
    text = fmt_table(head, rows)
    print(text)
    write_json(OUT / "real_budget.json", {"results": results, "table": text})
    return finish("real_budget", results)


if __name__ == "__main__":
    raise SystemExit(main())
