"""Constrained Delaunay triangulation of a simple polygon, behind one function with two engines.

This is the only module that imports ``triangle``. Engines:

``"triangle"``
    Shewchuk's Triangle through the ``triangle`` package with the ``p`` switch (a planar straight
    line graph: the segments stay, triangles outside them are removed). Triangle is free for
    research and non-commercial use only; its licence restricts commercial distribution.
``"earclip"``
    Written here with numpy only, no licence restriction: ear clipping of the polygon loop, then
    Lawson edge flips of every non-constraint edge until each is locally Delaunay, which for a
    triangulated simple polygon ends at its constrained Delaunay triangulation. It handles one
    simple polygon loop (no holes, no interior points), which is all a node loop needs, in
    O(n^2) Python steps: fine for cross-sections of tens of vertices, not for big meshes.
    ``"scipy"`` is accepted as an alias (the earlier name of the licence-free engine).
``"auto"``
    ``"triangle"`` when the package imports, else ``"earclip"``.

For points in general position both engines give the same triangles (the CDT is unique).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

ENGINES = ("auto", "triangle", "earclip", "scipy")

_triangle: Any = None  # the module, once imported; False when it does not import


def _load_triangle() -> Any:
    """``triangle`` imported on first use (optional at runtime: the licence-free engine needs
    nothing but numpy), or None."""
    global _triangle
    if _triangle is None:
        try:
            import triangle
        except ImportError:  # exercised by the CI run without triangle
            triangle = False
        _triangle = triangle
    return _triangle or None


def has_triangle() -> bool:
    """Whether the ``triangle`` engine is available."""
    return _load_triangle() is not None


def cdt(points2d: np.ndarray, segments: np.ndarray, engine: str = "auto") -> np.ndarray:
    """Constrained Delaunay triangulation of the polygon bounded by ``segments``.

    Parameters
    ----------
    points2d : (n, 2) float
        Distinct polygon vertices.
    segments : (m, 2) int
        Constraint edges into ``points2d``. For ``"earclip"`` they must form one closed simple
        loop; ``"triangle"`` takes any planar straight line graph but must not need Steiner points.
    engine : {"auto", "triangle", "earclip"}

    Returns
    -------
    (t, 3) int64
        Triangles into ``points2d``, counter-clockwise, covering the region the segments bound.

    Raises
    ------
    ValueError
        On bad shapes, an unknown or unavailable engine, a loop that is not simple, or input for
        which Triangle had to add points (crossing segments).
    """
    pts = np.asarray(points2d, dtype=np.float64)
    seg = np.asarray(segments, dtype=np.int64)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points2d must be (n, 2), got {pts.shape}")
    if seg.ndim != 2 or seg.shape[1] != 2:
        raise ValueError(f"segments must be (m, 2), got {seg.shape}")
    if seg.size and (seg.min() < 0 or seg.max() >= len(pts)):
        raise ValueError("segments index outside points2d")
    if not np.isfinite(pts).all():
        raise ValueError("points2d must be finite")
    if engine not in ENGINES:
        raise ValueError(f"unknown cdt engine {engine!r}; expected one of {ENGINES}")
    if engine == "auto":
        engine = "triangle" if has_triangle() else "earclip"
    if engine == "triangle":
        return _cdt_triangle(pts, seg)
    return _cdt_earclip(pts, seg)


def loop_cdt(points2d: np.ndarray, engine: str = "auto") -> np.ndarray:
    """:func:`cdt` of the polygon whose vertices ``points2d`` ``(n, 2)`` are in boundary order
    (segments ``i -> i + 1 mod n``), with the checks that only a built segment list needs left
    out and the rest in plain Python: a node loop has tens of vertices, where numpy's per-call
    cost is most of the time. Same triangles, in the same order, as :func:`cdt`."""
    pts = np.asarray(points2d, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points2d must be (n, 2), got {pts.shape}")
    n = len(pts)
    seg = np.empty((n, 2), dtype=np.int64)
    seg[:, 0] = np.arange(n)
    seg[:, 1] = seg[:, 0] + 1
    if n:
        seg[-1, 1] = 0
    if engine not in ENGINES:
        raise ValueError(f"unknown cdt engine {engine!r}; expected one of {ENGINES}")
    if engine == "auto":
        engine = "triangle" if has_triangle() else "earclip"
    if engine != "triangle" or n > 64:
        return cdt(pts, seg, engine)
    tr = _load_triangle()
    if tr is None:
        raise ValueError("cdt engine 'triangle' needs the 'triangle' package")
    xs: list[float] = pts[:, 0].tolist()
    ys: list[float] = pts[:, 1].tolist()
    if not all(map(math.isfinite, xs + ys)):
        raise ValueError("points2d must be finite")
    if n < 3:
        return np.zeros((0, 3), dtype=np.int64)
    # equal rows by value, as _has_repeats (n = 1 or 2 would join a point to itself)
    if len(set(zip(xs, ys, strict=True))) != n:
        raise ValueError("points2d has repeated points")
    out = tr.triangulate({"vertices": pts, "segments": seg}, "pQ")
    if len(out["vertices"]) != n:
        raise ValueError("triangle added Steiner points: the segments cross or touch")
    rows = np.asarray(out.get("triangles", np.zeros((0, 3))), dtype=np.int64).reshape(-1, 3)
    # counter-clockwise rows, as _ccw: the same products and differences in plain floats
    tl = rows.tolist()
    flip = [
        (xs[b] - xs[a]) * (ys[c] - ys[a]) - (ys[b] - ys[a]) * (xs[c] - xs[a]) < 0 for a, b, c in tl
    ]
    if any(flip):
        tl = [[a, c, b] if f else [a, b, c] for (a, b, c), f in zip(tl, flip, strict=True)]
        return np.array(tl, dtype=np.int64).reshape(-1, 3)
    return rows.copy()


def _cdt_triangle(pts: np.ndarray, seg: np.ndarray) -> np.ndarray:
    tr = _load_triangle()
    if tr is None:
        raise ValueError("cdt engine 'triangle' needs the 'triangle' package")
    if len(seg) < 3:
        return np.zeros((0, 3), dtype=np.int64)
    # Triangle can crash the process (segfault) on repeated points or zero-length segments, as
    # a node loop folded flat by its projection gives: refuse them here.
    if (seg[:, 0] == seg[:, 1]).any():
        raise ValueError("a segment joins a point to itself")
    if _has_repeats(pts):
        raise ValueError("points2d has repeated points")
    # Q: quiet (Triangle writes to stdout otherwise).
    out = tr.triangulate({"vertices": pts, "segments": seg}, "pQ")
    if len(out["vertices"]) != len(pts):
        raise ValueError("triangle added Steiner points: the segments cross or touch")
    tri = np.asarray(out.get("triangles", np.zeros((0, 3))), dtype=np.int64).reshape(-1, 3)
    return _ccw(pts, tri)


def _has_repeats(pts: np.ndarray) -> bool:
    """Whether two rows of finite ``(n, 2)`` points are equal (as ``np.unique(axis=0)`` counts
    them, by value), from one lexicographic sort."""
    s = pts[np.lexsort((pts[:, 1], pts[:, 0]))]
    return bool(((s[1:, 0] == s[:-1, 0]) & (s[1:, 1] == s[:-1, 1])).any())


def _ccw(pts: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """``tri`` with clockwise rows turned counter-clockwise (a copy): the corners from one
    gather, and no row copies when every row already turns the right way (Triangle's do)."""
    q = pts[tri]  # (t, 3, 2)
    ab = q[:, 1] - q[:, 0]
    ac = q[:, 2] - q[:, 0]
    flip = ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0] < 0
    tri = tri.copy()
    if flip.any():
        tri[flip] = tri[flip][:, [0, 2, 1]]
    return tri


def loop_order(segments: np.ndarray) -> np.ndarray:
    """Vertex order of the single closed loop the segments form.

    Parameters
    ----------
    segments : (m, 2) int

    Returns
    -------
    (m,) int64
        Vertices along the loop, ``segments`` direction ignored.

    Raises
    ------
    ValueError
        When the segments are not exactly one closed loop.
    """
    seg = np.asarray(segments, dtype=np.int64)
    m = len(seg)
    if m < 3:
        raise ValueError("a loop needs at least 3 segments")
    verts, inv = np.unique(seg, return_inverse=True)
    inv = inv.reshape(-1, 2)
    if len(verts) != m or (np.bincount(inv.ravel(), minlength=m) != 2).any():
        raise ValueError("segments do not form one closed loop")
    # Two neighbours per vertex; walk from vertex 0.
    nb = np.full((m, 2), -1, dtype=np.int64)
    fill = np.zeros(m, dtype=np.int64)
    for a, b in inv:  # m is a loop length (tens), not a mesh size
        nb[a, fill[a]] = b
        fill[a] += 1
        nb[b, fill[b]] = a
        fill[b] += 1
    order = np.empty(m, dtype=np.int64)
    prev, cur = -1, 0
    for i in range(m):
        order[i] = cur
        nxt = nb[cur, 0] if nb[cur, 0] != prev else nb[cur, 1]
        prev, cur = cur, nxt
    if cur != 0 or len(set(order.tolist())) != m:
        raise ValueError("segments do not form one closed loop")
    return verts[order]


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def _check_simple(P: np.ndarray) -> None:
    """Raise if the closed polygon ``P`` (n, 2) has crossing or touching non-adjacent edges."""
    n = len(P)
    a = P
    b = np.roll(P, -1, axis=0)
    # Vectorised proper-intersection test of all edge pairs; n is small.
    d = b - a
    ia, ib = np.triu_indices(n, k=2)
    keep = ~((ia == 0) & (ib == n - 1))
    ia, ib = ia[keep], ib[keep]

    def orient(o, u, v):
        return (u[:, 0] - o[:, 0]) * (v[:, 1] - o[:, 1]) - (u[:, 1] - o[:, 1]) * (v[:, 0] - o[:, 0])

    d1 = orient(a[ia], b[ia], a[ib])
    d2 = orient(a[ia], b[ia], b[ib])
    d3 = orient(a[ib], b[ib], a[ia])
    d4 = orient(a[ib], b[ib], b[ia])
    scale = float(np.abs(d).max()) ** 2 * 1e-12
    hit = (d1 * d2 <= scale) & (d3 * d4 <= scale)
    # Collinear edges pass the orientation test; they meet only if their boxes do.
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    hit &= (np.maximum(lo[ia], lo[ib]) <= np.minimum(hi[ia], hi[ib])).all(axis=1)
    if hit.any():
        raise ValueError("the polygon loop is not simple")


def _cdt_earclip(pts: np.ndarray, seg: np.ndarray) -> np.ndarray:
    order = loop_order(seg)
    P = pts[order]
    n = len(P)
    if len(np.unique(P, axis=0)) != n:
        raise ValueError("the polygon loop has repeated points")
    x, y = P[:, 0], P[:, 1]
    area2 = float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
    if area2 == 0.0:
        raise ValueError("the polygon loop has no area")
    if area2 < 0:
        order = order[::-1]
        P = P[::-1]
    _check_simple(P)
    tri_local = _ear_clip(P)
    tri_local = _lawson(P, tri_local)
    return order[tri_local]


def _ear_clip(P: np.ndarray) -> np.ndarray:
    """Ear clipping of a counter-clockwise simple polygon (n, 2) -> (n - 2, 3) local indices.

    Each step clips the fattest ear (fewer slivers for the flips to repair; ties to the lowest
    vertex). A vertex's ear status is kept between steps: it changes only when a neighbour is
    clipped (its triangle changes) or when the vertex that blocked it is clipped, so each step
    tests a few triangles instead of every vertex against every other. Plain floats: the loops
    run over a loop's tens of vertices, where numpy's per-call cost would dominate.
    """
    n = len(P)
    scale = float(np.ptp(P, axis=0).max()) ** 2
    eps = scale * 1e-14
    xs: list[float] = P[:, 0].tolist()
    ys: list[float] = P[:, 1].tolist()
    nxt = [*range(1, n), 0]
    prv = [n - 1, *range(n - 1)]
    alive = [True] * n
    cr = [0.0] * n
    # -2: reflex or flat (not an ear while its triangle stays), -1: an ear, else a vertex
    # inside or on its triangle (a touching vertex would make a degenerate diagonal).
    block = [-1] * n

    def evaluate(k: int) -> None:
        i0, i2 = prv[k], nxt[k]
        ax, ay, bx, by, cx, cy = xs[i0], ys[i0], xs[k], ys[k], xs[i2], ys[i2]
        c = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
        cr[k] = c
        if c <= eps:
            block[k] = -2
            return
        j = nxt[i2]
        while j != i0:
            px, py = xs[j], ys[j]
            if (
                (bx - ax) * (py - ay) - (by - ay) * (px - ax) >= -eps
                and (cx - bx) * (py - by) - (cy - by) * (px - bx) >= -eps
                and (ax - cx) * (py - cy) - (ay - cy) * (px - cx) >= -eps
            ):
                block[k] = j
                return
            j = nxt[j]
        block[k] = -1

    for k in range(n):
        evaluate(k)
    tris: list[tuple[int, int, int]] = []
    for m in range(n, 3, -1):
        best, best_cross = -1, -np.inf
        for k in range(n):
            if not alive[k]:
                continue
            b = block[k]
            if b >= 0 and not alive[b]:
                evaluate(k)  # its blocker was clipped; its triangle is the same
                b = block[k]
            if b == -1 and cr[k] > best_cross:
                best, best_cross = k, cr[k]
        if best < 0:
            raise ValueError("ear clipping found no ear: the polygon loop is not simple")
        i0, i2 = prv[best], nxt[best]
        tris.append((i0, best, i2))
        alive[best] = False
        nxt[i0], prv[i2] = i2, i0
        if m > 4:
            evaluate(i0)
            evaluate(i2)
    tris.append(tuple(k for k in range(n) if alive[k]))  # type: ignore[arg-type]
    return np.asarray(tris, dtype=np.int64)


def _in_circle(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> float:
    """> 0 when ``d`` lies inside the circumcircle of the counter-clockwise triangle a, b, c."""
    m = np.array(
        [
            [a[0] - d[0], a[1] - d[1], (a[0] - d[0]) ** 2 + (a[1] - d[1]) ** 2],
            [b[0] - d[0], b[1] - d[1], (b[0] - d[0]) ** 2 + (b[1] - d[1]) ** 2],
            [c[0] - d[0], c[1] - d[1], (c[0] - d[0]) ** 2 + (c[1] - d[1]) ** 2],
        ]
    )
    return float(np.linalg.det(m))


def _lawson(P: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Flip non-constraint edges until every one is locally Delaunay (the CDT of the polygon).

    Each round flips the first edge, in (triangle, corner) order, that is not locally Delaunay
    and has a strictly convex quadrilateral. A flip changes only the edges of its two triangles,
    so the next scan starts at the first of those two triangles and their neighbours on the
    quadrilateral's sides (every edge before it was tested and is unchanged) instead of at 0.
    """
    n = len(P)
    xs: list[float] = P[:, 0].tolist()
    ys: list[float] = P[:, 1].tolist()
    tris: list[list[int]] = tri.tolist()
    scale = float(np.ptp(P, axis=0).max()) ** 4
    tol = scale * 1e-12
    # The in-circle determinant in plain floats is within ~1e-13 scale of LAPACK's; near the
    # tolerance the LAPACK value decides, as it always did.
    near = 0.5 * tol

    def cross(o: int, a: int, b: int) -> float:
        return (xs[a] - xs[o]) * (ys[b] - ys[o]) - (ys[a] - ys[o]) * (xs[b] - xs[o])

    def inside(u: int, v: int, w: int, z: int) -> bool:
        dx, dy = xs[z], ys[z]
        ax, ay, bx, by, cx, cy = (
            xs[u] - dx,
            ys[u] - dy,
            xs[v] - dx,
            ys[v] - dy,
            xs[w] - dx,
            ys[w] - dy,
        )
        a2, b2, c2 = ax * ax + ay * ay, bx * bx + by * by, cx * cx + cy * cy
        det = ax * (by * c2 - b2 * cy) - ay * (bx * c2 - b2 * cx) + a2 * (bx * cy - by * cx)
        if abs(det - tol) <= near:
            det = _in_circle(P[u], P[v], P[w], P[z])
        return det > tol

    # Directed edge u->v (inside a CCW triangle) -> that triangle.
    edge_tri: dict[tuple[int, int], int] = {}
    for ti, (a, b, c) in enumerate(tris):
        edge_tri[(a, b)] = ti
        edge_tri[(b, c)] = ti
        edge_tri[(c, a)] = ti
    start = 0
    guard = 0
    n_pos = 3 * len(tris)
    while guard < 10 * n * n:
        for pos in range(start, n_pos):
            ti, s = divmod(pos, 3)
            t1 = tris[ti]
            u, v = t1[s], t1[(s + 1) % 3]
            if u > v or (u - v) % n in (1, n - 1):
                continue  # the other half, or a polygon side (a constraint)
            tj = edge_tri.get((v, u))
            if tj is None:
                continue
            w = t1[(s + 2) % 3]  # opposite in t1 (u, v, w CCW)
            t2 = tris[tj]
            z = next(k for k in t2 if k != u and k != v)  # opposite in t2
            if not inside(u, v, w, z):
                continue
            # Flip only a strictly convex quad u, z, v, w.
            if cross(z, v, w) <= 0 or cross(w, u, z) <= 0:
                continue
            for a, b in ((u, v), (v, w), (w, u), (v, u), (u, z), (z, v)):
                del edge_tri[(a, b)]
            tris[ti] = [w, u, z]
            tris[tj] = [z, v, w]
            for a, b, t in ((w, u, ti), (u, z, ti), (z, w, ti), (z, v, tj), (v, w, tj), (w, z, tj)):
                edge_tri[(a, b)] = t
            # The quad's sides seen from outside: the neighbours holding them.
            first = min(ti, tj)
            for a, b in ((u, w), (w, v), (v, z), (z, u)):
                tn = edge_tri.get((a, b))
                if tn is not None and tn < first:
                    first = tn
            start = 3 * first
            guard += 1
            break
        else:
            break
    return np.asarray(tris, dtype=np.int64)
