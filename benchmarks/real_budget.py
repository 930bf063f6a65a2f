"""Real hair with authored bones, with and without a chain budget.

The same judging and scoring as :mod:`benchmarks.real` (recall of the authored chains the hair
surrounds, at 5% / 2.5% of the hair's diagonal, root to tip the right way), for ``usdrig --all``
unbudgeted and with ``--max-chains`` at half, once and twice the number of authored chains: how
well the budget keeps the chains an artist would keep.

    python -m benchmarks.real_budget [--only MODEL ...]

Skips (exit 0) when ``../shared/data/real`` is absent (exit 1 under ``HAIRRIG_REQUIRE_DATA=1``).
Writes ``benchmarks/out/real_budget.json``.
"""

from __future__ import annotations

from benchmarks import real
from benchmarks.common import OUT, finish, fmt_table, real_models_args, run_rigger, write_json


def main(argv: list[str] | None = None) -> int:
    args = real_models_args("real_budget", "authored-chain recall under a chain budget", argv)
    if isinstance(args, int):
        return args
    work = OUT / "real_budget"
    work.mkdir(parents=True, exist_ok=True)
    rows, results = [], []
    for model in real.models(args.data, tuple(args.only)):
        usda = real.obj_to_usda(model.obj, work / f"{model.name}.usda", model.up, model.mpu)
        j = real.judge(model, real.stage_meshes(usda))
        judged, diag = j.judged, j.diag
        n = len(judged)
        for budget in (None, max(1, n // 2), n, 2 * n):
            extra = ["--all"] + ([] if budget is None else ["--max-chains", str(budget)])
            tag = "none" if budget is None else str(budget)
            entry = {"model": model.name, "budget": tag, "authored": n}
            try:
                out = work / f"{model.name}.b{tag}.usda"
                rep = run_rigger(usda, out, work / f"{model.name}.b{tag}.json", extra)
                res = real._score(out, judged, diag)
                entry.update({k: v for k, v in res.items() if k != "chains_xyz"})
                entry["seconds"] = rep["seconds"]
            except Exception as exc:
                entry["error"] = f"{type(exc).__name__}: {exc}"[:300]
            results.append(entry)
            if "error" in entry:
                rows.append([model.name, tag, n, f"FAILED: {entry['error'][:80]}"])
                continue
            rows.append(
                [
                    model.name,
                    tag,
                    f"{entry['judged']} / {n}",
                    entry["generated"],
                    entry["joints"],
                    entry["recall_5"],
                    entry["recall_2_5"],
                    entry["roots_right_share"],
                    entry["seconds"],
                ]
            )
    head = [
        "model", "budget", "judged / authored", "chains", "joints", "recall 5%", "recall 2.5%",
        "roots right", "seconds",
    ]  # fmt: skip
    text = fmt_table(head, rows)
    print(text)
    write_json(OUT / "real_budget.json", {"results": results, "table": text})
    return finish("real_budget", results)


if __name__ == "__main__":
    raise SystemExit(main())
