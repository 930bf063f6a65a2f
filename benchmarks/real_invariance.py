"""Real hair written another way: does the rig notice what should not matter?

Every model of ``../shared/data/real`` is rigged in process (``pipeline.run``, the defaults, as
``usdrig --all``) as read, and then as another exporter or unit would write it
(:mod:`hairrig_usd.testing.variants`): points and faces renumbered, every polygon stored as
triangles, in centimetres (x100), mirrored left to right, and turned 35 degrees about the up
axis (which changes the bounding box every length is a fraction of). Chains found on a moved
variant are moved back and judged against the authored chains as :mod:`benchmarks.real`
judges them. "same rig" counts the models whose chains are the original's, joint for joint
(to 1e-6 of the hair's size): renumbering, triangles and units must give 7 of 7; a mirror or
a turn orders the points another way, and the table shows how much the ties then move.

The 80 heads of :mod:`benchmarks.realistic` are rigged the same ways (in process, without the
scoring): their chain count in all, and how many heads got the same rig.

    python -m benchmarks.real_invariance [--only MODEL ...] [--no-realistic]

Skips (exit 0) when the data folder is absent. Writes ``benchmarks/out/real_invariance.json``.
"""

from __future__ import annotations

import time

import numpy as np

from benchmarks import metrics, real
from benchmarks.common import OUT, fmt_table, real_models_args, write_json
from hairrig_usd.testing import variants as V

VARIANTS = ("as read", "renumbered", "triangles", "centimetres", "mirrored", "turned 35°")


def _variant(name: str, meshes: list, up: np.ndarray) -> tuple[list, np.ndarray]:
    """The meshes as ``name`` writes them, and the matrix taking their points back."""
    if name == "renumbered":
        return [V.renumbered(m, seed=1) for m in meshes], np.eye(3)
    if name == "triangles":
        return [V.triangulated(m) for m in meshes], np.eye(3)
    mat = {
        "as read": np.eye(3),
        "centimetres": 100.0 * np.eye(3),
        "mirrored": np.diag([-1.0, 1.0, 1.0]),
        "turned 35°": V.turn_about(up, 35.0),
    }[name]
    return [V.transformed(m, mat) for m in meshes], np.linalg.inv(mat)


def _rig_each(meshes: list, up: np.ndarray):
    """(variant, chains moved back, seconds, same rig as read) for every variant."""
    from hairrig_usd import pipeline
    from hairrig_usd.params import ChainParams, RigParams

    params = RigParams(chains=ChainParams(up=tuple(map(float, up))))
    size = float(np.linalg.norm(np.ptp(np.concatenate([m.points for m in meshes]), axis=0)))
    first = None
    for name in VARIANTS:
        moved, back = _variant(name, meshes, up)
        t0 = time.perf_counter()
        rig = pipeline.run(moved, params)
        seconds = time.perf_counter() - t0
        chains = [c.joints @ back.T for c in rig.chains]
        first = chains if first is None else first
        yield name, chains, seconds, V.same_chains(first, chains, 1e-6 * size)


def _realistic() -> dict[str, dict]:
    """Per variant: the realistic suite's chains in all and the heads rigged the same."""
    from benchmarks.realistic import cases
    from hairrig_usd.testing import realistic as R

    out = {v: {"chains": 0, "same": 0, "heads": 0} for v in VARIANTS}
    for case in cases(smoke=False):
        hair = R.make_head(
            case["style"], case["seed"], space=case["space"], defects=case["defects"],
            n_locks=case["n_locks"],
        )  # fmt: skip
        for name, chains, _, same in _rig_each(hair.meshes(), np.asarray(hair.up, float)):
            row = out[name]
            row["chains"] += len(chains)
            row["heads"] += 1
            row["same"] += same
    return out


def main(argv: list[str] | None = None) -> int:
    args = real_models_args(
        "real_invariance", "the rig under renumbering, units and mirrors", argv,
        extra=[("--no-realistic", "leave out the realistic heads")],
    )  # fmt: skip
    if isinstance(args, int):
        return args
    by_variant: dict[str, list[dict]] = {v: [] for v in VARIANTS}
    for model in real.models(args.data, tuple(args.only)):
        meshes, up = real.hair_meshes(model)
        j = real.judge(model, [(m.name, m.points, m.face_counts, m.face_indices) for m in meshes])
        for name, chains, seconds, same in _rig_each(meshes, up):
            row = metrics.recall_summary(metrics.match_authored(j.judged, chains, j.diag))
            row.update(
                model=model.name, generated=len(chains), joints=int(sum(map(len, chains))),
                authored=len(j.authored), authored_joints=j.n_joints, seconds=seconds, same=same,
            )  # fmt: skip
            by_variant[name].append(row)
    rows = []
    for name, got in by_variant.items():
        pool = real._pool(got)
        rows.append(
            [
                name, pool["recall_5"], pool["recall_2_5"], pool["roots_right_share"],
                f"{pool['generated']} / {pool['authored']}",
                f"{pool['joints']} / {pool['authored_joints']}",
                f"{sum(r['same'] for r in got)} / {len(got)}",
                ", ".join(f"{r['model']} {r['generated']}" for r in got if not r["same"]) or "-",
            ]
        )  # fmt: skip
    head = [
        "written as", "recall 5%", "recall 2.5%", "roots right", "chains / authored",
        "joints / authored", "same rig", "models that moved (their chains)",
    ]  # fmt: skip
    text = fmt_table(head, rows)
    heads = {} if args.no_realistic else _realistic()
    if heads:
        text += "\n\nthe realistic suite's heads\n\n" + fmt_table(
            ["written as", "chains", "same rig"],
            [[n, r["chains"], f"{r['same']} / {r['heads']}"] for n, r in heads.items()],
        )
    print(text)
    write_json(
        OUT / "real_invariance.json", {"variants": by_variant, "realistic": heads, "table": text}
    )
    must = ("as read", "renumbered", "triangles", "centimetres")
    broken = [n for n in must if not all(r["same"] for r in by_variant[n])]
    broken += [f"{n} (realistic)" for n in must if heads and heads[n]["same"] < heads[n]["heads"]]
    if broken:
        print(f"real_invariance: the rig changed when written as: {', '.join(broken)}")
    return 1 if broken else 0


if __name__ == "__main__":
    raise SystemExit(main())
