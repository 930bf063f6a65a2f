"""Where the head is and which end of each strand is its root (paper §3.2 (4)).

**The head.** Hints come first, in order: the ``--head-center`` option, the prims'
``HairRigAPI`` root hints (a prim's own hint is also that prim's head), a head joint of a
Skeleton already in the stage (moved up from it halfway into the hair above: a head joint sits
at the top of the neck). Otherwise the centre is estimated from the hair, the same whichever
way is up: hair never passes through the head and grows from its surface, so the head is the
large ball empty of hair, inside the hair's convex hull, on whose surface the strands' nearer
ends lie (:func:`estimate_head_center`). A scalp cap found later refines an estimate: the
centre of the sphere through the cap.

**The root of a strand** is the end with the lower *scalp potential*
``phi(p) = |p - c| - beta (p - c) . up``: nearer the head centre ``c`` and higher up (``beta``
0.75 with an up axis, else 0). Distance settles hair that leaves the head sideways or upward
(twin tails, an ahoge, whose tip is much farther than its root); height settles hair that hugs
the head (bangs over the forehead, locks over a dome, whose two ends are about as far from the
centre). Attachment adds to it: an end touching other hair (another strand's surface) counts
half a strand length of potential, an end touching the scalp cap two. A strand whose potential
dips well below both of its ends in between (a lock over the crown, from one side of the head to
the other) is split there into two chains, both rooted at the dip.

**The scalp cap** is a surface lying along the scalp, from which other strands grow: a connected
piece of hair that fills the patch of directions it covers around the head centre (a bowl, not
two locks meeting over the crown), at a nearly constant distance from it, from which three or
more strands grow (a strand grows from a surface when it touches it with one end and its other
end leaves both the surface and the scalp: layered locks lying on each other do not count); or
a single strand, radially flat, along which three or more growing roots touch it, spread over
half its length. Bangs hugging the forehead are radially flat too, but nothing grows from them,
so they stay hair.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import connected_components

from ..geometry import polyline
from ..geometry.proximity import contacts, quad_triangles
from ..types import QuadMesh
from .strands import Strand, strand_of_quad

BETA_UP = 0.75  # weight of height against distance in the scalp potential
ATTACH_BONUS = 0.5  # strand lengths of potential an end touching other hair is worth
CAP_BONUS = 2.0  # ... and an end touching the scalp cap
SPLIT_MARGIN = 0.15  # a dip this many strand lengths below both ends splits the strand
CAP_MIN_ROOTS = 3


@dataclass(frozen=True)
class Head:
    """The head the chains hang from."""

    center: np.ndarray  # (3,) float world
    up: np.ndarray | None  # (3,) unit world up, None when unknown
    method: str  # how the centre was found

    def potential(self, p: np.ndarray) -> np.ndarray:
        """Scalp potential of points ``p`` ((k, 3) float -> (k,) float); lower = more root-like."""
        d = np.asarray(p, dtype=float) - self.center
        phi = np.linalg.norm(d, axis=-1)
        if self.up is not None:
            phi = phi - BETA_UP * (d @ self.up)
        return phi


@dataclass(frozen=True)
class StrandRoot:
    """The root decision for one strand."""

    flip: bool  # True: the centre line's last point is the root
    split: int = -1  # >= 0: index of the centre-line point both halves are rooted at
    method: str = ""  # "cap contact", "attachment", "head distance", "split at the scalp"
    cap: bool = False  # the strand is (part of) the scalp cap: rigid, no chain


# ----------------------------------------------------------------------------- the head


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else v


def _wquantile(x: np.ndarray, w: np.ndarray, q: float) -> float:
    order = np.argsort(x)
    cw = np.cumsum(w[order])
    return float(x[order][min(int(np.searchsorted(cw, q * cw[-1])), len(x) - 1)])


def _horizontal_basis(up: np.ndarray) -> np.ndarray:
    a = np.array([1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = _unit(np.cross(up, a))
    return np.stack([e1, np.cross(up, e1)])


def estimate_head_center(
    ends: np.ndarray,
    points: np.ndarray,
    up: np.ndarray | None = None,
    weights: np.ndarray | None = None,
    max_points: int = 20000,
    max_strands: int = 400,
    solids: list[np.ndarray] | None = None,
) -> np.ndarray:
    """Estimate the head centre from the strands' two ends and the hair's points.

    ends (s, 2, 3) float: both ends of every strand; points (n, 3) float. Hair never passes
    through the head and grows from its surface, so the head is a large ball empty of hair with
    the strands' root ends on its surface. For a candidate centre ``c`` let ``R(c)`` be the
    distance to the nearest hair point (the largest empty ball there) and ``gap(c)`` the median
    over strands of how far the strand's nearer end is from that ball's surface; the estimate
    maximises ``R - 2 gap`` over a grid spanning the hair's bounding box, refined twice around
    the best cell. Seen from the centre of the space a curtain of long hair hangs around, the
    nearest ends are far off the ball, so the head wins over it. ``up`` and ``weights`` are not
    needed (the estimate does not depend on which way is up); they are accepted for callers that
    have them. ``solids``: vertices ((k, 3) float each) of closed pieces of hair (hair balls):
    the empty space inside one is not the head, so no candidate inside their hulls counts.
    """
    from scipy.spatial import cKDTree

    del up, weights
    points = np.asarray(points, dtype=float)
    lo, hi = points.min(axis=0), points.max(axis=0)
    if len(points) > max_points:  # an even subsample keeps the estimate deterministic
        points = points[np.linspace(0, len(points) - 1, max_points).astype(np.int64)]
    ends = np.asarray(ends, dtype=float).reshape(-1, 2, 3)
    if len(ends) == 0:
        return 0.5 * (lo + hi)
    if len(ends) > max_strands:
        span = np.linalg.norm(ends[:, 0] - ends[:, 1], axis=1)
        ends = ends[np.argsort(-span, kind="stable")[:max_strands]]
    tree = cKDTree(points)
    # the head is inside the hair: candidates outside its convex hull score nothing (flat or
    # degenerate hair, a single card: no hull to test against)
    hull = hull_planes(points)

    inner = [h for h in (hull_planes(v) for v in solids or [] if len(v) >= 4) if h is not None]

    def score(c: np.ndarray) -> np.ndarray:
        r, _ = tree.query(c)
        d = np.linalg.norm(c[:, None, None, :] - ends[None], axis=3).min(axis=2)  # (c, s)
        gap = np.median(np.abs(d - r[:, None]), axis=1)
        out = r - 2.0 * gap
        if hull is not None:
            out = np.where(_inside(hull, c), out, -np.inf)
        for solid in inner:  # hair balls: few
            out = np.where(_inside(solid, c), -np.inf, out)
        return out

    size = np.maximum(hi - lo, 1e-12)
    centre, half = 0.5 * (lo + hi), 0.5 * size
    best = centre
    for steps in (16, 7, 7):
        axes = [np.linspace(centre[k] - half[k], centre[k] + half[k], steps) for k in range(3)]
        cand = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        sc = score(cand)
        if not np.isfinite(sc).any():
            break
        best = cand[int(np.argmax(sc))]
        half = half / (steps - 1) * 2.0
        centre = best
    return best


def hull_planes(points: np.ndarray) -> tuple[np.ndarray, float] | None:
    """The facet planes ((f, 4) float, outward normals) of the convex hull of ``points`` and a
    tolerance; None when the points are flat or too few."""
    from scipy.spatial import ConvexHull, QhullError

    points = np.asarray(points, dtype=float)
    try:
        eq = ConvexHull(points).equations
    except (QhullError, ValueError):
        return None
    return eq, 1e-9 * (float(np.ptp(points, axis=0).max()) or 1.0)


def _inside(planes: tuple[np.ndarray, float], probes: np.ndarray) -> np.ndarray:
    eq, tol = planes
    return (np.asarray(probes, float).reshape(-1, 3) @ eq[:, :3].T + eq[:, 3] <= tol).all(axis=1)


def inside_hull(points: np.ndarray, probes: np.ndarray) -> np.ndarray:
    """(k,) bool: which ``probes`` ((k, 3) float) lie inside the convex hull of ``points``
    ((n, 3) float); none when the points are flat. Facet planes, not a Delaunay
    tetrahedralisation: points on a ball are cospherical, which Delaunay handles slowly."""
    planes = hull_planes(points)
    if planes is None:
        return np.zeros(len(np.asarray(probes).reshape(-1, 3)), dtype=bool)
    return _inside(planes, probes)


def head_below_joint(joint: np.ndarray, points: np.ndarray, up: np.ndarray | None) -> np.ndarray:
    """A head centre from a head joint (at the top of the neck): halfway up the hair above it."""
    joint = np.asarray(joint, dtype=float)
    if up is None:
        return joint
    up = _unit(np.asarray(up, dtype=float))
    h = (np.asarray(points, dtype=float) - joint) @ up
    above = h[h > 0]
    if len(above) == 0:
        return joint
    return joint + 0.5 * float(np.quantile(above, 0.98)) * up


def fit_sphere(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares sphere through ``points`` ((n, 3) float): centre (3,) and radius."""
    p = np.asarray(points, dtype=float)
    a = np.c_[2.0 * p, np.ones(len(p))]
    b = np.einsum("ij,ij->i", p, p)
    x, *_ = np.linalg.lstsq(a, b, rcond=None)
    c = x[:3]
    return c, float(np.sqrt(max(x[3] + c @ c, 0.0)))


# ----------------------------------------------------------------------------- contacts


@dataclass(frozen=True)
class Contacts:
    """Which strand ends touch other hair, over all meshes (strands numbered mesh by mesh)."""

    end_touch: np.ndarray  # (S, 2) bool: the end touches another strand's surface
    pairs: np.ndarray  # (k, 4) int: (strand, end, touched strand, -) per contact
    where: np.ndarray  # (k,) float: arc position (0..1) along the touched strand of the contact


def find_contacts(quads: list[QuadMesh], strands: list[list[Strand]], diag: float) -> Contacts:
    """Strand ends lying on another strand's surface (any mesh), within a quarter of the end's
    width (at least 1e-4 of the hair's size)."""
    offsets = np.cumsum([0] + [len(s) for s in strands])
    total = int(offsets[-1])
    pts, tris, owner = [], [], []
    base = 0
    for m, (q, ss) in enumerate(zip(quads, strands)):
        t, src = quad_triangles(q.quads)
        sq = strand_of_quad(q.n_quads, ss)[src]
        pts.append(q.points)
        tris.append(t + base)
        owner.append(np.where(sq >= 0, sq + offsets[m], -1))
        base += len(q.points)
    ends = np.zeros((total, 2, 3))
    radius = np.zeros((total, 2))
    for m, ss in enumerate(strands):
        for i, s in enumerate(ss):
            c = s.centerline
            ends[offsets[m] + i] = (c[0], c[-1])
            radius[offsets[m] + i] = 0.25 * np.asarray(s.end_widths, float)
    radius = np.maximum(radius, 1e-4 * diag)
    if total == 0:
        return Contacts(np.zeros((0, 2), bool), np.zeros((0, 4), np.int64), np.zeros(0))
    P = np.concatenate(pts)
    T = np.concatenate(tris)
    owners = np.concatenate(owner)
    pi, ti, _ = contacts(ends.reshape(-1, 3), radius.ravel(), P, T)
    strand, end = pi // 2, pi % 2
    other = owners[ti]
    ok = (other >= 0) & (other != strand)
    strand, end, other, ti = strand[ok], end[ok], other[ok], ti[ok]
    touch = np.zeros((total, 2), dtype=bool)
    touch[strand, end] = True
    # where along the touched strand the contact is (by the touched triangle's centroid)
    where = np.zeros(len(strand))
    flat_lines = [s.centerline for ss in strands for s in ss]
    cen = P[T[ti]].mean(axis=1)
    for o in np.unique(other):  # touched strands, each once
        sel = other == o
        line = flat_lines[o]
        total_len = polyline.length(line)
        if total_len > 0:
            _, pos = polyline.point_segment_distance(cen[sel], line)
            where[sel] = pos / total_len
    pairs = np.stack([strand, end, other, np.zeros_like(other)], axis=1)
    return Contacts(touch, pairs, where)


# ----------------------------------------------------------------------------- cap and roots


def _components(q: QuadMesh) -> np.ndarray:
    """(quads,) int: connected component of each quad (through shared vertices)."""
    n = len(q.points)
    if q.n_quads == 0:
        return np.zeros(0, dtype=np.int64)
    rows = np.repeat(np.arange(q.n_quads), 4)
    inc = sparse.csr_matrix((np.ones(len(rows)), (rows, q.quads.ravel())), shape=(q.n_quads, n))
    _, lab = connected_components(inc @ inc.T, directed=False)
    return lab


def _radially_flat(d: np.ndarray, length: float) -> bool:
    return bool(np.ptp(d) <= 0.25 * max(length, 1e-300))


def _cross2(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """z of the cross product of 2-D vectors (broadcasting)."""
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _footprint_fill(points: np.ndarray, tris: np.ndarray, center: np.ndarray) -> float:
    """How much of its convex footprint a surface covers, seen from ``center`` (0..1).

    The surface's directions from ``center`` are mapped to a plane (azimuthal equidistant, about
    their mean direction); the share of a 32 x 32 grid inside the convex hull of the mapped
    vertices that the mapped triangles cover. A cap over the scalp fills its footprint; two
    locks meeting over the crown (a V or an arch seen from the centre) leave most of it empty.
    """
    from scipy.spatial import ConvexHull, Delaunay, QhullError

    v = points - center
    r = np.linalg.norm(v, axis=1)
    d = v / np.maximum(r[:, None], 1e-300)
    m = _unit(d.mean(axis=0))
    e = _horizontal_basis(m)
    cos = np.clip(d @ m, -1.0, 1.0)
    pol = np.arccos(cos)
    sin = np.maximum(np.sqrt(1.0 - cos * cos), 1e-12)
    p2 = (d @ e.T) * (pol / sin)[:, None]
    try:
        hull = ConvexHull(p2)
    except QhullError:
        return 0.0
    lo, hi = p2.min(axis=0), p2.max(axis=0)
    g = np.stack(np.meshgrid(*(np.linspace(lo[k], hi[k], 32) for k in range(2))), -1)
    g = g.reshape(-1, 2)
    inside = Delaunay(p2[hull.vertices]).find_simplex(g) >= 0
    cells = g[inside]
    if len(cells) == 0:
        return 0.0
    a, b, c = p2[tris[:, 0]], p2[tris[:, 1]], p2[tris[:, 2]]
    covered = np.zeros(len(cells), dtype=bool)
    step = max(1, (1 << 20) // max(len(tris), 1))
    for lo_i in range(0, len(cells), step):  # blocks of grid cells
        q = cells[lo_i : lo_i + step, None, :]
        d1 = _cross2(b - a, q - a)
        d2 = _cross2(c - b, q - b)
        d3 = _cross2(a - c, q - c)
        neg = (d1 < 0) | (d2 < 0) | (d3 < 0)
        pos = (d1 > 0) | (d2 > 0) | (d3 > 0)
        covered[lo_i : lo_i + step] = (~(neg & pos)).any(axis=1)
    return float(covered.mean())


def _bowl(points: np.ndarray, tris: np.ndarray, center: np.ndarray) -> bool:
    """True if a surface (points, triangles into them) lies over the head like a cap: at a
    nearly constant distance from ``center`` and filling the patch of directions it spans."""
    r = np.linalg.norm(points - center, axis=1)
    if len(points) < 6 or np.median(r) <= 0 or np.std(r) > 0.15 * np.median(r):
        return False
    return _footprint_fill(points, tris, center) >= 0.7


def find_caps(
    quads: list[QuadMesh],
    strands: list[list[Strand]],
    contacts_: Contacts,
    head: Head,
) -> list[np.ndarray]:
    """(n_strands,) bool per mesh: strands forming the scalp cap.

    Only strands *growing* from a surface count as its roots: a toucher whose far end lies at
    least a quarter of its length away from the surface (hair leaves the scalp; a lock lying on
    another lock, as in layered hair, does not).
    """
    from scipy.spatial import cKDTree

    offsets = np.cumsum([0] + [len(s) for s in strands])
    flat = [s for ss in strands for s in ss]
    far_end = np.array([(s.centerline[-1], s.centerline[0]) for s in flat]).reshape(-1, 2, 3)
    near_end = far_end[:, ::-1]
    lengths = np.array([s.length for s in flat])
    is_bit = np.array([s.bit for s in flat], dtype=bool)
    gain = head.potential(far_end.reshape(-1, 3)) - head.potential(near_end.reshape(-1, 3))
    gain = gain.reshape(-1, 2)
    pr = contacts_.pairs
    out = []
    for m, (q, ss) in enumerate(zip(quads, strands)):
        cap = np.zeros(len(ss), dtype=bool)
        if not ss or not len(pr):
            out.append(cap)
            continue
        lab = _components(q)
        sq = strand_of_quad(q.n_quads, ss)
        strand_comp = np.full(len(ss), -1)
        strand_comp[sq[sq >= 0]] = lab[sq >= 0]
        mine = (pr[:, 2] >= offsets[m]) & (pr[:, 2] < offsets[m + 1])
        touched = pr[mine, 2] - offsets[m]
        toucher, tend = pr[mine, 0], pr[mine, 1]
        where = contacts_.where[mine]
        toucher_comp = np.full(len(toucher), -2)
        local = (toucher >= offsets[m]) & (toucher < offsets[m + 1])
        toucher_comp[local] = strand_comp[toucher[local] - offsets[m]]

        def growing(sel: np.ndarray, pts: np.ndarray, toucher=toucher, tend=tend) -> np.ndarray:
            """Which contacts in ``sel`` are of hair growing from the surface ``pts``: not a
            bit, its far end off the surface and off the scalp (it gains potential)."""
            sel = sel & ~is_bit[toucher]
            if not sel.any():
                return sel
            t, e = toucher[sel], tend[sel]
            d, _ = cKDTree(pts).query(far_end[t, e])
            out = sel.copy()
            out[sel] = (d >= 0.25 * lengths[t]) & (gain[t, e] >= 0.25 * lengths[t])
            return out

        # component level: a bowl three or more strands of other components grow from
        for comp in np.unique(strand_comp[touched]):
            sel = (strand_comp[touched] == comp) & (toucher_comp != comp)
            if len(np.unique(toucher[sel])) < CAP_MIN_ROOTS:
                continue
            cq = q.quads[lab == comp]
            vid, inv = np.unique(cq, return_inverse=True)
            verts = q.points[vid]
            tris, _ = quad_triangles(inv.reshape(-1, 4))
            grow = growing(sel, verts)
            if len(np.unique(toucher[grow])) >= CAP_MIN_ROOTS and _bowl(verts, tris, head.center):
                cap[strand_comp == comp] = True
        # strand level: three or more roots along at least half of it, radially flat
        for s in np.unique(touched):
            if cap[s] or ss[s].bit:
                continue
            sel = touched == s
            if len(np.unique(toucher[sel])) < CAP_MIN_ROOTS:
                continue
            line = ss[s].centerline
            d = np.linalg.norm(line - head.center, axis=1)
            if not _radially_flat(d, polyline.length(line)):
                continue
            grow = growing(sel, q.points[np.unique(q.quads[ss[s].quads])])
            if len(np.unique(toucher[grow])) >= CAP_MIN_ROOTS and np.ptp(where[grow]) >= 0.5:
                cap[s] = True
        out.append(cap)
    return out


def choose_roots(
    strands: list[list[Strand]],
    contacts_: Contacts,
    caps: list[np.ndarray],
    head: Head,
    min_length: float,
    hints: list[np.ndarray | None] | None = None,
) -> list[list[StrandRoot]]:
    """The root decision of every strand, mesh by mesh (see the module notes).

    ``hints`` (per mesh, optional): a prim's own root hint, used as its head centre.
    """
    offsets = np.cumsum([0] + [len(s) for s in strands])
    cap_flat = np.concatenate(caps) if caps else np.zeros(0, bool)
    touch_cap = np.zeros((int(offsets[-1]), 2), dtype=bool)
    pr = contacts_.pairs
    if len(pr):
        on_cap = cap_flat[pr[:, 2]]
        touch_cap[pr[on_cap, 0], pr[on_cap, 1]] = True
    out: list[list[StrandRoot]] = []
    for m, ss in enumerate(strands):
        local = head
        if hints is not None and hints[m] is not None:
            local = Head(np.asarray(hints[m], float), head.up, "HairRigAPI rootHint")
        decisions = []
        for i, s in enumerate(ss):
            g = offsets[m] + i
            if caps[m][i]:
                decisions.append(StrandRoot(False, method="scalp cap", cap=True))
                continue
            line = s.centerline
            length = polyline.length(line)
            if len(line) < 2 or length <= 0:
                decisions.append(StrandRoot(False, method="head distance"))
                continue
            phi = local.potential(line)
            lead = (phi[-1] - phi[0]) / length  # > 0: the first point is more root-like
            att = contacts_.end_touch[g].astype(float)
            cap_end = touch_cap[g].astype(float)
            score = lead + ATTACH_BONUS * (att[0] - att[1]) + CAP_BONUS * (cap_end[0] - cap_end[1])
            flip = score < 0
            if cap_end.any() and cap_end[0] != cap_end[1]:
                method = "cap contact"
            elif (
                att[0] != att[1]
                and np.sign(lead) != np.sign(att[0] - att[1])
                and (abs(lead) < ATTACH_BONUS)
            ):
                method = "attachment"
            else:
                method = "head distance"
            split = -1
            if len(line) >= 3 and not cap_end.any() and not s.bit:
                k = 1 + int(np.argmin(phi[1:-1]))
                cum = polyline.arc_length(line)
                if (
                    phi[k] < min(phi[0], phi[-1]) - SPLIT_MARGIN * length
                    and cum[k] >= min_length
                    and cum[-1] - cum[k] >= min_length
                ):
                    split = k
                    method = "split at the scalp"
            decisions.append(StrandRoot(bool(flip), split, method))
        out.append(decisions)
    return out


# ----------------------------------------------------------------------------- the whole step


@dataclass(frozen=True)
class RootPlan:
    """The head and, per mesh, every strand's root decision and scalp-cap flag."""

    head: Head
    roots: list[list[StrandRoot]]
    caps: list[np.ndarray]  # (n_strands,) bool per mesh
    contacts: Contacts


def _vertex_areas(q: QuadMesh) -> np.ndarray:
    """(points,) float: a quarter of the area of each quad, given to each of its corners."""
    out = np.zeros(len(q.points))
    if q.n_quads:
        p = q.points[q.quads]
        a = 0.5 * np.linalg.norm(np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1]), axis=1)
        np.add.at(out, q.quads.ravel(), np.repeat(a / 4.0, 4))
    return out


def locate_head(
    quads: list[QuadMesh],
    strands: list[list[Strand]],
    head_center: tuple[float, float, float] | None,
    prim_hints: list[tuple[float, float, float] | None],
    head_joint: tuple[float, float, float] | None = None,
    head_joint_name: str | None = None,
    up: tuple[float, float, float] | None = None,
    solids: list[np.ndarray] | None = None,
) -> Head:
    """The head centre by the hints in order (see the module notes), else estimated
    (``solids``: vertices of closed round pieces, see :func:`estimate_head_center`)."""
    u = None if up is None else _unit(np.asarray(up, dtype=float))
    pts = np.concatenate([q.points for q in quads])
    hints = [h for h in prim_hints if h is not None]
    if head_center is not None:
        return Head(np.asarray(head_center, dtype=float), u, "head-center option")
    if hints:
        return Head(np.mean(np.asarray(hints, float), axis=0), u, "HairRigAPI rootHint")
    if head_joint is not None:
        name = f" {head_joint_name}" if head_joint_name else ""
        return Head(head_below_joint(np.asarray(head_joint, float), pts, u), u, f"head joint{name}")
    ends = np.array(
        [(s.centerline[0], s.centerline[-1]) for ss in strands for s in ss if not s.bit]
    ).reshape(-1, 2, 3)
    w = np.concatenate([_vertex_areas(q) for q in quads])
    if w.sum() <= 0:
        w = None
    return Head(estimate_head_center(ends, pts, u, w, solids=solids), u, "estimated from the hair")


def plan_roots(
    quads: list[QuadMesh],
    strands: list[list[Strand]],
    head: Head,
    diag: float,
    min_length: float,
    prim_hints: list[tuple[float, float, float] | None] | None = None,
) -> RootPlan:
    """Contacts, the scalp cap and every strand's root; an estimated head centre is refined on
    the cap (the centre of the sphere through it) when there is one."""
    found = find_contacts(quads, strands, diag)
    caps = find_caps(quads, strands, found, head)
    if head.method == "estimated from the hair" and any(c.any() for c in caps):
        cap_pts = []
        for q, ss, cap in zip(quads, strands, caps):
            for i in np.flatnonzero(cap):
                if ss[i].quads is not None and len(ss[i].quads):
                    cap_pts.append(q.points[np.unique(q.quads[ss[i].quads])])
        if cap_pts:
            center, radius = fit_sphere(np.concatenate(cap_pts))
            if np.isfinite(center).all() and 0 < radius < diag:
                head = Head(center, head.up, "estimated from the scalp cap")
                caps = find_caps(quads, strands, found, head)
    hints = None
    if prim_hints is not None and any(h is not None for h in prim_hints):
        hints = [None if h is None else np.asarray(h, float) for h in prim_hints]
    roots = choose_roots(strands, found, caps, head, min_length, hints)
    return RootPlan(head, roots, caps, found)
