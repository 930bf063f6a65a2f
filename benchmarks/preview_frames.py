"""A few frames of the baked preview on real hair, and the spring defaults it used.

Seed-san's hair (``../shared/data/real/seedsan.hair.obj``, centimetres, +Z up) is rigged with
``usdrig --all`` and previewed with a head turn (``--preview turn``); the skinned hair is read
back through UsdSkel at a few frames and drawn from above and from the side
(``benchmarks/results/preview_frames.png``). Prints the spring defaults per chain kind as set
from the chains' length and thickness, and the preview's timings.

    python -m benchmarks.preview_frames [--motion turn] [--frames 1,8,15,24,40]

Skips (exit 0, says so) when the data folder is absent, and fails instead under
``HAIRRIG_REQUIRE_DATA=1`` (``benchmarks.common.data_absent``). Needs matplotlib (the ``bench``
extra).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from benchmarks.common import OUT, REAL, data_absent, exit_status, fmt_table, write_json

RESULTS = Path(__file__).with_name("results")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--motion", default="turn")
    ap.add_argument("--frames", default="1,8,15,24,40")
    ap.add_argument("--model", default="seedsan")
    args = ap.parse_args(argv)
    if (absent := data_absent("preview_frames", REAL)) is not None:
        return absent
    obj = REAL / f"{args.model}.hair.obj"
    if not obj.is_file():
        return exit_status("preview_frames", [f"{obj} not found"])
    import hairrig_adapters
    from pxr import Usd

    import hairrig_usd
    from hairrig_usd.testing.pose import animated
    from hairrig_usd.usd.preview import hair_skeletons

    OUT.mkdir(parents=True, exist_ok=True)
    usda = OUT / f"{args.model}.usda"
    stage = hairrig_adapters.load(obj, hairrig_adapters.AdapterOptions("Z", 0.01))
    stage.GetRootLayer().Export(str(usda))
    t0 = time.perf_counter()
    result = hairrig_usd.rig(usda, all_meshes=True)
    t_rig = time.perf_counter() - t0
    frames = [int(f) for f in args.frames.split(",")]
    t0 = time.perf_counter()
    preview = hairrig_usd.api.preview(
        result.output, motion=args.motion, frames=max(frames), input_path=usda
    )
    t_preview = time.perf_counter() - t0

    # The defaults per chain shape (what a lock's skin is like), as the rig set them.
    springs = result.rig.springs
    rows = []
    mpu = 0.01
    for kind in ("belt", "sheet", "pillar", "blob"):
        pick = [(c, s) for c, s in zip(result.rig.chains, springs.chains) if c.shape == kind]
        if not pick:
            continue
        lengths = np.array([np.linalg.norm(np.diff(c.joints, axis=0), axis=1).sum() for c, _ in
                            pick]) * mpu * 100  # fmt: skip
        k = np.array([s.stiffness for _, s in pick])
        c = np.array([s.damping for _, s in pick])
        hz = np.sqrt(k) / (2 * np.pi)
        rows.append([
            kind, len(pick), f"{lengths.min():.1f}-{lengths.max():.1f}",
            f"{hz.min():.2f}-{hz.max():.2f}", f"{k.min():.0f}-{k.max():.0f}",
            f"{(c / (2 * np.sqrt(k))).mean():.2f}", f"{pick[0][1].gravity:g}",
            f"{min(s.radius for _, s in pick) * mpu * 100:.2f}-"
            f"{max(s.radius for _, s in pick) * mpu * 100:.2f}",
        ])  # fmt: skip
    print(f"{args.model}: {len(result.rig.chains)} chains, rig {t_rig:.2f} s, "
          f"preview ({args.motion}, {max(frames)} frames) {t_preview:.2f} s")  # fmt: skip
    print(fmt_table(["kind", "chains", "length cm", "Hz", "stiffness 1/s²", "damping ratio",
                     "gravity", "radius cm"], rows))  # fmt: skip

    view = Usd.Stage.Open(str(preview))
    joints, points = animated(view, frames)
    (hs,) = hair_skeletons(view)
    (xyz,) = joints.values()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(frames), figsize=(3.0 * len(frames), 6.4))
    allp = np.concatenate([p[0] for p in points.values()])
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    pad = 0.15 * (hi - lo).max()
    for col, f in enumerate(frames):
        for row, (a, b, label) in enumerate(((0, 1, "top (x, y)"), (1, 2, "side (y, z)"))):
            ax = axes[row, col]
            for p in points.values():
                ax.scatter(p[col][:, a], p[col][:, b], s=0.3, c="#8a5a44", alpha=0.35,
                           linewidths=0)  # fmt: skip
            for s, n in zip(hs.chains.starts + hs.start, hs.chains.counts):
                seg = xyz[col][s : s + n]
                ax.plot(seg[:, a], seg[:, b], "-", c="#1f5fbf", lw=0.7)
            ax.set_xlim(lo[a] - pad, hi[a] + pad)
            ax.set_ylim(lo[b] - pad, hi[b] + pad)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            if row == 0:
                ax.set_title(f"frame {f}")
            if col == 0:
                ax.set_ylabel(label)
    fig.suptitle(f"{args.model}: usdrig --preview {args.motion} (hair through UsdSkel, "
                 f"joints blue)")  # fmt: skip
    fig.tight_layout()
    RESULTS.mkdir(exist_ok=True)
    png = RESULTS / "preview_frames.png"
    fig.savefig(png, dpi=110)
    print(f"wrote {png}")
    write_json(OUT / "preview_frames.json", {"model": args.model, "rig_s": t_rig,
               "preview_s": t_preview, "defaults": rows})  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
