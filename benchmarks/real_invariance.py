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

The 64 heads of :mod:`benchmarks.realistic` are rigged the same ways (in process, without the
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


def _params(up: np.ndarray):
    from hairrig_usd.params import ChainParams, RigParams

    return RigParams(chains=ChainParams(up=tuple(map(float, up))))


def _realistic(run, params_for) -> dict[str, dict]:
    """Per variant: the realistic suite's chains in all and the heads rigged the same."""
    from benchmarks.realistic import cases
    from hairrig_usd.testing import realistic as R

    out = {v: {"chains": 0, "same": 0, "heads": 0} for v in VARIANTS}
    for case in cases(smoke=False):
        hair = R.make_head(
            case["style"], case["seed"], space=case["space"], defects=case["defects"],
            n_locks=case["n_locks"],
        )  # fmt: skip
        meshes, up = hair.meshes(), np.asarray(hair.up, float)
        first = None
        for name in VARIANTS:
            moved, back = _variant(name, meshes, up)
            chains = [c.joints @ back.T for c in run(moved, params_for(up)).chains]
            first = chains if first is None else first
            row = out[name]
            row["chains"] += len(chains)
            row["heads"] += 1
            row["same"] += V.same_chains(first, chains, 1e-6 * hair.diag)
    return out


def main(argv: list[str] | None = None) -> int:
    args = real_models_args(
        "real_invariance", "the rig under renumbering, units and mirrors", argv,
        extra=[("--no-realistic", "leave out the realistic heads")],
    )  # fmt: skip
    if isinstance(args, int):
        return args
    import hairrig_adapters
    from pxr import Usd

    from hairrig_usd import pipeline
    from hairrig_usd.usd import read

    by_variant: dict[str, list[dict]] = {v: [] for v in VARIANTS}
    for model in real.models(args.data, tuple(args.only)):
        stage = hairrig_adapters.load(
            model.obj, hairrig_adapters.AdapterOptions(model.up, model.mpu)
        )
        sel = read.Selection(all_meshes=True)
        meshes = [h.mesh for h in read.read_hair(stage, sel, Usd.TimeCode.Default(), model.name)]
        up = np.asarray(read.up_vector(stage), float)
        pts = np.concatenate([m.points for m in meshes])
        offs = np.cumsum([0] + [len(m.points) for m in meshes])
        tris = np.concatenate(
            [real.fan(m.face_counts, m.face_indices) + o for m, o in zip(meshes, offs)]
        )
        diag = float(np.linalg.norm(np.ptp(pts, axis=0)))
        judged = metrics.judge_authored(metrics.authored_chains(model.bones), pts, tris, diag)
        params = _params(up)
        first = None
        for name in VARIANTS:
            moved, back = _variant(name, meshes, up)
            t0 = time.perf_counter()
            rig = pipeline.run(moved, params)
            seconds = time.perf_counter() - t0
            chains = [c.joints @ back.T for c in rig.chains]
            first = chains if first is None else first
            row = metrics.recall_summary(metrics.match_authored(judged, chains, diag))
            row.update(
                model=model.name, generated=len(chains), joints=int(sum(map(len, chains))),
                authored=len(metrics.authored_chains(model.bones)),
                authored_joints=int(model.bones.get("n_hair_joints") or 0), seconds=seconds,
                same=V.same_chains(first, chains, 1e-6 * diag),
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
    heads = {} if args.no_realistic else _realistic(pipeline.run, params_for=_params)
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
