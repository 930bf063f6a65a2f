"""Speed of the belt phase (prints a table).

    /work/venv/bin/python benchmarks/bench_belts.py [--repeat 3] [--sizes 25000 100000 ...]

Two meshes per size, built as QuadMesh directly (untimed):

* ``cards``: bent, jittered cards of 4 x 50 quads side by side, with every fifth one a tube of
  8 sides (long quads) and every seventh a tube of short, wide quads (the ring rule's case);
* ``synth``: the synthetic hair of :func:`hairrig_usd.testing.synth.scaled_hair` (ribbons,
  cards, tubes, tipped tubes, flat bundles), welded and quad-checked by ``preprocess``.

Wall time and process CPU time are the best of ``--repeat`` runs (other work on the machine
shows in the wall time).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from hairrig_usd.params import BeltParams
from hairrig_usd.stages.belts import find_belts
from hairrig_usd.testing.meshgen import quad_mesh
from hairrig_usd.types import HairMesh, QuadMesh


def _grid(rows: int, cols: int, closed: bool) -> np.ndarray:
    w = cols if closed else cols + 1
    i, j = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    i, j = i.ravel(), j.ravel()
    j1 = (j + 1) % w if closed else j + 1
    return np.stack([i * w + j, i * w + j1, (i + 1) * w + j1, (i + 1) * w + j], axis=1)


def _piece(kind: str, rows: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    bend = np.radians(rng.uniform(0.0, 3.0))
    phi = bend * np.arange(rows + 1)
    height = 0.04 if kind == "wide_tube" else 0.3
    tangent = np.stack([np.zeros_like(phi), np.cos(phi), np.sin(phi)], axis=1)
    normal = np.stack([np.zeros_like(phi), -np.sin(phi), np.cos(phi)], axis=1)
    center = np.cumsum(np.vstack([np.zeros(3), height * tangent[1:]]), axis=0)
    ex = np.array([1.0, 0.0, 0.0])
    if kind == "card":
        x = 0.1 * (np.arange(5) - 2.0)
        across = x[None, :, None] * ex[None, None, :] + 0 * normal[:, None, :]
        quads = _grid(rows, 4, closed=False)
    else:
        r = 0.1 / (2 * math.sin(math.pi / 8))
        t = 2 * math.pi * np.arange(8) / 8
        across = r * (np.cos(t)[None, :, None] * ex + np.sin(t)[None, :, None] * normal[:, None])
        quads = _grid(rows, 8, closed=True)
    pts = (center[:, None, :] + across).reshape(-1, 3)
    return pts + rng.normal(scale=0.005, size=pts.shape), quads


def cards_mesh(n_quads: int, seed: int = 0) -> QuadMesh:
    rng = np.random.default_rng(seed)
    pts_all, quads_all, base, total, k = [], [], 0, 0, 0
    while total < n_quads:
        kind = "wide_tube" if k % 7 == 6 else "tube" if k % 5 == 4 else "card"
        pts, quads = _piece(kind, 50, rng)
        pts_all.append(pts + [0.5 * k, 0.0, 0.0])
        quads_all.append(quads + base)
        base += len(pts)
        total += len(quads)
        k += 1
    return quad_mesh(np.vstack(pts_all), np.vstack(quads_all))


def synth_mesh(n_quads: int, seed: int = 0) -> QuadMesh:
    from hairrig_usd.stages.preprocess import preprocess
    from hairrig_usd.testing.synth import scaled_hair

    hair = scaled_hair(n_quads, seed=seed)
    mesh = HairMesh("synth", hair.points, hair.face_counts, hair.face_indices)
    return preprocess(mesh)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--sizes", type=int, nargs="*", default=[25_000, 50_000, 100_000, 200_000, 400_000]
    )
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--meshes", nargs="*", default=["cards", "synth"])
    args = ap.parse_args()
    params = BeltParams()
    build = {"cards": cards_mesh, "synth": synth_mesh}
    print(
        f"{'mesh':>6} {'quads':>8} {'seconds':>8} {'cpu s':>7} {'us/quad':>8} {'belts':>7} "
        f"{'>=3 share':>9} {'sheets':>7} {'split':>6} {'other':>6}"
    )
    for name in args.meshes:
        for n in args.sizes:
            mesh = build[name](n)
            best = cpu = float("inf")
            for _ in range(args.repeat):
                t, c = time.perf_counter(), time.process_time()
                r = find_belts(mesh, params)
                best = min(best, time.perf_counter() - t)
                cpu = min(cpu, time.process_time() - c)
            s = r.stats
            print(
                f"{name:>6} {mesh.n_quads:>8} {best:>8.3f} {cpu:>7.3f} "
                f"{1e6 * best / mesh.n_quads:>8.2f} "
                f"{int(s['n_belts']):>7} {s['share_faces_in_belts_ge3']:>9.3f} "
                f"{int(s['n_sheets']):>7} {int(s['faces_split_out']):>6} "
                f"{int(s['seeds_other_core']):>6}"
            )


if __name__ == "__main__":
    main()
