"""Spring settings per chain: defaults from each chain's kind, length and thickness.

Short stiff bangs, loose long tails: a chain's natural frequency falls with the square root of
its length in metres, as a pendulum's does, from a base frequency per kind at 15 cm, and rises
with its thickness (a chain as thick as a fifth of its length is 20% stiffer). Damping is a
ratio of critical per kind. A prim's own ``HairRigAPI`` spring attributes win over the command
line's settings, and those over these defaults.

The head collider is a sphere round the head centre, just inside the scalp: 90% of the 10th
percentile of the chain roots' distances from the centre.

:func:`vrm_values` maps the settings onto VRM spring-bone numbers (VRM 0.x
``secondaryAnimation``, ``VRMC_springBone``), whose solver is stepped once per engine frame.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..params import SpringParams
from ..types import Chain, SpringOverrides, Springs, SpringSettings

GRAVITY = 9.81  # m/s²
REFERENCE_LENGTH = 0.15  # metres: the length at which a kind has its base frequency
# kind: (base frequency in Hz at 15 cm, damping ratio, gravity factor)
KIND_DEFAULTS: dict[str, tuple[float, float, float]] = {
    "belt": (1.6, 0.5, 1.0),  # cards and ribbons: bangs, side locks
    "sheet": (1.4, 0.5, 1.0),  # one of several chains across a wide card
    "pillar": (1.1, 0.4, 1.0),  # tubes: tails, braids, thick locks
    "blob": (2.5, 0.6, 0.5),  # hair balls and buns: one jiggle bone
}
MIN_HZ, MAX_HZ = 0.3, 6.0
TIP_STIFFNESS = 0.5  # share of the root's stiffness left at a chain's tip
VRM_FPS = 60.0  # the engine frame rate VRM spring numbers are set for
VRM_MAX_SAG = 0.2  # VRM gravityPower at most this share of stiffness (see vrm_values)


def chain_length(joints: np.ndarray) -> float:
    """Length of a joint polyline ((j, 3) float) in its own units."""
    return float(np.linalg.norm(np.diff(joints, axis=0), axis=1).sum()) if len(joints) > 1 else 0.0


def default_settings(
    kind: str, length: float, width: float, meters_per_unit: float, down: np.ndarray
) -> SpringSettings:
    """The defaults for a chain of ``kind``, ``length`` and ``width`` (scene units)."""
    hz0, zeta, gravity = KIND_DEFAULTS.get(kind, KIND_DEFAULTS["belt"])
    metres = max(length * meters_per_unit, 0.02)
    thick = min(width / length, 0.5) if length > 0 else 0.0
    hz = float(np.clip(hz0 * np.sqrt(REFERENCE_LENGTH / metres) * (1.0 + thick), MIN_HZ, MAX_HZ))
    omega = 2.0 * np.pi * hz
    radius = 0.5 * width if width > 0 else 0.02 * length
    radius = float(min(radius, 0.25 * length))
    return SpringSettings(
        stiffness=float(omega * omega),
        damping=float(2.0 * zeta * omega),
        gravity=gravity,
        gravity_dir=tuple(float(v) + 0.0 for v in down),  # no -0.0
        radius=radius,
    )


def _apply(base: SpringSettings, o: SpringOverrides | None) -> SpringSettings:
    if o is None:
        return base
    gdir = base.gravity_dir
    if o.gravity_dir is not None:
        g = np.asarray(o.gravity_dir, float)
        n = float(np.linalg.norm(g))
        gdir = tuple(float(v) for v in g / n) if n > 0 else gdir
    return SpringSettings(
        stiffness=base.stiffness if o.stiffness is None else float(o.stiffness),
        damping=base.damping if o.damping is None else float(o.damping),
        gravity=base.gravity if o.gravity is None else float(o.gravity),
        gravity_dir=gdir,
        radius=base.radius if o.radius is None else float(o.radius),
    )


def rig_springs(
    chains: Sequence[Chain],
    prim_overrides: Sequence[SpringOverrides | None],
    head_center: np.ndarray,
    params: SpringParams,
    up: tuple[float, float, float] | None,
) -> Springs:
    """Settings of every chain (``prim_overrides[c.mesh]`` for chain ``c``) and the collider."""
    up_v = np.asarray(up if up is not None else (0.0, 1.0, 0.0), float)
    down = -up_v / (np.linalg.norm(up_v) or 1.0)
    out = []
    for c in chains:
        base = default_settings(
            c.shape, chain_length(c.joints), c.width, params.meters_per_unit, down
        )
        mine = prim_overrides[c.mesh] if c.mesh < len(prim_overrides) else None
        wanted = mine.over(params.overrides) if mine is not None else params.overrides
        out.append(_apply(base, wanted))
    center = np.asarray(head_center, float)
    roots = np.array([c.joints[0] for c in chains]).reshape(-1, 3)
    radius = 0.0
    if len(roots):
        radius = 0.9 * float(np.percentile(np.linalg.norm(roots - center, axis=1), 10))
    return Springs(tuple(out), center, radius, tuple(c.shape for c in chains))


def joint_stiffness(stiffness: float, n_joints: int) -> np.ndarray:
    """(n_joints,) float: the chain's stiffness eased from the root to ``TIP_STIFFNESS`` of it
    at the tip."""
    s = np.linspace(0.0, 1.0, n_joints) if n_joints > 1 else np.zeros(n_joints)
    return stiffness * (1.0 - (1.0 - TIP_STIFFNESS) * s)


def vrm_values(
    s: SpringSettings, joints: np.ndarray, meters_per_unit: float = 1.0
) -> dict[str, np.ndarray]:
    """VRM spring-bone numbers per joint of a chain (``joints`` (j, 3) float, scene units).

    VRM moves a bone's tail each engine frame (dt = 1/60 s) by ``stiffness * dt`` along its rest
    direction and ``gravityPower * dt`` along gravity, and keeps ``1 - dragForce`` of its last
    move: accelerations ``stiffness * angle / dt`` and ``gravityPower / dt``, where ours are
    ``k * bone length * angle`` and ``9.81 * gravity``. VRM has no rest balance, so gravity
    would make a chain sag at rest by about ``gravityPower / stiffness`` radians: gravityPower is
    held to a fifth of the stiffness (about 11 degrees at most).

    Returns arrays of length j (the last, the tail, repeats the bone before it): ``stiffness``,
    ``dragForce``, ``gravityPower``, ``hitRadius`` (metres).
    """
    joints = np.asarray(joints, float)
    n = len(joints)
    dt = 1.0 / VRM_FPS
    bones = np.linalg.norm(np.diff(joints, axis=0), axis=1) * meters_per_unit
    bones = np.append(bones, bones[-1] if len(bones) else 0.0)
    stiff = joint_stiffness(s.stiffness, n) * bones * dt
    gravity = np.minimum(s.gravity * GRAVITY * dt, VRM_MAX_SAG * stiff)
    drag = np.full(n, 1.0 - np.exp(-s.damping * dt))
    return {
        "stiffness": np.clip(stiff, 0.0, 4.0),
        "dragForce": np.clip(drag, 0.0, 1.0),
        "gravityPower": np.clip(gravity, 0.0, 2.0),
        "hitRadius": np.full(n, max(s.radius * meters_per_unit, 0.0)),
    }
