"""Speed (and centring) of the pillar phase; prints a table.

    /work/venv/bin/python benchmarks/bench_pillars.py [--repeat 3] [--sizes 25000 100000]

Meshes per size (inputs built untimed; only ``find_pillars`` is timed):

* ``tubes``: many bent tubes with their belts built by hand (no belt phase involved): round
  tubes of 4-12 sides, every third one ending in a fan tip, every fifth one flattened 3:1-5:1
  with 16 sides; ``axis err`` is the mean distance of round pillars' centres to the true axis,
  relative to the radius;
* ``synth``: :func:`hairrig_usd.testing.synth.scaled_hair` (ribbons, cards, tubes, tipped tubes,
  flat bundles) through ``preprocess`` and ``find_belts``;
* ``cards``: only open cards (the phase must find nothing, fast).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hairrig_usd.params import BeltParams, PillarParams, PreprocessParams
from hairrig_usd.stages.belts import find_belts
from hairrig_usd.stages.pillars import find_pillars
from hairrig_usd.stages.preprocess import preprocess
from hairrig_usd.types import Belt, Belts, HairMesh, QuadMesh


def _axis(rows: int, length: float, bend: float, rng):
    s = np.linspace(0.0, length, rows + 1)
    rad = length / bend
    a = s / rad
    c = np.c_[rad * (1 - np.cos(a)), np.zeros_like(s), rad * np.sin(a)]
    t = np.c_[np.sin(a), np.zeros_like(s), np.cos(a)]
    rot = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    c, t = c @ rot, t @ rot
    v = np.cross(t, rot[0])
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    u = np.cross(v, t)
    return c, u, v


def _tube(n, rows, ratio, tip, rng):
    c, u, v = _axis(rows, 1.0, rng.uniform(0.3, 1.0), rng)
    th = rng.uniform(0, 2 * np.pi) + 2 * np.pi * np.arange(n) / n
    r = 0.03
    ring = r * (
        ratio * np.cos(th)[None, :, None] * u[:, None] + np.sin(th)[None, :, None] * v[:, None]
    )
    nring = rows if tip else rows + 1
    pts = (c[:nring, None, :] + ring[:nring]).reshape(-1, 3)
    idx = np.arange(nring * n).reshape(nring, n)
    quads = np.stack([idx[:-1], np.roll(idx[:-1], -1, 1), np.roll(idx[1:], -1, 1), idx[1:]], -1)
    quads = quads.reshape(-1, 4)
    faces = [np.arange(nring - 1) * n + j for j in range(n)]
    ne = [np.c_[idx[:, j], idx[:, (j + 1) % n]] for j in range(n)]
    if tip:
        t = len(pts)
        pts = np.vstack([pts, c[-1:]])
        last = idx[-1]
        base = len(quads)
        quads = np.vstack([quads, np.stack([last, np.roll(last, -1), [t] * n, [t] * n], -1)])
        faces = [np.r_[f, base + j] for j, f in enumerate(faces)]
        ne = [np.vstack([e, [t, t]]) for e in ne]
    return pts, quads, list(zip(faces, ne, strict=True)), c, r


def _card(across, rows, rng):
    c, u, _ = _axis(rows, 1.0, rng.uniform(0.3, 1.0), rng)
    x = np.linspace(-0.03, 0.03, across + 1)
    pts = (c[:, None, :] + x[None, :, None] * u[:, None, :]).reshape(-1, 3)
    idx = np.arange((rows + 1) * (across + 1)).reshape(rows + 1, across + 1)
    quads = np.stack([idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]], -1).reshape(-1, 4)
    belts = [(np.arange(rows) * across + j, np.c_[idx[:, j], idx[:, j + 1]]) for j in range(across)]
    return pts, quads, belts, None, 0.0


def build(kind: str, n_faces: int, seed: int = 0):
    """QuadMesh, Belts and the round tubes' (axis, radius, belt ids) for the ``tubes`` mesh."""
    rng = np.random.default_rng(seed)
    pts_l, quads_l, belts, truth = [], [], [], []
    v0 = f0 = k = 0
    while f0 < n_faces:
        if kind == "cards":
            P, Q, B, c, r = _card(int(rng.integers(2, 6)), 50, rng)
            ratio = 0
        else:
            flat = k % 5 == 4
            ratio = rng.uniform(3, 5) if flat else 1.0
            n = 16 if flat else int(rng.integers(4, 13))
            P, Q, B, c, r = _tube(n, 50, ratio, tip=(k % 3 == 2) and not flat, rng=rng)
        off = np.array([0.2 * (k % 50), 0.2 * (k // 50), 0.0])
        pts_l.append(P + off)
        quads_l.append(Q + v0)
        ids = []
        for faces, ne in B:
            ids.append(len(belts))
            belts.append(Belt(faces=faces + f0, node_edges=ne + v0))
        if ratio == 1.0:
            truth.append((c + off, r, ids))
        v0 += len(P)
        f0 += len(Q)
        k += 1
    pts = np.vstack(pts_l)
    quads = np.vstack(quads_l)
    q = len(quads)
    qm = QuadMesh(
        points=pts,
        quads=quads,
        vertex_map=np.arange(len(pts)),
        quad_source=np.c_[np.arange(q), np.full(q, -1)],
        face_quad=np.arange(q),
        face_twin=np.full(q, -1),
    )
    fb = np.empty(q, dtype=np.int64)
    for i, b in enumerate(belts):
        fb[b.faces] = i
    return qm, Belts(belts=tuple(belts), face_belt=fb), truth


def synth(n_faces: int, seed: int = 0):
    from hairrig_usd.testing.synth import scaled_hair

    h = scaled_hair(n_faces, seed=seed)
    mesh = HairMesh("/hair", h.points, h.face_counts, h.face_indices)
    qm = preprocess(mesh, PreprocessParams())
    return qm, find_belts(qm, BeltParams()), None


def _axis_error(res, truth) -> float:
    errs = []
    for c, r, ids in truth:
        p = res.belt_pillar[ids[0]]
        if p < 0:
            errs.append(np.inf)
            continue
        cen = res.pillars[p].centers
        a, b = c[:-1], c[1:]
        d = b - a
        t = np.einsum("pij,ij->pi", cen[:, None] - a[None], d) / np.einsum("ij,ij->i", d, d)
        foot = a[None] + np.clip(t, 0, 1)[..., None] * d[None]
        errs.append(np.linalg.norm(cen[:, None] - foot, axis=2).min(axis=1).mean() / r)
    return float(np.mean(errs)) if errs else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[25_000, 100_000])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--engine", default="auto")
    args = ap.parse_args()
    # Wall time is shared-machine noise; "cpu s" (process time, best run) is steadier.
    params = PillarParams(engine=args.engine)
    head = f"{'mesh':<7} {'quads':>8} {'belts':>7} {'loops':>7} {'pillars':>8} {'in pillars':>10}"
    head += f" {'axis err':>9} {'best s':>8} {'median s':>9} {'cpu s':>7}"
    print(head)
    print("-" * len(head))
    for size in args.sizes:
        for kind in ("tubes", "synth", "cards"):
            qm, belts, truth = synth(size) if kind == "synth" else build(kind, size)
            times, cpu = [], []
            for _ in range(args.repeat):
                t0, c0 = time.perf_counter(), time.process_time()
                res = find_pillars(qm, belts, params)
                times.append(time.perf_counter() - t0)
                cpu.append(time.process_time() - c0)
            err = _axis_error(res, truth) if truth else float("nan")
            loops = int(res.stats.get("loops", 0))
            print(
                f"{kind:<7} {qm.n_quads:>8} {len(belts.belts):>7} {loops:>7}"
                f" {len(res.pillars):>8} {int((res.belt_pillar >= 0).sum()):>10}"
                f" {err:>9.4f} {min(times):>8.3f} {float(np.median(times)):>9.3f}"
                f" {min(cpu):>7.3f}"
            )


if __name__ == "__main__":
    main()
