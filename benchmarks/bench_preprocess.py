"""Speed of the preprocessing phase on triangulated quad-grid strips (prints a table).

    /work/venv/bin/python benchmarks/bench_preprocess.py [--repeat 3] [--sizes 25000 100000 ...]
    /work/venv/bin/python benchmarks/bench_preprocess.py --synth [--synth-sizes 250000 ...]

Each mesh is a set of bent, twisted quad strips, triangulated with random diagonals and split at
random seams (as real exports are), so welding and pairing both have work to do. ``--synth``
times the synthetic hair asset of benchmarks/million.py instead (ribbons, cards, tubes and tube
tips with fans, triangulated; squatter quads, and at 1M faces a few tips weld shut, so dropped
faces are measured against the result).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hairrig_usd.params import PreprocessParams
from hairrig_usd.stages.preprocess import preprocess
from hairrig_usd.testing import meshgen as mg


def strips_mesh(n_faces: int, seed: int = 0):
    """About ``n_faces`` triangles: strips of 4 x 50 quads side by side, damaged."""
    rng = np.random.default_rng(seed)
    n_strips = max(1, n_faces // 400)
    pts_all, quads_all, base = [], [], 0
    for s in range(n_strips):
        pts, quads = mg.grid_strip(4, 50, width=0.5, length=10.0, bend=1.0, twist=0.5)
        pts = pts + [s * 0.8, 0.0, 0.0]
        pts_all.append(pts)
        quads_all.append(quads + base)
        base += len(pts)
    pts = np.vstack(pts_all)
    counts, idx, _ = mg.triangulate(np.vstack(quads_all), rng)
    pts, counts, idx = mg.split_seams(pts, counts, idx, rng, share=0.2, jitter=1e-7)
    return mg.hair_mesh(pts, counts, idx)


def synth_mesh(n_faces: int):
    """The asset of benchmarks/million.py at about ``n_faces`` faces."""
    from hairrig_usd.testing.synth import scaled_hair
    from hairrig_usd.types import HairMesh

    hair = scaled_hair(n_faces, seed=1, n_strands=120, triangulate=True,
                       kinds=("ribbon", "card", "tube", "tube_tip"))  # fmt: skip
    return HairMesh("/Hair/hair", hair.points, hair.face_counts, hair.face_indices)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--sizes", type=int, nargs="*", default=[25_000, 50_000, 100_000, 200_000, 400_000]
    )
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--bumps", type=float, default=0.0, help="bump_tolerance to benchmark")
    ap.add_argument("--synth", action="store_true", help="the synthetic hair asset instead")
    ap.add_argument("--synth-sizes", type=int, nargs="*", default=[250_000, 500_000, 1_000_000])
    args = ap.parse_args()
    params = PreprocessParams(bump_tolerance=args.bumps)
    make, sizes = (synth_mesh, args.synth_sizes) if args.synth else (strips_mesh, args.sizes)
    print(
        f"{'faces':>8} {'seconds':>8} {'us/face':>8} {'quads':>8} {'paired':>7} "
        f"{'dropped':>7} {'hausdorff':>9}"
    )
    for n in sizes:
        mesh = make(n)
        best = float("inf")
        for _ in range(args.repeat):
            t = time.perf_counter()
            r = preprocess(mesh, params)
            best = min(best, time.perf_counter() - t)
        print(
            f"{mesh.n_faces:>8} {best:>8.3f} {1e6 * best / mesh.n_faces:>8.2f} "
            f"{r.n_quads:>8} {r.stats['tri_pair_share']:>7.3f} "
            f"{int(r.stats['degenerate_dropped']):>7} {r.stats['hausdorff']:>9.2e}"
        )


if __name__ == "__main__":
    main()
