"""Bone chains (paper §3.2 (4)): one unbranched chain per lock, root at the scalp end.

Joints sit on the lock's centre line (:mod:`.locks`: node-face centroids of a pillar, node-edge
centres of a belt, the middle of a card, or the centroids of a lock's level-set cross-sections),
root first, ending in an end joint at the tip. The bone count is set by accuracy, the paper's
future-work item ("make the number of bones adjustable to the required accuracy"):

* ``tolerance``: the largest distance allowed between the chain and the lock's centre line.
  Joints are dropped in Douglas-Peucker order of significance, so straight runs lose joints
  first and a larger tolerance never gives more joints (default 1% of the hair's size, or half
  the lock's median edge or a fifth of its width where more: a low-poly lock cannot follow
  finer joints, and a sway inside a thick lock is not a bend of it);
* ``max_bone_length``: no bone longer than this (default 15%), so a long lock still bends;
* ``bone_length``: joints resampled evenly at about this spacing instead of the defaults;
* ``max_joints``: at most this many joints per chain (end joint included), most significant kept;
* ``smooth``: Laplacian passes over the joints (the ends stay put).

A global budget (``max_chains``, and a prim's own ``hairRig:maxChains``) is met greedily by the
cheapest of two moves, costed as area times displacement (how far the faces concerned end up
from the line that moves them): *merge* two neighbouring chains of one mesh into one along their
mean line, owning both strands' faces; or *drop* one, its faces going to the nearest kept chain
of the same mesh (or, if none is near, rigidly to the hair root joint, costed as the strand's
whole length). Small scraps go first, then fragments of one lock, then neighbouring locks.

A closed round piece (a hair ball, a bun) gets a chain of kind ``"blob"``: one bone (two joints)
from where it attaches (the centre of the patch touching other hair, else its point nearest the
head centre) through its centroid to its far side, owning all its quads, so the ball swings
rigidly about its attachment. The budget never merges such a bone nor hands faces to or from
it; it may only make it rigid.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, replace

import numpy as np

from ..geometry import polyline
from ..geometry.proximity import contacts, quad_triangles
from ..geometry.vectors import group_scatter
from ..params import ChainParams, joint_spacing, resolve_length
from ..types import Chain, Chains, Diagnostic, Locks, QuadMesh
from .roots import Head, inside_hull
from .strands import short_median

_SAMPLES = 16  # points per chain when chains are compared for the budget
DROP_FACTOR = 3.0  # a merge keeps both strands' motion on their mean line; a drop loses one's own


def chain_joints(
    line: np.ndarray, params: ChainParams, diag: float, edge: float = 0.0, width: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Joints for one root-first centre line under the level-of-detail settings, for a lock
    whose median edge is ``edge`` long and ``width`` wide
    (:func:`~hairrig_usd.params.joint_spacing`).

    Returns joint positions (j, 3) float and their arc-length positions along ``line`` (j,).
    """
    line = polyline.drop_repeats(np.asarray(line, dtype=float), 1e-9 * diag)
    cum = polyline.arc_length(line)
    total = float(cum[-1])
    if len(line) < 2 or total <= 0:  # a one-station strand still needs a bone
        p = line[:1]
        return np.vstack([p, p + [0.0, -1e-3 * diag, 0.0]]), np.array([0.0, 1e-3 * diag])
    bone_length = resolve_length(params.bone_length, diag)
    tolerance, longest = joint_spacing(params, diag, edge, width)
    pts, at = line, cum
    if bone_length:
        n = max(1, int(round(total / bone_length)))
        at = np.linspace(0.0, total, n + 1)
        pts = polyline.point_at(line, at)
    keep = np.ones(len(pts), dtype=bool)
    if tolerance is not None:
        keep &= polyline.importance(pts, floor=tolerance) > tolerance
    if longest:
        # Split bones longer than the longest allowed evenly along the line. The count per run
        # is ceil(run / longest), which never grows when two runs merge: joints never increase
        # with the tolerance.
        kept = at[keep]
        runs = np.diff(kept)
        parts = np.maximum(np.ceil(runs / longest - 1e-9), 1).astype(int)
        if (parts > 1).any():
            start = np.repeat(kept[:-1], parts)
            frac = np.concatenate([np.arange(p) / p for p in parts])
            at_new = np.append(start + frac * np.repeat(runs, parts), kept[-1])
            pts = polyline.point_at(line, at_new)
            at, keep = at_new, np.ones(len(at_new), dtype=bool)
    if params.max_joints is not None and keep.sum() > max(2, params.max_joints):
        imp = polyline.importance(pts)
        order = np.argsort(-np.where(keep, imp, -np.inf), kind="stable")
        keep[:] = False
        keep[order[: max(2, params.max_joints)]] = True
    pts, at = pts[keep], at[keep]
    if params.smooth:
        pts = polyline.smooth(pts, params.smooth)
    return np.asarray(pts, dtype=float), np.asarray(at, dtype=float)


def _make_chain(
    mesh: int,
    kind,
    belts: tuple[int, ...],
    line: np.ndarray,
    params: ChainParams,
    diag: float,
    label: str,
    width: float,
    method: str,
    quads: np.ndarray,
    edge: float,
    cap_edge: np.ndarray | None = None,
) -> Chain:
    """A chain of lock ``quads`` (their median side ``edge``, the lock ``width`` wide) along
    ``line``."""
    line = polyline.drop_repeats(np.asarray(line, dtype=float), 1e-9 * diag)
    joints, at = chain_joints(line, params, diag, edge, float(width))
    hold_at = None
    if cap_edge is not None and len(line) >= 2:
        hold_at = float(polyline.point_segment_distance(np.asarray(cap_edge)[None], line)[1][0])
    return Chain(
        mesh=mesh,
        kind=kind,
        belts=tuple(belts),
        joints=joints,
        label=label,
        line=line,
        joint_at=at,
        width=float(width),
        root_method=method,
        quads=np.asarray(quads, dtype=np.int64),
        hold_at=hold_at,
    )


def median_edges(quads: QuadMesh, groups: list[np.ndarray], most: int = 128) -> np.ndarray:
    """Median length of the sides of each group of quads (``groups``: (k,) int each; a
    triangle's repeated corner makes no side), over at most ``most`` of a group's quads evenly
    spread (a lock's edges vary slowly): (g,) float, 0 for a group with none. All groups in
    one pass: a lock at a time costs more than the rest of the phase."""
    picks = []
    for g in groups:  # locks: tens to hundreds
        g = np.asarray(g, dtype=np.int64)
        picks.append(g[np.linspace(0, len(g) - 1, most).astype(np.int64)] if len(g) > most else g)
    out = np.zeros(len(picks))
    end = 4 * np.cumsum([len(g) for g in picks], dtype=np.int64)
    if not len(end) or not end[-1]:
        return out
    q = quads.quads[np.concatenate(picks)]
    p = quads.points
    side = np.linalg.norm(p[q] - p[np.roll(q, -1, axis=1)], axis=2).ravel()
    # each group's sides are one run, in group order
    for k, (a, b) in enumerate(zip(np.r_[0, end[:-1]], end, strict=True)):
        run = side[a:b]
        run = run[run > 0]
        if len(run):
            out[k] = short_median(run)
    return out


@dataclass(frozen=True)
class BlobBone:
    """The single bone of a closed round piece (a hair ball, a bun): it swings rigidly."""

    quads: np.ndarray  # (k,) int quads of the piece
    joints: np.ndarray  # (2, 3) float: where it attaches, then its far side
    width: float  # the piece's diameter
    method: str  # how the attachment was found


def blob_bone(
    quads: QuadMesh,
    piece: np.ndarray,
    head_center: np.ndarray,
    others: tuple[np.ndarray, np.ndarray] | None,
    diag: float,
) -> BlobBone:
    """One bone for the closed round piece made of quads ``piece`` ((k,) int).

    It starts where the piece attaches: the centre of the patch of its vertices touching other
    hair (within 2% of its diameter of a triangle of ``others``: points (n, 3) float and
    triangles (t, 3) int of the rest of the hair), else its vertex nearest the head centre; and
    it runs through the piece's centroid to its far side (its farthest extent that way).
    """
    v = quads.points[np.unique(quads.quads[piece])]
    centroid = v.mean(axis=0)
    axes = np.linalg.svd(v - centroid, full_matrices=False)[2]
    size = float(np.ptp((v - centroid) @ axes.T, axis=0).max())
    attach, method = None, "head distance"
    if others is not None and len(others[1]):
        tol = np.full(len(v), max(0.02 * size, 1e-4 * diag))
        pi, _, _ = contacts(v, tol, others[0], others[1])
        if len(pi):
            attach, method = v[np.unique(pi)].mean(axis=0), "attachment"
    if attach is None:
        attach = v[int(np.argmin(np.linalg.norm(v - head_center, axis=1)))]
    d = centroid - attach
    if np.linalg.norm(d) <= 1e-6 * max(size, 1e-300):  # attached at its centre: point outward
        d = centroid - head_center
    if np.linalg.norm(d) <= 1e-300:
        d = axes[0]
    d = d / np.linalg.norm(d)
    far = centroid + d * max(float(((v - centroid) @ d).max()), 1e-6 * diag)
    return BlobBone(np.asarray(piece, np.int64), np.stack([attach, far]), size, method)


def blob_bones(
    mesh_index: int,
    quads: QuadMesh,
    pieces: list[np.ndarray],
    head_center: np.ndarray,
    surface: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    min_size: float,
    diag: float,
) -> list[BlobBone]:
    """The bones of one mesh's closed round pieces (``pieces``: each one's quads).

    A piece gets none when it is under ``min_size`` across (a small bit rides on the hair root
    joint) or when it encloses the head centre (a closed shell over the head is a scalp, not a
    bun).
    ``surface``: :func:`hair_surface` of all meshes, what a piece may attach to.
    """
    pts, tris, tri_mesh, tri_quad = surface
    head_center = np.asarray(head_center, dtype=float)
    out = []
    for pq in pieces:  # closed round pieces: few
        v = quads.points[np.unique(quads.quads[pq])]
        if inside_hull(v, head_center)[0]:
            continue
        mine = np.zeros(quads.n_quads, dtype=bool)
        mine[pq] = True
        other = ~((tri_mesh == mesh_index) & mine[np.minimum(tri_quad, quads.n_quads - 1)])
        bone = blob_bone(quads, pq, head_center, (pts, tris[other]), diag)
        if bone.width >= min_size:
            out.append(bone)
    return out


def hair_surface(quads: list[QuadMesh]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """All meshes' triangles in one array: points (n, 3), triangles (t, 3) into them, and each
    triangle's mesh and quad ((t,) int each)."""
    pts, tris, mesh, quad = [], [], [], []
    base = 0
    for m, q in enumerate(quads):
        t, src = quad_triangles(q.quads)
        pts.append(q.points)
        tris.append(t + base)
        mesh.append(np.full(len(t), m, dtype=np.int64))
        quad.append(src)
        base += len(q.points)
    if not pts:
        z = np.zeros(0, np.int64)
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64), z, z
    return np.concatenate(pts), np.concatenate(tris), np.concatenate(mesh), np.concatenate(quad)


ROUND = 0.35  # thickness over width of a cross-section: a card ~0.05, a U-fold ~0.5, a tube 1


def is_round(quads: QuadMesh, q: np.ndarray, line: np.ndarray) -> bool:
    """Whether the skin of quads ``q`` lies all round ``line`` (a tube, a folded or half-open
    bundle) rather than across it (a card or ribbon, single or double-sided).

    The vertices' offsets from their nearest points on the line, in eight runs along it: in
    each, the spread of the offsets across their widest direction over along it (the two
    largest singular values, the square roots of the two largest eigenvalues of the run's
    scatter matrix: eight 3 x 3 eigenproblems in one call); the median over the runs against
    :data:`ROUND`.
    """
    verts = np.unique(quads.quads[q])
    if len(verts) < 16 or len(line) < 2:
        return False
    if len(verts) > 4000:  # an even subsample: the median needs no more
        verts = verts[np.linspace(0, len(verts) - 1, 4000).astype(np.int64)]
    pts = np.take(quads.points, verts, axis=0)
    _, at = polyline.point_segment_distance(pts, line)
    cum = polyline.arc_length(line)
    foot = np.stack([np.interp(at, cum, line[:, k]) for k in range(3)], axis=1)
    off = pts - foot
    run = np.minimum((at / max(float(cum[-1]), 1e-300) * 8).astype(np.int64), 7)
    count = np.bincount(run, minlength=8)
    # per-run sums of several columns in one bincount over (run, column) bins: each bin adds
    # its values in vertex order, as one bincount per column does
    mean = np.bincount((run[:, None] * 3 + np.arange(3)).ravel(), off.ravel(), 24).reshape(8, 3)
    off -= mean[run] / np.maximum(count, 1)[run, None]
    scatter = group_scatter(off, run, 8)
    ev = np.linalg.eigvalsh(scatter[count >= 6])  # ascending
    ev = ev[ev[:, 2] > 0]
    ratios = np.sqrt(np.maximum(ev[:, 1], 0.0) / ev[:, 2])
    return len(ratios) > 0 and short_median(ratios.tolist()) > ROUND


def lock_chains(
    mesh_index: int,
    quads: QuadMesh,
    locks: Locks,
    bones: list[BlobBone],
    params: ChainParams,
    diag: float,
    label: str,
) -> Chains:
    """One chain per lock, then one bone per hair ball (``bones``), and who owns each quad.

    A chain owns its lock's quads; a ball's bone owns all its piece's quads; every other quad
    rides rigidly on the hair root joint (-1).
    """
    chains: list[Chain] = []
    quad_chain = np.full(quads.n_quads, -1, dtype=np.int64)
    methods: dict[str, int] = {}
    edges = median_edges(quads, [lk.quads for lk in locks.locks])
    for lk, edge in zip(locks.locks, edges, strict=True):
        c = len(chains)
        chain = _make_chain(mesh_index, lk.kind, (), lk.line, params, diag, f"{label}_{c}",
                            lk.width, lk.root_method, lk.quads, edge, lk.cap_edge)  # fmt: skip
        if lk.kind == "lock" and is_round(quads, lk.quads, chain.line):
            chain = replace(chain, round=True)
        chains.append(chain)
        quad_chain[lk.quads] = c
        methods[lk.root_method] = methods.get(lk.root_method, 0) + 1
    for b in bones:
        c = len(chains)
        at = np.array([0.0, float(np.linalg.norm(b.joints[1] - b.joints[0]))])
        chains.append(
            Chain(mesh_index, "blob", (), b.joints, f"{label}_{c}", b.joints, at, b.width,
                  b.method, b.quads)
        )  # fmt: skip
        quad_chain[b.quads] = c
        methods[b.method] = methods.get(b.method, 0) + 1
    diags = list(locks.diagnostics)
    if bones:
        diags.append(
            Diagnostic(
                "blob-bones",
                f"{len(bones)} closed round piece(s) (hair balls, buns) got one bone each, "
                "swinging rigidly about where it attaches",
                "info",
                count=len(bones),
            )
        )
    stats = dict(locks.stats)
    stats.update(
        {
            "chains": len(chains),
            "blob_bones": len(bones),
            "rigid_quads": int((quad_chain < 0).sum()),
        }
    )
    stats.update({f"root: {k}": v for k, v in methods.items()})
    return Chains(
        chains=tuple(chains),
        quad_chain=quad_chain,
        root_method=summarise_methods(methods),
        stats=stats,
        diagnostics=tuple(diags),
    )


def summarise_methods(methods: dict[str, int]) -> str:
    """ "head distance" or "head distance 12, split at the scalp 2" (most used first)."""
    if not methods:
        return ""
    if len(methods) == 1:
        return next(iter(methods))
    return ", ".join(f"{k} {v}" for k, v in sorted(methods.items(), key=lambda kv: -kv[1]))


# ----------------------------------------------------------------------------- the budget


@dataclass
class _Item:
    mesh: int  # index into the list of Chains
    chain: Chain
    quads: np.ndarray
    area: float
    samples: np.ndarray  # (_SAMPLES, 3) at even fractions of the line, root first
    alive: bool = True
    version: int = 0


def _quad_areas(quads: QuadMesh) -> np.ndarray:
    """Area of every quad (half its diagonals' cross product): (q,) float."""
    p = quads.points[quads.quads]
    a = np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1])
    return 0.5 * np.linalg.norm(a, axis=1)


def _line_of(c: Chain) -> np.ndarray:
    return np.asarray(c.line if c.line is not None else c.joints, dtype=float)


def budget_chains(
    chains: list[Chains],
    quads: list[QuadMesh],
    max_chains: int | None,
    params: ChainParams,
    diag: float,
    per_mesh: list[int | None] | None = None,
    head: Head | None = None,
) -> tuple[list[Chains], Diagnostic | None]:
    """Meet the chain budgets (per mesh first, then ``max_chains`` over all) by merging and
    dropping chains (see the module notes). Chains keep their meshes; labels are renumbered.
    Also returns a note of what the budget did (None when it did nothing).

    With ``head``, making a chain rigid costs its area times how far it swings away from the
    scalp (its gain of scalp potential, root to tip), not its whole length: a piece lying along
    the scalp loses little by riding on the head, a lock hanging free loses all its motion.
    """
    budgets = list(per_mesh or [None] * len(chains))
    if max_chains is None and all(b is None for b in budgets):
        return chains, None  # no budget: nothing to measure
    items: list[_Item] = []
    f = np.linspace(0.0, 1.0, _SAMPLES)
    areas = [_quad_areas(q) for q in quads]
    for m, cs in enumerate(chains):
        for c in cs.chains:
            q = np.asarray(c.quads if c.quads is not None else np.zeros(0), dtype=np.int64)
            items.append(
                _Item(
                    m,
                    c,
                    q,
                    max(float(areas[m][q].sum()), 1e-30),
                    polyline.at_fractions(_line_of(c), f),
                )
            )
    merged = dropped = to_rigid = 0
    for m, limit in enumerate(budgets):
        if limit is not None:
            a, b, c = _reduce(items, [m], limit, quads, params, diag, head)
            merged, dropped, to_rigid = merged + a, dropped + b, to_rigid + c
    if max_chains is not None:
        a, b, c = _reduce(items, list(range(len(chains))), max_chains, quads, params, diag, head)
        merged, dropped, to_rigid = merged + a, dropped + b, to_rigid + c
    if not (merged or dropped or to_rigid):
        return chains, None
    out = []
    for m, cs in enumerate(chains):
        mine = [it for it in items if it.alive and it.mesh == m]
        quad_chain = np.full(quads[m].n_quads, -1, dtype=np.int64)
        new = []
        stem = _stem(cs)
        for k, it in enumerate(mine):
            new.append(replace(it.chain, label=f"{stem}_{k}", quads=it.quads))
            quad_chain[it.quads] = k
        stats = {k: v for k, v in cs.stats.items() if not k.startswith("root: ")}
        stats["chains"] = len(new)
        stats["rigid_quads"] = int((quad_chain < 0).sum())
        counts: dict[str, int] = {}
        for c in new:
            counts[c.root_method] = counts.get(c.root_method, 0) + 1
        stats.update({f"root: {k}": v for k, v in counts.items()})
        out.append(
            replace(
                cs,
                chains=tuple(new),
                quad_chain=quad_chain,
                stats=stats,
                root_method=summarise_methods(counts),
            )
        )
    note = Diagnostic(
        "chain-budget",
        f"chain budget: {merged} merge(s) of neighbouring chains, {dropped} chain(s) dropped "
        f"into a neighbour, {to_rigid} made rigid",
        "info",
        count=merged + dropped + to_rigid,
    )
    return out, note


def _stem(cs: Chains) -> str:
    if not cs.chains:
        return "hair"
    return cs.chains[0].label.rsplit("_", 1)[0]


def _to_polylines(p: np.ndarray, lines: np.ndarray) -> np.ndarray:
    """Distance from points ``p`` (S, 3) to each of ``lines`` (k, L, 3): (k, S) float."""
    a = lines[:, :-1]  # (k, L-1, 3)
    ab = lines[:, 1:] - a
    den = np.maximum(np.einsum("ksj,ksj->ks", ab, ab), 1e-300)
    ap = p[None, :, None, :] - a[:, None]  # (k, S, L-1, 3)
    t = np.clip(np.einsum("kpsj,ksj->kps", ap, ab) / den[:, None], 0.0, 1.0)
    diff = ap - t[..., None] * ab[:, None]
    return np.sqrt(np.einsum("kpsj,kpsj->kps", diff, diff).min(axis=2))


def _reduce(items, meshes, limit, quads, params, diag, head=None) -> tuple[int, int, int]:
    """Greedy merges and drops over the live items of ``meshes`` until at most ``limit``."""
    pool = [i for i, it in enumerate(items) if it.alive and it.mesh in meshes]
    excess = len(pool) - max(int(limit), 0)
    if excess <= 0:
        return 0, 0, 0
    heap: list[tuple[float, int, int, int, int, int]] = []
    seq = 0

    member = np.zeros(len(items), dtype=bool)
    member[pool] = True
    mesh_of = np.array([it.mesh for it in items])
    desc = np.array([np.concatenate([it.samples[0], it.samples[_SAMPLES // 2]]) for it in items])
    # A hair ball's bone neither merges nor takes or gives faces: a mean line through a ball
    # and a lock, or a lock skinned to a ball's bone, moves neither right. It only goes rigid.
    ball = np.array([it.chain.kind == "blob" for it in items], dtype=bool)

    def neighbours(i: int, k: int = 12) -> list[int]:
        """The live chains of i's mesh nearest it by root and by middle (vectorised)."""
        if ball[i]:
            return []
        ok = member & (mesh_of == mesh_of[i]) & ~ball
        ok[i] = False
        cand = np.flatnonzero(ok)
        if len(cand) == 0:
            return []
        d = np.linalg.norm(desc[cand, :3] - desc[i, :3], axis=1) + np.linalg.norm(
            desc[cand, 3:] - desc[i, 3:], axis=1
        )
        part = np.argpartition(d, min(k, len(d) - 1))[:k] if len(d) > k else np.arange(len(d))
        return [int(c) for c in cand[part]]

    def push(i: int) -> None:
        """Queue the moves of item ``i``: a merge with each neighbour, and its best drop."""
        nonlocal seq
        it = items[i]
        swing = polyline.length(it.samples)
        if head is not None:
            phi = head.potential(it.samples)
            swing = min(swing, max(float(phi[-1] - phi[0]), 0.0))
        best_drop = (DROP_FACTOR * it.area * max(swing, 1e-12 * diag), -1)  # rigid: motion lost
        nb = neighbours(i)
        if nb:
            other = np.stack([items[j].samples for j in nb])  # (k, S, 3)
            areas = np.array([items[j].area for j in nb])
            dev = np.linalg.norm(other - it.samples[None], axis=2).mean(axis=1)
            merge = 2.0 * it.area * areas / (it.area + areas) * dev
            drop = DROP_FACTOR * it.area * _to_polylines(it.samples, other).mean(axis=1)
            for j, cm in zip(nb, merge):
                ver = it.version * 1_000_003 + items[j].version
                heapq.heappush(heap, (float(cm), seq, 0, i, j, ver))
                seq += 1
            b = int(np.argmin(drop))
            if drop[b] < best_drop[0]:
                best_drop = (float(drop[b]), nb[b])
        heapq.heappush(heap, (best_drop[0], seq, 1, i, best_drop[1], it.version * 1_000_003))
        seq += 1

    for i in pool:
        push(i)
    merges = drops = rigid = 0
    while excess > 0 and heap:
        _cost, _, kind, i, j, ver = heapq.heappop(heap)
        it = items[i]
        if not it.alive:
            continue
        if kind == 0:
            jt = items[j]
            if not jt.alive or ver != it.version * 1_000_003 + jt.version:
                continue
            _merge(items, i, j, quads, params, diag)
            member[j] = False
            desc[i] = np.concatenate([it.samples[0], it.samples[_SAMPLES // 2]])
            merges += 1
            excess -= 1
            push(i)  # pairs with its neighbours are queued from its side (costs are symmetric)
        else:
            if ver != it.version * 1_000_003:
                continue
            if j >= 0 and not items[j].alive:
                it.version += 1
                push(i)
                continue
            it.alive = False
            member[i] = False
            excess -= 1
            if j >= 0:
                jt = items[j]
                jt.quads = np.concatenate([jt.quads, it.quads])
                jt.area += it.area
                jt.version += 1
                drops += 1
                push(j)
            else:
                rigid += 1
    return merges, drops, rigid


def _merge(items, i: int, j: int, quads, params: ChainParams, diag: float) -> None:
    """Item ``i`` becomes the merge of ``i`` and ``j`` (along their area-weighted mean line)."""
    a, b = items[i], items[j]
    la, lb = _line_of(a.chain), _line_of(b.chain)
    line = polyline.mean_line([la, lb], np.array([a.area, b.area]))
    big = a if a.area >= b.area else b
    q = np.concatenate([a.quads, b.quads])
    width = float(max(a.chain.width, b.chain.width))
    chain = _make_chain(
        big.chain.mesh,
        big.chain.kind,
        tuple(sorted(set(a.chain.belts) | set(b.chain.belts))),
        line,
        params,
        diag,
        big.chain.label,
        width,
        big.chain.root_method,
        q,
        float(median_edges(quads[big.chain.mesh], [q])[0]),
    )
    a.chain = chain
    a.quads = q
    a.area = a.area + b.area
    a.samples = polyline.at_fractions(line, np.linspace(0.0, 1.0, _SAMPLES))
    a.version += 1
    b.alive = False
