"""Hand-shaped hair around a spherical head, for root-direction tests (pure numpy).

Where :mod:`hairrig_usd.testing.synth` grows every strand the same way (out of the scalp, round
the head, then down), these are the awkward cases for choosing a strand's root: bangs that hug
the forehead (both ends about as far from the head centre), twin tails that leave the head
sideways, an ahoge pointing up, and back hair hanging down. Each strand knows its true centre
line, root first, and the range of vertices it owns.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

HEAD_CENTER = np.array([0.0, 1.6, 0.0])
HEAD_RADIUS = 0.1


@dataclass(frozen=True)
class Piece:
    name: str  # "bangs", "twin_tail", "ahoge", "back", "cap"
    centerline: np.ndarray  # (s, 3) root first (empty for a cap)
    vertices: tuple[int, int]  # [start, stop) in the merged points


@dataclass(frozen=True)
class Hair:
    points: np.ndarray  # (n, 3) float
    face_counts: np.ndarray  # (m,) int
    face_indices: np.ndarray  # (sum,) int
    pieces: tuple[Piece, ...]
    head_center: np.ndarray  # (3,)
    up_axis: str = "Y"


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def _frames(c: np.ndarray, hint: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Side and normal vectors along ``c`` by projection transport from ``hint``."""
    t = np.gradient(c, axis=0)
    t = _unit(t)
    side = np.empty_like(c)
    s = hint - np.dot(hint, t[0]) * t[0]
    side[0] = _unit(s)
    for i in range(1, len(c)):  # stations of one strand
        s = side[i - 1] - np.dot(side[i - 1], t[i]) * t[i]
        side[i] = _unit(s)
    return side, np.cross(t, side)


def tube(c: np.ndarray, radius: float, sides: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """An open tube of quads around centre line ``c`` (s, 3): points (s*sides, 3), quads."""
    side, normal = _frames(c, np.array([0.0, 0.0, 1.0]) + 0.1)
    ang = np.arange(sides) * 2 * np.pi / sides
    ring = np.cos(ang)[None, :, None] * side[:, None] + np.sin(ang)[None, :, None] * normal[:, None]
    pts = (c[:, None] + radius * ring).reshape(-1, 3)
    i = np.arange(len(c) - 1)[:, None]
    j = np.arange(sides)[None, :]
    a, b = i * sides + j, i * sides + (j + 1) % sides
    quads = np.stack([a, b, b + sides, a + sides], -1).reshape(-1, 4)
    return pts, quads


def card(c: np.ndarray, half_width: float, across: int, side_hint: np.ndarray):
    """A card ``across`` quads wide along ``c``, its width along ``side_hint``."""
    side, _ = _frames(c, np.asarray(side_hint, dtype=float))
    u = np.linspace(-1.0, 1.0, across + 1)
    pts = (c[:, None] + half_width * u[None, :, None] * side[:, None]).reshape(-1, 3)
    cols = across + 1
    i = np.arange(len(c) - 1)[:, None]
    j = np.arange(across)[None, :]
    a = i * cols + j
    quads = np.stack([a, a + 1, a + 1 + cols, a + cols], -1).reshape(-1, 4)
    return pts, quads


def _on_head(theta: np.ndarray, phi: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Points at polar angle ``theta`` from +Y, azimuth ``phi`` (0 = +Z, the face) and radius."""
    st = np.sin(theta)
    d = np.stack([st * np.sin(phi), np.cos(theta), st * np.cos(phi)], axis=-1)
    return HEAD_CENTER + r[..., None] * d


def bangs_line(phi: float, n: int = 12, lift: float = 0.008) -> np.ndarray:
    """A bang over the forehead: from the hairline (polar 0.45) down to the brows (polar 1.25),
    hugging the head at a nearly constant distance (it rises ``lift`` off the scalp)."""
    th = np.linspace(0.45, 1.25, n)
    r = HEAD_RADIUS + lift * (1 - np.exp(-(th - 0.45) / 0.1))
    return _on_head(th, np.full(n, phi), r)


def twin_tail_line(side: float, n: int = 14, length: float = 0.3) -> np.ndarray:
    """A tail leaving the side of the head (polar 1.1) outward, level at first, then drooping."""
    root = _on_head(np.array(1.1), np.array(side * np.pi / 2), np.array(HEAD_RADIUS))
    s = np.linspace(0.0, length, n)
    out = np.array([side, 0.0, 0.0])
    droop = -0.8 * s**2 / length
    return root + s[:, None] * out + droop[:, None] * np.array([0.0, 1.0, 0.0])


def ahoge_line(n: int = 10, length: float = 0.12) -> np.ndarray:
    """An ahoge: from the crown straight up, curling forward at the end."""
    root = HEAD_CENTER + [0.0, HEAD_RADIUS, 0.0]
    s = np.linspace(0.0, 1.0, n)
    return root + length * np.stack([0 * s, s, 0.35 * s**2], axis=1)


def back_line(phi: float, n: int = 14, length: float = 0.25) -> np.ndarray:
    """Back hair: out of the scalp at polar 0.6, round the head to its equator, then down."""
    th = np.linspace(0.6, np.pi / 2, n // 2)
    r = HEAD_RADIUS + 0.01 * (1 - np.exp(-(th - 0.6) / 0.1))
    shell = _on_head(th, np.full(len(th), phi), r)
    drop = np.linspace(0.0, length, n - len(th) + 1)[1:]
    return np.concatenate([shell, shell[-1] + drop[:, None] * [0.0, -1.0, 0.0]])


def head_of_hair(
    bangs: int = 5,
    twin_tails: bool = True,
    ahoge: bool = True,
    back: int = 6,
    up_axis: str = "Y",
) -> Hair:
    """Bangs (cards) over the forehead, two sideways twin tails and an ahoge (tubes), and back
    hair (cards), merged into one mesh; ``up_axis="Z"`` turns everything +90 degrees about X."""
    parts: list[tuple[str, np.ndarray, np.ndarray, np.ndarray]] = []
    for phi in np.linspace(-0.7, 0.7, bangs) if bangs else []:
        c = bangs_line(float(phi))
        side = np.array([np.cos(phi), 0.0, -np.sin(phi)])
        parts.append(("bangs", c, *card(c, 0.012, 2, side)))
    if twin_tails:
        for sgn in (-1.0, 1.0):
            c = twin_tail_line(sgn)
            parts.append(("twin_tail", c, *tube(c, 0.012, 8)))
    if ahoge:
        c = ahoge_line()
        parts.append(("ahoge", c, *tube(c, 0.004, 6)))
    for phi in np.linspace(np.pi - 1.0, np.pi + 1.0, back) if back else []:
        c = back_line(float(phi))
        side = np.array([np.cos(phi), 0.0, -np.sin(phi)])
        parts.append(("back", c, *card(c, 0.015, 2, side)))
    pts, counts, idx, pieces = [], [], [], []
    nv = 0
    for name, c, p, q in parts:
        pts.append(p)
        counts.append(np.full(len(q), 4))
        idx.append(q.ravel() + nv)
        pieces.append(Piece(name, c, (nv, nv + len(p))))
        nv += len(p)
    points = np.concatenate(pts)
    head = HEAD_CENTER.copy()
    if up_axis == "Z":
        rot = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # row vectors
        points, head = points @ rot, head @ rot
        pieces = [Piece(p.name, p.centerline @ rot, p.vertices) for p in pieces]
    return Hair(points, np.concatenate(counts), np.concatenate(idx), tuple(pieces), head, up_axis)


def write_usd(path, hair: Hair, mesh_path: str = "/Hair/hair", skeleton_head=None) -> str:
    """Write ``hair`` as a one-mesh ``.usda``; with ``skeleton_head`` (a world point), also a
    body Skeleton ``/Body/Skel`` whose joint ``.../Neck/Head`` sits there. Returns the path."""
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt

    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z if hair.up_axis == "Z" else UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    top = Sdf.Path(mesh_path).GetParentPath()
    for prefix in top.GetPrefixes():
        UsdGeom.Xform.Define(stage, prefix)
    stage.SetDefaultPrim(stage.GetPrimAtPath(top.GetPrefixes()[0]))
    mesh = UsdGeom.Mesh.Define(stage, mesh_path)
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(hair.points, np.float32)))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(hair.face_counts.astype(np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(hair.face_indices.astype(np.int32)))
    if skeleton_head is not None:
        UsdSkel.Root.Define(stage, "/Body")
        skel = UsdSkel.Skeleton.Define(stage, "/Body/Skel")
        joints = ["Hips", "Hips/Spine", "Hips/Spine/Neck", "Hips/Spine/Neck/Head"]
        head = np.asarray(skeleton_head, dtype=float)
        up = np.array([0.0, 0.0, 1.0]) if hair.up_axis == "Z" else np.array([0.0, 1.0, 0.0])
        pos = [head - 0.6 * up, head - 0.35 * up, head - 0.1 * up, head]
        local = [pos[0]] + [pos[k] - pos[k - 1] for k in range(1, len(pos))]

        def at(p):
            return Gf.Matrix4d(1.0).SetTranslate(Gf.Vec3d(*map(float, p)))

        skel.CreateJointsAttr(joints)
        skel.CreateBindTransformsAttr(Vt.Matrix4dArray([at(p) for p in pos]))
        skel.CreateRestTransformsAttr(Vt.Matrix4dArray([at(p) for p in local]))
    stage.GetRootLayer().Save()
    return str(path)
