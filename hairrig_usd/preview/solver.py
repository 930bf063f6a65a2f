"""The spring solver: position Verlet on every hair joint, chains kept at their lengths.

Each chain's first joint rides on the head. Every other joint is pulled toward where the rest
pose puts it relative to its parent bone (``stiffness`` times the distance, in 1/s²), loses
``damping`` of its velocity per second, feels gravity less the share the rest pose already hangs
under (the rest pose turned with the head: a still head leaves every joint exactly at rest), is
put back at its bone's length from its parent and then outside the head sphere, exactly (the
bone swings on its parent's sphere until it clears). Joints are solved root to tip, all chains
at once per depth, on a fixed step of ``1 / (fps * substeps)``: the result depends only on the
inputs.

Spaces: everything is in the skeleton's space, transforms row-vector 4x4 as Gf's; rotations
here are column-vector 3x3.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..stages.springs import GRAVITY, TIP_STIFFNESS
from ..types import _freeze

MIN_SUBSTEPS = 4
MAX_OMEGA_DT = 0.25  # more sub-steps until the stiffest spring turns by at most this per step


@dataclass(frozen=True)
class HairChains:
    """The hair joints of a skeleton as the solver sees them.

    ``rest`` (n, 3) joint positions at the bind pose, chain after chain, each root first;
    ``starts`` / ``counts`` (c,) int each chain's first row in ``rest`` and its joint count;
    per chain ``stiffness``, ``damping``, ``gravity`` (c,) float, ``gravity_dir`` (c, 3) float,
    ``radius`` (c,) float; the head sphere ``collider_center`` (3,) at the bind pose and
    ``collider_radius`` (0: none); ``meters_per_unit`` turns 9.81 m/s² into scene units.
    """

    rest: np.ndarray
    starts: np.ndarray
    counts: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    gravity: np.ndarray
    gravity_dir: np.ndarray
    radius: np.ndarray
    collider_center: np.ndarray
    collider_radius: float
    meters_per_unit: float = 1.0

    def __post_init__(self) -> None:
        _freeze(self, "rest", "starts", "counts", "stiffness", "damping", "gravity",
                "gravity_dir", "radius", "collider_center")  # fmt: skip
        c = len(self.starts)
        for name in ("counts", "stiffness", "damping", "gravity", "radius"):
            if getattr(self, name).shape != (c,):
                raise ValueError(f"HairChains.{name} must be ({c},)")
        if self.gravity_dir.shape != (c, 3) or self.rest.ndim != 2 or self.rest.shape[1] != 3:
            raise ValueError("HairChains: gravity_dir must be (c, 3) and rest (n, 3)")
        if c and (self.counts.min() < 1 or (self.starts + self.counts).max() > len(self.rest)):
            raise ValueError("HairChains: chains reach outside rest")


@dataclass(frozen=True)
class Simulation:
    """Per frame, every hair joint's position (f, n, 3) and rotation from its rest frame
    (f, n, 3, 3), column-vector; the joint's frame at frame ``i`` is its bind frame turned by
    ``rotations[i]`` and moved to ``positions[i]``."""

    positions: np.ndarray
    rotations: np.ndarray
    substeps: int

    def __post_init__(self) -> None:
        _freeze(self, "positions", "rotations")


def substeps_for(chains: HairChains, fps: float, wanted: int = MIN_SUBSTEPS) -> int:
    """Sub-steps per frame: ``wanted``, or more if the stiffest spring needs them to stay
    accurate."""
    omega = float(np.sqrt(max(chains.stiffness.max(initial=0.0), 0.0)))
    return max(int(wanted), int(np.ceil(omega / (MAX_OMEGA_DT * fps))), 1)


def min_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(m, 3, 3) column rotations taking the directions ``a`` to ``b`` ((m, 3) float) by the
    shortest arc (a half turn about some perpendicular axis when they are opposite)."""
    a = a / np.maximum(np.linalg.norm(a, axis=1, keepdims=True), 1e-300)
    b = b / np.maximum(np.linalg.norm(b, axis=1, keepdims=True), 1e-300)
    v = np.cross(a, b)
    c = np.einsum("ij,ij->i", a, b)
    k = np.zeros((len(a), 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    k[:, 1, 0], k[:, 2, 0], k[:, 2, 1] = v[:, 2], -v[:, 1], v[:, 0]
    opposite = c < -1.0 + 1e-12
    scale = 1.0 / np.where(opposite, 1.0, 1.0 + c)
    r = np.eye(3) + k + (k @ k) * scale[:, None, None]
    if opposite.any():
        ao = a[opposite]
        guess = np.where(np.abs(ao[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        n = np.cross(ao, guess)
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        r[opposite] = 2.0 * n[:, :, None] * n[:, None, :] - np.eye(3)
    return r


def simulate(chains: HairChains, head: np.ndarray, fps: float, substeps: int) -> Simulation:
    """Run the springs under ``head``: (s * (f - 1) + 1, 4, 4) row-vector head transforms
    relative to the bind pose at every sub-step time (frame ``i`` at row ``s * i``, ``s`` =
    ``substeps``, frames ``1 / fps`` seconds apart). Returns the joints at every frame."""
    head = np.asarray(head, float)
    s = int(substeps)
    if s < 1 or fps <= 0:
        raise ValueError("substeps must be at least 1 and fps positive")
    if head.ndim != 3 or head.shape[1:] != (4, 4) or (len(head) - 1) % s:
        raise ValueError("head must be (substeps * (frames - 1) + 1, 4, 4)")
    n_frames = (len(head) - 1) // s + 1
    rest = np.asarray(chains.rest, float)
    n = len(rest)
    pos = np.zeros((n_frames, n, 3))
    rots = np.zeros((n_frames, n, 3, 3))
    if n == 0:
        return Simulation(pos, rots, s)
    starts, counts = chains.starts.astype(np.int64), chains.counts.astype(np.int64)
    depth = int(counts.max())
    # idx[c, d]: row of chain c's joint d (-1 past its tip)
    d_range = np.arange(depth)
    idx = np.where(d_range[None] < counts[:, None], starts[:, None] + d_range[None], -1)
    owner = np.zeros(n, np.int64)
    frac = np.zeros(n)
    for c, (a, k) in enumerate(zip(starts, counts)):
        owner[a : a + k] = c
        frac[a : a + k] = np.arange(k) / max(k - 1, 1)
    k_joint = chains.stiffness[owner] * (1.0 - (1.0 - TIP_STIFFNESS) * frac)
    center0 = np.asarray(chains.collider_center, float)
    big_r = float(chains.collider_radius)
    # Clearance of each joint from the head centre: the collider plus the joint's radius, but
    # never more than the joint's rest distance (a rest pose is always allowed).
    clear = np.minimum(big_r + chains.radius[owner], np.linalg.norm(rest - center0, axis=1))
    gdir = np.asarray(chains.gravity_dir, float)
    gain = chains.gravity * (GRAVITY / chains.meters_per_unit)
    dt = 1.0 / (fps * s)
    keep = np.exp(-chains.damping[owner] * dt)[:, None]  # velocity kept per step
    levels = []
    child = np.zeros(0, np.int64)
    parent = np.zeros(0, np.int64)
    for d in range(1, depth):
        on = np.flatnonzero(idx[:, d] >= 0)
        jj, pp = idx[on, d], idx[on, d - 1]
        gp = idx[on, d - 2] if d >= 2 else None
        levels.append((jj, pp, gp, np.linalg.norm(rest[jj] - rest[pp], axis=1)))
        child, parent = np.concatenate([child, jj]), np.concatenate([parent, pp])
    offset = rest[child] - rest[parent]
    k_bone = k_joint[child, None]
    # The rest pose is the hair's shape under gravity with the head at rest: gravity moves it
    # by how much the head turns it away from that (g less g turned with the head). Holding
    # only the share across each bone looks more physical, but soft curved chains then creep
    # (their tensions do not balance), so the whole of it is held.
    g_full = gain[owner[child], None] * gdir[owner[child]]
    keep_c = keep[child]
    roots = idx[:, 0]

    x = head[0][3, :3] + rest @ head[0][:3, :3]
    x_prev = x.copy()
    q = np.repeat(head[0][:3, :3].T[None], n, axis=0)
    pos[0], rots[0] = x, q
    carried_before = x.copy()
    for step in range(1, len(head)):
        m = head[step]
        carried = rest @ m[:3, :3] + m[3, :3]  # where each joint would be, rigid on the head
        x_prev_all = x.copy()
        x[roots] = carried[roots]
        # Each bone springs toward its rest direction turned with the head, pulling its two
        # joints alike (a conservative force: no flutter), under gravity less what the rest
        # pose holds.
        f = k_bone * (x[parent] + offset @ m[:3, :3] - x[child])
        accel = f + g_full - g_full @ m[:3, :3]
        accel_p = np.zeros_like(x)
        accel_p[parent] = -f  # chains do not branch: one child per parent
        # Inertia in the world; damping of the motion relative to the head only (the hair's
        # own friction: a head turning at a steady rate does not drag the hair behind it).
        moved_by = x[child] - x_prev[child]
        rigid_by = carried[child] - carried_before[child]
        moved = x[child] + rigid_by + (moved_by - rigid_by) * keep_c
        moved += (accel + accel_p[child]) * (dt * dt)
        x_prev = x_prev_all
        x[child] = moved
        carried_before = carried
        # Bone lengths and the head sphere, root to tip (each joint swings on its parent's
        # sphere).
        center = center0 @ m[:3, :3] + m[3, :3]
        for jj, pp, _, ln in levels:
            u = x[jj] - x[pp]
            norm = np.linalg.norm(u, axis=1, keepdims=True)
            fallback = (rest[jj] - rest[pp]) @ m[:3, :3] / ln[:, None]
            u = np.where(norm > 1e-300, u / np.maximum(norm, 1e-300), fallback)
            if big_r > 0:
                u = _clear_sphere(x[pp] - center, u, ln, clear[jj])
            x[jj] = x[pp] + u * ln[:, None]
        if step % s:
            continue
        # Joint rotations for the frame: each joint aims at its child, rolling no more than
        # its parent does; tips turn with their parent.
        qh = m[:3, :3].T
        q[roots] = qh
        for jj, pp, gp, _ in levels:
            q_above = np.broadcast_to(qh, (len(jj), 3, 3)) if gp is None else q[gp]
            aim = np.einsum("kij,kj->ki", q_above, rest[jj] - rest[pp])
            q[pp] = np.einsum("kij,kjl->kil", min_rotation(aim, x[jj] - x[pp]), q_above)
        tips = starts + counts - 1
        long = counts > 1
        q[tips[long]] = q[tips[long] - 1]
        pos[step // s], rots[step // s] = x, q
    return Simulation(pos, rots, s)


def _clear_sphere(e: np.ndarray, u: np.ndarray, length: np.ndarray, clear: np.ndarray):
    """Unit directions ``u`` ((k, 3)) from parents at ``e`` (relative to the sphere centre)
    turned just enough that ``|e + length * u| >= clear``, keeping their way round the head."""
    rho = np.linalg.norm(e, axis=1)
    ok_rho = rho > 1e-300
    e_hat = e / np.where(ok_rho, rho, 1.0)[:, None]
    cos_min = (clear**2 - rho**2 - length**2) / np.maximum(2.0 * length * rho, 1e-300)
    cos_u = np.einsum("ij,ij->i", u, e_hat)
    bad = ok_rho & (cos_u < cos_min)
    if not bad.any():
        return u
    u = u.copy()
    cm = np.minimum(cos_min[bad], 1.0)
    tangent = u[bad] - cos_u[bad, None] * e_hat[bad]
    tn = np.linalg.norm(tangent, axis=1, keepdims=True)
    fallback = np.cross(e_hat[bad], [[0.0, 0.0, 1.0]])
    fallback = np.where(np.linalg.norm(fallback, axis=1, keepdims=True) > 1e-6, fallback,
                        np.cross(e_hat[bad], [[1.0, 0.0, 0.0]]))  # fmt: skip
    tangent = np.where(tn > 1e-12, tangent / np.maximum(tn, 1e-300), fallback)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    u[bad] = cm[:, None] * e_hat[bad] + np.sqrt(1.0 - cm * cm)[:, None] * tangent
    return u
