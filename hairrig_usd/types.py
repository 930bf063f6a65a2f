"""Frozen dataclasses passed between the phases of the pipeline.

Every phase is a pure function from the previous phase's dataclass(es) to its own; arrays are
numpy, made read-only on construction, and no ``pxr`` type appears here. Index conventions:

* *original vertex / face*: as in the user's mesh prim (``HairMesh``);
* *vertex*: a welded vertex, an index into ``QuadMesh.points``;
* *quad*: a row of ``QuadMesh.quads``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

# Spring settings a user set: a parameter (standard library), also a prim's own (PrimSettings).
from .params import SpringOverrides as SpringOverrides


def frozen_array(a: np.ndarray | list | tuple, dtype: type | None = None) -> np.ndarray:
    """Return a read-only copy-free view of ``a`` (copied only when dtype conversion needs it)."""
    arr = np.asarray(a, dtype=dtype)
    if arr.flags.writeable:
        arr = arr.view()
        arr.flags.writeable = False
    return arr


def _freeze(obj: object, *names: str) -> None:
    d = obj.__dict__  # a frozen dataclass's fields, set as its generated __init__ does
    for name in names:
        value = d[name]
        if value.__class__ is np.ndarray:  # frozen_array's view, without its asarray
            if value.flags.writeable:
                value = value.view()
                value.flags.writeable = False
                d[name] = value
        elif isinstance(value, np.ndarray) and value.flags.writeable:
            d[name] = frozen_array(value)


Severity = Literal["info", "warning", "error"]


@dataclass(frozen=True)
class Diagnostic:
    """A non-fatal finding, returned with the result and printed by the CLI."""

    code: str  # short stable identifier, e.g. "faces-dropped"
    message: str
    severity: Severity = "warning"
    prim: str | None = None
    count: int | None = None


@dataclass(frozen=True)
class PrimSettings:
    """Per-prim settings, from the ``HairRigAPI`` schema when present (``None`` = use the CLI's)."""

    enabled: bool = True
    max_chains: int | None = None
    bone_length: float | None = None
    root_hint: tuple[float, float, float] | None = None  # world space
    # Spring settings of every chain of the prim (``hairRig:stiffness`` ...); None = default.
    springs: SpringOverrides | None = None


@dataclass(frozen=True)
class HairMesh:
    """One hair mesh prim as read from the stage, points in world space."""

    name: str  # prim path (or object name for adapters); used in messages
    points: np.ndarray  # (n, 3) float64
    face_counts: np.ndarray  # (m,) int64
    face_indices: np.ndarray  # (sum(face_counts),) int64
    settings: PrimSettings = field(default_factory=PrimSettings)
    display_name: str | None = None  # the prim's displayName: joint names are made from it
    # texture coordinates per face corner (the prim's ``st``), None when it has none
    uv: np.ndarray | None = None  # (sum(face_counts), 2) float64

    def __post_init__(self) -> None:
        _freeze(self, "points", "face_counts", "face_indices", "uv")

    @property
    def n_points(self) -> int:
        return int(self.points.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self.face_counts.shape[0])


@dataclass(frozen=True)
class QuadMesh:
    """The paper's intermediate model (§3.2 (1)): welded, cleaned, every face a quad.

    A lone triangle becomes a trapezoid stored as a quad with its apex repeated
    (``a, b, t, t``: the apex ``t`` is the vertex opposite the shortest edge ``a-b``), so its face
    core runs from the middle of ``a-b`` to the apex, as a pointed strand tip needs.
    """

    points: np.ndarray  # (p, 3) float64 welded vertex positions
    quads: np.ndarray  # (q, 4) int64 indices into points, consistent winding where possible
    vertex_map: np.ndarray  # (n,) int64 original vertex -> welded vertex
    quad_source: np.ndarray  # (q, 2) int64 original faces of each quad; second is -1 if one face
    face_quad: np.ndarray  # (m,) int64 original face -> quad, -1 when set aside
    face_twin: np.ndarray  # (m,) int64 original face a set-aside duplicate repeats, else -1
    stats: Mapping[str, float] = field(default_factory=dict)
    diagnostics: tuple[Diagnostic, ...] = ()

    def __post_init__(self) -> None:
        _freeze(self, "points", "quads", "vertex_map", "quad_source", "face_quad", "face_twin")

    @property
    def n_quads(self) -> int:
        return int(self.quads.shape[0])


@dataclass(frozen=True, init=False)
class Belt:
    """A strip of quads linked across node edges (§3.2 (2)), in strip order.

    ``node_edges[i]`` is the edge by which ``faces[i]`` is entered and ``node_edges[i + 1]`` the
    edge by which it is left, each as a (welded) vertex pair; a trapezoid tip's far edge repeats one
    vertex. ``closed`` marks a ring whose last node edge is its first.
    """

    faces: np.ndarray  # (k,) int64 quads
    node_edges: np.ndarray  # (k + 1, 2) int64 vertex pairs
    closed: bool = False

    def __init__(self, faces: np.ndarray, node_edges: np.ndarray, closed: bool = False) -> None:
        # A mesh has thousands of belts, most made of read-only views: the fields go straight
        # into the instance's dict (what the generated frozen __init__ does, less its
        # overhead), and only arrays still writeable (or not plain arrays) are frozen.
        d = self.__dict__
        d["faces"], d["node_edges"], d["closed"] = faces, node_edges, closed
        if (
            faces.__class__ is not np.ndarray
            or node_edges.__class__ is not np.ndarray
            or faces.flags.writeable
            or node_edges.flags.writeable
        ):
            _freeze(self, "faces", "node_edges")

    @property
    def n_faces(self) -> int:
        return int(self.faces.shape[0])


@dataclass(frozen=True)
class Belts:
    """All belts of one mesh: a partition of its quads."""

    belts: tuple[Belt, ...]
    face_belt: np.ndarray  # (q,) int64 belt of each quad
    # Belts side by side in one open card, in order across it (only groups of two or more).
    sheets: tuple[tuple[int, ...], ...] = ()
    stats: Mapping[str, float] = field(default_factory=dict)
    diagnostics: tuple[Diagnostic, ...] = ()

    def __post_init__(self) -> None:
        _freeze(self, "face_belt")


@dataclass(frozen=True)
class Pillar:
    """Belts ringing one bundle, merged into a tube (§3.2 (3)).

    ``centers[s]`` is the centroid of the node face at station ``s`` (in the member belts' strip
    order, not yet oriented root to tip) and ``radii[s]`` its mean radius.
    """

    belts: tuple[int, ...]
    centers: np.ndarray  # (s, 3) float64
    radii: np.ndarray  # (s,) float64

    def __post_init__(self) -> None:
        _freeze(self, "centers", "radii")


@dataclass(frozen=True)
class Pillars:
    pillars: tuple[Pillar, ...]
    belt_pillar: np.ndarray  # (n_belts,) int64 pillar of each belt, -1 if it stays a belt
    stats: Mapping[str, float] = field(default_factory=dict)
    diagnostics: tuple[Diagnostic, ...] = ()

    def __post_init__(self) -> None:
        _freeze(self, "belt_pillar")


# How a chain's centre line was found: the paper's clean strands ("belt", "sheet", "pillar"),
# level sets of a lock ("lock"), or a hair ball's single bone ("blob").
StrandKind = Literal["belt", "sheet", "pillar", "blob", "lock"]


@dataclass(frozen=True)
class Lock:
    """One lock a rigger sees (or one finger of a lock that forks), root at the scalp.

    ``line`` runs from the root region to the free end through the centroids of the lock's
    cross-sections (or along the paper's strand where the lock is exactly one), ``widths`` the
    lock's width across at each of its points.
    """

    kind: StrandKind
    piece: int  # connected piece of the welded surface it lies on
    line: np.ndarray  # (s, 3) float, root first
    widths: np.ndarray  # (s,) float
    quads: np.ndarray  # (k,) int quads it owns
    root_method: str  # how its root region was found
    # where it leaves the scalp cap it hangs from (its line starts up on the cap), or None
    cap_edge: np.ndarray | None = None  # (3,) float

    def __post_init__(self) -> None:
        _freeze(self, "line", "widths", "quads", "cap_edge")

    @property
    def width(self) -> float:
        """The median width: ``np.median``'s middle value (the mean of the two middle ones
        for an even count), from one partition without its overhead."""
        w = self.widths
        n = len(w)
        if n == 0:
            return 0.0
        if n < 3 or np.isnan(w).any():
            return float(np.median(w))
        k = n // 2
        if n % 2:
            return float(np.partition(w, k)[k])
        part = np.partition(w, (k - 1, k))
        return float((part[k - 1] + part[k]) / 2.0)


@dataclass(frozen=True)
class Locks:
    """The locks of one mesh and the ownership of its quads."""

    locks: tuple[Lock, ...]
    quad_lock: np.ndarray  # (q,) int index into ``locks``, -1 = rigid on the head
    quad_piece: np.ndarray  # (q,) int connected piece of each quad (-1: set apart)
    cap_quads: np.ndarray  # (k,) int quads of a scalp cap (rigid; other locks start on it)
    stats: Mapping[str, float] = field(default_factory=dict)
    diagnostics: tuple[Diagnostic, ...] = ()

    def __post_init__(self) -> None:
        _freeze(self, "quad_lock", "quad_piece", "cap_quads")


@dataclass(frozen=True)
class Chain:
    """One unbranched bone chain, root (scalp end) first, ending in an end joint at the tip."""

    mesh: int  # index of the HairMesh it belongs to
    kind: StrandKind
    belts: tuple[int, ...]  # the belts whose faces it owns
    joints: np.ndarray  # (j, 3) float64 world positions, root first, end joint last
    label: str  # readable stem for joint names, unique across the rig, e.g. "bangs_2"
    # The strand's centre line the joints were placed on (root first) and each joint's
    # arc-length position along it; skin weights measure positions along this line.
    line: np.ndarray | None = None  # (s, 3) float64
    joint_at: np.ndarray | None = None  # (j,) float64, 0 at the root, increasing
    width: float = 0.0  # across the strand (tube diameter, card width)
    root_method: str = ""  # how its root end was chosen
    quads: np.ndarray | None = None  # (k,) int64 quads of its mesh it owns
    # arc position along ``line`` where its lock leaves the rigid scalp cap it hangs from
    # (its skin is held on the cap there and handed to the chain below), or None
    hold_at: float | None = None
    # its skin lies all round its line (a tube, a tail), not across it (a card, a ribbon)
    round: bool = False

    def __post_init__(self) -> None:
        _freeze(self, "joints", "line", "joint_at", "quads")

    @property
    def shape(self) -> str:
        """What the chain's skin is like, for settings that depend on it (springs, the blend):
        ``"pillar"`` round (a pillar or a round lock), ``"sheet"`` one band of a wide card,
        ``"belt"`` a card, ribbon or flat lock, ``"blob"`` a hair ball."""
        if self.round or self.kind == "pillar":
            return "pillar"
        return "belt" if self.kind == "lock" else self.kind

    @property
    def n_joints(self) -> int:
        return int(self.joints.shape[0])


@dataclass(frozen=True)
class Chains:
    """The chains of one mesh and the ownership of its quads."""

    chains: tuple[Chain, ...]
    quad_chain: np.ndarray  # (q,) int64 index into ``chains``, -1 = rigid on the hair root joint
    root_method: str  # how the root end was chosen, for the report
    stats: Mapping[str, float] = field(default_factory=dict)
    diagnostics: tuple[Diagnostic, ...] = ()

    def __post_init__(self) -> None:
        _freeze(self, "quad_chain")


@dataclass(frozen=True)
class Skeleton:
    """The joints of the whole rig; world-space bind matrices in Gf's row-vector convention."""

    joints: tuple[str, ...]  # joint paths, parents before children ("hair_root/bangs_0_0")
    parents: np.ndarray  # (j,) int64, -1 for the root joint
    bind: np.ndarray  # (j, 4, 4) float64 world-space bind transforms

    def __post_init__(self) -> None:
        _freeze(self, "parents", "bind")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(j.rsplit("/", 1)[-1] for j in self.joints)


@dataclass(frozen=True)
class Weights:
    """Skin weights of one mesh per *original* vertex, heaviest first, rows summing to 1."""

    indices: np.ndarray  # (n, k) int32 joint indices into Skeleton.joints
    weights: np.ndarray  # (n, k) float32

    def __post_init__(self) -> None:
        _freeze(self, "indices", "weights")

    @property
    def influences(self) -> int:
        return int(self.indices.shape[1])


@dataclass(frozen=True)
class MeshRig:
    """Everything the pipeline found for one hair mesh."""

    mesh: HairMesh
    quads: QuadMesh
    belts: Belts
    pillars: Pillars
    locks: Locks
    chains: Chains
    weights: Weights
    seconds: Mapping[str, float]
    diagnostics: tuple[Diagnostic, ...] = ()


@dataclass(frozen=True)
class Rig:
    """The result of the pipeline over all hair meshes: one skeleton, weights per mesh."""

    meshes: tuple[MeshRig, ...]
    skeleton: Skeleton
    head_center: np.ndarray  # (3,) float64
    root_method: str
    diagnostics: tuple[Diagnostic, ...] = ()
    springs: Springs | None = None  # spring settings per chain (set by pipeline.run)

    def __post_init__(self) -> None:
        _freeze(self, "head_center")

    @property
    def chains(self) -> tuple[Chain, ...]:
        return tuple(c for m in self.meshes for c in m.chains.chains)


@dataclass(frozen=True)
class SpringSettings:
    """Secondary-motion settings of one chain: a damped spring pulling each joint back to where
    its rest pose puts it relative to its parent bone.

    ``stiffness`` (1/s², the spring's acceleration per unit of displacement: natural frequency
    ``sqrt(stiffness) / 2π`` Hz) at the chain's root, easing to half at its tip; ``damping``
    (1/s) on each joint's velocity; ``gravity`` a factor of 9.81 m/s² along ``gravity_dir``
    (a world unit vector; the rest pose is taken as already hanging under it, so gravity moves a
    chain only when the head turns it away from its rest orientation); ``radius`` the collision
    radius of its joints in scene units.
    """

    stiffness: float
    damping: float
    gravity: float
    gravity_dir: tuple[float, float, float]
    radius: float


@dataclass(frozen=True)
class Springs:
    """Spring settings of every chain of a rig (``chains[i]`` for ``Rig.chains[i]``) and the
    head collider: a sphere of ``collider_radius`` around ``collider_center`` (world)."""

    chains: tuple[SpringSettings, ...]
    collider_center: np.ndarray  # (3,) float64 world
    collider_radius: float
    kinds: tuple[str, ...] = ()  # chain kind of each entry, for reports

    def __post_init__(self) -> None:
        _freeze(self, "collider_center")


@dataclass(frozen=True)
class CharacterSkeleton:
    """A character's own Skeleton as the stage holds it (facts read from the stage, not user
    parameters): what a rig is hung from instead of a skeleton of its own.

    ``bind`` is skeleton space (as authored), ``rest`` parent-local (derived from ``bind``
    where the stage authors none, ``rest_authored`` False); ``skel_to_world`` the Skeleton
    prim's transform at the time the hair was read. ``head`` indexes ``joints``; ``springs``
    are joints the file marks as spring bones (VRM), ``head_method`` how the head was found.
    """

    path: str  # the Skeleton prim
    joints: tuple[str, ...]  # joint tokens, parents before children
    parents: np.ndarray  # (j,) int64, -1 for a root
    bind: np.ndarray  # (j, 4, 4) float64 skeleton-space bind transforms (row vectors)
    rest: np.ndarray  # (j, 4, 4) float64 parent-local rest transforms
    skel_to_world: np.ndarray  # (4, 4) float64
    head: int
    head_method: str
    rest_authored: bool = True
    springs: tuple[int, ...] = ()
    joint_names: tuple[str, ...] | None = None  # the Skeleton's jointNames, when authored

    def __post_init__(self) -> None:
        _freeze(self, "parents", "bind", "rest", "skel_to_world")

    @property
    def leaves(self) -> tuple[str, ...]:
        return tuple(j.rsplit("/", 1)[-1] for j in self.joints)

    @property
    def head_path(self) -> str:
        return self.joints[self.head]

    @property
    def bind_world(self) -> np.ndarray:
        """(j, 4, 4) world bind transforms."""
        return np.einsum("kij,jl->kil", self.bind, self.skel_to_world)


@dataclass(frozen=True)
class Skin:
    """A mesh's skinning on a character's skeleton as the stage holds it, per original vertex:
    ``indices`` (n, k) into ``CharacterSkeleton.joints`` (a mesh's own ``skel:joints`` order
    already mapped), ``weights`` (n, k), as authored (rigid bindings spread per vertex)."""

    indices: np.ndarray  # (n, k) int64
    weights: np.ndarray  # (n, k) float32

    def __post_init__(self) -> None:
        _freeze(self, "indices", "weights")
