"""Parameters of each phase, in one place; lengths relative to the hair's size are fractions of
the bounding-box diagonal of all hair meshes together (``diag``)."""

from __future__ import annotations

from dataclasses import dataclass, field


def resolve_length(value: float | str | None, diag: float) -> float | None:
    """Scene units from a number, or from ``"N%"`` of ``diag``; None stays None."""
    if value is None:
        return None
    if isinstance(value, str):
        text = value.strip()
        if text.endswith("%"):
            return float(text[:-1]) / 100.0 * diag
        return float(text)
    return float(value)


@dataclass(frozen=True)
class PreprocessParams:
    weld_tolerance: float = 1e-4  # fraction of diag; vertices closer than this are one vertex
    drop_duplicates: bool = True  # set aside faces repeating another face (either winding)
    bump_tolerance: float = 0.0  # fraction of diag; 0 disables the removal of fine bumps
    max_hausdorff: float = 0.005  # fraction of diag the preprocessed surface may deviate
    pair_min_quality: float = 0.35  # lowest rectangularity (0..1) a tri pair may have
    pair_max_fold_deg: float = 40.0  # largest fold between two paired triangles


@dataclass(frozen=True)
class BeltParams:
    max_turn_deg: float = 60.0  # largest turn between consecutive face cores
    max_fold_deg: float = 75.0  # largest fold between consecutive face normals
    split_rule: bool = True  # the paper's rule: split B2 where B1's end node edge is B2's side
    # A belt may enter a quad across what would be its side edge when the core it then takes is
    # at least this fraction of the quad's longer core (0: always; see stages/belts.py).
    min_core_ratio: float = 0.0
    split_min_faces: int = 2  # B1 needs this many quads for its end to split B2 (paper: 1)
    # A seed grows along its shorter core when the smooth strip that way is this many times
    # longer than along its face core (dense ribbons, tubes of short quads); 0 = paper's rule.
    other_core_ratio: float = 3.0


@dataclass(frozen=True)
class PillarParams:
    enabled: bool = True
    engine: str = "auto"  # "triangle", "earclip" (licence-free) or "auto" (triangle if importable)
    min_roundness: float = 0.45  # isoperimetric quotient a merged region must reach
    # Two regions merge while the union keeps this fraction of the rounder part's roundness (1 =
    # only strictly rounder unions: jittered round loops then stay split; 0.9 splits a 3:1
    # cross-section in 2-3, 5:1 in 3-5).
    merge_ratio: float = 0.9


@dataclass(frozen=True)
class LockParams:
    """How the hair is cut into locks (``stages/locks.py``); lengths are fractions of diag."""

    # A free end is a lock of its own (or a finger) when it hangs this far, and min_aspect x
    # its width, past where it parts from a longer branch.
    min_length: float = 0.05
    min_aspect: float = 0.5
    # ... except that a fork into parts about as wide as where they part (less than fork_ratio
    # times narrower: fingers, the corners of a card's free edge) reaches fork_aspect x that
    fork_aspect: float = 0.0
    fork_ratio: float = 2.5
    min_piece: float = 0.02  # smaller pieces ride rigidly on the head
    root_band: float = 0.01  # root region: potential within this x the piece's size of its least
    # A root region in a piece's middle stands when its potential lies this x the piece's
    # reach below its most root-like free end (a lock over the crown); else that end is root.
    split_margin: float = 0.15
    touch: float = 0.01  # pieces this close touch (a lock starting on a scalp cap)
    slab: float = 0.01  # level-set spacing ...
    min_slabs: int = 8  # ... but at least this many along a piece
    max_slabs: int = 64  # ... and at most this many
    geodesics: str = "auto"  # "heat" (potpourri3d), "graph" (Dijkstra) or "auto"
    robust_heat: bool = True  # the heat method on an intrinsic (mollified) triangulation
    smooth: int = 4  # Laplacian passes over a level-set centre line (its ends stay put)
    # Locks lying on one another (layered sheets) are one when their lines run this x their
    # mean width apart or nearer (locks side by side are about one width apart).
    max_bands: int = 8  # chains across a lock wide for its length, at most
    cap_lead: float = 2.0  # a chain below a cap starts this many lock widths above its edge
    merge_layers: bool = True
    layer_closeness: float = 0.35
    strand_lines: bool = True  # a lock that is exactly one clean strand takes its centre line


@dataclass(frozen=True)
class ChainParams:
    head_center: tuple[float, float, float] | None = None  # world; None = estimate
    # Lengths a user sets are scene units, or a string "N%" of the hair's bounding-box diagonal.
    # The bone count is set by accuracy: joints are kept in order of significance while the
    # chain strays more than ``tolerance`` from the lock's centre line (None: keep them all),
    # and no bone is longer than ``max_bone_length``, so long locks still bend. "auto" is
    # AUTO_TOLERANCE / AUTO_MAX_BONE, unless ``bone_length`` asks for even bones instead.
    tolerance: float | str | None = "auto"  # largest chain-to-centre-line deviation
    max_bone_length: float | str | None = "auto"
    bone_length: float | str | None = None  # resample joints to this spacing
    max_joints: int | None = None  # per chain, end joint included
    max_chains: int | None = None  # global budget over all meshes
    smooth: int = 0  # Laplacian smoothing passes over joint positions
    sheet_max_aspect: float = 0.5  # a sheet narrower than this x its length gets one chain
    min_strand_length: float = 0.02  # fraction of diag; shorter strands ride on the root joint
    # Closed round pieces (hair balls, buns) at least min_strand_length across: "bone" gives
    # each a single bone from where it attaches through its centre, "rigid" rides them on the
    # hair root joint.
    blobs: str = "bone"
    # Filled by rig() from the stage, not by users: a head joint of a Skeleton already there
    # (world position; used when neither head_center nor a rootHint is given) and the stage's
    # up axis (a world vector; None = unknown, roots then follow distance alone).
    head_joint: tuple[float, float, float] | None = None
    head_joint_name: str | None = None
    up: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if self.blobs not in ("bone", "rigid"):
            from .errors import HairRigError

            raise HairRigError(f"ChainParams.blobs must be 'bone' or 'rigid', got {self.blobs!r}")


AUTO_TOLERANCE = "1%"
AUTO_MAX_BONE = "15%"


def joint_spacing(params: ChainParams, diag: float) -> tuple[float | None, float | None]:
    """The tolerance and longest bone of ``params`` in scene units (None: not applied)."""
    even = params.bone_length is not None
    tol = params.tolerance
    longest = params.max_bone_length
    if tol == "auto":
        tol = None if even else AUTO_TOLERANCE
    if longest == "auto":
        longest = None if even else AUTO_MAX_BONE
    return resolve_length(tol, diag), resolve_length(longest, diag)


@dataclass(frozen=True)
class WeightParams:
    max_influences: int = 4
    blend: float = 1.0  # fraction of the child bone over which a joint hands over to it
    min_blend_widths: float = 5.0  # ... but a tube over at least this many thicknesses


@dataclass(frozen=True)
class RigParams:
    preprocess: PreprocessParams = field(default_factory=PreprocessParams)
    belts: BeltParams = field(default_factory=BeltParams)
    pillars: PillarParams = field(default_factory=PillarParams)
    locks: LockParams = field(default_factory=LockParams)
    chains: ChainParams = field(default_factory=ChainParams)
    weights: WeightParams = field(default_factory=WeightParams)
