"""Realistic synthetic hair heads with per-lock truth, for judging the rigger (pure numpy, seeded).

Where :mod:`hairrig_usd.testing.synth` builds clean strands (quad strips and closed tubes, one
strand per piece), this module builds hair the way character exports come: locks that are open
surfaces (a tube with an open seam, a folded card, a shell open toward the head), several cards
layered into one lock, twin tails and the band joining them over the head as one connected
surface, a lock that branches into fingers, bangs and side locks hanging from the scalp cap in the
same mesh, an ahoge growing up, wide capes of hair, and curtains of cards side by side whose
shared edges a weld fuses (each card its own UV island). Every asset then takes the damage a real
export does: rows of varying vertex counts zipped into irregular triangles, random edge flips and
fan splits, vertices split at UV seams, duplicate (double-sided) shells, slight noise.

What is known about every lock (:class:`Lock`): its kind, its truth chains (centre lines root to
tip, one per finger; a wide cape gets a few evenly spaced ones; none for the rigid scalp cap or
the twin tails' band), its radius or half-width, the vertex and face ranges it owns in the merged
mesh, and whether it should get a chain at all.

Conventions of the canonical frame every head is built in: Y up, metres, head centre
``(0, 1.6, 0)``, head radius 0.1, the face toward +Z. A *space* then places the head as an asset
comes: VRM-like (Y up, metres), Z up in centimetres, MMD units (~8 cm), a bare hair part at the
origin, with a small random tilt and any yaw. Truth is transformed with the points.

UVs: each lock lays out as its own island (a layered lock: one island per card), packed in a grid
over the unit square, with the growth direction along v (root at the island's top or bottom,
chosen per head) and u across, as artists lay out hair cards. ``Defects.uv`` can drop them
(``"none"``) or make them useless (``"planar"``: a front projection; ``"constant"``: all zero).
Vertices are split where UVs are discontinuous (island borders, the wrap seam of a closed
ring) whatever ``uv`` says, since the split happened in the exporting tool.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..stages.strands import sheet_chain_count
from ..types import HairMesh
from .synth import _frames, _unit, make_hair

HEAD_CENTER = np.array([0.0, 1.6, 0.0])
HEAD_RADIUS = 0.1
CAP_OFFSET = 0.006  # the scalp cap floats this far above the head sphere

# lock kinds a rigger puts chains on, then the rigid ones
SHAPE_KINDS = ("open_tube", "folded_sheet", "shell", "layered", "fingers", "tapered")
CLEAN_KINDS = ("ribbon", "card", "tube", "tube_tip", "flat_bundle", "curly")
RIGGED_KINDS = (
    *SHAPE_KINDS,
    "twin_tail",
    "bang",
    "side_lock",
    "ahoge",
    "cape",
    "fused_card",
    *CLEAN_KINDS,
)
RIGID_KINDS = ("cap", "tail_patch")
LOCK_KINDS = RIGGED_KINDS + RIGID_KINDS

# what make_head builds: one style per lock kind family, tails-only cuts, mixtures
STYLES = (
    *SHAPE_KINDS,
    "cap_bangs",
    "twin_tails",
    "ahoge",
    "cape",
    "tails_only",
    "clean",
    "twintail_girl",
    "bob",
    "long_hair",
    "fused_cards",
)

# name: (up axis, metres per unit, head centre in that space's units, yaw of the face)
SPACES = {
    "vrm": ("Y", 1.0, (0.0, 1.45, 0.0), 0.0),  # VRM / glTF: Y up, metres, faces +Z
    "zup_cm": ("Z", 0.01, (0.0, 0.0, 152.0), 0.0),  # DCC export: Z up, centimetres, faces -Y
    "mmd": ("Y", 0.08, (0.0, 18.0, 0.0), np.pi),  # MMD: Y up, ~8 cm units, faces -Z
    "part": ("Y", 1.0, (0.0, 0.0, 0.0), 0.0),  # a bare hair part modelled at the origin
}


# ----------------------------------------------------------------------------- results


@dataclass(frozen=True)
class Lock:
    """One lock of a :class:`RealisticHair` and what is known about it.

    ``chains`` are truth centre lines ``(s, 3) float``, root first: one for a plain lock, one per
    finger (all from the lock's root), a few evenly spaced ones on a cape, none for a rigid piece
    (``rigged`` False: the scalp cap, the band joining twin tails). ``vertices`` and ``faces``
    are ``[start, stop)`` ranges in the merged mesh (every copy the lock owns: seam splits,
    duplicate shells). ``radius``: tube radius or half-width (of one band, on a cape).
    """

    name: str
    kind: str
    chains: tuple[np.ndarray, ...]
    radius: float
    vertices: tuple[int, int]
    faces: tuple[int, int]
    rigged: bool
    prim: int  # index into RealisticHair.prims
    islands: tuple[int, ...] = ()

    @property
    def length(self) -> float:
        """Arc length of the longest truth chain (0 for a rigid piece)."""
        return max((_arc(c)[-1] for c in self.chains if len(c) > 1), default=0.0)


@dataclass(frozen=True)
class Prim:
    """One mesh prim of the head: its name and ``[start, stop)`` vertex and face ranges."""

    name: str
    vertices: tuple[int, int]
    faces: tuple[int, int]


@dataclass(frozen=True)
class RealisticHair:
    """A generated head: triangles (USD face-vertex layout), per-corner UVs, locks, prims.

    ``st`` is ``(3 m, 2) float`` per face corner (faceVarying), or None when the asset has no
    UVs. ``head_inside`` is False for a tails-only cut (the head is not inside the hair).
    ``up`` is the world up vector of the space (gravity along ``-up``).
    """

    name: str
    points: np.ndarray  # (n, 3) float64
    face_counts: np.ndarray  # (m,) int64, all 3
    face_indices: np.ndarray  # (3 m,) int64
    st: np.ndarray | None  # (3 m, 2) float64
    locks: tuple[Lock, ...]
    prims: tuple[Prim, ...]
    head_center: np.ndarray  # (3,)
    head_radius: float
    up: np.ndarray  # (3,)
    up_axis: str = "Y"
    meters_per_unit: float = 1.0
    head_inside: bool = True
    face_island: np.ndarray | None = None  # (m,) int64 UV island of each face (truth)
    params: dict = field(default_factory=dict)

    @property
    def n_faces(self) -> int:
        return int(self.face_counts.shape[0])

    @property
    def diag(self) -> float:
        """Bounding-box diagonal of the hair."""
        return float(np.linalg.norm(np.ptp(self.points, axis=0)))

    @property
    def rigged_locks(self) -> tuple[Lock, ...]:
        return tuple(lk for lk in self.locks if lk.rigged)

    def vertex_lock(self) -> np.ndarray:
        """``(n,) int64`` index into ``locks`` of each vertex."""
        out = np.full(len(self.points), -1, np.int64)
        for i, lk in enumerate(self.locks):
            out[lk.vertices[0] : lk.vertices[1]] = i
        return out

    def face_lock(self) -> np.ndarray:
        """``(m,) int64`` index into ``locks`` of each face."""
        out = np.full(self.n_faces, -1, np.int64)
        for i, lk in enumerate(self.locks):
            out[lk.faces[0] : lk.faces[1]] = i
        return out

    def triangles(self) -> np.ndarray:
        """``(m, 3) int64`` face corners."""
        return self.face_indices.reshape(-1, 3)

    def meshes(self, root: str = "/Hair") -> list[HairMesh]:
        """One :class:`~hairrig_usd.types.HairMesh` per prim (its own points, indices
        renumbered), named ``<root>/<prim>``, as the stage writer lays them out."""
        out = []
        for p in self.prims:
            (v0, v1), (f0, f1) = p.vertices, p.faces
            out.append(
                HairMesh(
                    name=f"{root}/{p.name}",
                    points=self.points[v0:v1],
                    face_counts=self.face_counts[f0:f1],
                    face_indices=self.face_indices[3 * f0 : 3 * f1] - v0,
                    uv=None if self.st is None else self.st[3 * f0 : 3 * f1],
                )
            )
        return out


@dataclass(frozen=True)
class Defects:
    """The damage an export does, applied per asset.

    fragment : 0 keeps rows of equal counts split into regular triangle pairs; 1 gives rows of
        varying counts, jittered, with random edge flips and fan splits (irregular triangles).
    split_seams : split vertices where UVs are discontinuous (island borders, ring seams).
    double_sided : share of locks given a duplicate, reversed shell on its own vertices.
    shell_offset : that shell's distance from the first, as a fraction of the lock's radius.
    noise : vertex jitter, as a fraction of the local edge length.
    uv : "islands" (per-lock islands, growth along v), "none", "planar", "constant".
    density : vertices per unit length, relative (2 doubles the rows and the columns); below 1
        the scalp cap's hairline coarsens with it (and holds fewer bangs).
    """

    fragment: float = 0.6
    split_seams: bool = True
    double_sided: float = 0.0
    shell_offset: float = 0.0
    noise: float = 0.05
    uv: str = "islands"
    density: float = 1.0


CLEAN = Defects(fragment=0.0, split_seams=False, noise=0.0)
# EXPORT is calibrated on the real models (../shared/data/real) as the rigger's preprocessing
# and belts see them: 0.87-0.88 of the triangles pair into quads and 0.69-0.76 of the belts are
# one or two faces (real: 0.90-1.00 / 0.46-0.66 on the larger MMD / VRM meshes, 0.70-0.74 /
# 0.75-0.81 on the low-poly PMCA parts). HEAVY is harsher than any of them (half the locks
# doubled, 0.4-0.6 paired): a stress case. LOW_POLY is an EXPORT of a game or parts-kit head:
# 90-500 triangles, median edge 0.05-0.11 of the hair's diagonal (the PMCA parts and Godette:
# 180-260 triangles, 0.08-0.095), locks of 10-70 triangles.
EXPORT = Defects(fragment=0.6)
LOW_POLY = Defects(fragment=0.6, density=0.3)
HEAVY = Defects(fragment=1.0, double_sided=0.5, noise=0.1, density=1.4)


# ----------------------------------------------------------------------------- small helpers


def _arc(p: np.ndarray) -> np.ndarray:
    """``(s,)`` cumulative arc length of a polyline."""
    if len(p) < 2:
        return np.zeros(len(p))
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])


def _at(p: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points at arc lengths ``s`` along polyline ``p`` (clamped to its ends)."""
    a = _arc(p)
    s = np.clip(np.asarray(s, float), 0.0, a[-1])
    return np.stack([np.interp(s, a, p[:, k]) for k in range(3)], axis=-1)


def _sph(theta, phi, r) -> np.ndarray:
    """Points at polar angle ``theta`` (from +Y), azimuth ``phi`` (0 = +Z, the face), radius r."""
    theta, phi, r = np.broadcast_arrays(
        np.asarray(theta, float), np.asarray(phi, float), np.asarray(r, float)
    )
    st = np.sin(theta)
    d = np.stack([st * np.sin(phi), np.cos(theta), st * np.cos(phi)], axis=-1)
    return HEAD_CENTER + r[..., None] * d


def _side(phi: float) -> np.ndarray:
    """Horizontal unit vector along increasing azimuth (tangent to the head, across a lock)."""
    return np.array([np.cos(phi), 0.0, -np.sin(phi)])


def _jittered(k: int, rng: np.random.Generator, amount: float, closed: bool = False) -> np.ndarray:
    """``k`` increasing params over [0, 1] ([0, 1) for a ring), interior ones jittered."""
    if k == 1:
        return np.array([0.5])
    if closed:
        u = np.arange(k) / k
        u[1:] += rng.uniform(-amount, amount, k - 1) / k
        return u
    u = np.linspace(0.0, 1.0, k)
    u[1:-1] += rng.uniform(-amount, amount, k - 2) / (k - 1)
    return u


def _stations(length: float, edge: float, rng, fragment: float, dense_root: bool = True):
    """Arc-length stations 0..length for rows: spacing ~1-2.5 edges, varying along the lock."""
    out = [0.0]
    phase = rng.uniform(0, 2 * np.pi)
    base = edge * rng.uniform(1.2, 2.0)
    while out[-1] < length:
        t = out[-1] / length
        vary = 1.0 + 0.45 * fragment * np.sin(2 * np.pi * 1.3 * t + phase)
        step = base * vary * (0.7 + 0.6 * t if dense_root else 1.0)
        step *= 1.0 + fragment * rng.uniform(-0.25, 0.25)
        out.append(out[-1] + max(step, 0.25 * edge))
    s = np.array(out)
    s = s * (length / s[-1])
    if len(s) < 4:
        s = np.linspace(0.0, length, 4)
    return s


def _count(width: float, edge: float, rng, fragment: float, minimum: int, prev=None) -> int:
    """Vertices across a row of ``width``; a modeller's rows keep their count along a lock unless
    the width changes a lot, so ``prev`` is kept while within one, more often when clean."""
    k = max(minimum, int(round(width / edge * (1.0 + fragment * rng.uniform(-0.2, 0.25)))) + 1)
    if prev is not None and abs(k - prev) <= 1 + int(0.15 * prev) and rng.random() > fragment**2:
        return prev
    return k


def _rotation(axis, angle: float) -> np.ndarray:
    """``(3, 3)`` column-vector rotation."""
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)


# ----------------------------------------------------------------------------- the mesh builder


@dataclass
class _Row:
    """One row of vertices across a lock: ids, merge keys (u across, increasing), island uvs."""

    ids: np.ndarray  # (k,) int
    key: np.ndarray  # (k,) float in [0, 1]
    uv: np.ndarray  # (k, 2) float, island coordinates
    closed: bool = False

    def extended(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A ring repeats its first vertex at key 1 (its uv one period on: the wrap seam)."""
        if not self.closed or len(self.ids) < 2:
            return self.ids, self.key, self.uv
        uv0 = self.uv[:1].copy()
        uv0[0, 0] += 1.0
        return np.r_[self.ids, self.ids[:1]], np.r_[self.key, 1.0], np.r_[self.uv, uv0]


def _zip(ka: np.ndarray, kb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Triangles between two rows by merging their keys: ``(t, 3)`` row side (0/1), index.

    Winding: (a_i, a_i+1, b_j) and (a_i, b_j+1, b_j), normal along key x row direction.
    """
    na, nb = len(ka), len(kb)
    if na == 1 and nb == 1:
        return np.zeros((0, 3), int), np.zeros((0, 3), int)
    if na == 1:
        j = np.arange(nb - 1)
        return np.tile([0, 1, 1], (nb - 1, 1)), np.stack([0 * j, j + 1, j], 1)
    if nb == 1:
        i = np.arange(na - 1)
        return np.tile([0, 0, 1], (na - 1, 1)), np.stack([i, i + 1, 0 * i], 1)
    keys = np.r_[ka[1:], kb[1:]]
    tag = np.r_[np.zeros(na - 1, int), np.ones(nb - 1, int)]
    order = np.lexsort((tag, keys))
    tag = tag[order]
    i = np.r_[0, np.cumsum(tag == 0)[:-1]]
    j = np.r_[0, np.cumsum(tag == 1)[:-1]]
    a_ev = tag == 0
    side = np.where(a_ev[:, None], [0, 0, 1], [0, 1, 1])
    idx = np.where(a_ev[:, None], np.stack([i, i + 1, j], 1), np.stack([i, j + 1, j], 1))
    return side, idx


class _Asset:
    """Vertices and triangles of one asset (a prim of the export), before the export's damage."""

    def __init__(self, name: str):
        self.name = name
        self.pos: list[np.ndarray] = []
        self.n = 0
        self.tris: list[np.ndarray] = []
        self.cuv: list[np.ndarray] = []
        self.flock: list[np.ndarray] = []
        self.fisl: list[np.ndarray] = []
        self.edge: dict[int, float] = {}  # lock -> typical edge length (for noise)

    def add(self, p: np.ndarray) -> np.ndarray:
        p = np.atleast_2d(np.asarray(p, float))
        ids = self.n + np.arange(len(p))
        self.pos.append(p)
        self.n += len(p)
        return ids

    def zip(self, a: _Row, b: _Row, lock: int, island: int) -> None:
        ia, ka, ua = a.extended()
        ib, kb, ub = b.extended()
        side, idx = _zip(ka, kb)
        if not len(side):
            return
        ids = np.where(
            side == 0, ia[np.minimum(idx, len(ia) - 1)], ib[np.minimum(idx, len(ib) - 1)]
        )
        uv = np.where(
            (side == 0)[..., None],
            ua[np.minimum(idx, len(ua) - 1)],
            ub[np.minimum(idx, len(ub) - 1)],
        )
        self.tris.append(ids)
        self.cuv.append(uv)
        self.flock.append(np.full(len(ids), lock))
        self.fisl.append(np.full(len(ids), island))

    def faces(self, tris: np.ndarray, uv: np.ndarray, lock: int, island: int) -> None:
        self.tris.append(np.asarray(tris, int))
        self.cuv.append(np.asarray(uv, float))
        self.flock.append(np.full(len(tris), lock))
        self.fisl.append(np.full(len(tris), island))

    def arrays(self):
        return (
            np.concatenate(self.pos) if self.pos else np.zeros((0, 3)),
            np.concatenate(self.tris) if self.tris else np.zeros((0, 3), int),
            np.concatenate(self.cuv) if self.cuv else np.zeros((0, 3, 2)),
            np.concatenate(self.flock) if self.flock else np.zeros(0, int),
            np.concatenate(self.fisl) if self.fisl else np.zeros(0, int),
        )


@dataclass
class _LockSpec:
    """A lock while its head is being built (asset-local; ranges come at the export)."""

    name: str
    kind: str
    chains: list[np.ndarray]
    radius: float
    rigged: bool
    asset: int
    islands: list[int] = field(default_factory=list)


class _Head:
    """Collects assets, locks and islands while a head is built."""

    def __init__(self, rng: np.random.Generator, defects: Defects):
        self.rng = rng
        self.d = defects
        self.assets: list[_Asset] = []
        self.locks: list[_LockSpec] = []
        self.n_islands = 0

    def asset(self, name: str) -> int:
        self.assets.append(_Asset(name))
        return len(self.assets) - 1

    def lock(self, name, kind, asset, rigged=True, radius=0.0) -> int:
        self.locks.append(_LockSpec(name, kind, [], radius, rigged, asset))
        return len(self.locks) - 1

    def island(self, lock: int) -> int:
        self.locks[lock].islands.append(self.n_islands)
        self.n_islands += 1
        return self.n_islands - 1

    def edge(self, base: float) -> float:
        """An edge length for one lock: the head's density, varied per lock."""
        return base / self.d.density * (1.0 + 0.5 * self.d.fragment * self.rng.uniform(-0.4, 0.6))


# ----------------------------------------------------------------------------- centre paths


def _hang_path(
    theta0: float,
    phi: float,
    length: float,
    lift0: float,
    lift1: float,
    rng: np.random.Generator,
    *,
    sway: float = 0.0,
    flare: float = 0.0,
    curl: float = 0.0,
) -> np.ndarray:
    """Dense centre path (300 points, length ``length``) from the scalp at (theta0, phi).

    Round the head at a lift growing from ``lift0`` to ``lift1`` down to its equator, then
    down along -Y, flaring outward (``flare`` x length at the tip), swaying sideways
    (amplitude ``sway``) and curling the tip toward the head (``curl``).
    """
    th_end = max(theta0, np.pi / 2)
    th = np.linspace(theta0, th_end, 160)
    lift = lift0 + (lift1 - lift0) * (1.0 - np.exp(-(th - theta0) / 0.15))
    shell = _sph(th, phi, HEAD_RADIUS + lift)
    drop = np.linspace(0.0, length + 0.05, 240)[1:]
    out = np.array([np.sin(phi), 0.0, np.cos(phi)])
    hang = shell[-1] + drop[:, None] * np.array([0.0, -1.0, 0.0])
    hang += (flare * drop**2 / (length + 0.05))[:, None] * out
    path = np.concatenate([shell, hang])
    a = _arc(path)
    t = np.clip(a / length, 0.0, 1.0)
    if sway:
        w = rng.uniform(0.6, 1.4)
        ph = rng.uniform(0, 2 * np.pi)
        path = path + (sway * np.sin(np.pi * w * t + ph) * t)[:, None] * _side(phi)
    if curl:
        path = path - (curl * t**3)[:, None] * out
    return _at(path, np.linspace(0.0, min(length, _arc(path)[-1]), 300))


def _frames_out(c: np.ndarray, b0: np.ndarray, outward_at: int = 0):
    """Rotation-minimising frames (tangent, across, normal) with the normal pointing away from
    the head at station ``outward_at``."""
    t, b, n = _frames(c, b0)
    if np.dot(n[outward_at], c[outward_at] - HEAD_CENTER) < 0:
        b, n = -b, -n
    return t, b, n


# ----------------------------------------------------------------------------- cross-sections


def _shape(kind: str, u: np.ndarray, p: dict) -> np.ndarray:
    """``(k, 2)`` unit cross-section (across, outward) at params ``u`` in [0, 1].

    card: a slightly bulged strip; fold: a V with its ridge outward; open_tube: a circle with a
    gap toward the head; shell: an arc around the outside; ring: a closed circle.
    """
    if kind == "card":
        x = 2 * u - 1
        return np.stack([x, p.get("bulge", 0.1) * (1 - x**2)], 1)
    if kind == "fold":
        x = 2 * u - 1
        d = p.get("depth", 0.6)
        return np.stack([x * np.sqrt(1 - 0.3 * d), d * (1 - np.abs(x)) - 0.5 * d], 1)
    if kind == "open_tube":
        g = p.get("gap", 1.0)
        a = g / 2 + u * (2 * np.pi - g)
        return np.stack([np.sin(a), -np.cos(a) * p.get("flat", 1.0)], 1)
    if kind == "shell":
        arc = p.get("arc", np.pi)
        a = (u - 0.5) * arc
        return np.stack([np.sin(a), np.cos(a) * p.get("flat", 1.0)], 1)
    if kind == "ring":
        a = 2 * np.pi * u
        return np.stack([np.sin(a), np.cos(a) * p.get("flat", 1.0)], 1)
    raise ValueError(kind)


def _centroid(section: np.ndarray, closed: bool) -> np.ndarray:
    """Centre of a cross-section polyline ``(k, 3)``: the area centroid of the polygon it bounds
    (an open one closed by its chord), or the length-weighted centroid when it encloses ~nothing.
    """
    if len(section) == 1:
        return section[0]
    m = section.mean(axis=0)
    p0 = section - m
    p1 = np.roll(p0, -1, axis=0)
    cr = 0.5 * np.cross(p0, p1)
    tot = cr.sum(axis=0)
    ext = float(np.ptp(section, axis=0).max())
    if ext < 1e-12:  # a tip collapsed to one point
        return m
    area = float(np.linalg.norm(tot))
    if area > 0.08 * ext**2:
        nrm = tot / area
        a = cr @ nrm
        return m + ((p0 + p1) / 3.0 * a[:, None]).sum(axis=0) / a.sum()
    q = np.r_[section, section[:1]] if closed else section
    mid = 0.5 * (q[1:] + q[:-1])
    ln = np.linalg.norm(np.diff(q, axis=0), axis=1)
    return (mid * ln[:, None]).sum(axis=0) / max(ln.sum(), 1e-30)


# ----------------------------------------------------------------------------- lock builders


def _sweep(
    H: _Head,
    a: int,
    lock: int,
    island: int,
    c: np.ndarray,
    b: np.ndarray,
    n: np.ndarray,
    shape: str,
    sp: dict,
    half,
    edge: float,
    *,
    point_tip: bool,
    thick: float = 1.0,
    s_range: tuple[float, float] | None = None,
    morph=None,
) -> tuple[list[_Row], np.ndarray, np.ndarray]:
    """Rows of a cross-section swept along ``c`` with frames ``(b, n)``; emitted into asset ``a``.

    ``half(t)``: half-width at arc fraction t; ``thick`` scales the outward axis; ``morph(t)``
    (optional) returns (shape, params) blends for the twin tails' band. Returns the rows, the
    stations' arc lengths and their truth centres ``(s, 3)``.
    """
    rng = H.rng
    fr = H.d.fragment
    arc = _arc(c)
    L = arc[-1]
    lo, hi = s_range if s_range else (0.0, L)
    st = lo + _stations(hi - lo, edge, rng, fr)
    closed = shape == "ring"
    dense = np.linspace(0.0, 1.0, 65)[:-1] if closed else np.linspace(0.0, 1.0, 65)
    rows, centres = [], []
    bi = np.stack([np.interp(st, arc, b[:, k]) for k in range(3)], 1)
    ni = np.stack([np.interp(st, arc, n[:, k]) for k in range(3)], 1)
    ci = _at(c, st)
    regular = None
    for r, s in enumerate(st):
        t = s / L
        h = float(half(t))
        bb, nn = _unit(bi[r]), _unit(ni[r] - np.dot(ni[r], _unit(bi[r])) * _unit(bi[r]))

        def sec(u, t=t, h=h, bb=bb, nn=nn, cc=ci[r]):
            xy = _shape(shape, u, sp) if morph is None else morph(t, u)
            return cc + h * xy[:, :1] * bb + h * thick * xy[:, 1:] * nn

        last = r == len(st) - 1
        if last and point_tip:
            rows.append(_Row(H.assets[a].add(ci[r]), np.array([0.5]), np.array([[0.5, t]])))
            centres.append(ci[r])
            continue
        perim = float(np.linalg.norm(np.diff(sec(dense), axis=0), axis=1).sum())
        k = _count(perim, edge, rng, fr, 3 if closed else 2, regular)
        regular = k
        u = _jittered(k, rng, 0.35 * fr, closed)
        p = sec(u)
        ids = H.assets[a].add(p)
        rows.append(_Row(ids, u, np.stack([u, np.full(k, t)], 1), closed))
        centres.append(_centroid(sec(dense), closed))
    for r0, r1 in zip(rows[:-1], rows[1:]):
        H.assets[a].zip(r0, r1, lock, island)
    H.assets[a].edge[lock] = edge
    return rows, st, np.asarray(centres)


def _place(theta0, phi, length, rng, lift, *, sway=0.01, flare=0.1, curl=0.0):
    c = _hang_path(theta0, phi, length, lift, lift + 0.006, rng, sway=sway, flare=flare, curl=curl)
    _t, b, n = _frames_out(c, _side(phi))
    return c, b, n


def _taper(kind: str, rng):
    """Half-width profile over arc fraction t: 'point' goes to zero, 'blunt' narrows a little."""
    if kind == "point":
        p = rng.uniform(1.5, 3.0)
        return lambda t: (
            np.maximum(1.0 - np.asarray(t) ** p, 0.0) ** 0.6
            * (0.85 + 0.15 * np.exp(-np.asarray(t) / 0.1))
        )
    k = rng.uniform(0.2, 0.5)
    return lambda t: 1.0 - k * np.asarray(t) ** 1.5


def _simple_lock(H: _Head, a: int, kind: str, theta0, phi, room, name) -> None:
    """open_tube / folded_sheet / shell / tapered / layered: one lock hanging from (theta0, phi)."""
    rng = H.rng
    L = rng.uniform(0.18, 0.36)
    point = kind == "tapered" or rng.random() < 0.5
    tap = _taper("point" if point else "blunt", rng)
    edge = H.edge(0.007)
    if kind == "layered":
        _layered_lock(H, a, theta0, phi, room, L, name)
        return
    if kind == "open_tube":
        r = min(rng.uniform(0.010, 0.016), room)
        shape, sp, thick = (
            "open_tube",
            dict(gap=rng.uniform(0.6, 1.6), flat=rng.uniform(0.6, 1.0)),
            1.0,
        )
        lift = CAP_OFFSET + 0.004 + r
    elif kind == "folded_sheet":
        r = min(rng.uniform(0.012, 0.02), room)
        shape, sp, thick = "fold", dict(depth=rng.uniform(0.4, 1.0)), 1.0
        lift = CAP_OFFSET + 0.004 + 0.6 * r
    elif kind == "shell":
        r = min(rng.uniform(0.011, 0.018), room)
        shape, sp, thick = "shell", dict(arc=rng.uniform(0.8, 1.25) * np.pi, flat=0.8), 1.0
        lift = CAP_OFFSET + 0.003
    else:  # tapered: a folded or bulged card to a point, curling in at the tip
        r = min(rng.uniform(0.010, 0.018), room)
        if rng.random() < 0.5:
            shape, sp, thick = "fold", dict(depth=rng.uniform(0.3, 0.7)), 1.0
        else:
            shape, sp, thick = "card", dict(bulge=0.2), 1.0
        lift = CAP_OFFSET + 0.004 + 0.5 * r
    curl = rng.uniform(0.0, 0.03) if kind == "tapered" else 0.0
    c, b, n = _place(theta0, phi, L, rng, lift, curl=curl)
    lk = H.lock(name, kind, a, radius=r)
    isl = H.island(lk)
    _rows, _st, centres = _sweep(
        H, a, lk, isl, c, b, n, shape, sp, lambda t: r * tap(t), edge, point_tip=point, thick=thick
    )
    H.locks[lk].chains.append(centres)
    H.locks[lk].radius = r


def _layered_lock(H: _Head, a: int, theta0, phi, room, L, name) -> None:
    """Two to four bulged cards stacked with small gaps and shifts: one lock, one chain."""
    rng = H.rng
    k = int(rng.integers(2, 5))
    hw = min(rng.uniform(0.012, 0.02), room / 1.25)
    lk = H.lock(name, "layered", a, radius=hw)
    gap = rng.uniform(0.002, 0.005)
    base = _hang_path(theta0, phi, L, CAP_OFFSET + 0.004, CAP_OFFSET + 0.01, rng, sway=0.008)
    _, b0, n0 = _frames_out(base, _side(phi))
    lines, lens = [], []
    for j in range(k):
        lj = L * rng.uniform(0.75, 1.0) if j else L
        shift = rng.uniform(-0.25, 0.25) * hw
        off = j * gap
        cj = base + shift * b0 + off * n0
        cj = _at(cj, np.linspace(0, lj, 300))
        _, bj, nj = _frames_out(cj, b0[0])
        tap = _taper("point" if rng.random() < 0.5 else "blunt", rng)
        isl = H.island(lk)
        hwj = hw * rng.uniform(0.8, 1.0)
        _, _st, centres = _sweep(
            H,
            a,
            lk,
            isl,
            cj,
            bj,
            nj,
            "card",
            dict(bulge=0.12),
            lambda t, h=hwj, tp=tap: h * tp(t),
            H.edge(0.007),
            point_tip=False,
        )
        lines.append(centres)
        lens.append(lj)
    # truth: at each arc length, the mean of the layers still present there
    s = np.linspace(0.0, L, 40)
    pts = []
    for sv in s:
        here = [_at(ln, sv) for ln, lj in zip(lines, lens) if lj >= sv - 1e-9]
        pts.append(np.mean(here, axis=0))
    H.locks[lk].chains.append(np.asarray(pts))
    H.locks[lk].radius = hw + 0.25 * hw


def _columns(theta0, phis, length, lift0, lift1, rng, sway=0.0, flare=0.05):
    """``(C, 300, 3)`` hang paths of neighbouring columns (same sway: one surface)."""
    seed = int(rng.integers(1 << 30))
    return np.stack(
        [
            _hang_path(
                th, ph, length, lift0, lift1, np.random.default_rng(seed), sway=sway, flare=flare
            )
            for th, ph in zip(np.broadcast_to(theta0, np.shape(phis)), phis)
        ]
    )


def _surface(cols: np.ndarray, uc: np.ndarray, length: float):
    """Evaluate a column sheet: ``f(u (k,), s) -> (k, 3)`` by linear interpolation."""
    S = cols.shape[1]

    def f(u, s):
        x = np.clip(s / length, 0.0, 1.0) * (S - 1)
        i = min(int(x), S - 2)
        w = x - i
        row = cols[:, i] * (1 - w) + cols[:, i + 1] * w  # (C, 3)
        return np.stack([np.interp(u, uc, row[:, k]) for k in range(3)], 1)

    return f


def _band_centre(f, lo: float, hi: float, s: float) -> tuple[np.ndarray, float]:
    """Length-weighted centroid and half-width of the sheet between params lo and hi at s."""
    p = f(np.linspace(lo, hi, 17), s)
    return _centroid(p, False), 0.5 * float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def _sheet_rows(
    H: _Head,
    a: int,
    lock: int,
    island: int,
    f,
    length: float,
    edge: float,
    band,
    *,
    point_tip: bool,
    first: _Row | None = None,
    s_range: tuple[float, float] = (0.0, 1.0),
    uv_of=None,
    last_keys: np.ndarray | None = None,
):
    """Rows of a column sheet between params ``band(t) -> (lo, hi)``; emitted into asset ``a``.

    ``first``: the first row's vertices already exist (a bang hanging from the cap's rim).
    ``uv_of(u, t)``: island uvs (default ``(u_local, t)``). ``last_keys``: params the last row
    must have (where fingers split off). Returns rows, stations, centres.
    """
    rng = H.rng
    fr = H.d.fragment
    s0, s1 = s_range[0] * length, s_range[1] * length
    st = s0 + _stations(s1 - s0, edge, rng, fr)
    rows, centres = [], []
    regular = None
    for r, s in enumerate(st):
        t = s / length
        lo, hi = band(t)
        cen, _ = _band_centre(f, lo, hi, s)
        centres.append(cen)
        if r == 0 and first is not None:
            rows.append(first)
            continue
        if r == len(st) - 1 and point_tip:
            p = f(np.array([0.5 * (lo + hi)]), s)
            uv = uv_of(np.array([0.5]), t) if uv_of else np.array([[0.5, t]])
            rows.append(_Row(H.assets[a].add(p), np.array([0.5]), uv))
            continue
        width = 2 * _band_centre(f, lo, hi, s)[1]
        k = _count(width, edge, rng, fr, 2, regular)
        regular = k
        u = _jittered(k, rng, 0.35 * fr)
        if last_keys is not None and r == len(st) - 1:
            u = np.unique(np.r_[u, last_keys])
            k = len(u)
        p = f(lo + u * (hi - lo), s)
        uv = uv_of(u, t) if uv_of else np.stack([u, np.full(k, t)], 1)
        rows.append(_Row(H.assets[a].add(p), u, uv))
    for r0, r1 in zip(rows[:-1], rows[1:]):
        H.assets[a].zip(r0, r1, lock, island)
    H.assets[a].edge[lock] = edge
    return rows, st, np.asarray(centres)


def _fingers_lock(H: _Head, a: int, theta0, phi, room, name) -> None:
    """A bulged card that splits into 2-4 fingers toward the tip, each tapering to a point.

    Truth: one chain per finger from the lock's root; above the split the chains run from the
    lock's middle to their own finger's band.
    """
    rng = H.rng
    L = rng.uniform(0.2, 0.36)
    k = int(rng.integers(2, 5))
    hw = min(rng.uniform(0.016, 0.026), room / 1.3)
    r_head = HEAD_RADIUS + CAP_OFFSET + 0.005
    dphi = 2 * hw / (r_head * np.sin(theta0))
    uc = np.linspace(-0.6, 1.6, 23)
    cols = _columns(
        theta0, phi + (uc - 0.5) * dphi, L, CAP_OFFSET + 0.005, CAP_OFFSET + 0.01, rng, sway=0.006
    )
    f = _surface(cols, uc, L)
    split = rng.uniform(0.35, 0.6)
    spread = rng.uniform(0.15, 0.5)
    edge = H.edge(0.006)
    lk = H.lock(name, "fingers", a, radius=hw)
    isl = H.island(lk)
    # the split row keeps the band borders exactly, so neighbouring fingers share one vertex
    borders = np.linspace(0.0, 1.0, k + 1)
    rows, st, _ = _sheet_rows(
        H,
        a,
        lk,
        isl,
        f,
        L,
        edge,
        lambda t: (0.0, 1.0),
        point_tip=False,
        s_range=(0.0, split),
        last_keys=borders,
    )
    srow = rows[-1]
    keys = srow.key
    s_split = st[-1]
    for j in range(k):
        sel = (keys >= borders[j] - 1e-12) & (keys <= borders[j + 1] + 1e-12)
        sub = _Row(
            srow.ids[sel],
            (keys[sel] - borders[j]) * k,
            srow.uv[sel],
        )
        cj = (j + 0.5) / k
        tip = rng.uniform(0.8, 1.0) if j else 1.0
        tapj = _taper("point", rng)

        def band(t, cj=cj, tapj=tapj):
            g = np.clip((t - split) / (1 - split), 0.0, 1.0)
            centre = cj + spread * (cj - 0.5) * g**1.2
            w = 0.5 / k * float(tapj(g))
            return centre - w, centre + w

        def uv_of(u, t, j=j):
            return np.stack([(j + u) / k, np.full(len(u), t)], 1)

        _frows, _fst, fcent = _sheet_rows(
            H,
            a,
            lk,
            isl,
            f,
            L,
            edge * rng.uniform(0.8, 1.1),
            band,
            point_tip=True,
            first=sub,
            s_range=(s_split / L, split + tip * (1 - split)),
            uv_of=uv_of,
        )
        # truth above the split: from the lock's middle, blending to this finger's band
        s_up = np.linspace(0.0, s_split, 16)
        up = []
        for sv in s_up:
            g = np.clip(sv / s_split, 0.0, 1.0) ** 2
            lo, hi = (1 - g) * 0.0 + g * borders[j], (1 - g) * 1.0 + g * borders[j + 1]
            up.append(_band_centre(f, lo, hi, sv)[0])
        H.locks[lk].chains.append(np.r_[np.asarray(up)[:-1], fcent])
    H.locks[lk].radius = hw


def _cap(H: _Head, a: int, rim, n_rim: int) -> tuple[int, _Row]:
    """The scalp cap from the crown to ``rim(phi)``: a pole, then rings; returns its rim row.

    Columns of the last rings are the rim's ``n_rim`` azimuths starting at the back (the UV
    seam is at the back); the earlier rings have fewer, varying counts.
    """
    rng = H.rng
    fr = H.d.fragment
    lk = H.lock("cap", "cap", a, rigged=False, radius=HEAD_RADIUS)
    isl = H.island(lk)
    r = HEAD_RADIUS + CAP_OFFSET
    edge = 2 * np.pi * r / n_rim * 0.9
    n_lat = max(4, int(round(1.7 * r / edge)))
    ts = np.linspace(0.0, 1.0, n_lat + 1)
    ts[1:-1] += fr * rng.uniform(-0.2, 0.2, n_lat - 1) / n_lat
    pole = H.assets[a].add(_sph(0.0, 0.0, r))
    rows = [_Row(pole, np.array([0.5]), np.array([[0.5, 0.0]]))]
    for i, t in enumerate(ts[1:], 1):
        if i >= n_lat - 1 or fr == 0.0:
            k = n_rim
        else:
            circ = 2 * np.pi * r * np.sin(t * 1.3)
            k = max(6, min(n_rim, _count(circ, edge, rng, fr, 6)))
        psi = _jittered(k, rng, 0.3 * fr if i < n_lat - 1 else 0.0, closed=True)
        phi = np.pi + 2 * np.pi * psi
        th = t * np.array([rim(p) for p in phi])
        p = _sph(th, phi, r + 0.002 * np.sin(np.pi * t))
        rows.append(_Row(H.assets[a].add(p), psi, np.stack([psi, np.full(k, t)], 1), closed=True))
    for r0, r1 in zip(rows[:-1], rows[1:]):
        H.assets[a].zip(r0, r1, lk, isl)
    H.assets[a].edge[lk] = edge
    return lk, rows[-1]


def _rim(front: float, side: float, back: float):
    """Hairline polar angle by azimuth: ``front`` at phi = 0, ``side`` at +-pi/2, ``back`` at pi."""

    def rim(phi):
        c = np.cos(phi)
        return side + 0.5 * (front - back) * c + (0.5 * (front + back) - side) * c**2

    return rim


def _cap_bangs(H: _Head, a: int, *, bangs: bool = True, sides: bool = True) -> None:
    """A cap with short bangs over the forehead and side locks at the temples, one mesh."""
    rng = H.rng
    n_rim = int(2 * rng.integers(20, 30))
    if H.d.density < 1.0:  # a low-poly head has a coarse scalp too
        n_rim = max(12, 2 * int(round(0.5 * n_rim * H.d.density)))
    front = rng.uniform(0.6, 0.8)
    rim = _rim(front, rng.uniform(1.15, 1.3), rng.uniform(1.6, 1.85))
    cap, rim_row = _cap(H, a, rim, n_rim)
    if not (bangs or sides):
        return
    psi = rim_row.key
    phi = np.pi + 2 * np.pi * psi
    phi = np.where(phi > np.pi, phi - 2 * np.pi, phi)  # (-pi, pi], 0 at the face
    plan = []
    if bangs:
        nb = int(rng.integers(3, 7))
        if H.d.density < 1.0:  # a coarse hairline has room for fewer bangs, 2+ columns each
            nb = max(1, min(nb, int(np.count_nonzero(np.abs(phi) <= 0.85)) // 3))
        edges = np.linspace(-0.85, 0.85, nb + 1)
        for j in range(nb):
            plan.append(("bang", edges[j], edges[j + 1]))
    if sides:
        # a side lock spans 0.34 rad of the hairline, or two columns of a coarse one
        hw = 0.17 if H.d.density >= 1.0 else max(0.17, 2 * np.pi / n_rim)
        for sgn in (-1.0, 1.0):
            c = sgn * rng.uniform(1.3, 1.5)
            plan.append(("side_lock", c - hw, c + hw))
    shared = rng.random() < 0.3  # some artists unwrap the bangs with the cap
    for kind, p0, p1 in plan:
        sel = np.flatnonzero((phi >= p0) & (phi <= p1))
        if kind == "bang" and len(sel) > 3:
            sel = sel[1:]  # a notch between neighbouring bangs
        if len(sel) < 2:
            continue
        sel = sel[np.argsort(phi[sel])]
        ph = phi[sel]
        if kind == "bang":
            L = rng.uniform(0.06, 0.12)
            lift1 = CAP_OFFSET + rng.uniform(0.004, 0.012)
        else:
            L = rng.uniform(0.15, 0.28)
            lift1 = CAP_OFFSET + 0.008
        th0 = np.array([rim(p) for p in ph])
        seed = int(rng.integers(1 << 30))
        cols = np.stack(
            [
                _hang_path(
                    t0,
                    p,
                    L,
                    CAP_OFFSET,
                    lift1,
                    np.random.default_rng(seed),
                    sway=0.006 if kind == "side_lock" else 0.0,
                    flare=0.05,
                )
                for t0, p in zip(th0, ph)
            ]
        )
        uc = np.linspace(0.0, 1.0, len(sel))
        f = _surface(cols, uc, L)
        lk = H.lock(f"{kind}_{len(H.locks)}", kind, a)
        isl = H.locks[cap].islands[0]
        if not shared:
            isl = H.island(lk)
        tap = _taper("point" if kind == "bang" or rng.random() < 0.6 else "blunt", rng)
        sweep = rng.uniform(-0.15, 0.15)

        def band(t, tap=tap, sweep=sweep):
            w = 0.5 * float(tap(t))
            c = 0.5 + sweep * t
            return c - w, c + w

        if shared:
            first = _Row(rim_row.ids[sel], uc, rim_row.uv[sel])
            p_lo, p_hi = psi[sel].min(), psi[sel].max()

            def uv_of(u, t, p_lo=p_lo, p_hi=p_hi):
                return np.stack([p_lo + u * (p_hi - p_lo), np.full(len(u), 1.0 + t)], 1)
        else:
            first = _Row(rim_row.ids[sel], uc, np.stack([uc, np.zeros(len(sel))], 1))
            uv_of = None
        _rows, _st, cent = _sheet_rows(
            H,
            a,
            lk,
            isl,
            f,
            L,
            H.edge(0.006),
            band,
            point_tip=kind == "bang" or rng.random() < 0.5,
            first=first,
            uv_of=uv_of,
        )
        H.locks[lk].chains.append(cent)
        H.locks[lk].radius = _band_centre(f, 0.0, 1.0, 0.0)[1]


def _twin_tails(H: _Head, a: int | None, *, band: bool = True, prefix: str = "") -> None:
    """Two tails tied at the sides-back of the head; with ``band``, and the band joining them
    over the head, swept as one connected surface (the band is rigid, each tail one chain).
    Without ``band`` (a tails-only cut) the tails are separate open tubes in one asset.
    """
    rng = H.rng
    th_t = rng.uniform(0.85, 1.1)
    ph_t = np.pi / 2 + rng.uniform(0.2, 0.5)
    ties = [
        _sph(th_t, -ph_t, HEAD_RADIUS + CAP_OFFSET + 0.012),
        _sph(th_t, ph_t, HEAD_RADIUS + CAP_OFFSET + 0.012),
    ]
    L = rng.uniform(0.3, 0.55)
    r_t = rng.uniform(0.018, 0.03)
    tails = []
    for tie in ties:
        out = _unit(tie - HEAD_CENTER)
        out = _unit(out + np.array([0.0, 0.3, 0.0]))
        ell = rng.uniform(0.05, 0.09)
        s = np.linspace(0.0, L, 300)
        g = 1.0 - np.exp(-s / ell)
        d = _unit(out[None] * (1 - g)[:, None] + np.array([0.0, -1.0, 0.0]) * g[:, None])
        ds = np.diff(s)[:, None]
        path = tie + np.r_[np.zeros((1, 3)), np.cumsum(0.5 * (d[1:] + d[:-1]) * ds, axis=0)]
        sway = rng.uniform(0.0, 0.03)
        path = path + (sway * np.sin(np.pi * s / L * rng.uniform(0.8, 1.6)) * s / L)[:, None] * [
            0.0,
            0.0,
            1.0,
        ]
        tails.append(path)
    gap = rng.uniform(0.5, 1.4)
    flat = rng.uniform(0.7, 1.0)
    point = rng.random() < 0.5

    def tail_r(t):  # along a tail from its tie: swell, then taper
        t = np.asarray(t)
        body = 0.55 + 0.45 * np.sin(0.5 * np.pi * np.clip(t / 0.2, 0, 1))
        end = np.maximum(1 - t**2.5, 0.0) ** 0.5 if point else 1 - 0.5 * t**1.5
        return r_t * body * np.maximum(end, 0.08)

    if a is None or not band:
        asset = H.asset(f"{prefix}tails") if a is None else a
        for k, path in enumerate(tails):
            lk = H.lock(f"twin_tail_{k}", "twin_tail", asset, radius=r_t)
            isl = H.island(lk)
            _, b, n = _frames_out(path, np.array([0.0, 0.0, 1.0]))
            _, _, cent = _sweep(
                H,
                asset,
                lk,
                isl,
                path,
                b,
                n,
                "open_tube",
                dict(gap=gap, flat=flat),
                lambda t: tail_r(t),
                H.edge(0.008),
                point_tip=point,
            )
            H.locks[lk].chains.append(cent)
        return
    # one sweep: left tip -> left tie -> over the head -> right tie -> right tip
    h = HEAD_RADIUS + CAP_OFFSET + 0.012
    ang = np.linspace(0.0, 1.0, 120)
    u0, u1 = _unit(ties[0] - HEAD_CENTER), _unit(ties[1] - HEAD_CENTER)
    mid = _unit(u0 + u1 + np.array([0.0, 0.6, -0.5]))
    arcp = []
    for w in ang:  # a smooth arc over the crown-back, through `mid`
        v = _unit((1 - w) ** 2 * u0 + 2 * w * (1 - w) * mid * 1.6 + w**2 * u1)
        arcp.append(HEAD_CENTER + h * v)
    arcp = np.asarray(arcp)
    path = np.r_[tails[0][::-1], arcp[1:-1], tails[1]]
    arc = _arc(path)
    l_tail = _arc(tails[0])[-1]
    s_tie0, s_tie1 = l_tail, arc[-1] - _arc(tails[1])[-1]
    _t0, b, n = _frames(path, np.array([1.0, 0.0, 0.0]))
    m = int(np.argmin(np.abs(arc - 0.5 * (s_tie0 + s_tie1))))
    if np.dot(n[m], path[m] - HEAD_CENTER) < 0:
        b, n = -b, -n
    w_band = rng.uniform(0.018, 0.028)
    total = arc[-1]

    def dist_tail(t):  # arc length from the nearer tie into its tail (<0: on the band)
        s = t * total
        return np.maximum(s_tie0 - s, s - s_tie1)

    def half(t):
        d = float(dist_tail(t))
        return (
            w_band
            if d <= 0
            else float(tail_r(d / l_tail))
            if d > 0.03
            else (w_band + (float(tail_r(d / l_tail)) - w_band) * d / 0.03)
        )

    def morph(t, u):
        d = float(dist_tail(t))
        mix = np.clip((d + 0.01) / 0.04, 0.0, 1.0)
        band_xy = _shape("card", u, dict(bulge=-0.15))
        tube_xy = _shape("open_tube", u, dict(gap=gap, flat=flat))
        return (1 - mix) * band_xy + mix * tube_xy

    lk_l = H.lock(f"{prefix}twin_tail_l", "twin_tail", a, radius=r_t)
    lk_b = H.lock(f"{prefix}tail_band", "tail_patch", a, rigged=False, radius=w_band)
    lk_r = H.lock(f"{prefix}twin_tail_r", "twin_tail", a, radius=r_t)
    isl = {lk: H.island(lk) for lk in (lk_l, lk_b, lk_r)}
    asset = H.assets[a]
    first_face = sum(len(x) for x in asset.tris)
    rows, st, cent = _sweep(
        H,
        a,
        lk_b,
        isl[lk_b],
        path,
        b,
        n,
        "card",
        {},
        half,
        H.edge(0.008),
        point_tip=False,
        morph=morph,
    )
    # faces between stations belong to the band or a tail by where their rows are
    r_of = np.concatenate([np.full(len(r.ids), i) for i, r in enumerate(rows)])
    id0 = rows[0].ids[0]
    tris = np.concatenate(asset.tris)[first_face:]
    row_lo = r_of[tris - id0].min(axis=1)
    s_lo = st[row_lo]
    lock_f = np.where(s_lo < s_tie0, lk_l, np.where(s_lo >= s_tie1, lk_r, lk_b))
    isl_f = np.vectorize(isl.get)(lock_f)
    # rewrite the lock and island of the faces just added
    done = sum(len(x) for x in asset.flock) - len(tris)
    fl = np.concatenate(asset.flock)
    fi = np.concatenate(asset.fisl)
    fl[done:] = lock_f
    fi[done:] = isl_f
    asset.flock, asset.fisl = [fl], [fi]
    asset.tris, asset.cuv = [np.concatenate(asset.tris)], [np.concatenate(asset.cuv)]
    asset.edge[lk_l] = asset.edge[lk_r] = asset.edge[lk_b]
    # uvs per lock: v runs from each tail's tie to its tip, the band across its own length
    cuv = asset.cuv[0]
    sel = slice(done, None)
    t_corner = cuv[sel, :, 1] * total
    v = np.where(
        (lock_f == lk_l)[:, None],
        (s_tie0 - t_corner) / l_tail,
        np.where(
            (lock_f == lk_r)[:, None],
            (t_corner - s_tie1) / (total - s_tie1),
            (t_corner - s_tie0) / (s_tie1 - s_tie0),
        ),
    )
    cuv[sel, :, 1] = v
    tie_l = int(np.searchsorted(st, s_tie0))
    tie_r = int(np.searchsorted(st, s_tie1))
    H.locks[lk_l].chains.append(cent[: tie_l + 1][::-1])
    H.locks[lk_r].chains.append(cent[tie_r:])


def _ahoge(H: _Head, a: int, name: str, phi: float | None = None) -> None:
    """An upward tuft from the crown, curling over: its root is lower than its tip.

    ``phi``: the azimuth of its root (several tufts fan out from the crown); None: anywhere.
    """
    rng = H.rng
    if phi is None:
        th0, ph0 = rng.uniform(0.05, 0.35), rng.uniform(-np.pi, np.pi)
        away = _side(rng.uniform(-np.pi, np.pi))
    else:
        th0, ph0 = rng.uniform(0.3, 0.45), phi
        away = -_side(ph0 + np.pi / 2)  # curling away from the crown
    root = _sph(th0, ph0, HEAD_RADIUS + CAP_OFFSET + 0.001)
    up = _unit(root - HEAD_CENTER)
    fwd = _unit(away - np.dot(away, up) * up) if phi is not None else _unit(np.cross(up, away))
    L = rng.uniform(0.06, 0.14)
    turn = rng.uniform(0.6, 1.5)  # radians the tuft turns over its length (it stays up)
    s = np.linspace(0.0, L, 200)
    ang = turn * (s / L) ** 1.6
    d = np.cos(ang)[:, None] * up + np.sin(ang)[:, None] * fwd
    path = (
        root + np.r_[np.zeros((1, 3)), np.cumsum(0.5 * (d[1:] + d[:-1]) * np.diff(s)[:, None], 0)]
    )
    if path[-1, 1] <= path[0, 1] + 0.2 * L:  # keep the tip well above the root
        path = path + (np.linspace(0, 1, 200) ** 2 * (path[0, 1] + 0.2 * L - path[-1, 1]))[
            :, None
        ] * [0.0, 1.0, 0.0]
    _, b, n = _frames(path, np.cross(up, fwd))
    hw = rng.uniform(0.005, 0.011)
    lk = H.lock(name, "ahoge", a, radius=hw)
    isl = H.island(lk)
    tap = _taper("point", rng)
    shape = "fold" if rng.random() < 0.6 else "card"
    _, _, cent = _sweep(
        H,
        a,
        lk,
        isl,
        path,
        b,
        n,
        shape,
        dict(depth=0.6, bulge=0.2),
        lambda t: hw * tap(t),
        H.edge(0.004),
        point_tip=True,
    )
    H.locks[lk].chains.append(cent)


def _cape(H: _Head, a: int, name: str) -> None:
    """A wide sheet of back hair: evenly spaced truth chains, one per band at most half as wide
    as the sheet is long."""
    rng = H.rng
    span = rng.uniform(1.6, 2.6)  # azimuth covered, radians
    th0 = rng.uniform(0.4, 0.7)
    L = rng.uniform(0.3, 0.5)
    uc = np.linspace(0.0, 1.0, 33)
    cols = _columns(
        th0,
        np.pi + (uc - 0.5) * span,
        L,
        CAP_OFFSET + 0.004,
        CAP_OFFSET + 0.014,
        rng,
        sway=0.01,
        flare=0.12,
    )
    f = _surface(cols, uc, L)
    width = 2 * _band_centre(f, 0.0, 1.0, 0.6 * L)[1]
    # as many evenly spaced chains as keep each band no wider than half its length: the rule
    # usdrig documents for wide sheets (--sheet-aspect, default 0.5)
    k = sheet_chain_count(width, L, 0.5, 8)
    lk = H.lock(name, "cape", a)
    isl = H.island(lk)
    narrow = rng.uniform(0.0, 0.25)

    def band(t):
        return 0.5 * narrow * t, 1.0 - 0.5 * narrow * t

    _, st, _ = _sheet_rows(H, a, lk, isl, f, L, H.edge(0.009), band, point_tip=False)
    s = np.linspace(0.0, st[-1], 30)
    for j in range(k):
        pts = []
        for sv in s:
            lo, hi = band(sv / L)
            w = (hi - lo) / k
            pts.append(_band_centre(f, lo + j * w, lo + (j + 1) * w, sv)[0])
        H.locks[lk].chains.append(np.asarray(pts))
    H.locks[lk].radius = 0.5 * width / k


def _fused_cards(H: _Head, a: int, n: int, phi_mid: float, theta0: float) -> None:
    """``n`` flat cards hanging side by side round the head from ``theta0``, each a lock of its
    own, as one surface: neighbours share the vertices of the edge between them down to where
    the shorter one ends (its tip), and each card is its own UV island (so the export splits
    those vertices again, at the same positions: a weld fuses the cards along their length)."""
    rng = H.rng
    hw = rng.uniform(0.011, 0.016)  # half-width of each card
    lift = CAP_OFFSET + 0.004
    L = rng.uniform(0.2, 0.3)
    lens = L * rng.uniform(0.9, 1.0, n)
    edge = H.edge(0.007)
    dphi = 2 * hw / ((HEAD_RADIUS + lift) * np.sin(theta0))
    phis = phi_mid + (np.arange(n + 1) - 0.5 * n) * dphi  # the borders between cards
    st = _stations(L, edge, rng, H.d.fragment)  # rows along every card and border alike
    borders = []
    for ph in phis:  # straight borders (no sway): neighbours stay side by side
        path = _hang_path(theta0, ph, L, lift, lift + 0.006, rng, flare=0.08)
        borders.append(_at(path, st))
    # each card's last row; a border is shared down to the shorter of its two cards
    last = [int(np.searchsorted(st, lens[j] - 1e-12)) for j in range(n)]
    border_ids: dict[tuple[int, int, int], int] = {}

    def border_id(b: int, r: int, card: int) -> int:
        near = [j for j in (b - 1, b) if 0 <= j < n]
        shared = r <= min(last[j] for j in near)
        key = (b, r, -1 if shared else card)
        if key not in border_ids:
            border_ids[key] = int(H.assets[a].add(borders[b][r])[0])
        return border_ids[key]

    for j in range(n):
        lk = H.lock(f"fused_card_{j}", "fused_card", a, radius=hw)
        isl = H.island(lk)
        rows, centres, regular = [], [], None
        for r in range(last[j] + 1):
            p0, p1 = borders[j][r], borders[j + 1][r]
            k = _count(float(np.linalg.norm(p1 - p0)), edge, rng, H.d.fragment, 2, regular)
            regular = k
            u = _jittered(k, rng, 0.35 * H.d.fragment)
            inner = H.assets[a].add(p0 + u[1:-1, None] * (p1 - p0)) if k > 2 else []
            ids = np.r_[border_id(j, r, j), np.asarray(inner, int), border_id(j + 1, r, j)]
            rows.append(_Row(ids, u, np.stack([u, np.full(k, st[r] / L)], 1)))
            centres.append(0.5 * (p0 + p1))
        for r0, r1 in zip(rows[:-1], rows[1:]):
            H.assets[a].zip(r0, r1, lk, isl)
        H.assets[a].edge[lk] = edge
        H.locks[lk].chains.append(np.asarray(centres))


def _ring_locks(H: _Head, a: int, kinds: Sequence[str], n: int, phi_range, theta=(0.85, 1.05)):
    """``n`` separate locks of ``kinds`` (cycled) in a ring over ``phi_range``, in one asset."""
    rng = H.rng
    lo, hi = phi_range
    phis = lo + (np.arange(n) + 0.5) * (hi - lo) / n + rng.uniform(-0.1, 0.1, n) * (hi - lo) / n
    for i, ph in enumerate(phis):
        kind = kinds[i % len(kinds)]
        th0 = rng.uniform(*theta)
        room = 0.5 * (hi - lo) / n * (HEAD_RADIUS + CAP_OFFSET) * np.sin(th0) - 0.003
        if kind == "fingers":
            _fingers_lock(H, a, th0, ph, room, f"fingers_{i}")
        else:
            _simple_lock(H, a, kind, th0, ph, room, f"{kind}_{i}")


# ----------------------------------------------------------------------------- the export


def _flip_edges(pos, tris, cuv, flock, fisl, rng, share: float):
    """Flip a random ``share`` of interior edges inside one island (never across a seam)."""
    f = len(tris)
    if f < 2 or share <= 0:
        return tris, cuv
    e_a = tris.reshape(-1)
    e_b = tris[:, [1, 2, 0]].reshape(-1)
    opp = np.tile([2, 0, 1], f)
    face = np.repeat(np.arange(f), 3)
    n = len(pos)
    key = np.minimum(e_a, e_b) * n + np.maximum(e_a, e_b)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    same = np.flatnonzero(ks[1:] == ks[:-1])
    # exactly two faces on the edge
    single = np.ones(len(same), bool)
    single[1:] &= same[1:] != same[:-1] + 1
    single[:-1] &= same[:-1] + 1 != same[1:]
    same = same[single]
    h1, h2 = order[same], order[same + 1]  # half-edges
    f1, f2 = face[h1], face[h2]
    ok = (flock[f1] == flock[f2]) & (fisl[f1] == fisl[f2]) & (e_a[h1] == e_b[h2])
    k1 = h1 % 3
    k2 = h2 % 3
    uv_a1 = cuv[f1, k1]
    uv_b1 = cuv[f1, (k1 + 1) % 3]
    uv_b2 = cuv[f2, k2]
    uv_a2 = cuv[f2, (k2 + 1) % 3]
    ok &= np.all(np.isclose(uv_a1, uv_a2), 1) & np.all(np.isclose(uv_b1, uv_b2), 1)
    ok &= rng.random(len(ok)) < share
    h1, h2, f1, f2, k1, k2 = h1[ok], h2[ok], f1[ok], f2[ok], k1[ok], k2[ok]
    pri = rng.random(len(f1))
    best = np.full(f, np.inf)
    np.minimum.at(best, f1, pri)
    np.minimum.at(best, f2, pri)
    keep = (best[f1] == pri) & (best[f2] == pri)
    h1, h2, f1, f2, k1, k2 = h1[keep], h2[keep], f1[keep], f2[keep], k1[keep], k2[keep]
    a = e_a[h1]
    b = e_b[h1]
    c = tris[f1, opp[h1]]
    d = tris[f2, opp[h2]]
    p = pos
    n_old = np.cross(p[b] - p[a], p[c] - p[a]) + np.cross(p[a] - p[b], p[d] - p[b])
    n1 = np.cross(p[d] - p[a], p[c] - p[a])
    n2 = np.cross(p[b] - p[d], p[c] - p[d])
    ar = np.linalg.norm(n_old, axis=1)
    good = (np.einsum("ij,ij->i", n1, n_old) > 0.05 * ar**2 / 4) & (
        np.einsum("ij,ij->i", n2, n_old) > 0.05 * ar**2 / 4
    )
    exist = np.isin(np.minimum(c, d) * n + np.maximum(c, d), key)
    good &= ~exist & (c != d)
    f1, f2, a, b, c, d = f1[good], f2[good], a[good], b[good], c[good], d[good]
    k1, k2 = k1[good], k2[good]
    uva = cuv[f1, k1]
    uvb = cuv[f1, (k1 + 1) % 3]
    uvc = cuv[f1, (k1 + 2) % 3]
    uvd = cuv[f2, (k2 + 2) % 3]
    tris = tris.copy()
    cuv = cuv.copy()
    tris[f1] = np.stack([a, d, c], 1)
    tris[f2] = np.stack([d, b, c], 1)
    cuv[f1] = np.stack([uva, uvd, uvc], 1)
    cuv[f2] = np.stack([uvd, uvb, uvc], 1)
    return tris, cuv


def _fan_split(pos, tris, cuv, flock, fisl, rng, share: float):
    """Split a random ``share`` of triangles into three around their centroid."""
    sel = np.flatnonzero(rng.random(len(tris)) < share)
    if not len(sel):
        return pos, tris, cuv, flock, fisl
    m = len(pos) + np.arange(len(sel))
    pos = np.r_[pos, pos[tris[sel]].mean(axis=1)]
    t = tris[sel]
    uv = cuv[sel]
    um = uv.mean(axis=1)
    new_t = np.concatenate(
        [
            np.stack([t[:, 0], t[:, 1], m], 1),
            np.stack([t[:, 1], t[:, 2], m], 1),
            np.stack([t[:, 2], t[:, 0], m], 1),
        ]
    )
    new_uv = np.concatenate(
        [
            np.stack([uv[:, 0], uv[:, 1], um], 1),
            np.stack([uv[:, 1], uv[:, 2], um], 1),
            np.stack([uv[:, 2], uv[:, 0], um], 1),
        ]
    )
    keep = np.ones(len(tris), bool)
    keep[sel] = False
    return (
        pos,
        np.r_[tris[keep], new_t],
        np.r_[cuv[keep], new_uv],
        np.r_[flock[keep], np.tile(flock[sel], 3)],
        np.r_[fisl[keep], np.tile(fisl[sel], 3)],
    )


def _pack(cuv: np.ndarray, fisl: np.ndarray, n_islands: int, flip_v: bool) -> np.ndarray:
    """Island coordinates -> a grid of cells over [0, 1]^2, each island filling its cell."""
    out = np.zeros_like(cuv)
    cols = max(1, int(np.ceil(np.sqrt(max(n_islands, 1)))))
    cell = 1.0 / cols
    margin = 0.04 * cell
    for i in np.unique(fisl):
        f = fisl == i
        uv = cuv[f]
        lo = uv.reshape(-1, 2).min(axis=0)
        hi = uv.reshape(-1, 2).max(axis=0)
        nrm = (uv - lo) / np.where(hi - lo > 0, hi - lo, 1.0)
        if flip_v:
            nrm[..., 1] = 1.0 - nrm[..., 1]
        x0, y0 = (i % cols) * cell, (i // cols) * cell
        out[f] = np.stack(
            [
                x0 + margin + nrm[..., 0] * (cell - 2 * margin),
                1.0 - y0 - margin - nrm[..., 1] * (cell - 2 * margin),
            ],
            -1,
        )
    return out


def _export(H: _Head, ai: int, rng: np.random.Generator):
    """One asset with the export's damage: (points, tris, corner uvs, face lock) per lock order."""
    d = H.d
    pos, tris, cuv, flock, fisl = H.assets[ai].arrays()
    # drop degenerate faces the zipper may leave where rows touch (a shared tip, a notch)
    ok = (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 2] != tris[:, 0])
    tris, cuv, flock, fisl = tris[ok], cuv[ok], flock[ok], fisl[ok]
    # outward normals, decided once per lock (so a lock stays consistently wound)
    fn = np.cross(pos[tris[:, 1]] - pos[tris[:, 0]], pos[tris[:, 2]] - pos[tris[:, 0]])
    side = np.einsum("ij,ij->i", fn, pos[tris].mean(axis=1) - HEAD_CENTER)
    tot = np.bincount(flock, weights=side, minlength=len(H.locks))
    flip = tot[flock] < 0
    tris[flip] = tris[flip][:, [0, 2, 1]]
    cuv[flip] = cuv[flip][:, [0, 2, 1]]
    if d.fragment > 0:
        pos, tris, cuv, flock, fisl = _fan_split(
            pos, tris, cuv, flock, fisl, rng, 0.02 * d.fragment
        )
        for _ in range(2):
            # flips are what unpairs triangles most: real exports keep most pairs (0.9 of the
            # triangles of the larger real models pair up, 0.7 of the low-poly ones)
            tris, cuv = _flip_edges(pos, tris, cuv, flock, fisl, rng, 0.08 * d.fragment**3)
    if d.noise > 0:
        edge = np.array([H.assets[ai].edge.get(int(k), 0.005) for k in range(len(H.locks))])
        v_lock = np.zeros(len(pos), int)
        v_lock[tris.reshape(-1)] = np.repeat(flock, 3)
        pos = pos + rng.normal(0.0, 1.0, pos.shape) * (d.noise * edge[v_lock] / 2)[:, None]
    # split vertices where the corners' uvs differ (island borders, ring seams)
    corner_v = tris.reshape(-1)
    corner_isl = np.repeat(fisl, 3)
    corner_uv = cuv.reshape(-1, 2)
    if d.split_seams:
        q = np.round(corner_uv * 1e6).astype(np.int64)
        keys = np.stack([corner_v, corner_isl, q[:, 0], q[:, 1]], 1)
    else:
        keys = corner_v[:, None]
    _uniq, first, inv = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    inv = inv.reshape(-1)
    new_pos = pos[corner_v[first]]
    tris = inv.reshape(-1, 3)
    corner_lock = np.repeat(flock, 3)
    # a vertex shared by two locks (one island across a cap and its bangs) goes to the rigged one
    rigged = np.array([lk.rigged for lk in H.locks])
    pri = np.where(rigged[corner_lock], 0, 1)
    o = np.lexsort((corner_lock, pri, inv))
    _, first_of = np.unique(inv[o], return_index=True)
    v_owner = np.empty(len(new_pos), int)
    v_owner[inv[o][first_of]] = corner_lock[o][first_of]
    # duplicate shells
    if d.double_sided > 0:
        dup_locks = [
            k for k in np.unique(flock) if rng.random() < d.double_sided and H.locks[k].rigged
        ]
        for k in dup_locks:
            fsel = np.flatnonzero(flock == k)
            vs = np.unique(tris[fsel])
            remap = np.full(len(new_pos), -1)
            remap[vs] = len(new_pos) + np.arange(len(vs))
            shell = new_pos[vs]
            if d.shell_offset:
                fn = np.cross(
                    new_pos[tris[fsel, 1]] - new_pos[tris[fsel, 0]],
                    new_pos[tris[fsel, 2]] - new_pos[tris[fsel, 0]],
                )
                vn = np.zeros_like(new_pos)
                for j in range(3):
                    np.add.at(vn, tris[fsel, j], fn)
                shell = shell - d.shell_offset * H.locks[k].radius * _unit(vn[vs])
            new_pos = np.r_[new_pos, shell]
            v_owner = np.r_[v_owner, np.full(len(vs), k)]
            tris = np.r_[tris, remap[tris[fsel]][:, [0, 2, 1]]]
            cuv = np.r_[cuv, cuv[fsel][:, [0, 2, 1]]]
            flock = np.r_[flock, flock[fsel]]
            fisl = np.r_[fisl, fisl[fsel]]
    # vertices and faces contiguous per lock (in lock order)
    vo = np.argsort(v_owner, kind="stable")
    rank = np.empty(len(vo), int)
    rank[vo] = np.arange(len(vo))
    fo = np.argsort(flock, kind="stable")
    return new_pos[vo], rank[tris[fo]], cuv[fo], flock[fo], fisl[fo], v_owner[vo]


# ----------------------------------------------------------------------------- heads


def _build(H: _Head, style: str, n_locks: int, seed: int) -> bool:
    """Fill ``H`` for ``style``; returns whether the head is inside the hair."""
    rng = H.rng
    (np.pi - 1.35, np.pi + 1.35)
    around = (0.95, 2 * np.pi - 0.95)
    if style in SHAPE_KINDS:
        a = H.asset("hair")
        _cap_bangs(H, a, bangs=False, sides=False)
        _ring_locks(H, H.asset("locks"), (style,), n_locks, around)
    elif style == "cap_bangs":
        _cap_bangs(H, H.asset("hair"))
    elif style == "twin_tails":
        a = H.asset("hair")
        _cap_bangs(H, a, bangs=False, sides=False)
        _twin_tails(H, H.asset("tails"))
    elif style == "ahoge":
        a = H.asset("hair")
        _cap_bangs(H, a, bangs=False, sides=False)
        n = max(1, min(3, n_locks // 3))
        phi0 = rng.uniform(0, 2 * np.pi)
        for k in range(n):
            _ahoge(
                H, H.asset(f"ahoge_{k}"), f"ahoge_{k}", phi0 + 2 * np.pi * k / n if n > 1 else None
            )
    elif style == "cape":
        a = H.asset("hair")
        _cap_bangs(H, a, bangs=False, sides=False)
        _cape(H, H.asset("back"), "cape")
    elif style == "fused_cards":
        a = H.asset("hair")
        _cap_bangs(H, a, bangs=False, sides=False)
        c = H.asset("cards")
        for k in range(2):  # two curtains, left and right of the back
            _fused_cards(
                H, c, int(rng.integers(3, 5)), np.pi + (k - 0.5) * 1.2, rng.uniform(0.9, 1.05)
            )
    elif style == "tails_only":
        if rng.random() < 0.7:
            _twin_tails(H, None, band=False)
        else:  # a ponytail: one or two locks from the back of the head
            a = H.asset("tails")
            kinds = ("open_tube", "layered") if rng.random() < 0.5 else ("open_tube",)
            _ring_locks(H, a, kinds, len(kinds), (np.pi - 0.3, np.pi + 0.3), theta=(1.0, 1.2))
        return False
    elif style == "twintail_girl":
        a = H.asset("hair")
        _cap_bangs(H, a)
        _twin_tails(H, H.asset("tails"))
        _ahoge(H, a, "ahoge")
    elif style == "bob":
        a = H.asset("hair")
        _cap_bangs(H, a, bangs=True, sides=False)
        _ring_locks(
            H,
            a,
            ("folded_sheet", "fingers", "shell", "layered", "open_tube"),
            n_locks,
            (1.1, 2 * np.pi - 1.1),
        )
    elif style == "long_hair":
        a = H.asset("hair")
        _cap_bangs(H, a)
        _cape(H, a, "cape")
        _ahoge(H, a, "ahoge")
    else:
        raise ValueError(f"unknown style {style!r}; choose from {STYLES}")
    return True


def make_head(
    style: str,
    seed: int = 0,
    *,
    space: str = "vrm",
    defects: Defects = EXPORT,
    n_locks: int = 8,
    prims: str = "assets",
    tilt_deg: float = 8.0,
) -> RealisticHair:
    """A seeded head of realistic hair of one ``style`` (see :data:`STYLES`).

    Parameters
    ----------
    style : a lock shape ("open_tube", "folded_sheet", "shell", "layered", "fingers",
        "tapered": ``n_locks`` of them round the sides and back, over a rigid cap), "cap_bangs",
        "twin_tails", "ahoge", "cape", "tails_only" (only tails: no scalp, the head is not inside
        the hair), "clean" (synth.py's clean strand kinds), a character: "twintail_girl",
        "bob", "long_hair", or "fused_cards" (two curtains of three or four flat cards side by
        side, neighbours sharing the edge between them, each card its own UV island).
    space : a key of :data:`SPACES` (up axis, units, placement).
    defects : the export's damage (:class:`Defects`; ``CLEAN``, ``EXPORT``, ``HEAVY``).
    prims : "assets" (one mesh per asset, as built), "one" (everything in one mesh).
    tilt_deg : largest random tilt of the head (any yaw is added by the space).
    """
    if space not in SPACES:
        raise ValueError(f"unknown space {space!r}; choose from {tuple(SPACES)}")
    if prims not in ("assets", "one"):
        raise ValueError("prims must be 'assets' or 'one'")
    if defects.uv not in ("islands", "none", "planar", "constant"):
        raise ValueError(f"unknown uv mode {defects.uv!r}")
    rng = np.random.default_rng([seed, STYLES.index(style) if style in STYLES else 99])
    H = _Head(rng, defects)
    if style == "clean":
        head_inside = _clean(H, seed, n_locks)
    else:
        head_inside = _build(H, style, n_locks, seed)
    parts = []
    for ai in range(len(H.assets)):
        if not H.assets[ai].tris:
            continue
        parts.append((ai, *_export(H, ai, np.random.default_rng([seed, 7, ai]))))
    flip_v = bool(rng.random() < 0.5)
    return _assemble(H, parts, style, seed, space, defects, prims, tilt_deg, flip_v, head_inside)


def _clean(H: _Head, seed: int, n: int) -> bool:
    """synth.py's clean strand kinds, one lock each, carried over with uvs from their axes."""
    hair = make_hair(CLEAN_KINDS, max(n, len(CLEAN_KINDS)), seed=seed, triangulate=True)
    a = H.asset("strands")
    for i, s in enumerate(hair.strands):
        lk = H.lock(f"{s.kind}_{i}", s.kind, a, radius=s.radius + s.curl)
        isl = H.island(lk)
        lo, hi = s.vertices
        pts = hair.points[lo:hi]
        _counts, idx = hair.faces_of(i)
        tris = (idx - lo).reshape(-1, 3)
        ids = H.assets[a].add(pts)
        # uv: v = arc fraction of the foot on the centre line, u = offset across it
        c = s.centerline
        arc = _arc(c)
        seg = np.linspace(0.0, arc[-1], 200)
        dense = _at(c, seg)
        k = np.argmin(((pts[:, None] - dense[None]) ** 2).sum(-1), axis=1)
        _, b, _ = _frames(dense, _side(0.0))
        off = np.einsum("ij,ij->i", pts - dense[k], b[k])
        u = 0.5 + 0.5 * off / max(s.radius + s.curl, 1e-9)
        uv = np.stack([u, seg[k] / arc[-1]], 1)
        H.assets[a].faces(ids[tris], uv[tris], lk, isl)
        H.locks[lk].chains.append(np.asarray(c, float))
        H.assets[a].edge[lk] = float(
            np.median(np.linalg.norm(np.diff(pts[tris[:, :2]], axis=1), axis=-1))
        )
    return True


def _assemble(H, parts, style, seed, space, defects, prims, tilt_deg, flip_v, head_inside):
    up_axis, mpu, head_pos, yaw = SPACES[space]
    rng = np.random.default_rng([seed, 11])
    # the head's pose: a small tilt about a random horizontal axis, the space's yaw about up
    ax = _side(rng.uniform(0, 2 * np.pi))
    rot = _rotation([0.0, 1.0, 0.0], yaw) @ _rotation(ax, np.radians(rng.uniform(-1, 1) * tilt_deg))
    to_z = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # +Y -> +Z, +Z -> -Y
    if up_axis == "Z":
        rot = to_z @ rot
    scale = 1.0 / mpu
    hp = np.asarray(head_pos, float)

    def xf(p):
        return ((np.asarray(p, float) - HEAD_CENTER) @ rot.T) * scale + hp

    pts, tris, cuv, locks_out, prim_rows = [], [], [], [], []
    nv = nf = 0
    specs = []
    for pi, (ai, p, t, uv, fl, _fi, vo) in enumerate(parts):
        pv0, pf0 = nv, nf
        for k in np.unique(fl):  # both sorted by lock: ranges by binary search
            v0, v1 = np.searchsorted(vo, [k, k + 1])
            f0, f1 = np.searchsorted(fl, [k, k + 1])
            specs.append((k, pv0 + v0, pv0 + v1, pf0 + f0, pf0 + f1, pi))
        pts.append(p)
        tris.append(t + nv)
        cuv.append(uv)
        nv += len(p)
        nf += len(t)
        prim_rows.append((H.assets[ai].name, (pv0, nv), (pf0, nf)))
    fisl_all = np.concatenate([x[5] for x in parts])
    cuv_all = _pack(np.concatenate(cuv), fisl_all, H.n_islands, flip_v)
    points = xf(np.concatenate(pts))
    if prims == "one":
        prim_rows = [("hair", (0, nv), (0, nf))]
    prim_objs = tuple(Prim(n, v, f) for n, v, f in prim_rows)
    for k, v0, v1, f0, f1, pi in specs:
        s = H.locks[k]
        locks_out.append(
            Lock(
                name=s.name,
                kind=s.kind,
                chains=tuple(xf(c) for c in s.chains) if s.rigged else (),
                radius=float(s.radius) * scale,
                vertices=(int(v0), int(v1)),
                faces=(int(f0), int(f1)),
                rigged=s.rigged,
                prim=0 if prims == "one" else pi,
                islands=tuple(s.islands),
            )
        )
    tri = np.concatenate(tris)
    st = None
    if defects.uv == "islands":
        st = cuv_all.reshape(-1, 2)
    elif defects.uv == "planar":
        q = points[tri.reshape(-1)]
        lo, hi = q.min(axis=0), q.max(axis=0)
        st = ((q - lo) / np.where(hi - lo > 0, hi - lo, 1.0))[:, :2]
    elif defects.uv == "constant":
        st = np.zeros((tri.size, 2))
    up = np.array([0.0, 0.0, 1.0]) if up_axis == "Z" else np.array([0.0, 1.0, 0.0])  # world up
    return RealisticHair(
        name=f"{style}_{space}_s{seed}",
        points=points,
        face_counts=np.full(len(tri), 3, np.int64),
        face_indices=tri.reshape(-1).astype(np.int64),
        st=st,
        locks=tuple(locks_out),
        prims=prim_objs,
        head_center=xf(HEAD_CENTER),
        head_radius=HEAD_RADIUS * scale,
        up=up,
        up_axis=up_axis,
        meters_per_unit=mpu,
        head_inside=head_inside,
        face_island=fisl_all.astype(np.int64),
        params=dict(
            style=style,
            seed=seed,
            space=space,
            defects=defects.__dict__.copy(),
            prims=prims,
            flip_v=flip_v,
        ),
    )


# ----------------------------------------------------------------------------- OBJ


def write_obj(path, hair: RealisticHair) -> str:
    """Write ``hair`` as a Wavefront OBJ: one ``g`` group per prim, ``vt`` per distinct uv.

    Points are written as they are (a Z-up head stays Z up: pass ``--up-axis Z`` and the
    units to the reader). Returns the path.
    """
    lines = [f"# realistic synthetic hair {hair.name} (hairrig_usd.testing.realistic)"]
    lines += [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in hair.points]
    tri = hair.triangles() + 1
    if hair.st is not None:
        uv, inv = np.unique(np.round(hair.st, 9), axis=0, return_inverse=True)
        lines += [f"vt {u:.9g} {v:.9g}" for u, v in uv]
        ti = inv.reshape(-1, 3) + 1
    for p in hair.prims:
        lines.append(f"g {p.name}")
        for f in range(*p.faces):
            a, b, c = tri[f]
            if hair.st is None:
                lines.append(f"f {a} {b} {c}")
            else:
                x, y, z = ti[f]
                lines.append(f"f {a}/{x} {b}/{y} {c}/{z}")
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")
    return str(path)
