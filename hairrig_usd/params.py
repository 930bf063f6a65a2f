"""Parameters of each phase, in one place; lengths relative to the hair's size are fractions of
the bounding-box diagonal of all hair meshes together (``diag``).

Every parameter class checks itself on construction (type, range, finiteness, a known engine
that is installed) and raises :class:`~hairrig_usd.errors.UsageError` naming the field and its
command-line option, so a bad setting fails before anything is read or written instead of being
clamped, ignored or tripping a phase later. Standard library only (plus the triangulation module
when an engine other than ``auto`` is asked for).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from numbers import Integral, Real

from .errors import UsageError

# The command-line option of each field, named in messages.
_OPTIONS = {
    "PreprocessParams.weld_tolerance": "--weld-tolerance",
    "PillarParams.enabled": "--no-pillars",
    "PillarParams.engine": "--pillar-engine",
    "ChainParams.head_center": "--head-center",
    "ChainParams.head_near": "--head-near",
    "ChainParams.tolerance": "--tolerance",
    "ChainParams.max_bone_length": "--max-bone-length",
    "ChainParams.bone_length": "--bone-length",
    "ChainParams.max_joints": "--max-joints",
    "ChainParams.max_chains": "--max-chains",
    "ChainParams.smooth": "--smooth",
    "ChainParams.sheet_max_aspect": "--sheet-aspect",
    "ChainParams.blobs": "--blobs",
    "WeightParams.max_influences": "--max-influences",
    "SpringOverrides.stiffness": "--stiffness",
    "SpringOverrides.damping": "--damping",
    "SpringOverrides.gravity": "--gravity",
    "SpringOverrides.gravity_dir": "--gravity-dir",
    "SpringOverrides.radius": "--collision-radius",
}


def _fail(obj: object, name: str, requirement: str, value: object) -> None:
    key = f"{type(obj).__name__}.{name}"
    option = _OPTIONS.get(key)
    raise UsageError(f"{key}{f' ({option})' if option else ''} {requirement}, got {value!r}")


def _is_int(v: object) -> bool:
    return isinstance(v, Integral) and not isinstance(v, bool)


def _is_real(v: object) -> bool:
    return isinstance(v, Real) and not isinstance(v, bool) and math.isfinite(float(v))


def _int(obj: object, name: str, low: int, *, optional: bool = False) -> None:
    v = getattr(obj, name)
    if v is None and optional:
        return
    if not _is_int(v) or v < low:
        _fail(obj, name, f"must be a whole number of at least {low}", v)


def _real(
    obj: object,
    name: str,
    low: float = -math.inf,
    high: float = math.inf,
    *,
    above: bool = False,
) -> None:
    """A finite number in [low, high] (in (low, high] when ``above``)."""
    v = getattr(obj, name)
    if not _is_real(v) or (v <= low if above else v < low) or v > high:
        bounds = (
            f"in {'(' if above else '['}{low:g}, {high:g}]"
            if high < math.inf
            else (f"above {low:g}" if above else f"at least {low:g}")
        )
        _fail(obj, name, f"must be a finite number {bounds}", v)


def _bool(obj: object, name: str) -> None:
    v = getattr(obj, name)
    if not isinstance(v, bool):
        _fail(obj, name, "must be True or False", v)


def _choice(obj: object, name: str, choices: tuple[str, ...]) -> None:
    v = getattr(obj, name)
    if not isinstance(v, str) or v not in choices:
        _fail(obj, name, f"must be one of {', '.join(map(repr, choices))}", v)


def _length(obj: object, name: str, *, auto: bool = False) -> None:
    """None, a positive finite length, or a string ``"N%"`` (or ``"N"``) with N positive; with
    ``auto``, also ``"auto"`` (a default that follows other settings)."""
    v = getattr(obj, name)
    if v is None or (auto and v == "auto"):
        return
    number: object = v
    if isinstance(v, str):
        text = v.strip()
        try:
            number = float(text[:-1] if text.endswith("%") else text)
        except ValueError:
            number = None
    if not _is_real(number) or number <= 0:
        _fail(obj, name, "must be a positive length or a string 'N%' of the hair's size", v)


def _point(obj: object, name: str, *, nonzero: bool = False) -> None:
    """None or three finite numbers, stored as a tuple of floats."""
    v = getattr(obj, name)
    if v is None:
        return
    try:
        xyz = tuple(v)
    except TypeError:
        xyz = ()
    if len(xyz) != 3 or not all(_is_real(c) for c in xyz):
        _fail(obj, name, "must be three finite numbers (x, y, z)", v)
    if nonzero and not any(float(c) for c in xyz):
        _fail(obj, name, "must not be the zero vector", v)
    object.__setattr__(obj, name, tuple(float(c) for c in xyz))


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
    # Where the mesh has UVs, the weld leaves apart two islands meeting along their length,
    # each at least this long (fraction of diag): cards side by side (geometry.uv.seams_apart)
    uv_seams: bool = True
    uv_seam_length: float = 0.05

    def __post_init__(self) -> None:
        for name in ("weld_tolerance", "bump_tolerance", "max_hausdorff", "uv_seam_length"):
            _real(self, name, 0, 1)
        _bool(self, "drop_duplicates")
        _bool(self, "uv_seams")
        _real(self, "pair_min_quality", 0, 1)
        _real(self, "pair_max_fold_deg", 0, 180)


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

    def __post_init__(self) -> None:
        _real(self, "max_turn_deg", 0, 180)
        _real(self, "max_fold_deg", 0, 180)
        _bool(self, "split_rule")
        _real(self, "min_core_ratio", 0, 1)
        _int(self, "split_min_faces", 1)
        _real(self, "other_core_ratio", 0)


@dataclass(frozen=True)
class PillarParams:
    enabled: bool = True
    engine: str = "auto"  # "triangle", "earclip" (licence-free) or "auto" (triangle if importable)
    min_roundness: float = 0.45  # isoperimetric quotient a merged region must reach
    # Two regions merge while the union keeps this fraction of the rounder part's roundness (1 =
    # only strictly rounder unions: jittered round loops then stay split; 0.9 splits a 3:1
    # cross-section in 2-3, 5:1 in 3-5).
    merge_ratio: float = 0.9

    def __post_init__(self) -> None:
        _bool(self, "enabled")
        if self.engine != "auto":  # only then is the triangulation module needed
            from .geometry.triangulate import ENGINES, has_triangle

            _choice(self, "engine", ENGINES)
            if self.engine == "triangle" and not has_triangle():
                _fail(self, "engine", "is not installed (pip install triangle; or use 'earclip')",
                      self.engine)  # fmt: skip
        _real(self, "min_roundness", 0, 1)
        _real(self, "merge_ratio", 0, 1)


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
    heat_limit: int = 60_000  # "auto": heat up to this many vertices, Dijkstra above
    smooth: int = 4  # Laplacian passes over a level-set centre line (its ends stay put)
    max_bands: int = 8  # chains across a lock wide for its length, at most
    cap_lead: float = 2.0  # a chain below a cap starts this many lock widths above its edge
    # Locks lying on one another (layered sheets) are one when their lines run this x the
    # narrower one's width apart or nearer across their width (locks side by side are about one
    # width apart) and layer_depth x it off their faces (stacked cards lie a gap or a few apart)
    merge_layers: bool = True
    layer_closeness: float = 0.35
    layer_depth: float = 0.5
    strand_lines: bool = True  # a lock that is exactly one clean strand takes its centre line

    def __post_init__(self) -> None:
        for name in ("min_length", "min_piece", "root_band", "split_margin", "touch", "slab"):
            _real(self, name, 0, 1)
        for name in ("min_aspect", "fork_aspect", "cap_lead", "layer_closeness", "layer_depth"):
            _real(self, name, 0)
        _real(self, "fork_ratio", 1)
        _int(self, "min_slabs", 1)
        _int(self, "max_slabs", 1)
        if self.max_slabs < self.min_slabs:
            _fail(self, "max_slabs", f"must be at least min_slabs ({self.min_slabs})",
                  self.max_slabs)  # fmt: skip
        _int(self, "smooth", 0)
        _int(self, "max_bands", 1)
        _int(self, "heat_limit", 0)
        _choice(self, "geodesics", ("auto", "heat", "graph"))
        for name in ("robust_heat", "merge_layers", "strand_lines"):
            _bool(self, name)


@dataclass(frozen=True)
class ChainParams:
    head_center: tuple[float, float, float] | None = None  # world; None = estimate
    # roughly where the head is (a head bone, a guess): the estimate searches around it
    head_near: tuple[float, float, float] | None = None
    # Lengths a user sets are scene units, or a string "N%" of the hair's bounding-box diagonal.
    # The bone count is set by accuracy: joints are kept in order of significance while the
    # chain strays more than ``tolerance`` from the lock's centre line (None: keep them all),
    # and no bone is longer than ``max_bone_length``, so long locks still bend. "auto" is
    # AUTO_TOLERANCE / AUTO_MAX_BONE, unless ``bone_length`` asks for even bones instead; the
    # auto tolerance is also never below AUTO_TOLERANCE_EDGES of the lock's median edge, nor
    # AUTO_TOLERANCE_WIDTHS of its width.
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
        _point(self, "head_center")
        _point(self, "head_near")
        if self.head_center is not None and self.head_near is not None:
            _fail(self, "head_near", "cannot be given with --head-center", self.head_near)
        _length(self, "tolerance", auto=True)
        _length(self, "max_bone_length", auto=True)
        _length(self, "bone_length")
        _int(self, "max_joints", 2, optional=True)  # a chain is at least a root and an end
        _int(self, "max_chains", 1, optional=True)
        _int(self, "smooth", 0)
        _real(self, "sheet_max_aspect", 0, above=True)
        _real(self, "min_strand_length", 0, 1)
        _choice(self, "blobs", ("bone", "rigid"))
        _point(self, "head_joint")
        if self.head_joint_name is not None and not isinstance(self.head_joint_name, str):
            _fail(self, "head_joint_name", "must be a string", self.head_joint_name)
        _point(self, "up", nonzero=True)


AUTO_TOLERANCE = "1%"
AUTO_MAX_BONE = "15%"
# A centre line traced over coarse triangles wanders by a fraction of an edge, which no vertex
# of the lock can follow: the auto tolerance does not chase it (it only tells on low-poly hair,
# whose edges are 5-10% of its size; on meshes of small edges 1% is the larger).
AUTO_TOLERANCE_EDGES = 0.5
# A bend of the centre line well inside the lock's own width is not a bend of the lock: a thick
# tail's line sways inside it, and a joint there moves no part of its outline. A fifth of the
# width: twin tails (0.74-0.78 of the hair's size, and thick) keep their curves in 7-8 joints.
AUTO_TOLERANCE_WIDTHS = 0.2


def joint_spacing(
    params: ChainParams, diag: float, edge: float = 0.0, width: float = 0.0
) -> tuple[float | None, float | None]:
    """The tolerance and longest bone of ``params`` in scene units (None: not applied), for a
    lock whose median edge is ``edge`` long and ``width`` wide."""
    even = params.bone_length is not None
    tol = params.tolerance
    longest = params.max_bone_length
    if tol == "auto":
        tol = None if even else AUTO_TOLERANCE
    if longest == "auto":
        longest = None if even else AUTO_MAX_BONE
    tolerance = resolve_length(tol, diag)
    if params.tolerance == "auto" and not even:  # a tolerance given is kept as given
        tolerance = max(tolerance, AUTO_TOLERANCE_EDGES * edge, AUTO_TOLERANCE_WIDTHS * width)
    return tolerance, resolve_length(longest, diag)


@dataclass(frozen=True)
class WeightParams:
    max_influences: int = 4
    blend: float = 1.0  # fraction of the child bone over which a joint hands over to it
    min_blend_widths: float = 5.0  # ... but a tube over at least this many thicknesses
    # below a rigid scalp cap, a lock's skin passes from the cap to its chain over this many
    # lock widths (0: at once, by the quads' shares)
    cap_blend: float = 1.0

    def __post_init__(self) -> None:
        _int(self, "max_influences", 1)
        _real(self, "blend", 0, above=True)
        _real(self, "min_blend_widths", 0)
        _real(self, "cap_blend", 0)


@dataclass(frozen=True)
class SpringOverrides:
    """Spring settings a user set (a prim's ``HairRigAPI`` attributes or the command line);
    ``None`` leaves the chain's default. Units as in :class:`~hairrig_usd.types.SpringSettings`.
    Here, not in ``types``, so the parameters stay standard library; ``types`` re-exports it.
    """

    stiffness: float | None = None
    damping: float | None = None
    gravity: float | None = None
    gravity_dir: tuple[float, float, float] | None = None
    radius: float | None = None

    def over(self, base: SpringOverrides | None) -> SpringOverrides:
        """These settings where set, else ``base``'s."""
        if base is None:
            return self
        mine = {f.name: getattr(self, f.name) for f in fields(self)}
        return replace(base, **{k: v for k, v in mine.items() if v is not None})


@dataclass(frozen=True)
class SpringParams:
    # Settings for every chain (the command line's --stiffness ...); a prim's own HairRigAPI
    # spring attributes win over these, and these over the defaults from each chain's shape.
    overrides: SpringOverrides = field(default_factory=SpringOverrides)
    # Filled by rig() from the stage, not by users: metres per scene unit (defaults are set by
    # a chain's length in metres and gravity is 9.81 m/s²).
    meters_per_unit: float = 1.0

    def __post_init__(self) -> None:
        o = self.overrides
        if not isinstance(o, SpringOverrides):
            _fail(self, "overrides", "must be a SpringOverrides", o)
        # The user's settings only: a prim's HairRigAPI values are the asset's, not checked here.
        for name in ("stiffness", "damping", "gravity", "radius"):
            if getattr(o, name) is not None:
                _real(o, name, 0)
        _point(o, "gravity_dir", nonzero=True)
        _real(self, "meters_per_unit", 0, above=True)


@dataclass(frozen=True)
class RigParams:
    preprocess: PreprocessParams = field(default_factory=PreprocessParams)
    belts: BeltParams = field(default_factory=BeltParams)
    pillars: PillarParams = field(default_factory=PillarParams)
    locks: LockParams = field(default_factory=LockParams)
    chains: ChainParams = field(default_factory=ChainParams)
    weights: WeightParams = field(default_factory=WeightParams)
    springs: SpringParams = field(default_factory=SpringParams)

    def __post_init__(self) -> None:
        for name, cls in (
            ("preprocess", PreprocessParams),
            ("belts", BeltParams),
            ("pillars", PillarParams),
            ("locks", LockParams),
            ("chains", ChainParams),
            ("weights", WeightParams),
            ("springs", SpringParams),
        ):
            if not isinstance(getattr(self, name), cls):
                _fail(self, name, f"must be a {cls.__name__}", getattr(self, name))
