"""The whole rig, phase after phase: preprocess -> belts -> pillars -> locks -> chains ->
weights.

Each phase is a pure function of the previous phases' frozen results; this module only runs them
in order, times them and checks the contracts between them.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace

import numpy as np
from threadpoolctl import threadpool_limits

from .errors import GeometryError, NoHairError
from .naming import joint_label
from .params import RigParams
from .stages.belts import find_belts
from .stages.chains import blob_bones, budget_chains, hair_surface, lock_chains
from .stages.locks import LockSurface, find_locks, lock_surface, refit_on_caps
from .stages.pillars import find_pillars
from .stages.preprocess import check_mesh, preprocess
from .stages.roots import Head, check_one_head, locate_head
from .stages.skeleton import build_skeleton
from .stages.springs import rig_springs
from .stages.strands import find_strands, round_pieces
from .stages.weights import compute_weights
from .types import Belts, Chains, Diagnostic, HairMesh, Locks, MeshRig, Pillars, QuadMesh, Rig


@contextmanager
def _timed(seconds: dict[str, float], phase: str):
    t0 = time.perf_counter()
    yield
    seconds[phase] = seconds.get(phase, 0.0) + time.perf_counter() - t0


def _share(seconds: list[dict[str, float]], phase: str, spent: float, meshes) -> None:
    """Charge time spent on all meshes at once to each in proportion to its faces."""
    faces = np.array([m.n_faces for m in meshes], dtype=float)
    for sec, f in zip(seconds, faces / max(faces.sum(), 1.0)):
        sec[phase] = sec.get(phase, 0.0) + spent * float(f)


def _label(mesh: HairMesh, taken: set[str]) -> str:
    """The stem of the mesh's joint names, from its display name (the original, perhaps Japanese,
    object name adapters keep) or its prim name, valid and unique across the rig."""
    leaf = mesh.name.rstrip("/").rsplit("/", 1)[-1]
    stem = joint_label(mesh.display_name or leaf)
    label, k = stem, 1
    while label in taken:
        k += 1
        label = f"{stem}{k}"
    taken.add(label)
    return label


@dataclass
class _Mesh:
    """One mesh on its way through the phases."""

    mesh: HairMesh
    seconds: dict[str, float] = field(default_factory=dict)
    quads: QuadMesh | None = None
    belts: Belts | None = None
    pillars: Pillars | None = None
    strands: list = field(default_factory=list)
    balls: list[np.ndarray] = field(default_factory=list)  # closed round pieces' quads
    locks: Locks | None = None
    chains: Chains | None = None
    lock_surface: LockSurface | None = None  # kept for the cut round a refitted head

    def head(self, head: Head, option_given: bool) -> Head:
        """A prim's own root hint is its head (unless the head-center option overrides)."""
        own = self.mesh.settings.root_hint
        if own is None or option_given:
            return head
        return Head(np.asarray(own, float), head.up, "HairRigAPI rootHint")


def run(meshes: Sequence[HairMesh], params: RigParams | None = None) -> Rig:
    """Rig ``meshes`` together: one skeleton, weights for every original vertex of each mesh."""
    # BLAS on one thread: the phases' matrix products are small (frames, fits, a few thousand
    # rows by three), and OpenBLAS's hand-offs between threads cost more than the work (Seed-san
    # 0.62 s on two threads, 0.39 s on one; on a busy machine 1.2-5.4 s against 0.36-0.58 s).
    # threadpoolctl finds numpy's and scipy's separate copies of the library.
    with threadpool_limits(limits=1, user_api="blas"):
        return _run(meshes, params or RigParams())


def _run(meshes: Sequence[HairMesh], params: RigParams) -> Rig:
    if not meshes:
        raise NoHairError("no hair meshes to rig")
    for mesh in meshes:
        check_mesh(mesh)
    usable = [m for m in meshes if m.n_faces and m.n_points]
    diagnostics: list[Diagnostic] = [
        Diagnostic("no-faces", "mesh has no faces; left unrigged", prim=m.name)
        for m in meshes
        if not (m.n_faces and m.n_points)
    ]
    if not usable:
        raise GeometryError("no hair mesh has any faces", prim=meshes[0].name)
    all_pts = np.concatenate([m.points for m in usable])
    diag = float(np.linalg.norm(all_pts.max(axis=0) - all_pts.min(axis=0))) or 1.0
    cp = params.chains
    given = (cp.head_center, cp.head_near, cp.head_joint)
    if all(g is None for g in given) and all(m.settings.root_hint is None for m in usable):
        check_one_head(usable, all_pts, diag)  # hairstyles side by side: refused, said why
    work = [_Mesh(m) for m in usable]

    # The paper's phases per mesh, independent of where the head is: quads, belts, pillars and
    # the strands they make (evidence for the locks), and closed round pieces (hair balls).
    for w in work:
        with _timed(w.seconds, "preprocess"):
            w.quads = preprocess(w.mesh, params.preprocess, diag)
        with _timed(w.seconds, "belts"):
            w.belts = find_belts(w.quads, params.belts)
        with _timed(w.seconds, "pillars"):
            w.pillars = find_pillars(w.quads, w.belts, params.pillars)
        with _timed(w.seconds, "locks"):
            w.strands = find_strands(
                w.quads, w.belts, w.pillars, sheet_max_aspect=cp.sheet_max_aspect,
                min_length=cp.min_strand_length * diag,
            )  # fmt: skip
            w.balls = round_pieces(w.quads, w.strands)[1]

    # The head: the option, prims' root hints, a head joint in the stage, else estimated.
    t0 = time.perf_counter()
    head = locate_head(
        [w.quads for w in work], [w.strands for w in work], cp.head_center,
        [w.mesh.settings.root_hint for w in work], cp.head_joint, cp.head_joint_name, cp.up,
        _solids(work, diag), cp.head_near,
    )  # fmt: skip
    _share([w.seconds for w in work], "locks", time.perf_counter() - t0, usable)

    # Locks per mesh; an estimated head is refitted on a bare scalp cap found under the hair,
    # and the locks are cut again round it.
    _cut_locks(work, head, params, diag)
    refit = refit_on_caps(head, [w.quads for w in work], [w.locks for w in work], diag)
    if refit is not None:
        head = refit
        _cut_locks(work, head, params, diag)

    # A chain per lock, a bone per hair ball; then the budgets (a prim's hairRig:maxChains,
    # then --max-chains over all prims).
    surface = hair_surface([w.quads for w in work]) if cp.blobs == "bone" else None
    taken: set[str] = set()
    for i, w in enumerate(work):
        with _timed(w.seconds, "chains"):
            mp = replace(cp, bone_length=w.mesh.settings.bone_length or cp.bone_length)
            bones = []
            if surface is not None and w.balls:
                min_size = cp.min_strand_length * diag
                bones = blob_bones(i, w.quads, w.balls, head.center, surface, min_size, diag)
            w.chains = lock_chains(i, w.quads, w.locks, bones, mp, diag, _label(w.mesh, taken))
    t0 = time.perf_counter()
    budgeted, note = budget_chains(
        [w.chains for w in work], [w.quads for w in work], cp.max_chains, cp, diag,
        [w.mesh.settings.max_chains for w in work], head,
    )  # fmt: skip
    for w, chains in zip(work, budgeted):
        w.chains = chains
    if note is not None:
        diagnostics.append(note)
    _share([w.seconds for w in work], "chains", time.perf_counter() - t0, usable)

    all_chains = tuple(c for w in work for c in w.chains.chains)
    skeleton, starts = build_skeleton(all_chains, head.center)
    out: list[MeshRig] = []
    first = 0
    for w in work:
        mine = starts[first : first + len(w.chains.chains)]
        first += len(w.chains.chains)
        with _timed(w.seconds, "weights"):
            weights = compute_weights(w.quads, w.chains, mine, params.weights)
        if len(weights.indices) != w.mesh.n_points:
            raise AssertionError("weights must cover every original vertex")
        diags = (
            w.quads.diagnostics + w.belts.diagnostics + w.pillars.diagnostics
            + w.chains.diagnostics
        )  # fmt: skip
        diags = tuple(d if d.prim else replace(d, prim=w.mesh.name) for d in diags)
        out.append(
            MeshRig(w.mesh, w.quads, w.belts, w.pillars, w.locks, w.chains, weights, w.seconds,
                    diags)
        )  # fmt: skip
    # Spring settings per chain for previews and game engines: defaults from each chain's shape,
    # then the command line's, then each prim's own.
    springs = rig_springs(
        all_chains, [w.mesh.settings.springs for w in work], head.center, params.springs, cp.up
    )
    return Rig(tuple(out), skeleton, head.center, head.method, tuple(diagnostics), springs)


def _solids(work: list[_Mesh], diag: float) -> list[np.ndarray]:
    """Vertices of closed round pieces (hair balls, buns) under half the hair across: the head
    is not inside one (a closed shell round the whole head may hold it)."""
    return [
        v
        for w in work
        for v in (w.quads.points[np.unique(w.quads.quads[pq])] for pq in w.balls)
        if float(np.ptp(v, axis=0).max()) < 0.5 * diag
    ]


def _cut_locks(work: list[_Mesh], head: Head, params: RigParams, diag: float) -> None:
    given = params.chains.head_center is not None or params.chains.head_near is not None
    for w in work:
        with _timed(w.seconds, "locks"):
            if w.lock_surface is None:  # the same for every head: made at the first cut
                balls = np.zeros(w.quads.n_quads, dtype=bool)
                for pq in w.balls:
                    balls[pq] = True
                w.lock_surface = lock_surface(w.quads, params.locks, exclude=balls)
            w.locks = find_locks(
                w.quads, w.strands, w.head(head, given), params.locks, diag,
                sheets=w.belts.sheets, sheet_max_aspect=params.chains.sheet_max_aspect,
                prepared=w.lock_surface,
            )  # fmt: skip
