"""Issue 5's before/after: tubes rigged with belts only (``--no-pillars``) and with pillars.

    python -m benchmarks.pillars_effect

Prints axis error and chains per strand for tube-like strands, scored on the written layers
with the same metrics as ``benchmarks.quality``.
"""

from __future__ import annotations

import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import hairrig_usd
from hairrig_usd.testing.synth import make_hair
from hairrig_usd.testing.usdstage import write_stage

from . import metrics
from .common import exit_status

CASES = {
    "tube": dict(kinds=("tube",)),
    "tube triangulated": dict(kinds=("tube",), triangulate=True, split_seams=True),
    "tube_tip": dict(kinds=("tube_tip",)),
    "flat_bundle": dict(kinds=("flat_bundle",)),
    "curly": dict(kinds=("curly",)),
}


def main() -> int:
    rows = []
    failures: list[str] = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, kw in CASES.items():
            hair = make_hair(n_strands=12, seed=5, **kw)
            src = write_stage(Path(tmp) / f"{name.replace(' ', '_')}.usda", hair)
            layout = metrics.synth_layout(hair)
            for pillars in (False, True):
                base = hairrig_usd.RigParams()
                params = replace(base, pillars=replace(base.pillars, enabled=pillars))
                out = Path(tmp) / f"{src.stem}.{pillars}.usda"
                rig = "pillars" if pillars else "belts only"
                try:
                    hairrig_usd.rig(src, out, params=params)
                    s = metrics.score_synthetic(metrics.read_rig(out), hair, layout)["summary"]
                except Exception as exc:  # a failing case is a row, and a non-zero exit
                    failures.append(f"{name} {rig}: {type(exc).__name__}: {exc}")
                    s = {}
                rows.append((name, rig, s))
    keys = [
        ("covered", "covered_share"),
        ("ch/strand", "chains_per_strand"),
        ("outside", "chains_outside"),
        ("axis err", "axis_error_mean"),
        ("leak max", "leak_max"),
        ("follow", "follow_mean"),
    ]
    head = ["case", "rig"] + [k for k, _ in keys]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for name, rig, s in rows:
        vals = [f"{s.get(k, float('nan')):.3g}" for _, k in keys]
        print(f"| {name} | {rig} | " + " | ".join(vals) + " |")
    return exit_status("pillars_effect", failures)


if __name__ == "__main__":
    sys.exit(main())
