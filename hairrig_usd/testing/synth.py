"""Synthetic polygon hair with known centre lines, for tests and benchmarks (pure numpy).

Strands grow from a spherical head (Y up, metres): each root sits on the scalp, the strand leaves
the scalp outward, follows a shell around the head down to its equator and then hangs straight
down. Strands never touch each other by construction:

* every strand stays in the meridian half-plane of its root's azimuth, so two strands rooted at
  the same polar angle are kept apart by their azimuth difference;
* a strand rooted nearer the crown lifts further off the scalp (its shell radius is larger at
  every polar angle), so strands from different rows lie on nested shells and never cross.

Each strand knows its true centre line (the polyline through the mesh's own stations, root to
tip), its radius or half-width and the ranges of vertices and faces it owns in the merged mesh,
so rig metrics can be computed exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

KINDS = ("ribbon", "card", "tube", "tube_tip", "flat_bundle", "curly", "cap")

_HEAD_CENTER = (0.0, 1.6, 0.0)
_HEAD_RADIUS = 0.1
_ROOT_SPACING = 0.02  # metres between neighbouring root slots
_ROW_THETAS = (0.35, 0.55, 0.75, 0.95, 1.15, 1.35)  # polar angles (from +Y) of the root rows
_LIFT_PER_ROW = 0.020  # extra shell height per row nearer the crown: keeps rows apart
_LIFT_MIN = 0.010
_LIFT_RATE = 0.08  # radians over which a strand rises off the scalp


@dataclass(frozen=True)
class SynthStrand:
    """One strand of synthetic hair and what is known about it.

    ``centerline`` is ``(s, 3) float``, root first (empty for the scalp cap); ``vertices`` and
    ``faces`` are ``[start, stop)`` ranges in the merged mesh covering every copy the strand owns.
    """

    kind: str
    centerline: np.ndarray
    radius: float  # tube radius, major semi-axis of a flat bundle, half-width of a card
    vertices: tuple[int, int]
    faces: tuple[int, int]
    sides: int = 0  # tube sides, or quads across a card / ribbon
    thickness: float = 0.0  # minor semi-axis (flat bundle), radius for round tubes, 0 for cards
    curl: float = 0.0  # helix amplitude of a curly strand's centre line (0 otherwise)

    @property
    def length(self) -> float:
        """Arc length of the centre line."""
        c = self.centerline
        if c is None or len(c) < 2:
            return 0.0
        return float(np.linalg.norm(np.diff(c, axis=0), axis=1).sum())

    @property
    def n_vertices(self) -> int:
        return self.vertices[1] - self.vertices[0]


@dataclass(frozen=True)
class SynthHair:
    """A merged hair mesh (USD face-vertex layout) and its strands."""

    points: np.ndarray  # (n, 3) float64
    face_counts: np.ndarray  # (m,) int64
    face_indices: np.ndarray  # (sum(face_counts),) int64
    strands: tuple[SynthStrand, ...]
    head_center: np.ndarray  # (3,) float64
    up_axis: str = "Y"
    head_radius: float = _HEAD_RADIUS
    meters_per_unit: float = 1.0
    params: dict = field(default_factory=dict)

    @property
    def n_faces(self) -> int:
        return int(self.face_counts.shape[0])

    @property
    def hair_strands(self) -> tuple[SynthStrand, ...]:
        """The strands with a centre line (everything but the scalp cap)."""
        return tuple(s for s in self.strands if s.kind != "cap")

    def vertex_strand(self) -> np.ndarray:
        """``(n,) int64`` index into ``strands`` of each vertex."""
        out = np.full(len(self.points), -1, dtype=np.int64)
        for i, s in enumerate(self.strands):
            out[s.vertices[0] : s.vertices[1]] = i
        return out

    def face_strand(self) -> np.ndarray:
        """``(m,) int64`` index into ``strands`` of each face."""
        out = np.full(self.n_faces, -1, dtype=np.int64)
        for i, s in enumerate(self.strands):
            out[s.faces[0] : s.faces[1]] = i
        return out

    def faces_of(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Face counts and indices of strand ``i`` alone (indices still into ``points``)."""
        s = self.strands[i]
        offsets = np.concatenate([[0], np.cumsum(self.face_counts)])
        lo, hi = offsets[s.faces[0]], offsets[s.faces[1]]
        return self.face_counts[s.faces[0] : s.faces[1]], self.face_indices[lo:hi]


# ----------------------------------------------------------------------------- geometry helpers


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def _resample(poly: np.ndarray, n: int, length: float) -> np.ndarray:
    """``n`` points evenly spaced by arc length over the first ``length`` of ``poly``."""
    seg = np.linalg.norm(np.diff(poly, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    t = np.linspace(0.0, min(length, s[-1]), n)
    return np.stack([np.interp(t, s, poly[:, k]) for k in range(3)], axis=1)


def _frames(c: np.ndarray, b0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rotation-minimising frames (double reflection) along ``c`` ``(s, 3)``.

    Returns tangents, binormals (starting as ``b0`` made normal to the first tangent) and
    normals ``n = t x b``, each ``(s, 3)``.
    """
    t = np.empty_like(c)
    t[1:-1] = c[2:] - c[:-2]
    t[0] = c[1] - c[0]
    t[-1] = c[-1] - c[-2]
    t = _unit(t)
    b = np.empty_like(c)
    b[0] = _unit(b0 - np.dot(b0, t[0]) * t[0])
    for i in range(len(c) - 1):  # stations of one strand: few, so a loop is fine
        v1 = c[i + 1] - c[i]
        c1 = v1 @ v1
        if c1 < 1e-30:
            b[i + 1] = b[i]
            continue
        bl = b[i] - (2.0 / c1) * (v1 @ b[i]) * v1
        tl = t[i] - (2.0 / c1) * (v1 @ t[i]) * v1
        v2 = t[i + 1] - tl
        c2 = v2 @ v2
        b[i + 1] = bl if c2 < 1e-30 else bl - (2.0 / c2) * (v2 @ bl) * v2
    b = _unit(b - np.sum(b * t, axis=1, keepdims=True) * t)
    return t, b, np.cross(t, b)


def _root_slots() -> np.ndarray:
    """``(k, 2)`` (polar angle, azimuth) of all root slots, rows >= ``_ROOT_SPACING`` apart."""
    slots = []
    for r, th in enumerate(_ROW_THETAS):
        k = int(np.floor(2 * np.pi * _HEAD_RADIUS * np.sin(th) / _ROOT_SPACING))
        phis = (np.arange(k) + 0.5 * (r % 2)) * (2 * np.pi / k)
        slots += [(th, p) for p in phis]
    return np.array(slots)


def _dir(theta: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Unit direction from polar angle (from +Y) and azimuth (about Y)."""
    theta, phi = np.broadcast_arrays(theta, phi)
    st = np.sin(theta)
    return np.stack([st * np.cos(phi), np.cos(theta), st * np.sin(phi)], axis=-1)


def _base_curve(theta0: float, phi: float, length: float) -> np.ndarray:
    """Dense centre line of a strand rooted at (theta0, phi): shell to the equator, then down."""
    row = int(np.argmin(np.abs(np.asarray(_ROW_THETAS) - theta0)))
    lift = _LIFT_MIN + _LIFT_PER_ROW * (len(_ROW_THETAS) - 1 - row)
    th = np.linspace(theta0, np.pi / 2, 400)
    r = _HEAD_RADIUS + lift * (1.0 - np.exp(-(th - theta0) / _LIFT_RATE))
    shell = np.asarray(_HEAD_CENTER) + r[:, None] * _dir(th, np.full_like(th, phi))
    drop = np.linspace(0.0, length, 400)[1:]
    hang = shell[-1] + drop[:, None] * np.array([0.0, -1.0, 0.0])
    return np.concatenate([shell, hang])


# ----------------------------------------------------------------------------- strand builders


def _grid_quads(rows: int, cols: int, closed: bool, offset: int) -> np.ndarray:
    """Quads over a ``rows x cols`` vertex grid (row = station); ``closed`` wraps the columns."""
    i = np.arange(rows - 1)[:, None]
    ncol = cols if closed else cols - 1
    j = np.arange(ncol)[None, :]
    j1 = (j + 1) % cols
    a = i * cols + j
    b = i * cols + j1
    c = (i + 1) * cols + j1
    d = (i + 1) * cols + j
    return np.stack([a, b, c, d], axis=-1).reshape(-1, 4) + offset


def _sheet(c, b, n, half_width, across, rng):
    """Card / ribbon: ``across`` quads wide, width along the binormal; normals face outward."""
    u = np.linspace(-1.0, 1.0, across + 1)
    pts = c[:, None, :] + (half_width * u)[None, :, None] * b[:, None, :]
    quads = _grid_quads(len(c), across + 1, closed=False, offset=0)
    # grid order (a, b, c, d) runs across then along: normal = across x along = -n; flip to +n
    return pts.reshape(-1, 3), quads[:, ::-1].copy(), across


def _tube(c, b, n, ra, rb, sides, tip, rng):
    """Open (elliptical) tube with semi-axes ``ra`` along b and ``rb`` along n; outward normals."""
    ang = np.arange(sides) * (2 * np.pi / sides) + rng.uniform(0, 2 * np.pi)
    ring = (
        ra * np.cos(ang)[None, :, None] * b[:, None, :]
        + rb * np.sin(ang)[None, :, None] * (n[:, None, :])
    )
    rows = len(c) - 1 if tip else len(c)
    pts = (c[:rows, None, :] + ring[:rows]).reshape(-1, 3)
    quads = _grid_quads(rows, sides, closed=True, offset=0)
    faces = quads
    if tip:
        apex = rows * sides
        pts = np.concatenate([pts, c[-1:]])
        j = np.arange(sides)
        last = (rows - 1) * sides
        tris = np.stack([last + j, last + (j + 1) % sides, np.full(sides, apex), -np.ones_like(j)])
        faces = np.concatenate([quads, tris.T])
    return pts, faces


def _cap(theta_max: float, n_lat: int, n_lon: int) -> tuple[np.ndarray, list]:
    """Spherical cap of the scalp from the crown to ``theta_max``: a pole fan, then quads."""
    th = np.linspace(0.0, theta_max, n_lat + 1)[1:]
    ph = np.arange(n_lon) * (2 * np.pi / n_lon)
    grid = _dir(th[:, None], ph[None, :]).reshape(-1, 3)
    pts = np.concatenate([[[0.0, 1.0, 0.0]], grid]) * _HEAD_RADIUS + np.asarray(_HEAD_CENTER)
    j = np.arange(n_lon)
    fan = np.stack([np.zeros(n_lon, dtype=np.int64), 1 + (j + 1) % n_lon, 1 + j, -1 - 0 * j], 1)
    quads = _grid_quads(n_lat, n_lon, closed=True, offset=1)
    # outward normals: the grid runs around then down, (a, b, c, d) gives inward: reverse
    return pts, np.concatenate([fan, quads[:, ::-1]])


# Faces of one piece are an (f, 4) int array; a triangle's fourth entry is -1.


def _split_seam(pts: np.ndarray, faces: np.ndarray, seam_faces: np.ndarray, seam_verts):
    """Give ``seam_faces`` their own copies of ``seam_verts`` (a UV seam in an export)."""
    remap = np.arange(len(pts) + 1)  # the extra slot maps the -1 padding to itself
    remap[-1] = -1
    remap[seam_verts] = len(pts) + np.arange(len(seam_verts))
    faces = faces.copy()
    faces[seam_faces] = remap[faces[seam_faces]]
    return np.concatenate([pts, pts[seam_verts]]), faces


def _triangulate(faces: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Split each quad along a random diagonal, in place of the quad (order kept)."""
    quad = faces[:, 3] >= 0
    flip = rng.random(len(faces)) < 0.5
    a, b, c, d = faces.T
    pad = -np.ones_like(a)
    t1 = np.where(flip[:, None], np.stack([b, c, d, pad], 1), np.stack([a, b, c, pad], 1))
    t2 = np.where(flip[:, None], np.stack([b, d, a, pad], 1), np.stack([a, c, d, pad], 1))
    both = np.stack([t1, t2], 1)  # (f, 2, 4)
    keep = np.stack([np.ones_like(quad), quad], 1)
    both[~quad, 0] = faces[~quad]
    return both[keep]


def _reverse(faces: np.ndarray) -> np.ndarray:
    """The same faces wound the other way."""
    out = faces[:, ::-1].copy()
    tri = faces[:, 3] < 0
    out[tri] = faces[tri][:, [2, 1, 0, 3]]
    return out


# ----------------------------------------------------------------------------- public API


def make_hair(
    kinds: tuple[str, ...] | list[str] = ("ribbon", "card", "tube"),
    n_strands: int = 12,
    seed: int = 0,
    *,
    triangulate: bool = False,
    split_seams: bool = False,
    double_sided: bool = False,
    scalp_cap: bool = False,
    segments: int = 10,
    length: tuple[float, float] = (0.16, 0.32),
    tube_radius: tuple[float, float] = (0.004, 0.006),
    card_half_width: tuple[float, float] = (0.005, 0.007),
    sides: tuple[int, int] = (4, 12),
    card_quads: tuple[int, int] = (2, 5),
    flat_ratio: tuple[float, float] = (3.0, 5.0),
    curl_radius: float = 0.004,
    curl_pitch: float = 0.03,
    double_offset: float = 0.0,
    up_axis: str = "Y",
    meters_per_unit: float = 1.0,
) -> SynthHair:
    """Build seeded synthetic hair: ``n_strands`` strands of ``kinds`` (cycled) around a head.

    Parameters
    ----------
    kinds : strand kinds, cycled over the strands: "ribbon" (one quad wide), "card" (several
        quads wide), "tube" (round, open, 4-12 sides), "tube_tip" (round, ending in a fan into
        one vertex), "flat_bundle" (elliptical tube, cross section 3:1 and flatter), "curly"
        (round tube around a helical centre line). "cap" in ``kinds`` sets ``scalp_cap``.
    n_strands : number of strands (at most the number of root slots, about 130).
    seed : everything random follows from it.
    triangulate : split every quad along a random diagonal.
    split_seams : duplicate the vertices along one seam per strand (along a tube, across a card).
    double_sided : repeat every face reversed on its own vertex copies (offset ``double_offset``
        along the face normal, default 0 = coincident).
    scalp_cap : add a spherical-cap mesh of the scalp the strands grow from (strand kind "cap").
    segments : stations along each strand minus one (curly strands get at least 8 per turn).
    up_axis : "Y" (as built) or "Z" (rotated +90 degrees about X, head centre (0, 0, 1.6)).
    meters_per_unit : points are divided by it (0.01 gives centimetres).
    """
    kinds = tuple(kinds)
    if "cap" in kinds:
        scalp_cap = True
        kinds = tuple(k for k in kinds if k != "cap")
    bad = [k for k in kinds if k not in KINDS]
    if bad or not kinds:
        raise ValueError(f"unknown strand kinds {bad}; choose from {KINDS}")
    if segments < 2:
        raise ValueError("segments must be >= 2")
    slots = _root_slots()
    if n_strands > len(slots):
        raise ValueError(f"n_strands={n_strands} exceeds the {len(slots)} root slots")
    rng = np.random.default_rng(seed)
    chosen = _pick_slots(slots, n_strands, rng)
    room = _clearance(chosen)

    pieces: list[tuple] = []
    for i, slot in enumerate(chosen):
        kind = kinds[i % len(kinds)]
        srng = np.random.default_rng([seed, i])  # per strand: independent of segments
        pieces.append(
            _make_strand(
                kind,
                slot,
                srng,
                segments=segments,
                length=length,
                tube_radius=tube_radius,
                card_half_width=card_half_width,
                sides=sides,
                card_quads=card_quads,
                flat_ratio=flat_ratio,
                curl_radius=curl_radius,
                curl_pitch=curl_pitch,
                split_seams=split_seams,
                room=float(room[i]),
            )
        )
    if scalp_cap:
        theta_max = float(np.max(chosen[:, 0])) + 0.15 if len(chosen) else 1.5
        n_lat = max(4, segments // 2)
        pts, faces = _cap(theta_max, n_lat, 4 * n_lat)
        if split_seams:  # a seam along the meridian phi = 0: the last column of quads
            n_lon = 4 * n_lat
            col0 = 1 + np.arange(n_lat) * n_lon
            seam_faces = np.concatenate(
                [[n_lon - 1], n_lon + np.arange(n_lat - 1) * n_lon + n_lon - 1]
            )
            pts, faces = _split_seam(pts, faces, seam_faces, col0)
        pieces.append(("cap", np.zeros((0, 3)), faces, _HEAD_RADIUS, 0, 0.0, 0.0, pts))

    all_pts, counts, indices, strands = [], [], [], []
    nv = nf = 0
    for j, (kind, center, faces, radius, nside, thick, curl, pts) in enumerate(pieces):
        if triangulate:
            faces = _triangulate(faces, np.random.default_rng([seed, 10_000 + j]))
        if double_sided:
            back = pts
            if double_offset:
                normals = _face_normals(pts, faces)
                vn = np.zeros_like(pts)
                for k in range(4):
                    ok = faces[:, k] >= 0
                    np.add.at(vn, faces[ok, k], normals[ok])
                back = pts - double_offset * _unit(vn)
            rev = _reverse(faces)
            faces = np.concatenate([faces, np.where(rev >= 0, rev + len(pts), -1)])
            pts = np.concatenate([pts, back])
        strands.append(
            SynthStrand(
                kind=kind,
                centerline=center,
                radius=float(radius),
                vertices=(nv, nv + len(pts)),
                faces=(nf, nf + len(faces)),
                sides=int(nside),
                thickness=float(thick),
                curl=float(curl),
            )
        )
        all_pts.append(pts)
        counts.append((faces >= 0).sum(axis=1).astype(np.int64))
        indices.append(faces[faces >= 0].astype(np.int64) + nv)
        nv += len(pts)
        nf += len(faces)

    points = np.concatenate(all_pts)
    head = np.asarray(_HEAD_CENTER, dtype=np.float64)
    if up_axis == "Z":
        rot = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # row vectors
        points = points @ rot
        head = head @ rot
        strands = [_rotated(s, rot) for s in strands]
    elif up_axis != "Y":
        raise ValueError("up_axis must be 'Y' or 'Z'")
    if meters_per_unit != 1.0:
        k = 1.0 / meters_per_unit
        points = points * k
        head = head * k
        strands = [_scaled(s, k) for s in strands]
    return SynthHair(
        points=points,
        face_counts=np.concatenate(counts),
        face_indices=np.concatenate(indices),
        strands=tuple(strands),
        head_center=head,
        up_axis=up_axis,
        head_radius=_HEAD_RADIUS / meters_per_unit,
        meters_per_unit=meters_per_unit,
        params=dict(
            kinds=kinds,
            n_strands=n_strands,
            seed=seed,
            triangulate=triangulate,
            split_seams=split_seams,
            double_sided=double_sided,
            scalp_cap=scalp_cap,
            segments=segments,
        ),
    )


def scaled_hair(target_faces: int, seed: int = 0, **kw) -> SynthHair:
    """Hair of about ``target_faces`` faces (for the speed benchmark), by choosing ``segments``.

    ``n_strands`` defaults to 96 mixed strands (ribbons, cards, tubes, tipped tubes, flat
    bundles); other keywords go to :func:`make_hair`.
    """
    kw.setdefault("kinds", ("ribbon", "card", "tube", "tube_tip", "flat_bundle"))
    kw.setdefault("n_strands", 96)
    kw.pop("segments", None)
    probe = make_hair(seed=seed, segments=20, **kw)
    per_segment = probe.n_faces / 20.0
    segments = max(2, int(round(target_faces / per_segment)))
    return make_hair(seed=seed, segments=segments, **kw)


# ----------------------------------------------------------------------------- internals


def _pick_slots(slots: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Farthest-point choice of ``n`` root slots (spread over the scalp), seeded."""
    if n == 0:
        return np.zeros((0, 2))
    p = _dir(slots[:, 0], slots[:, 1])
    first = int(rng.integers(len(slots)))
    chosen = [first]
    d = np.linalg.norm(p - p[first], axis=1)
    for _ in range(n - 1):
        # jitter breaks ties between equally far slots differently per seed
        k = int(np.argmax(d + rng.uniform(0, 1e-3, len(d))))
        chosen.append(k)
        d = np.minimum(d, np.linalg.norm(p - p[k], axis=1))
    return slots[np.array(chosen)]


def _clearance(chosen: np.ndarray) -> np.ndarray:
    """Half the root distance to the nearest strand of the same row, less a 2.5 mm margin.

    Strands of one row share a shell and are kept apart only by their azimuth, narrowest at the
    root; strands of different rows lie on nested shells. So a strand's half-extent across its
    meridian plane must stay below this.
    """
    p = _HEAD_RADIUS * _dir(chosen[:, 0], chosen[:, 1])
    d = np.linalg.norm(p[:, None] - p[None], axis=-1)
    same = np.isclose(chosen[:, 0][:, None], chosen[:, 0][None]) & ~np.eye(len(p), dtype=bool)
    d = np.where(same, d, np.inf)
    return np.minimum(d.min(axis=1, initial=np.inf) / 2 - 0.0025, 0.05)


def _make_strand(
    kind,
    slot,
    rng,
    *,
    segments,
    length,
    tube_radius,
    card_half_width,
    sides,
    card_quads,
    flat_ratio,
    curl_radius,
    curl_pitch,
    split_seams,
    room,
):
    theta0, phi = float(slot[0]), float(slot[1])
    curl = 0.0
    ln = float(rng.uniform(*length))
    base = _base_curve(theta0, phi, ln + 0.3)
    # a crown strand rises off the scalp first: make it long enough to end below its root
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(base, axis=0), axis=1))])
    below = np.nonzero(base[:, 1] < base[0, 1] - 0.03)[0]
    ln = max(ln, float(arc[below[0]]) if len(below) else ln)
    e_phi = np.array([-np.sin(phi), 0.0, np.cos(phi)])
    nseg = segments
    if kind == "curly":
        turns = ln / curl_pitch
        nseg = max(segments, int(np.ceil(8 * turns)))
        c0 = _resample(base, 4 * nseg + 1, ln)
        _, b, n = _frames(c0, e_phi)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(c0, axis=0), axis=1))])
        # amplitude ramps in over the first centimetre so the root stays on the scalp
        r_curl = min(curl_radius, 0.6 * room)
        amp = r_curl * np.clip(s / 0.01, 0.0, 1.0)
        w = 2 * np.pi * s / curl_pitch
        curl = r_curl
        helix = c0 + amp[:, None] * (np.cos(w)[:, None] * b + np.sin(w)[:, None] * n)
        center = _resample(helix, nseg + 1, np.inf)
    else:
        center = _resample(base, nseg + 1, ln)
    _, b, n = _frames(center, e_phi)
    if np.dot(n[0], center[0] - np.asarray(_HEAD_CENTER)) < 0:  # keep n pointing away from head
        b = -b
        n = -n
    thick = 0.0
    if kind in ("ribbon", "card"):
        hw = float(rng.uniform(*card_half_width))
        across = 1 if kind == "ribbon" else int(rng.integers(card_quads[0], card_quads[1] + 1))
        if kind == "card":
            hw *= 1.0 + 0.25 * (across - 1)  # wider cards for more quads, still apart
        hw = min(hw, room)
        pts, faces, nside = _sheet(center, b, n, hw, across, rng)
        radius = hw
        if split_seams:  # a UV seam across the middle station
            cols = across + 1
            mid = len(center) // 2
            seam_verts = mid * cols + np.arange(cols)
            seam_faces = np.arange(mid * across, len(faces))
            pts, faces = _split_seam(pts, faces, seam_faces, seam_verts)
    else:
        r = min(float(rng.uniform(*tube_radius)), room / 1.4)
        nside = int(rng.integers(sides[0], sides[1] + 1))
        ra = rb = r
        if kind == "flat_bundle":
            ratio = float(rng.uniform(*flat_ratio))
            ra, rb = r * 1.4, r * 1.4 / ratio
        elif kind == "curly":
            ra = rb = min(r * 0.6, 0.4 * room)
            nside = min(nside, 8)
        tip = kind == "tube_tip"
        pts, faces = _tube(center, b, n, ra, rb, nside, tip, rng)
        radius, thick = ra, rb
        if split_seams:  # a seam along the tube: the last column of quads gets copies of column 0
            rows = len(center) - 1 if tip else len(center)
            seam_verts = np.arange(rows) * nside
            seam_faces = np.arange(rows - 1) * nside + (nside - 1)
            if tip:
                seam_faces = np.concatenate([seam_faces, [(rows - 1) * nside + nside - 1]])
            pts, faces = _split_seam(pts, faces, seam_faces, seam_verts)
    return kind, center, faces, radius, nside, thick, curl, pts


def _face_normals(pts: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``(f, 3)`` unit normals (Newell's diagonal cross product; triangles repeat a corner)."""
    f = np.where(faces >= 0, faces, faces[:, [2]])
    p = pts[f]
    return _unit(
        np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1])
        + np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    )


def _rotated(s: SynthStrand, rot: np.ndarray) -> SynthStrand:
    return replace(s, centerline=s.centerline @ rot)


def _scaled(s: SynthStrand, k: float) -> SynthStrand:
    return replace(
        s,
        centerline=s.centerline * k,
        radius=s.radius * k,
        thickness=s.thickness * k,
        curl=s.curl * k,
    )
