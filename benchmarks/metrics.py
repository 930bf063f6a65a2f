"""Rig quality metrics, computed on a *written* rig (any UsdSkel layer) against known strands.

``read_rig`` opens the layer with ``Usd.Stage.Open`` and reads what a consumer would: the
Skeleton's joints and bind transforms, its topology, each bound mesh's points, geomBindTransform
and influences (through ``UsdSkel.SkinningQuery``). Chains are the root-to-leaf joint paths
below the root joint(s) (the hub ``hair_root`` itself is not part of any chain).

``score_synthetic`` compares a reading with the true centre lines of a
:class:`~hairrig_usd.testing.synth.SynthHair`. Posing is linear blend skinning in numpy from the
bind transforms (``posed_points_usd`` does the same through UsdSkel and a ``SkelAnimation`` in
the session layer, to check the numpy path).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from hairrig_usd.geometry.proximity import nearest_candidate

# ----------------------------------------------------------------------------- reading a rig


@dataclass(frozen=True)
class MeshSkin:
    """One skinned mesh: rest points in world space and influences into the skeleton."""

    path: str
    points: np.ndarray  # (n, 3) float64 world
    indices: np.ndarray  # (n, k) int64 skeleton joint indices
    weights: np.ndarray  # (n, k) float64


@dataclass(frozen=True)
class RigReading:
    """What a written rig holds, in world space."""

    skeleton: str  # prim path
    joints: tuple[str, ...]
    parents: np.ndarray  # (j,) int64, -1 for roots
    bind: np.ndarray  # (j, 4, 4) float64 world bind matrices, row vectors
    chains: tuple[np.ndarray, ...]  # joint indices, root first, one per root-to-leaf path
    meshes: tuple[MeshSkin, ...]
    skel_to_world: np.ndarray  # (4, 4)

    @property
    def positions(self) -> np.ndarray:
        """``(j, 3)`` world joint positions."""
        return self.bind[:, 3, :3]

    def chain_points(self, i: int) -> np.ndarray:
        return self.positions[self.chains[i]]

    def mesh(self, path: str) -> MeshSkin:
        for m in self.meshes:
            if m.path == path:
                return m
        raise KeyError(path)


def chains_from_parents(parents: np.ndarray) -> tuple[np.ndarray, ...]:
    """Root-to-leaf paths starting at the children of each root joint (roots excluded)."""
    parents = np.asarray(parents)
    children: list[list[int]] = [[] for _ in range(len(parents))]
    for j, p in enumerate(parents):  # joints: few thousand at most
        if p >= 0:
            children[p].append(j)
    out: list[np.ndarray] = []
    for root in np.nonzero(parents < 0)[0]:
        stack = [[c] for c in reversed(children[root])]
        while stack:
            path = stack.pop()
            kids = children[path[-1]]
            if not kids:
                out.append(np.asarray(path, np.int64))
            else:
                stack += [[*path, k] for k in reversed(kids)]
    return tuple(out)


def read_rig(path: str | Path) -> RigReading:
    """Read the (first) Skeleton and every mesh bound to it from the layer at ``path``."""
    from pxr import Usd, UsdGeom, UsdSkel

    stage = Usd.Stage.Open(str(path))
    if stage is None:
        raise FileNotFoundError(path)
    cache = UsdSkel.Cache()
    roots = [p for p in stage.Traverse() if p.IsA(UsdSkel.Root)]
    for r in roots:
        cache.Populate(UsdSkel.Root(r), Usd.PrimDefaultPredicate)
    bindings = [
        b
        for r in roots
        for b in cache.ComputeSkelBindings(UsdSkel.Root(r), Usd.PrimDefaultPredicate)
    ]
    if not bindings:
        raise ValueError(f"{path}: no skeleton with bound meshes")
    binding = bindings[0]
    skel = binding.GetSkeleton()
    skel_query = cache.GetSkelQuery(skel)
    tc = Usd.TimeCode.Default()
    joints = tuple(str(t) for t in skel.GetJointsAttr().Get())
    parents = np.asarray(skel_query.GetTopology().GetParentIndices(), np.int64)
    l2w = np.asarray(UsdGeom.Xformable(skel.GetPrim()).ComputeLocalToWorldTransform(tc))
    bind = np.asarray(skel.GetBindTransformsAttr().Get(), np.float64).reshape(-1, 4, 4) @ l2w
    index_of = {j: i for i, j in enumerate(joints)}
    meshes = []
    for q in binding.GetSkinningTargets():
        prim = q.GetPrim()
        pts = np.asarray(UsdGeom.PointBased(prim).GetPointsAttr().Get(tc), np.float64)
        n = len(pts)
        geom = np.asarray(q.GetGeomBindTransform(tc), np.float64)
        world = (np.c_[pts, np.ones(n)] @ geom @ l2w)[:, :3]
        ok, idx, w = _influences(q, n)
        if not ok:
            raise ValueError(f"{path}: {prim.GetPath()}: cannot read joint influences")
        order = q.GetJointOrder()
        if order:  # the mesh addresses its own joint subset: map back to the skeleton
            remap = np.asarray([index_of.get(str(t), -1) for t in order], np.int64)
            idx = remap[idx]
        meshes.append(MeshSkin(str(prim.GetPath()), world, idx, w))
    return RigReading(
        skeleton=str(skel.GetPrim().GetPath()),
        joints=joints,
        parents=parents,
        bind=bind,
        chains=chains_from_parents(parents),
        meshes=tuple(meshes),
        skel_to_world=l2w,
    )


def _influences(q, n: int) -> tuple[bool, np.ndarray, np.ndarray]:
    """``(n, k)`` indices and weights of a skinning query, rigid ones broadcast to all points."""
    k = int(q.GetNumInfluencesPerComponent())
    res = q.ComputeJointInfluences()
    if not res:
        return False, np.zeros((0, 0), np.int64), np.zeros((0, 0))
    idx_v, w_v = res
    idx = np.asarray(idx_v, np.int64).reshape(-1, k)
    w = np.asarray(w_v, np.float64).reshape(-1, k)
    if q.IsRigidlyDeformed():
        idx = np.broadcast_to(idx[:1], (n, k)).copy()
        w = np.broadcast_to(w[:1], (n, k)).copy()
    return True, idx, w


# ----------------------------------------------------------------------------- posing


def rotation(axis: np.ndarray, angle_deg: float) -> np.ndarray:
    """``(3, 3)`` column-vector rotation about ``axis``."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    t = np.radians(angle_deg)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(t) * k + (1 - np.cos(t)) * (k @ k)


def pose_of_chain(
    reading: RigReading, chain: int, up: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Pivot (the chain's first joint) and rotation axis for the swing test.

    The axis is normal to the first bone and to ``up`` (a sideways swing), or to the world X
    axis when the bone is vertical.
    """
    pts = reading.chain_points(chain)
    pivot = pts[0]
    d = pts[1] - pts[0] if len(pts) > 1 else pivot - reading.positions[0]
    up = np.array([0.0, 1.0, 0.0]) if up is None else np.asarray(up, float)
    axis = np.cross(d, up)
    if np.linalg.norm(axis) < 1e-9 * max(np.linalg.norm(d), 1e-30):
        axis = np.cross(d, [1.0, 0.0, 0.0])
    if np.linalg.norm(axis) < 1e-30:
        axis = np.array([1.0, 0.0, 0.0])
    return pivot, axis / np.linalg.norm(axis)


def descendants(parents: np.ndarray, joint: int) -> np.ndarray:
    """``(j,) bool``: ``joint`` and everything below it (parents precede children)."""
    mask = np.zeros(len(parents), bool)
    mask[joint] = True
    for j in range(joint + 1, len(parents)):
        p = parents[j]
        if p >= 0 and mask[p]:
            mask[j] = True
    return mask


def swing_displacements(
    points: np.ndarray,
    indices: np.ndarray,
    weights: np.ndarray,
    moved: np.ndarray,
    pivot: np.ndarray,
    rot: np.ndarray,
) -> np.ndarray:
    """``(n, 3)`` LBS displacement when the joints in ``moved`` turn by ``rot`` about ``pivot``.

    Joints outside ``moved`` keep their bind pose (skinning transform = identity), those inside
    all get the same rigid motion, so ``v' - v = w_moved(v) * (R (v - p) + p - v)``.
    """
    safe = np.clip(indices, 0, len(moved) - 1)
    w_moved = np.sum(np.where((indices >= 0) & moved[safe], weights, 0.0), axis=1)
    rigid = (points - pivot) @ rot.T + pivot - points
    return w_moved[:, None] * rigid


def posed_points_usd(
    path: str | Path, reading: RigReading, chain: int, angle_deg: float = 40.0
) -> dict[str, np.ndarray]:
    """World points of every bound mesh with ``chain``'s first joint swung, through UsdSkel.

    A ``SkelAnimation`` holding the rest pose with that one joint turned is authored in the
    session layer, then ``UsdSkel.SkinningQuery.ComputeSkinnedPoints`` poses each mesh.
    """
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt

    stage = Usd.Stage.Open(str(path))
    skel_prim = stage.GetPrimAtPath(reading.skeleton)
    skel = UsdSkel.Skeleton(skel_prim)
    w2s = np.linalg.inv(reading.skel_to_world)
    bind_s = reading.bind @ w2s  # skeleton space
    parents = reading.parents
    local = bind_s.copy()
    has = parents >= 0
    local[has] = bind_s[has] @ np.linalg.inv(bind_s[parents[has]])
    pivot, axis = pose_of_chain(reading, chain)
    rot = rotation(axis, angle_deg)
    m = np.eye(4)  # row-vector world motion: x' = (x - p) R^T + p
    m[:3, :3] = rot.T
    m[3, :3] = pivot - pivot @ rot.T
    m_s = reading.skel_to_world @ m @ w2s
    f = int(reading.chains[chain][0])
    posed_f = bind_s[f] @ m_s
    local[f] = posed_f @ np.linalg.inv(bind_s[parents[f]]) if parents[f] >= 0 else posed_f

    tc = Usd.TimeCode.Default()
    with Usd.EditContext(stage, stage.GetSessionLayer()):
        anim_path = skel_prim.GetPath().GetParentPath().AppendChild("SwingTestAnim")
        anim = UsdSkel.Animation.Define(stage, anim_path)
        anim.CreateJointsAttr(skel.GetJointsAttr().Get())
        xf = Vt.Matrix4dArray([Gf.Matrix4d(*map(float, x.ravel())) for x in local])
        anim.SetTransforms(xf, tc)
        UsdSkel.BindingAPI.Apply(skel_prim).CreateAnimationSourceRel().SetTargets(
            [Sdf.Path(anim_path)]
        )
    cache = UsdSkel.Cache()
    root = UsdSkel.Root.Find(skel_prim)
    cache.Populate(root, Usd.PrimDefaultPredicate)
    sq = cache.GetSkelQuery(skel)
    xforms = sq.ComputeSkinningTransforms(tc)
    out: dict[str, np.ndarray] = {}
    for ms in reading.meshes:
        prim = stage.GetPrimAtPath(ms.path)
        q = cache.GetSkinningQuery(prim)
        pts = Vt.Vec3fArray(UsdGeom.PointBased(prim).GetPointsAttr().Get(tc))
        if not q.ComputeSkinnedPoints(xforms, pts, tc):
            raise RuntimeError(f"UsdSkel could not skin {ms.path}")
        p = np.asarray(pts, np.float64)
        out[ms.path] = (np.c_[p, np.ones(len(p))] @ reading.skel_to_world)[:, :3]
    return out


# ----------------------------------------------------------------------------- geometry


def sample_polyline(p: np.ndarray, step: float) -> np.ndarray:
    """Points every ``step`` along a polyline ``(s, 3)``, its vertices included."""
    p = np.asarray(p, float)
    if len(p) < 2:
        return p.copy()
    seg = np.diff(p, axis=0)
    n = np.maximum(1, np.ceil(np.linalg.norm(seg, axis=1) / step).astype(int))
    t = np.concatenate([np.arange(k) / k for k in n])
    i = np.repeat(np.arange(len(seg)), n)
    return np.concatenate([p[i] + t[:, None] * seg[i], p[-1:]])


def project(points: np.ndarray, poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance from each point to a polyline and the arc length of its foot: ``(n,)``, ``(n,)``.

    Chunked over points so memory stays ``O(chunk x segments)``.
    """
    points = np.asarray(points, float)
    a, b = poly[:-1], poly[1:]
    ab = b - a
    ll = np.einsum("ij,ij->i", ab, ab)
    cum = np.concatenate([[0.0], np.cumsum(np.sqrt(ll))])
    dist = np.empty(len(points))
    arc = np.empty(len(points))
    chunk = max(1, 2_000_000 // max(1, len(a)))
    for lo in range(0, len(points), chunk):
        x = points[lo : lo + chunk]
        ax = x[:, None, :] - a[None]
        t = np.clip(np.einsum("nsk,sk->ns", ax, ab) / np.where(ll > 0, ll, 1.0), 0.0, 1.0)
        foot = a[None] + t[..., None] * ab[None]
        d2 = np.sum((x[:, None, :] - foot) ** 2, axis=2)
        k = np.argmin(d2, axis=1)
        r = np.arange(len(x))
        dist[lo : lo + chunk] = np.sqrt(d2[r, k])
        arc[lo : lo + chunk] = cum[k] + t[r, k] * np.sqrt(ll[k])
    return dist, arc


def polyline_length(p: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0


# ----------------------------------------------------------------------------- synthetic scoring


def synth_layout(
    hair,
    *,
    split: bool = False,
    root: str = "/Hair",
    mesh_name: str = "hair",
    strand_name: str = "strand_{:03d}",
) -> dict[str, tuple[int, int]]:
    """Prim path -> ``[start, stop)`` of ``hair.points`` it holds, as ``write_stage`` wrote it."""
    if not split:
        return {f"{root}/{mesh_name}": (0, len(hair.points))}
    return {f"{root}/{strand_name.format(i)}": s.vertices for i, s in enumerate(hair.strands)}


def _gather(reading: RigReading, layout: Mapping[str, tuple[int, int]], n: int):
    """Points, indices, weights in the SynthHair's vertex order; ``bound`` marks skinned ones."""
    k = max((m.indices.shape[1] for m in reading.meshes), default=1)
    pts = np.full((n, 3), np.nan)
    idx = np.full((n, k), -1, np.int64)
    w = np.zeros((n, k))
    bound = np.zeros(n, bool)
    for m in reading.meshes:
        if m.path not in layout:
            continue
        lo, hi = layout[m.path]
        if hi - lo != len(m.points):
            raise ValueError(f"{m.path}: {len(m.points)} points, layout says {hi - lo}")
        pts[lo:hi] = m.points
        idx[lo:hi, : m.indices.shape[1]] = m.indices
        w[lo:hi, : m.weights.shape[1]] = m.weights
        bound[lo:hi] = True
    return pts, idx, w, bound


def score_synthetic(
    reading: RigReading,
    hair,
    layout: Mapping[str, tuple[int, int]],
    *,
    angle_deg: float = 40.0,
    inside: float = 1.5,
    cover: float = 0.7,
) -> dict:
    """All quality metrics of a rig of ``hair`` (a ``SynthHair``), as a JSON-ready dict.

    Parameters
    ----------
    layout : prim path -> vertex range of ``hair.points`` (see :func:`synth_layout`); meshes
        of the rig not in it are ignored, vertices of ``hair`` in no bound mesh are "unbound".
    inside : a chain is inside a strand when >= 90% of its joints lie within ``inside`` x the
        strand's radius (half-width for cards; plus the helix amplitude for curls) of its centre
        line; axis errors (mean over points along the bones) are fractions of the same radius.
    cover : a strand is covered by an inside chain running root to tip over this share of it.
    """
    n = len(hair.points)
    pts, idx, w, bound = _gather(reading, layout, n)
    missing = ~bound
    pts[missing] = hair.points[missing]  # unbound vertices stay where they are
    vstrand = hair.vertex_strand()
    strands = hair.strands
    hair_ids = [i for i, s in enumerate(strands) if s.kind != "cap"]
    radius = np.array([max(s.radius, 1e-9) for s in strands])
    # a curl's chain may run along the helix's axis: allow for its amplitude
    envelope = radius + np.array([getattr(s, "curl", 0.0) for s in strands])
    length = np.array([s.length for s in strands])
    diag = float(np.linalg.norm(np.ptp(hair.points, axis=0)))

    # dense samples of every centre line, to find candidate strands of a chain fast
    step = 0.5 * float(np.min(radius[hair_ids])) if hair_ids else 1.0
    samp, owner = [], []
    for i in hair_ids:
        s = sample_polyline(strands[i].centerline, step)
        samp.append(s)
        owner.append(np.full(len(s), i))
    tree = cKDTree(np.concatenate(samp)) if samp else None
    owner_a = np.concatenate(owner) if owner else np.zeros(0, int)

    head = np.asarray(hair.head_center, float)
    pos = reading.positions
    chain_rows = []
    strand_chains: dict[int, list[int]] = {i: [] for i in hair_ids}
    for c, joints in enumerate(reading.chains):
        cp = pos[joints]
        clen = polyline_length(cp)
        xs = sample_polyline(cp, step) if clen > 0 else cp
        best = None
        if tree is not None:
            reach = inside * float(envelope.max())
            dk, ik = tree.query(xs, k=8, distance_upper_bound=reach)
            cands = np.unique(owner_a[ik[np.isfinite(dk)]])
            for i in cands.astype(int):
                # inside: judged at the joints (bones may cut a curve's corners)...
                dj, _ = project(cp, strands[i].centerline)
                if np.mean(dj <= inside * envelope[i]) < 0.9:
                    continue
                # ...axis error: along the bones
                d, _ = project(xs, strands[i].centerline)
                score = float(np.mean(d)) / envelope[i]
                if best is None or score < best[1]:
                    best = (i, score)
        row = {"chain": c, "joints": len(joints), "length": clen}
        if best is None:
            row.update(
                strand=-1,
                root_first=bool(np.linalg.norm(cp[0] - head) < np.linalg.norm(cp[-1] - head)),
            )
        else:
            i, axis_err = best
            _, s_end = project(cp[[0, -1]], strands[i].centerline)
            span = float(s_end[1] - s_end[0]) / length[i]
            row.update(
                strand=int(i),
                kind=strands[i].kind,
                axis_error=axis_err,
                span=span,
                root_first=bool(s_end[1] > s_end[0]),
                start=float(s_end[0]) / length[i],
            )
            strand_chains[i].append(c)
        chain_rows.append(row)

    # swing each chain's first joint: leak onto other strands, follow of its own
    vert_arc = np.full(n, np.nan)
    for i in hair_ids:
        lo, hi = strands[i].vertices
        vert_arc[lo:hi] = project(pts[lo:hi], strands[i].centerline)[1]
    for row in chain_rows:
        joints = reading.chains[row["chain"]]
        pivot, axis = pose_of_chain(reading, row["chain"])
        rot = rotation(axis, angle_deg)
        moved = descendants(reading.parents, int(joints[0]))
        disp = swing_displacements(pts, idx, w, moved, pivot, rot)
        mag = np.linalg.norm(disp, axis=1)
        i = row["strand"]
        own = vstrand == i if i >= 0 else np.zeros(n, bool)
        # a chain in no strand: against the mean strand length (its own may be tiny)
        ref_len = length[i] if i >= 0 else float(np.mean(length[hair_ids]))
        row["leak"] = float(mag[~own].max(initial=0.0)) / ref_len
        if i >= 0:
            lo, hi = strands[i].vertices
            v = pts[lo:hi]
            s0 = row["start"] * length[i]
            # the part beyond the first joint, in the chain's direction, should turn rigidly
            ahead = (
                vert_arc[lo:hi] >= s0 - 1e-9 if row["root_first"] else vert_arc[lo:hi] <= s0 + 1e-9
            )
            ideal = ((v - pivot) @ rot.T + pivot - v) * ahead[:, None]
            tot = float(np.linalg.norm(ideal, axis=1).sum())
            row["follow"] = float(mag[lo:hi].sum()) / tot if tot > 0 else float("nan")
            row["follow_error"] = float(
                np.linalg.norm(disp[lo:hi] - ideal, axis=1).mean() / length[i]
            )

    # weight sanity
    wsum = w.sum(axis=1)
    weighted = bound & (wsum > 1e-6)
    nz = (w > 1e-6).sum(axis=1)
    joint_chain = np.full(len(reading.joints), -1)
    for row in chain_rows:
        j = reading.chains[row["chain"]]
        joint_chain[j[joint_chain[j] < 0]] = row["chain"]
    chain_strand = np.array([r["strand"] for r in chain_rows] + [-1])
    top = idx[np.arange(n), np.argmax(w, axis=1)]
    top_chain = np.where(top >= 0, joint_chain[np.clip(top, 0, None)], -1)
    on_hub = weighted & (top_chain < 0)
    top_strand = chain_strand[top_chain]  # -1 for the hub / no chain
    foreign = weighted & (top_chain >= 0) & (top_strand != vstrand)

    covered = {
        i: any(
            chain_rows[c]["root_first"] and chain_rows[c]["span"] >= cover for c in strand_chains[i]
        )
        for i in hair_ids
    }
    inside_rows = [r for r in chain_rows if r["strand"] >= 0]
    per_kind = {}
    for kind in sorted({strands[i].kind for i in hair_ids}):
        ids = [i for i in hair_ids if strands[i].kind == kind]
        ax = [r["axis_error"] for r in inside_rows if r["kind"] == kind]
        per_kind[kind] = {
            "strands": len(ids),
            "covered_share": float(np.mean([covered[i] for i in ids])),
            "axis_error_mean": float(np.mean(ax)) if ax else float("nan"),
        }
    leaks = np.array([r["leak"] for r in chain_rows]) if chain_rows else np.zeros(0)
    summary = {
        "strands": len(hair_ids),
        "faces": int(hair.n_faces),
        "joints": len(reading.joints),
        "chains": len(chain_rows),
        "covered": int(sum(covered.values())),
        "covered_share": float(np.mean(list(covered.values()))) if covered else float("nan"),
        "chains_per_strand": float(np.mean([len(v) for v in strand_chains.values()]))
        if strand_chains
        else float("nan"),
        "strands_multi_chain": int(sum(len(v) > 1 for v in strand_chains.values())),
        "chains_outside": int(sum(r["strand"] < 0 for r in chain_rows)),
        "axis_error_mean": _mean([r["axis_error"] for r in inside_rows]),
        "axis_error_max": _max([r["axis_error"] for r in inside_rows]),
        "root_first_share": _mean([r["root_first"] for r in chain_rows]),
        "leak_max": _max(leaks),
        "leak_mean": _mean(leaks),
        "leak_over_1pct": int((leaks > 0.01).sum()),
        "follow_mean": _mean([r["follow"] for r in inside_rows]),
        "follow_error_mean": _mean([r["follow_error"] for r in inside_rows]),
        "unbound": int(missing.sum()),
        "unweighted": int((bound & ~weighted).sum()),
        "influences_max": int(nz[bound].max(initial=0)),
        "influences_mean": _mean(nz[bound]),
        "weight_sum_error_max": float(np.abs(wsum[weighted] - 1.0).max(initial=0.0)),
        "negative_weights": int((w < -1e-7).sum()),
        "foreign_main_share": float(foreign.sum() / max(1, weighted.sum())),
        "hub_main_share": float(on_hub.sum() / max(1, weighted.sum())),
        "diag": diag,
    }
    return {"summary": summary, "per_kind": per_kind, "chains": chain_rows}


def _mean(v: Sequence | np.ndarray) -> float:
    v = np.asarray(v, float)
    return float(np.nanmean(v)) if v.size and not np.isnan(v).all() else float("nan")


def _max(v: Sequence | np.ndarray) -> float:
    v = np.asarray(v, float)
    return float(np.nanmax(v)) if v.size and not np.isnan(v).all() else float("nan")


# ----------------------------------------------------------------------------- authored bones


def authored_chains(bones_json: Mapping) -> list[np.ndarray]:
    """Root-to-leaf joint paths ``(j, 3)`` of every authored chain in a ``*.hair_bones.json``."""
    out = []
    for ch in bones_json["hair_chains"]:
        stack = [(ch["tree"], [])]
        while stack:
            node, path = stack.pop()
            path = [*path, node["head"]]
            if not node["children"]:
                out.append(np.asarray(path, float))
            for kid in node["children"]:
                stack.append((kid, path))
    return out


def compare_chains(
    authored: Sequence[np.ndarray], generated: Sequence[np.ndarray], diag: float
) -> dict:
    """Each authored chain against its nearest generated chain (mean joint distance / diag).

    ``same_direction``: the generated chain, projected on, runs the authored chain's way.
    """
    rows = []
    for a in authored:
        best = None
        for g in generated:
            if len(g) < 2:
                continue
            d, _ = project(a, g)
            m = float(d.mean())
            if best is None or m < best[0]:
                best = (m, g)
        if best is None:
            rows.append({"distance": float("inf"), "same_direction": False})
            continue
        m, g = best
        _, s = project(a[[0, -1]], g)
        rows.append({"distance": m / diag, "same_direction": bool(s[1] > s[0])})
    dist = np.array([r["distance"] for r in rows])
    same = np.array([r["same_direction"] for r in rows])
    return {
        "chains": rows,
        "authored": len(authored),
        "generated": len(generated),
        "recall_5": float(np.mean((dist <= 0.05) & same)) if rows else float("nan"),
        "recall_2_5": float(np.mean((dist <= 0.025) & same)) if rows else float("nan"),
        "recall_5_any_direction": float(np.mean(dist <= 0.05)) if rows else float("nan"),
        "distance_mean": _mean(dist[np.isfinite(dist)]),
    }


def rignet_distances(
    authored: Sequence[np.ndarray],
    generated: Sequence[np.ndarray],
    mesh_points: np.ndarray,
    step: float = 0.005,
) -> dict:
    """RigNet's CD-J2J, CD-J2B, CD-B2B (x1e-2) with the mesh normalised to the unit box.

    The mesh's bounding box is scaled uniformly so its longest side is 1; joints are the chains'
    joints (shared roots counted once), bones their segments, sampled every ``step``.
    """
    lo = mesh_points.min(axis=0)
    scale = 1.0 / float(np.ptp(mesh_points, axis=0).max())

    def norm(chs):
        return [(np.asarray(c, float) - lo) * scale for c in chs if len(c)]

    a, g = norm(authored), norm(generated)
    if not a or not g:
        return {"cd_j2j": float("nan"), "cd_j2b": float("nan"), "cd_b2b": float("nan")}
    ja = np.unique(np.round(np.concatenate(a), 9), axis=0)
    jg = np.unique(np.round(np.concatenate(g), 9), axis=0)

    def chamfer(x, y):
        return 0.5 * (cKDTree(y).query(x)[0].mean() + cKDTree(x).query(y)[0].mean())

    def to_bones(x, chs):
        d = np.full(len(x), np.inf)
        for c in chs:
            if len(c) >= 2:
                d = np.minimum(d, project(x, c)[0])
            else:
                d = np.minimum(d, np.linalg.norm(x - c[0], axis=1))
        return d

    sa = np.concatenate([sample_polyline(c, step) for c in a])
    sg = np.concatenate([sample_polyline(c, step) for c in g])
    j2b = 0.5 * (to_bones(ja, g).mean() + to_bones(jg, a).mean())
    return {
        "cd_j2j": 100.0 * chamfer(ja, jg),
        "cd_j2b": 100.0 * float(j2b),
        "cd_b2b": 100.0 * chamfer(sa, sg),
    }


# ----------------------------------------------------------------------------- real hair


def surface_distance(probes: np.ndarray, points: np.ndarray, tris: np.ndarray, reach: float):
    """Distance from each probe ``(k, 3)`` to the triangles ``tris`` ``(t, 3)`` of ``points``,
    exact up to ``reach`` (farther probes get ``inf``): ``(k,) float``."""
    from hairrig_usd.geometry.proximity import contacts

    probes = np.asarray(probes, float)
    out = np.full(len(probes), np.inf)
    pi, _, d = contacts(probes, np.full(len(probes), reach), points, tris)
    np.minimum.at(out, pi, d)
    return out


@dataclass(frozen=True)
class Judged:
    """An authored chain as the real-hair benchmark judges it."""

    path: np.ndarray  # (j, 3) authored joints, leading joints far from the hair left out
    judged: bool  # the cut hair surrounds it (else no mesh shows it and it is not scored)
    dropped: int  # leading joints left out


def judge_authored(
    paths: Sequence[np.ndarray],
    points: np.ndarray,
    tris: np.ndarray,
    diag: float,
    far: float = 0.05,
    near_share: float = 0.8,
) -> list[Judged]:
    """Which authored chains the hair shows, and from which joint on.

    Leading joints farther than ``far`` x ``diag`` from every hair surface (a VRM ``HairRoot``
    inside the skull, an MMD control bone above the head) are left out; a chain is judged when
    at least two joints remain and ``near_share`` of the points along its bones (sampled every
    0.5% of the diagonal) lie within ``far`` x ``diag`` of the hair.
    """
    out = []
    for p in paths:
        p = np.asarray(p, float)
        d = surface_distance(p, points, tris, far * diag)
        first = int(np.argmax(d <= far * diag)) if (d <= far * diag).any() else len(p)
        kept = p[first:]
        ok = len(kept) >= 2
        if ok:
            s = sample_polyline(kept, 0.005 * diag)
            ds = surface_distance(s, points, tris, far * diag)
            ok = bool(np.mean(ds <= far * diag) >= near_share)
        out.append(Judged(kept, ok, first))
    return out


def match_authored(
    judged: Sequence[Judged], generated: Sequence[np.ndarray], diag: float, samples: int = 12
) -> list[dict]:
    """Each judged authored chain against the generated chain that runs closest along it.

    Distance: the mean distance of ``samples`` points spread evenly along the authored chain's
    bones to the generated polyline, / ``diag``; direction: the authored root projects before its
    tip on that chain. Chains not judged get ``None``.
    """
    gens = [np.asarray(g, float) for g in generated if len(g) >= 2]
    rows: list[dict] = []
    for j in judged:
        if not j.judged:
            rows.append({"judged": False})
            continue
        cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(j.path, axis=0), axis=1))])
        at = np.linspace(0.0, cum[-1], samples)
        pts = np.stack([np.interp(at, cum, j.path[:, k]) for k in range(3)], axis=1)
        best = (np.inf, -1)
        for k, g in enumerate(gens):
            m = float(project(pts, g)[0].mean())
            if m < best[0]:
                best = (m, k)
        if best[1] < 0:
            rows.append({"judged": True, "distance": float("inf"), "same_direction": False})
            continue
        _, s = project(j.path[[0, -1]], gens[best[1]])
        rows.append(
            {
                "judged": True,
                "distance": best[0] / diag,
                "same_direction": bool(s[1] > s[0]),
                "generated": best[1],
            }
        )
    return rows


def recall_summary(rows: Sequence[dict]) -> dict:
    """Recall at 5% / 2.5% (same direction), roots right among the 5% matches in any direction."""
    judged = [r for r in rows if r.get("judged")]
    dist = np.array([r["distance"] for r in judged], float)
    same = np.array([r["same_direction"] for r in judged], bool)
    near = dist <= 0.05
    return {
        "judged": len(judged),
        "matched_5": int(np.sum(near & same)),
        "matched_2_5": int(np.sum((dist <= 0.025) & same)),
        "near_5_any": int(np.sum(near)),
        "roots_right": int(np.sum(near & same)),
        "recall_5": float(np.mean(near & same)) if len(judged) else float("nan"),
        "recall_2_5": float(np.mean((dist <= 0.025) & same)) if len(judged) else float("nan"),
        "roots_right_share": float(np.sum(near & same) / max(np.sum(near), 1))
        if np.sum(near)
        else float("nan"),
    }


# ----------------------------------------------------------------------------- realistic locks


def locks_layout(hair, *, root: str = "/Hair") -> dict[str, tuple[int, int]]:
    """Prim path -> ``[start, stop)`` of a ``RealisticHair``'s points, as
    ``usdstage.write_realistic_stage`` wrote it."""
    return {f"{root}/{p.name}": p.vertices for p in hair.prims}


def layout_by_name(reading: RigReading, hair) -> dict[str, tuple[int, int]]:
    """Prim path -> vertex range, matching the rig's meshes to ``hair.prims`` by their last
    path element (an OBJ read by the adapter: ``/<file stem>/<group>``)."""
    by = {p.name: p.vertices for p in hair.prims}
    return {
        m.path: by[m.path.rsplit("/", 1)[-1]]
        for m in reading.meshes
        if m.path.rsplit("/", 1)[-1] in by
    }


def resample_even(p: np.ndarray, n: int = 24) -> np.ndarray:
    """``n`` points evenly spaced by arc length along polyline ``p`` (ends kept)."""
    p = np.asarray(p, float)
    if len(p) < 2:
        return p.copy()
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    t = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(t, s, p[:, k]) for k in range(3)], axis=1)


def score_locks(
    reading: RigReading,
    hair,
    layout: Mapping[str, tuple[int, int]],
    *,
    angle_deg: float = 40.0,
    inside: float = 1.5,
) -> dict:
    """Lock-level metrics of a rig of ``hair`` (a ``RealisticHair``), as JSON-ready rows.

    * every generated chain is given to the lock that holds most of its joints: a joint belongs
      to the lock of its nearest hair vertex, when nearer than ``inside`` x that lock's radius;
      a chain with no such majority is "outside";
    * ``truth`` rows: each truth chain (resampled evenly) against every generated chain with
      :func:`compare_chains` (the issue's recall rule: mean distance of the truth chain's points
      to the generated chain under 5% / 2.5% of the hair's diagonal, same direction);
    * ``chains`` rows: the lock a chain went to, its axis error (mean distance along its bones to
      the lock's nearest truth chain, in lock radii), whether it runs root to tip, its joints,
      and its leak: the largest displacement of another lock's vertex when its first joint turns
      ``angle_deg`` (as :func:`score_synthetic` measures it), over its lock's length;
    * ``locks`` rows: truth chains and generated chains per lock.

    Aggregate rows of one or several heads with :func:`lock_kind_table`.
    """
    n = len(hair.points)
    pts, idx, w, bound = _gather(reading, layout, n)
    pts[~bound] = hair.points[~bound]
    vlock = hair.vertex_lock()
    locks = hair.locks
    radius = np.array([max(lk.radius, 1e-9) for lk in locks])
    length = np.array([lk.length for lk in locks])
    rigged = np.array([lk.rigged for lk in locks])
    mean_len = float(np.mean(length[rigged])) if rigged.any() else 1.0
    diag = float(hair.diag)

    truth = [
        (li, ci, resample_even(c)) for li, lk in enumerate(locks) for ci, c in enumerate(lk.chains)
    ]
    gen = [reading.chain_points(c) for c in range(len(reading.chains))]
    cmp = {"chains": [_compare_near(t[2], gen, diag) for t in truth]}

    near_face = _NearestFace(hair.points, hair.triangles())
    flock = hair.face_lock()
    chain_rows = []
    lock_chains: dict[int, list[int]] = {i: [] for i in range(len(locks))}
    for c, cp in enumerate(gen):
        d, f = near_face(cp)
        jl = flock[f]
        near = d <= inside * radius[jl]
        votes = np.bincount(jl[near], minlength=len(locks)) if near.any() else np.zeros(len(locks))
        li = int(np.argmax(votes)) if votes.max() > 0.5 * len(cp) else -1
        row = {"chain": c, "joints": len(cp), "lock": li, "kind": locks[li].kind if li >= 0 else ""}
        if li >= 0:
            lock_chains[li].append(c)
        if li >= 0 and locks[li].rigged and len(cp) >= 2:
            xs = sample_polyline(cp, 0.25 * radius[li])
            best = None
            for tc in locks[li].chains:
                dd, _ = project(xs, tc)
                m = float(dd.mean())
                if best is None or m < best[0]:
                    best = (m, tc)
            m, tc = best
            _, s = project(cp[[0, -1]], tc)
            row.update(axis_error=m / radius[li], root_first=bool(s[1] > s[0]))
        chain_rows.append(row)

    # leak: swing each chain's first joint, look at other locks' vertices
    for row in chain_rows:
        joints = reading.chains[row["chain"]]
        pivot, axis = pose_of_chain(reading, row["chain"], up=getattr(hair, "up", None))
        moved = descendants(reading.parents, int(joints[0]))
        disp = swing_displacements(pts, idx, w, moved, pivot, rotation(axis, angle_deg))
        mag = np.linalg.norm(disp, axis=1)
        li = row["lock"]
        if li < 0:  # outside every lock: its own is the lock it moves most
            li_own = int(np.argmax(np.bincount(vlock, weights=mag, minlength=len(locks))))
        else:
            li_own = li
        ref = length[li_own] if length[li_own] > 0 else mean_len
        row["leak"] = float(mag[vlock != li_own].max(initial=0.0)) / ref

    lock_rows = [
        {
            "lock": i,
            "name": lk.name,
            "kind": lk.kind,
            "rigged": bool(lk.rigged),
            "truth_chains": len(lk.chains),
            "chains": len(lock_chains[i]),
            "joints": int(sum(chain_rows[c]["joints"] for c in lock_chains[i])),
        }
        for i, lk in enumerate(locks)
    ]
    truth_rows = [
        {
            "lock": li,
            "kind": locks[li].kind,
            "finger": ci,
            "distance": r["distance"],
            "same_direction": r["same_direction"],
        }
        for (li, ci, _), r in zip(truth, cmp["chains"])
    ]
    return {
        "locks": lock_rows,
        "truth": truth_rows,
        "chains": chain_rows,
        "summary": lock_kind_table(lock_rows, truth_rows, chain_rows)["all"],
        "diag": diag,
    }


class _NearestFace:
    """The hair face nearest each query point and its distance, exact over the ``k`` faces with
    the nearest centroids. By faces, not vertices: a two-column card has no vertex inside it, so
    a joint down its middle is as near its neighbour's border vertices as its own."""

    def __init__(self, points: np.ndarray, tris: np.ndarray, k: int = 16):
        self.points = np.asarray(points, float)
        self.tris = np.asarray(tris, np.int64)
        self.tree = cKDTree(self.points[self.tris].mean(axis=1))
        self.k = min(k, len(tris))

    def __call__(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q = np.asarray(q, float)
        _, cand = self.tree.query(q, k=self.k)
        cand = cand.reshape(len(q), -1)
        d, best = nearest_candidate(q, cand, self.points, self.tris)
        return d, cand[np.arange(len(q)), best]


def _compare_near(truth: np.ndarray, gen: Sequence[np.ndarray], diag: float) -> dict:
    """:func:`compare_chains` of one truth chain against the generated chains that can be within
    5% of the diagonal of it (a chain within that mean distance has a joint within 5% plus half
    its longest bone of some truth point): the same verdicts at 5% and below, much faster."""
    if not gen:
        return {"distance": float("inf"), "same_direction": False}
    joints = np.concatenate(gen)
    owner = np.repeat(np.arange(len(gen)), [len(g) for g in gen])
    half_bone = max(
        (0.5 * np.linalg.norm(np.diff(g, axis=0), axis=1).max() for g in gen if len(g) > 1),
        default=0.0,
    )
    hits = cKDTree(joints).query_ball_point(truth, 0.05 * diag + half_bone + 1e-12)
    near = np.unique(owner[np.concatenate([np.asarray(h, int) for h in hits])])
    cand = [gen[i] for i in near if len(gen[i]) >= 2]
    if not cand:
        return {"distance": float("inf"), "same_direction": False}
    return compare_chains([truth], cand, diag)["chains"][0]


def lock_kind_table(
    lock_rows: Sequence[dict], truth_rows: Sequence[dict], chain_rows: Sequence[dict]
) -> dict:
    """Per lock kind (and ``"all"`` rigged kinds): chains per truth chain, recall at 5% / 2.5%,
    axis error, roots right, leak, joints per chain; rigid kinds count the chains spent on them.

    Rows may come from several heads (concatenate the lists of :func:`score_locks` results).
    """
    out: dict[str, dict] = {}
    kinds = sorted({r["kind"] for r in lock_rows})
    groups = [(k, {k}) for k in kinds] + [("all", {r["kind"] for r in lock_rows if r["rigged"]})]
    for name, ks in groups:
        lr = [r for r in lock_rows if r["kind"] in ks]
        if not lr:
            continue
        rig = all(r["rigged"] for r in lr)
        cr = [r for r in chain_rows if r["kind"] in ks]
        if not rig:
            out[name] = {
                "locks": len(lr),
                "rigged": False,
                "chains_on": int(sum(r["chains"] for r in lr)),
                "leak_max": _max([r["leak"] for r in cr]),
            }
            continue
        tr = [r for r in truth_rows if r["kind"] in ks]
        dist = np.array([r["distance"] for r in tr], float)
        same = np.array([r["same_direction"] for r in tr], bool)
        n_truth = int(sum(r["truth_chains"] for r in lr))
        n_chains = int(sum(r["chains"] for r in lr))
        leaks = np.array([r["leak"] for r in cr], float)
        out[name] = {
            "locks": len(lr),
            "rigged": True,
            "truth_chains": n_truth,
            "chains": n_chains,
            "chains_per_lock": n_chains / max(n_truth, 1),
            "locks_without_chain": int(sum(r["chains"] == 0 for r in lr)),
            "locks_multi_chain": int(sum(r["chains"] > r["truth_chains"] for r in lr)),
            "recall_5": float(np.mean((dist <= 0.05) & same)) if len(tr) else float("nan"),
            "recall_2_5": float(np.mean((dist <= 0.025) & same)) if len(tr) else float("nan"),
            "recall_5_any_direction": float(np.mean(dist <= 0.05)) if len(tr) else float("nan"),
            "axis_error_mean": _mean([r["axis_error"] for r in cr if "axis_error" in r]),
            "root_first_share": _mean([r["root_first"] for r in cr if "root_first" in r]),
            "leak_max": _max(leaks),
            "leak_over_1pct": float(np.mean(leaks > 0.01)) if len(leaks) else float("nan"),
            "joints_per_chain": _mean([r["joints"] for r in cr]),
            "joints_per_truth_chain": float(sum(r["joints"] for r in lr)) / max(n_truth, 1),
        }
    chains_out = [r for r in chain_rows if r["lock"] < 0]
    out["outside"] = {"chains": len(chains_out), "leak_max": _max([r["leak"] for r in chains_out])}
    return out
