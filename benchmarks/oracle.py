"""Reference rigs of synthetic hair built from its true centre lines (and deliberately broken ones).

The honest oracle puts one chain on each strand's centre line, root first, and binds every vertex
of a strand rigidly to the bone of its own chain it lies along; the scalp cap rides on the hub.
The broken variants are what the metric tests must catch:

* ``"skin"``: the same chains moved off the axis onto the strand's surface;
* ``"reversed"``: every chain tip first (weights follow the reversed bones);
* ``"nearest"``: honest chains, but each vertex bound to the nearest joint of *any* chain.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from benchmarks.metrics import project
from benchmarks.rigio import chain_starts

VARIANTS = ("honest", "skin", "reversed", "nearest")


def _resample(c: np.ndarray, n: int) -> np.ndarray:
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))])
    t = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(t, s, c[:, k]) for k in range(3)], axis=1)


def oracle_rig(
    hair, variant: str = "honest", *, bone: float | None = None, layout: dict | None = None
) -> tuple[list[np.ndarray], dict[str, tuple[np.ndarray, np.ndarray]]]:
    """Chains (``(j, 3)``, root first) and per-prim weights for :func:`rigio.write_rig`.

    ``bone``: None puts a joint on every station of the true centre line (the chain *is* the
    centre line); a length resamples the centre line to about that bone length (curls keep
    their stations). ``layout`` maps prim path -> vertex range (default: the merged mesh
    ``/Hair/hair``).
    """
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}")
    from benchmarks.metrics import synth_layout

    layout = layout or synth_layout(hair)
    strands = hair.strands
    ids = [i for i, s in enumerate(strands) if s.kind != "cap"]
    chains = []
    for i in ids:
        s = strands[i]
        if bone is None or s.curl > 0:  # the stations (a curl keeps its helix)
            chains.append(np.asarray(s.centerline, float).copy())
        else:
            chains.append(_resample(s.centerline, max(2, int(round(s.length / bone)) + 1)))
    starts = chain_starts(chains)
    n = len(hair.points)
    joint = np.zeros(n, np.int32)  # hub by default (the cap)
    for c, i in enumerate(ids):
        lo, hi = strands[i].vertices
        ch = chains[c]
        _, s_v = project(hair.points[lo:hi], ch)
        seg = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ch, axis=0), axis=1))])
        bone_of = np.clip(np.searchsorted(seg, s_v, side="right") - 1, 0, len(ch) - 2)
        if variant == "reversed":
            bone_of = len(ch) - 2 - bone_of
        joint[lo:hi] = starts[c] + bone_of
    if variant == "reversed":
        chains = [c[::-1].copy() for c in chains]
    elif variant == "skin":
        moved = []
        for c, i in enumerate(ids):
            lo, hi = strands[i].vertices
            v = hair.points[lo:hi]
            _, k = cKDTree(v).query(chains[c])
            # onto the surface: toward the nearest own vertex, by the strand's radius
            d = v[k] - chains[c]
            nrm = np.linalg.norm(d, axis=1, keepdims=True)
            moved.append(chains[c] + strands[i].radius * d / np.where(nrm > 0, nrm, 1.0))
        chains = moved
    elif variant == "nearest":
        allj = np.concatenate(chains)
        idx = np.concatenate([st + np.arange(len(c)) for st, c in zip(starts, chains)])
        hairv = hair.vertex_strand() >= 0
        is_hair = np.array([strands[k].kind != "cap" for k in hair.vertex_strand()]) & hairv
        _, k = cKDTree(allj).query(hair.points[is_hair])
        joint[is_hair] = idx[k]
    weights = {}
    for path, (lo, hi) in layout.items():
        weights[path] = (joint[lo:hi, None].copy(), np.ones((hi - lo, 1), np.float32))
    return chains, weights


def oracle_locks(
    hair, layout: dict, *, joints: int = 5
) -> tuple[list[np.ndarray], dict[str, tuple[np.ndarray, np.ndarray]]]:
    """The honest rig of a ``RealisticHair``: its truth chains (``joints`` joints each, root
    first) and every vertex bound rigidly to the nearest bone of its own lock's chains (rigid
    locks ride on the hub). What :func:`benchmarks.metrics.score_locks` must score perfectly.
    """
    chains, owner = [], []
    for li, lk in enumerate(hair.locks):
        for c in lk.chains:
            chains.append(_resample(np.asarray(c, float), joints))
            owner.append(li)
    starts = chain_starts(chains)
    owner = np.asarray(owner)
    vlock = hair.vertex_lock()
    joint = np.zeros(len(hair.points), np.int32)
    for li in np.unique(owner):
        sel = np.flatnonzero(vlock == li)
        v = hair.points[sel]
        best = np.full(len(sel), np.inf)
        for c in np.flatnonzero(owner == li):
            ch = chains[c]
            d, s_v = project(v, ch)
            seg = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ch, axis=0), axis=1))])
            bone = np.clip(np.searchsorted(seg, s_v, side="right") - 1, 0, len(ch) - 2)
            take = d < best
            joint[sel[take]] = starts[c] + bone[take]
            best = np.minimum(best, d)
    weights = {
        p: (joint[lo:hi, None].copy(), np.ones((hi - lo, 1), np.float32))
        for p, (lo, hi) in layout.items()
    }
    return chains, weights
