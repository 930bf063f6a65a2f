"""Where the head is, and how root-like a point is (paper §3.2 (4)).

**The head.** Hints come first, in order: the ``--head-center`` option (taken as given), the
``--head-near`` option (a head bone or a guess: the estimate below, searched only within a
quarter of the hair's diagonal of it), the prims' ``HairRigAPI`` root hints (a prim's own hint
is also that prim's head), a head joint of a Skeleton already in the stage (moved up from it
halfway into the hair above: a head joint sits at the top of the neck). Otherwise the centre is
estimated from the hair: hair never passes through the head and grows from its surface, so the
head is the large ball empty of hair, inside the hair's convex hull, on whose surface the
strands' root ends lie; with an up axis the root end of a strand is its upper end, since hair
hangs from the head
(:func:`estimate_head_center`). A bare scalp cap found under the hair later refines an estimate:
the centre of the sphere through it (:func:`~hairrig_usd.stages.locks.refit_on_caps`), a cap
being a bowl other pieces grow from or any bowl over the head whose sphere holds the estimate
and lies well beyond its empty ball (:func:`bowls_over`: a bare cap with two tufts on it).

**Scalp potential** ``phi(p) = |p - c| - beta (p - c) . up``: lower is more root-like, nearer
the head centre ``c`` and higher up (``beta`` 0.75 with an up axis, else 0). Distance settles
hair that leaves the head sideways or upward (twin tails, an ahoge, whose tip is much farther
than its root); height settles hair that hugs the head (bangs over the forehead, locks over a
dome, whose two ends are about as far from the centre). The locks (:mod:`.locks`) root each
piece of hair at its lowest potential, and tell a scalp cap by :func:`is_bowl`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import GeometryError
from ..geometry.proximity import spatial_groups
from ..geometry.topology import components, polygon_edges
from ..geometry.vectors import cross, group_scatter, group_sum, norms
from ..types import HairMesh, QuadMesh
from .strands import Strand

BETA_UP = 0.75  # weight of height against distance in the scalp potential
BOWL_SPREAD = 0.15  # a bowl's distances from the head centre: their spread over their median
# Hairstyles laid out side by side: three groups of hair or more far apart, the largest spanning
# less than this share of the whole (four a step apart: 0.11; the real models 1.00, the
# realistic suite's heads at least 0.68). Two groups may be one character's: its two tails cut
# without the head between them span 0.48 each, smaller tails less.
ONE_HEAD_SHARE = 1.0 / 3.0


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


# ----------------------------------------------------------------------------- the head


def check_one_head(meshes: list[HairMesh], points: np.ndarray, diag: float) -> None:
    """Raise GeometryError when the hair lies in three groups or more far apart, its largest
    spanning less than :data:`ONE_HEAD_SHARE` of the whole: hairstyles laid out side by side,
    characters in a row. One run rigs one character's hair round one head, and every length is
    a share of the hair's size, so such a rig would be one group's, badly, and the others'
    none: say so rather than write it. The pipeline asks only when no head is given: a head
    (an option, a joint, a prim's hint) says the hair is one character's.

    ``meshes``: checked (:func:`~.preprocess.check_mesh`); ``points``: theirs, in order, (n, 3)
    float. Only the corners of faces count (not loose vertices). Groups join corners within a
    cell of 5% of ``diag`` of each other, and the corners of every face (a coarse mesh's long
    edges).
    """
    offsets = np.cumsum([0] + [len(m.points) for m in meshes])
    corner = np.zeros(len(points), dtype=bool)
    for m, o in zip(meshes, offsets):
        counts = np.asarray(m.face_counts, dtype=np.int64)
        corner[np.asarray(m.face_indices)[np.repeat(counts >= 3, counts)] + o] = True
    used = np.flatnonzero(corner)
    if len(used) == 0:
        return
    pts = np.asarray(points, dtype=float)[used]
    n, group = spatial_groups(pts, 0.05 * diag)
    if n < 3:  # one character's hair, or two groups that may be (the usual case: one pass)
        return
    at = np.full(len(points), -1, dtype=np.int64)
    at[used] = np.arange(len(used))
    ea, eb = [], []
    for m, o in zip(meshes, offsets):
        e, face, _ = polygon_edges(m.face_counts, m.face_indices)
        e = e[np.asarray(m.face_counts)[face] >= 3] + o
        ea.append(group[at[e[:, 0]]])
        eb.append(group[at[e[:, 1]]])
    n, label = components(np.concatenate(ea), np.concatenate(eb), n)
    if n < 3:
        return
    group = label[group]
    lo = np.full((n, 3), np.inf)
    hi = np.full((n, 3), -np.inf)
    np.minimum.at(lo, group, pts)
    np.maximum.at(hi, group, pts)
    span = np.linalg.norm(hi - lo, axis=1)
    if span.max() >= ONE_HEAD_SHARE * diag:
        return
    owner = np.searchsorted(offsets, used, side="right") - 1
    first = [meshes[int(owner[np.argmax(group == k)])].name for k in range(min(n, 3))]
    more = f" and {n - 3} more" if n > 3 else ""
    raise GeometryError(
        f"the hair lies in {n} groups far apart (the largest spans {span.max() / diag:.0%} of "
        f"the whole; in {', '.join(first)}{more}): one run rigs one character's hair round "
        "one head, so rig each group on its own (--prim, or a file each), or give the head "
        "(--head-near) if they are one character's",
        prim=meshes[0].name,
    )


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else v


def _wquantile(x: np.ndarray, w: np.ndarray, q: float) -> float:
    order = np.argsort(x)
    cw = np.cumsum(w[order])
    return float(x[order][min(int(np.searchsorted(cw, q * cw[-1])), len(x) - 1)])


def _horizontal_basis(up: np.ndarray) -> np.ndarray:
    a = np.array([1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = _unit(cross(up, a))
    return np.stack([e1, cross(up, e1)])


def estimate_head_center(
    ends: np.ndarray,
    points: np.ndarray,
    up: np.ndarray | None = None,
    weights: np.ndarray | None = None,
    max_points: int = 20000,
    max_strands: int = 400,
    solids: list[np.ndarray] | None = None,
    around: tuple[np.ndarray, float] | None = None,
) -> np.ndarray:
    """Estimate the head centre from the strands' two ends and the hair's points.

    ends (s, 2, 3) float: both ends of every strand; points (n, 3) float. Hair never passes
    through the head and grows from its surface, so the head is a large ball empty of hair with
    the strands' root ends on its surface. For a candidate centre ``c`` let ``R(c)`` be the
    distance to the nearest hair point (the largest empty ball there) and ``gap(c)`` the median
    over strands of how far the strand's nearer end is from that ball's surface; the estimate
    maximises ``R - 2 gap`` over a grid spanning the hair's bounding box, refined twice around
    the best cell. Seen from the centre of the space a curtain of long hair hangs around, the
    nearest ends are far off the ball, so the head wins over it. With ``up`` known, hair hangs
    from the head: a strand's root is its upper end (an ahoge's is not, but the median does not
    mind a few), and the gap is measured there, so a ball low among the tips of hair hanging
    below the head (only tails, a curtain of ribbons) does not pass for it. ``weights`` are
    accepted for callers that have them. ``solids``: vertices ((k, 3) float each) of closed
    pieces of hair (hair balls): the empty space inside one is not the head, so no candidate
    inside their hulls counts. ``around`` (point, radius): search only the cube of that
    half-size round the point (a head bone, a guess), and return the point when nothing
    there scores.
    """
    from scipy.spatial import cKDTree

    del weights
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
    # a flatter tree (sliding-midpoint splits, bigger leaves) builds and answers these far
    # queries sooner; the nearest distance is the same whatever the tree
    tree = cKDTree(points, leafsize=64, balanced_tree=False)
    # the head is inside the hair: candidates outside its convex hull score nothing (flat or
    # degenerate hair, a single card: no hull to test against)
    hull = hull_planes(points)

    inner = [h for h in (hull_planes(v) for v in solids or [] if len(v) >= 4) if h is not None]

    if up is not None:
        u = _unit(np.asarray(up, dtype=float))
        upper = np.argmax(ends @ u, axis=1)
        ends = ends[np.arange(len(ends)), upper][:, None, :]  # (s, 1, 3): the root ends

    def score(c: np.ndarray) -> np.ndarray:
        # only candidates inside the hair's hull and outside every hair ball can score: the
        # others are not looked at (row by row, the same numbers as scoring all)
        ok = _inside(hull, c) if hull is not None else np.ones(len(c), dtype=bool)
        for solid in inner:  # hair balls: few
            ok &= ~_inside(solid, c)
        out = np.full(len(c), -np.inf)
        if ok.any():
            c = c[ok]
            r, _ = tree.query(c)
            d = _nearest_end(c, ends)  # (c, s)
            gap = np.median(np.abs(d - r[:, None]), axis=1)
            out[ok] = r - 2.0 * gap
        return out

    def allowed(c: np.ndarray) -> np.ndarray:
        ok = _inside(hull, c) if hull is not None else np.ones(len(c), dtype=bool)
        for solid in inner:  # hair balls: few
            ok &= ~_inside(solid, c)
        return ok

    def bound_scores(
        c: np.ndarray, sel: np.ndarray, best: list
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """Upper bounds of the scores of candidates ``sel`` (nan: not allowed), exact where
        scored; ``best`` ([score, index]) is updated. A score ``r - 2 gap`` is at most the
        candidate's empty radius ``r``, so candidates are scored in falling ``r`` and the rest
        left at ``r`` once it is below the best score (scores are row by row, so those scored
        are the same numbers). None when a score is not finite (not bounded by ``r``)."""
        ok = allowed(c[sel])
        ub = np.full(len(sel), np.nan)
        idx = sel[ok]
        if len(idx) == 0:
            return ub, ok
        r, _ = tree.query(c[idx])
        got = r.copy()
        order = np.argsort(-r, kind="stable")
        for lo in range(0, len(order), 64):
            part = order[lo : lo + 64]
            if best[1] >= 0 and r[part[0]] < best[0]:
                break
            gap = _row_median(np.abs(_nearest_end(c[idx[part]], ends) - r[part, None]))
            sc = r[part] - 2.0 * gap
            if not np.isfinite(sc).all():
                return None
            got[part] = sc
            top = sc.max()
            if top > best[0] or (top == best[0] and best[1] >= 0):
                i = int(idx[part][sc == top].min())
                if top > best[0] or i < best[1]:
                    best[0], best[1] = float(top), i
        ub[ok] = got
        return ub, ok

    def best_of(c: np.ndarray, steps: int) -> int | None:
        """``np.argmax(score(c))`` (the lowest index of the best), None when no candidate
        scores; ``c`` is a ``steps``-cubed grid in C order. ``r`` and each strand's ``d`` move
        by at most a candidate's displacement, so a score ``r - 2 median|d - r|`` is
        5-Lipschitz: the grid's even points (every other one per axis) are scored first, and
        the rest only where a neighbouring even point's score (or bound) leaves room for one at
        least the best."""
        ijk = np.stack(np.unravel_index(np.arange(len(c)), (steps,) * 3), axis=1)
        even = (ijk % 2 == 0).all(axis=1)
        best = [-np.inf, -1]
        first = bound_scores(c, np.nonzero(even)[0], best)
        if first is None:
            sc = score(c)
            return int(np.argmax(sc)) if np.isfinite(sc).any() else None
        ub = np.full(len(c), np.nan)
        ub[even] = first[0]
        rest = np.nonzero(~even)[0]
        if best[1] >= 0:
            # the least bound over the even corners of each point's cell (none: no bound), the
            # eight corners as one (8, rest) batch
            nb = (ijk[rest] & ~1)[None] + 2 * np.array(list(np.ndindex(2, 2, 2)))[:, None]
            nb_ok = (nb < steps).all(axis=2)
            np.minimum(nb, steps - 1, out=nb)
            flat = (nb[..., 0] * steps + nb[..., 1]) * steps + nb[..., 2]  # C order
            u = ub[flat] + 5.0 * np.linalg.norm(c[rest][None] - c[flat], axis=2)
            u = np.where(nb_ok & ~np.isnan(u), u, np.inf)
            lim = u.min(axis=0)
            margin = 1e-9 * (float(np.abs(c).max()) + float(np.ptp(c, axis=0).max()))
            rest = rest[lim >= best[0] - margin]
        if bound_scores(c, rest, best) is None:
            sc = score(c)
            return int(np.argmax(sc)) if np.isfinite(sc).any() else None
        return best[1] if best[1] >= 0 else None

    size = np.maximum(hi - lo, 1e-12)
    centre, half = 0.5 * (lo + hi), 0.5 * size
    if around is not None:
        centre = np.asarray(around[0], dtype=float)
        half = np.full(3, max(float(around[1]), 1e-12))
    best = centre
    for steps in (16, 7, 7):
        axes = [np.linspace(centre[k] - half[k], centre[k] + half[k], steps) for k in range(3)]
        cand = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        i = best_of(cand, steps)
        if i is None:
            break
        best = cand[i]
        half = half / (steps - 1) * 2.0
        centre = best
    return best


def _row_median(x: np.ndarray) -> np.ndarray:
    """``np.median(x, axis=1)`` of an (m, n) float array (overwritten): for finite values the
    same middle values (the mean of the two for even ``n``) from one partition, without its
    checks."""
    if not np.isfinite(x).all():
        return np.median(x, axis=1)
    n = x.shape[1]
    k = n // 2
    if n % 2:
        x.partition(k, axis=1)
        return x[:, k] / 1.0
    x.partition([k - 1, k], axis=1)
    return (x[:, k - 1] + x[:, k]) / 2.0


def _nearest_end(c: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Distance from each candidate ``c`` ((m, 3) float) to the nearer end of each strand
    (``ends`` (s, e, 3) float): (m, s) float. Coordinate by coordinate, the same sums as
    ``np.linalg.norm(c[:, None, None] - ends[None], axis=3).min(axis=2)`` without its
    (m, s, e, 3) temporaries."""
    out = None
    for k in range(ends.shape[1]):
        dx = c[:, 0, None] - ends[None, :, k, 0]
        dy = c[:, 1, None] - ends[None, :, k, 1]
        dz = c[:, 2, None] - ends[None, :, k, 2]
        dx *= dx
        dy *= dy
        dz *= dz
        dx += dy
        dx += dz
        d = np.sqrt(dx, out=dx)
        out = d if out is None else np.minimum(out, d, out=out)
    return out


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
    """Whether each probe is on the inner side of every facet plane (within ``tol``). The
    product is taken in row blocks into one buffer (each block's rows are the same product's
    rows) rather than as one (probes, facets) temporary, and each row's largest value is
    compared."""
    eq, tol = planes
    p = np.asarray(probes, float).reshape(-1, 3)
    out = np.ones(len(p), dtype=bool)
    if len(eq) == 0:
        return out
    if len(eq) > 64 and len(p) > 64:
        # Most probes outside lie outside one of a few facets spread over the hull: those are
        # settled by them (beyond one facet is beyond the hull), the rest by every facet.
        few = eq[:: len(eq) // 32]
        v = p @ few[:, :3].T
        v += few[:, 3]
        out = v.max(axis=1) <= tol
        todo = np.flatnonzero(out)
        out[todo] = _inside_all(eq, tol, p[todo])
        return out
    return _inside_all(eq, tol, p)


def _inside_all(eq: np.ndarray, tol: float, p: np.ndarray) -> np.ndarray:
    """:func:`_inside` against every facet plane."""
    out = np.ones(len(p), dtype=bool)
    step = 64  # rows per block: a multiple of the product's row blocking, one reused buffer
    buf = np.empty((min(step, len(p)), len(eq)))
    for lo in range(0, len(p), step):
        v = buf[: len(p[lo : lo + step])]
        np.matmul(p[lo : lo + step], eq[:, :3].T, out=v)
        v += eq[:, 3]
        out[lo : lo + step] = v.max(axis=1) <= tol
    return out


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
    from scipy.spatial import ConvexHull, QhullError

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
    n = 32
    lo, hi = p2.min(axis=0), p2.max(axis=0)
    step = np.maximum((hi - lo) / (n - 1), 1e-300)
    axes = np.linspace(lo, hi, n)  # (n, 2): both axes' grid lines, as one linspace per axis
    g = np.empty((n * n, 2))  # cell = iy * n + ix
    g[:, 0] = np.tile(axes[:, 0], n)
    g[:, 1] = np.repeat(axes[:, 1], n)
    # inside the footprint's hull: on the inner side of every edge (its outward unit normals)
    eq = hull.equations
    tol = 1e-12 * float(np.abs(p2).max() or 1.0)
    inside = (g @ eq[:, :2].T + eq[:, 2]).max(axis=1) <= tol
    if not inside.any():
        return 0.0
    # each triangle against the grid cells inside its bounding box only
    corners = p2[tris]
    first = np.minimum(np.maximum(np.ceil((corners.min(axis=1) - lo) / step - 1e-9), 0), n - 1)
    last = np.minimum(np.maximum(np.floor((corners.max(axis=1) - lo) / step + 1e-9), 0), n - 1)
    first, last = first.astype(int), last.astype(int)
    span = np.maximum(last - first + 1, 0)
    count = span[:, 0] * span[:, 1]
    t = np.repeat(np.arange(len(tris)), count)
    k = np.arange(len(t)) - np.repeat(np.cumsum(count) - count, count)
    ix = first[t, 0] + k % np.maximum(span[t, 0], 1)
    iy = first[t, 1] + k // np.maximum(span[t, 0], 1)
    q = g[iy * n + ix]
    a, b, c = corners[t, 0], corners[t, 1], corners[t, 2]
    d1, d2, d3 = _cross2(b - a, q - a), _cross2(c - b, q - b), _cross2(a - c, q - c)
    hit = ~(((d1 < 0) | (d2 < 0) | (d3 < 0)) & ((d1 > 0) | (d2 > 0) | (d3 > 0)))
    covered = np.zeros(len(g), dtype=bool)
    covered[(iy * n + ix)[hit]] = True
    return float(covered[inside].mean())


def is_bowl(points: np.ndarray, tris: np.ndarray, center: np.ndarray) -> bool:
    """True if a surface (points, triangles into them) lies over the head like a cap: at a
    nearly constant distance from ``center`` and filling the patch of directions it spans."""
    if len(points) < 6:
        return False
    r = np.linalg.norm(points - center, axis=1)
    med = np.median(r)
    if med <= 0 or np.std(r) > BOWL_SPREAD * med:
        return False
    return _footprint_fill(points, tris, center) >= 0.7


def empty_radius(hair: np.ndarray, center: np.ndarray) -> float:
    """The radius of the ball about ``center`` empty of ``hair`` ((n, 3) float): its distance
    to the nearest hair point (a few centres: no tree)."""
    d = hair - np.asarray(center, dtype=float)
    return float(np.sqrt(np.min(np.einsum("ij,ij->i", d, d))))


def direction_spread(d: np.ndarray, group: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit directions ``d`` ((m, 3) float) in ``n`` groups (``group`` (m,) int): each group's
    mean direction ((n, 3) unit) and how broad a patch its directions cover ((n,) float, radians):
    the standard deviation across the mean direction the narrower way (the square root of the
    middle eigenvalue of the covariance of the directions less their mean direction). A scalp
    cap covers a broad patch seen from the head's centre; a strip along the scalp does not."""
    cnt = np.maximum(np.bincount(group, minlength=n), 1)
    m = group_sum(d, group, n)
    m /= np.maximum(norms(m), 1e-300)[:, None]
    t = d - np.einsum("ij,ij->i", d, m[group])[:, None] * m[group]
    t -= (group_sum(t, group, n) / cnt[:, None])[group]
    cov = group_scatter(t, group, n) / cnt[:, None, None]
    return m, np.sqrt(np.maximum(np.linalg.eigvalsh(cov)[:, 1], 0.0))  # ascending: the middle


def bowls_over(
    estimate: np.ndarray,
    up: np.ndarray | None,
    points: np.ndarray,
    quads: np.ndarray,
    quad_piece: np.ndarray,
    hair: np.ndarray,
    least: float = 0.2,
) -> list[np.ndarray]:
    """The pieces of a surface that are a bowl over the head round an ``estimate`` of its centre
    (each as its vertex indices), whatever grows from them.

    A scalp cap lies on the skull, so the sphere fitted through it is the head: a piece is one
    when it is a bowl about its own fitted sphere (:func:`is_bowl`), spans a broad patch seen
    from that centre (a spread of at least ``least`` radians both ways: no strip along the
    scalp), lies above the centre with ``up`` known (hair hangs from the head) and holds the
    estimate inside; hair never passes through the head, so the sphere is empty of ``hair``
    ((n, 3) float, all of it) but for the bowl's own spread (:data:`BOWL_SPREAD`; a cape
    round the back fits a wider sphere the head's cap lies inside), and its empty ball is at
    least as large as the estimate's (the head is the large empty ball), while the estimate's
    empty ball falls short of the bowl by more than that spread (an estimate at the bowl's
    centre already stands). A bare cap with little hanging hair leaves the estimate high under
    its crown (the hair's hull ends at the rim, above the centre); its sphere does not.
    ``points`` (p, 3), ``quads`` (q, 4) int into them, ``quad_piece`` (q,) int piece of each
    quad (-1: none).
    """
    from ..geometry.proximity import quad_triangles

    est = np.asarray(estimate, dtype=float)
    hair = np.asarray(hair, dtype=float)
    empty = empty_radius(hair, est)
    keep = quad_piece >= 0
    quads, quad_piece = quads[keep], quad_piece[keep]
    if len(quads) == 0:
        return []
    vp = np.full(len(points), -1, dtype=np.int64)
    vp[quads] = quad_piece[:, None]
    used = np.flatnonzero(vp >= 0)
    lab, n = vp[used], int(quad_piece.max()) + 1
    cnt = np.bincount(lab, minlength=n)
    # every piece's least-squares sphere (fit_sphere) at once: about the piece's mean the
    # normal equations part into 4 S x = 2 sum(p |p|^2) for the centre's offset x (S the sum
    # of p p^T) and r^2 = |x|^2 + mean |p|^2
    mean = group_sum(points[used], lab, n) / np.maximum(cnt, 1)[:, None]
    p = points[used] - mean[lab]
    pp = np.einsum("ij,ij->i", p, p)
    x = 0.5 * np.einsum(
        "pij,pj->pi", np.linalg.pinv(group_scatter(p, lab, n)), group_sum(p * pp[:, None], lab, n)
    )
    center = mean + x
    radius = np.sqrt(np.einsum("ij,ij->i", x, x) + np.bincount(lab, pp, n) / np.maximum(cnt, 1))
    maybe = (cnt >= 6) & (np.linalg.norm(center - est, axis=1) < radius)
    # an estimate whose empty ball reaches a bowl, short of the bowl's own spread, is at its
    # centre already: only a bowl well beyond it says the estimate is off
    maybe &= empty < (1.0 - BOWL_SPREAD) * radius
    if not maybe.any():
        return []
    # each piece's directions from its centre: their mean above the centre, their spread
    # across it broad
    sel = maybe[lab]
    lab, used = lab[sel], used[sel]
    d = points[used] - center[lab]
    d /= np.maximum(norms(d), 1e-300)[:, None]
    m, spread = direction_spread(d, lab, n)
    if up is not None:
        maybe &= m @ _unit(np.asarray(up, dtype=float)) > 0
    maybe &= spread >= least
    out = []
    order = np.argsort(lab, kind="stable")
    start = np.searchsorted(lab[order], np.arange(n))
    for k in np.flatnonzero(maybe):  # broad bowls round the estimate: few
        vid = used[order[start[k] : start[k] + cnt[k]]]
        if empty_radius(hair, center[k]) < max(empty, (1.0 - BOWL_SPREAD) * radius[k]):
            continue  # hair inside the sphere, or a smaller empty ball than the estimate's
        local = np.searchsorted(vid, quad_triangles(quads[quad_piece == k])[0])
        if is_bowl(points[vid], local, center[k]):
            out.append(vid)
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
    head_near: tuple[float, float, float] | None = None,
    near_radius: float = 0.25,
) -> Head:
    """The head centre by the hints in order (see the module notes), else estimated
    (``solids``: vertices of closed round pieces, see :func:`estimate_head_center`).
    ``head_near``: estimated within ``near_radius`` x the hair's diagonal of that point."""
    u = None if up is None else _unit(np.asarray(up, dtype=float))
    pts = np.concatenate([q.points for q in quads])
    hints = [h for h in prim_hints if h is not None]
    if head_center is not None:
        return Head(np.asarray(head_center, dtype=float), u, "head-center option")
    around = None
    if head_near is not None:
        diag = float(np.linalg.norm(np.ptp(pts, axis=0)))
        around = (np.asarray(head_near, dtype=float), near_radius * diag)
    elif hints:
        return Head(np.mean(np.asarray(hints, float), axis=0), u, "HairRigAPI rootHint")
    elif head_joint is not None:
        name = f" {head_joint_name}" if head_joint_name else ""
        return Head(head_below_joint(np.asarray(head_joint, float), pts, u), u, f"head joint{name}")
    ends = np.array(
        [(s.centerline[0], s.centerline[-1]) for ss in strands for s in ss if not s.bit]
    ).reshape(-1, 2, 3)
    c = estimate_head_center(ends, pts, u, solids=solids, around=around)
    how = "estimated from the hair" if around is None else "estimated near the head-near option"
    return Head(c, u, how)
