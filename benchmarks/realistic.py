"""Rig quality on realistic synthetic hair with known locks (``hairrig_usd.testing.realistic``).

A fixed, seeded suite: every style of the generator (each lock kind, fused cap with bangs, twin
tails as one surface, tails-only cuts, capes, whole characters) over several seeds, spaces (Y-up
metres, Z-up centimetres, MMD units) and export defects (fragmented triangulation, UV seams,
duplicate shells, noise, UVs dropped, a low-poly head of a game or parts kit: 90-500
triangles). Each head is written as a USD stage and as OBJ; the
rigger runs as ``usdrig <file> --all`` (the OBJ cases through the OBJ adapter, with the space's
``--up-axis`` and ``--units``), and the *written layer* is scored with
``benchmarks.metrics.score_locks``:

* chains / lock: generated chains given to a lock over its truth chains (a finger, a cape band
  each count one); target <= 1.1;
* recall 5% / 2.5%: truth chains with a generated chain running along them root to tip, at a
  mean distance under 5% / 2.5% of the hair's diagonal (the rule of ``benchmarks/real.py``);
* a chain is given to the lock that holds most of its joints: a joint is in the lock of its
  nearest face (a two-column card has no vertex down its middle);
* axis error: mean distance of a chain's bones to its lock's truth centre line, in lock radii;
* roots right: chains that run from the root to the tip of their lock;
* leak >1%: chains whose first joint, turned 40 degrees, moves another lock's vertex by more
  than 1% of the lock's length; leak max: the largest such move;
* joints / chain; rigid pieces (the scalp cap, the twin tails' band) count the chains spent on
  them.

``oracle`` (the truth chains with weights by lock, written like a peer) must score perfectly: a
check on the instrument. ``hairrig-head`` (not run by default) is the rigger told the true head
centre (``--head-center``): what is left of its root errors without the head estimate.

    python -m benchmarks.realistic            # the whole suite (a few minutes)
    python -m benchmarks.realistic --smoke    # two small heads, seconds
    python -m benchmarks.realistic --styles bob,tails_only --methods hairrig,hairrig-head

Writes ``benchmarks/out/realistic.json`` (``realistic_smoke.json``). Exit 1 when a row of the
rigger misses a target, 2 when the oracle does (the metrics are wrong), 0 otherwise.
"""

from __future__ import annotations

import argparse
import time
import traceback
from dataclasses import replace
from pathlib import Path

from benchmarks import metrics, oracle, rigio
from benchmarks.common import OUT, fmt_table, rigger_available, run_rigger, write_json
from hairrig_usd.testing import realistic as R
from hairrig_usd.testing.usdstage import write_realistic_stage

SPACE_ARGS = {  # what an OBJ reader must be told about each space
    "vrm": ["--up-axis", "Y", "--units", "m"],
    "zup_cm": ["--up-axis", "Z", "--units", "cm"],
    "mmd": ["--up-axis", "Y", "--units", "0.08"],
    "part": ["--up-axis", "Y", "--units", "m"],
}

TARGETS = {  # column: (test, text)
    "chains_per_lock": (lambda v: v <= 1.1, "<= 1.1"),
    "recall_5": (lambda v: v >= 0.9, ">= 0.9"),
    "recall_2_5": (lambda v: v >= 0.7, ">= 0.7"),
    "root_first_share": (lambda v: v >= 0.95, ">= 0.95"),
    "leak_over_1pct": (lambda v: v <= 0.05, "<= 0.05"),
    "joints_per_chain": (lambda v: 2.0 <= v <= 8.0, "2..8"),
}
RIGID_TARGET = 0.25  # chains spent on a rigid piece, per piece


def cases(smoke: bool) -> list[dict]:
    """Case dicts: name, style, seed, space, defects, n_locks, route ("usd" or "obj")."""
    if smoke:
        return [
            dict(
                name="open_tube/vrm",
                style="open_tube",
                seed=0,
                space="vrm",
                defects=R.EXPORT,
                n_locks=3,
                route="usd",
            ),
            dict(
                name="tails_only/zup_cm/obj",
                style="tails_only",
                seed=0,
                space="zup_cm",
                defects=R.EXPORT,
                n_locks=2,
                route="obj",
            ),
        ]
    out = []
    no_uv = replace(R.EXPORT, uv="none")
    variants = [  # seed, space, defects, route, label
        (0, "vrm", R.EXPORT, "usd", "export"),
        (1, "zup_cm", R.HEAVY, "obj", "heavy"),
        (2, "mmd", no_uv, "usd", "no uv"),
        (3, "part", R.EXPORT, "obj", "export"),  # the OBJ route without the heavy damage
        (4, "part", R.LOW_POLY, "usd", "low poly"),  # a game or parts-kit head
    ]
    for style in R.STYLES:
        for seed, space, defects, route, label in variants:
            d = R.CLEAN if style == "clean" and seed == 0 else defects
            out.append(
                dict(
                    name=f"{style}/{space}/{label}" + ("/obj" if route == "obj" else ""),
                    style=style,
                    seed=seed,
                    space=space,
                    defects=d,
                    n_locks=8,
                    route=route,
                )
            )
    return out


def run_case(case: dict, methods: list[str], work: Path) -> list[dict]:
    hair = R.make_head(
        case["style"],
        case["seed"],
        space=case["space"],
        defects=case["defects"],
        n_locks=case["n_locks"],
    )
    stem = case["name"].replace("/", "_").replace(" ", "_")
    usda = write_realistic_stage(work / f"{stem}.usda", hair)
    obj = Path(R.write_obj(work / f"{stem}.obj", hair))
    out = []
    for method in methods:
        rig_path = work / f"{stem}.{method}.usda"
        entry = {
            "case": case["name"],
            "method": method,
            "style": case["style"],
            "faces": hair.n_faces,
            "locks": len(hair.rigged_locks),
            "truth_chains": sum(len(lk.chains) for lk in hair.locks),
        }
        try:
            t0 = time.perf_counter()
            if method in ("hairrig", "hairrig-head"):
                src = obj if case["route"] == "obj" else usda
                extra = ["--all"] + (SPACE_ARGS[case["space"]] if case["route"] == "obj" else [])
                if method == "hairrig-head":  # told where the head is (tails-only: still true)
                    extra += ["--head-center", ",".join(f"{v:.9g}" for v in hair.head_center)]
                rep = run_rigger(src, rig_path, work / f"{stem}.report.json", extra)
                entry["seconds"] = rep["seconds"]
                entry["head_center"] = rep.get("head_center")
                entry["root_method"] = rep.get("root_method")
            elif method == "oracle":
                layout = metrics.locks_layout(hair)
                chains, w = oracle.oracle_locks(hair, layout)
                rigio.write_rig(usda, rig_path, chains, w, hair.head_center)
                entry["seconds"] = time.perf_counter() - t0
            else:
                raise ValueError(method)
            reading = metrics.read_rig(rig_path)
            layout = metrics.layout_by_name(reading, hair)
            if sum(hi - lo for lo, hi in layout.values()) != len(hair.points):
                raise ValueError(f"rig binds {sorted(layout)}, not every prim of the head")
            scored = metrics.score_locks(reading, hair, layout)
            entry.update(
                locks_rows=scored["locks"],
                truth_rows=scored["truth"],
                chain_rows=scored["chains"],
                summary=scored["summary"],
                joints=len(reading.joints),
            )
        except Exception as exc:  # a failing method is a row, not a crash
            entry["error"] = f"{type(exc).__name__}: {exc}"[:300]
            entry["trace"] = traceback.format_exc()[-3000:]
        out.append(entry)
    return out


def fails(row: dict) -> list[str]:
    """The targets a kind row misses."""
    if not row.get("rigged", True):
        return (
            [f"chains on rigid {row['chains_on']}"]
            if row["chains_on"] > RIGID_TARGET * row["locks"]
            else []
        )
    bad = []
    for key, (ok, text) in TARGETS.items():
        v = row.get(key)
        if v is None or v != v or not ok(v):  # NaN fails
            bad.append(f"{key} {text}")
    return bad


COLUMNS = [
    ("locks", "locks"),
    ("truth", "truth_chains"),
    ("chains", "chains"),
    ("chains/lock", "chains_per_lock"),
    ("no chain", "locks_without_chain"),
    ("recall 5%", "recall_5"),
    ("recall 2.5%", "recall_2_5"),
    ("any dir 5%", "recall_5_any_direction"),
    ("axis err", "axis_error_mean"),
    ("roots right", "root_first_share"),
    ("leak >1%", "leak_over_1pct"),
    ("leak max", "leak_max"),
    ("joints/chain", "joints_per_chain"),
]


def kind_table(results: list[dict], method: str) -> tuple[str, dict, list[str]]:
    """Markdown table per lock kind over every case of ``method``; its rows; failing kinds."""
    lr, tr, cr = [], [], []
    for r in results:
        if r["method"] == method and "summary" in r:
            lr += r["locks_rows"]
            tr += r["truth_rows"]
            cr += r["chain_rows"]
    table = metrics.lock_kind_table(lr, tr, cr)
    order = [k for k in R.LOCK_KINDS if k in table] + ["all"]
    rows, failing = [], []
    for k in order:
        row = table[k]
        bad = fails(row)
        if bad and k != "all":
            failing.append(k)
        if row.get("rigged", True):
            rows.append([k, *[row[c] for _, c in COLUMNS], "; ".join(bad) or "ok"])
        else:  # a rigid piece: how many chains were spent on it, and what they move
            vals = {
                "locks": row["locks"],
                "truth_chains": 0,
                "chains": row["chains_on"],
                "leak_max": row["leak_max"],
            }
            rows.append([k, *[vals.get(c, "") for _, c in COLUMNS], "; ".join(bad) or "ok"])
    if table["outside"]["chains"]:
        vals = {"chains": table["outside"]["chains"], "leak_max": table["outside"]["leak_max"]}
        rows.append(["(outside any lock)", *[vals.get(c, "") for _, c in COLUMNS], ""])
    head = ["kind", *[c for c, _ in COLUMNS], "targets"]
    return fmt_table(head, rows), table, failing


def case_table(results: list[dict], method: str) -> str:
    head = [
        "case",
        "faces",
        "locks",
        "truth",
        "chains",
        "chains/lock",
        "recall 5%",
        "recall 2.5%",
        "roots right",
        "leak >1%",
        "joints/chain",
        "outside",
        "seconds",
    ]
    rows = []
    for r in results:
        if r["method"] != method:
            continue
        if "error" in r:
            rows.append([r["case"], r["faces"], f"FAILED: {r['error'][:100]}"])
            continue
        s = r["summary"]
        outside = sum(1 for c in r["chain_rows"] if c["lock"] < 0)
        rows.append(
            [
                r["case"],
                r["faces"],
                s["locks"],
                s["truth_chains"],
                s["chains"],
                s["chains_per_lock"],
                s["recall_5"],
                s["recall_2_5"],
                s["root_first_share"],
                s["leak_over_1pct"],
                s["joints_per_chain"],
                outside,
                r.get("seconds", ""),
            ]
        )
    return fmt_table(head, rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="rig quality on realistic synthetic hair")
    ap.add_argument("--smoke", action="store_true", help="two small heads")
    ap.add_argument("--methods", default="hairrig,oracle", help="also: hairrig-head")
    ap.add_argument("--styles", default="", help="only these generator styles (comma-separated)")
    args = ap.parse_args(argv)
    methods = [m for m in args.methods.split(",") if m]
    notes = {}
    why = rigger_available()
    for m in ("hairrig", "hairrig-head"):
        if m in methods and why:
            notes[m] = why
            methods.remove(m)
    stem = "realistic_smoke" if args.smoke else "realistic"
    work = OUT / stem
    work.mkdir(parents=True, exist_ok=True)
    results = []
    only = {x for x in args.styles.split(",") if x}
    for case in cases(args.smoke):
        if not only or case["style"] in only:
            results += run_case(case, methods, work)
    text, status, tables = [], 0, {}
    for method in methods:
        kt, table, failing = kind_table(results, method)
        tables[method] = {"per_kind": table, "failing": failing}
        crashed = [r["case"] for r in results if r["method"] == method and "error" in r]
        text += [
            f"## {method}: per lock kind",
            "",
            kt,
            "",
            f"## {method}: per case",
            "",
            case_table(results, method),
            "",
        ]
        if failing or crashed:
            text.append(
                f"{method}: misses targets on {', '.join(failing) or '-'}"
                + (f"; crashed on {', '.join(crashed)}" if crashed else "")
            )
            text.append("")
            status = max(status, 2 if method == "oracle" else 1)
    for k, v in notes.items():
        text.append(f"{k}: not run: {v}")
    print("\n".join(text))
    slim = [{k: v for k, v in r.items() if k != "trace"} for r in results]
    write_json(
        OUT / f"{stem}.json",
        {
            "results": slim,
            "tables": tables,
            "table": "\n".join(text),
            "notes": notes,
            "status": status,
        },
    )
    return status


if __name__ == "__main__":
    raise SystemExit(main())
