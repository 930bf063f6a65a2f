"""The whole rig, phase after phase: preprocess -> belts -> pillars -> chains -> weights.

Each phase is a pure function of the previous phases' frozen results; this module only runs them
in order, times them and checks the contracts between them.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import replace

import numpy as np

from .errors import GeometryError, NoHairError
from .naming import joint_label
from .params import RigParams
from .stages.belts import find_belts
from .stages.chains import budget_chains, hair_surface, mesh_chains
from .stages.pillars import find_pillars
from .stages.preprocess import check_mesh, preprocess
from .stages.roots import locate_head, plan_roots
from .stages.skeleton import build_skeleton
from .stages.springs import rig_springs
from .stages.strands import find_strands, round_pieces
from .stages.weights import compute_weights
from .types import Diagnostic, HairMesh, MeshRig, Rig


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


def run(meshes: Sequence[HairMesh], params: RigParams | None = None) -> Rig:
    """Rig ``meshes`` together: one skeleton, weights for every original vertex of each mesh."""
    params = params or RigParams()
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

    # Phases 1-3 per mesh, independent of where the head is; then each mesh's strands.
    cp = params.chains
    staged = []
    for mesh in usable:
        seconds: dict[str, float] = {}
        with _timed(seconds, "preprocess"):
            quads = preprocess(mesh, params.preprocess, diag)
        with _timed(seconds, "belts"):
            belts = find_belts(quads, params.belts)
        with _timed(seconds, "pillars"):
            pillars = find_pillars(quads, belts, params.pillars)
        with _timed(seconds, "chains"):
            strands = find_strands(
                quads,
                belts,
                pillars,
                sheet_max_aspect=cp.sheet_max_aspect,
                min_length=cp.min_strand_length * diag,
            )
        staged.append((mesh, quads, belts, pillars, strands, seconds))

    # The head (the option, prims' root hints, a head joint in the stage, else estimated) and
    # every strand's root end, scalp cap and split, over all meshes at once.
    t0 = time.perf_counter()
    all_quads = [q for _, q, *_ in staged]
    all_strands = [s for *_, s, _ in staged]
    hints = [m.settings.root_hint for m in usable]
    # Closed round pieces (hair balls, buns) under half the hair across: the head is not in one
    # (a closed shell round the whole head may hold it).
    round_ = [round_pieces(q, s) for q, s in zip(all_quads, all_strands)]
    solids = [
        v
        for q, (_, pieces) in zip(all_quads, round_)
        for v in (q.points[np.unique(q.quads[pq])] for pq in pieces)
        if float(np.ptp(v, axis=0).max()) < 0.5 * diag
    ]
    head = locate_head(
        all_quads, all_strands, cp.head_center, hints, cp.head_joint, cp.head_joint_name, cp.up,
        solids,
    )  # fmt: skip
    own_hints = None if cp.head_center is not None else hints  # a prim's hint is its own head
    plan = plan_roots(all_quads, all_strands, head, diag, cp.min_strand_length * diag, own_hints)
    _share([s[-1] for s in staged], "chains", time.perf_counter() - t0, usable)

    surface = hair_surface(all_quads) if cp.blobs == "bone" else None
    taken: set[str] = set()
    placed = []
    for i, (mesh, quads, belts, pillars, strands, seconds) in enumerate(staged):
        with _timed(seconds, "chains"):
            mp = replace(cp, bone_length=mesh.settings.bone_length or cp.bone_length)
            chains = mesh_chains(
                i, quads, belts, strands, round_[i], plan.caps[i], plan.roots[i],
                plan.head.center, surface, mp, diag, _label(mesh, taken),
            )  # fmt: skip
        placed.append([mesh, quads, belts, pillars, chains, seconds])

    # The chain budgets: a prim's own hairRig:maxChains, then --max-chains over all prims.
    t0 = time.perf_counter()
    per_prim = [m.settings.max_chains for m in usable]
    budgeted, note = budget_chains(
        [p[4] for p in placed], all_quads, cp.max_chains, cp, diag, per_prim, plan.head
    )
    for p, chains in zip(placed, budgeted):
        p[4] = chains
    if note is not None:
        diagnostics.append(note)
    _share([p[-1] for p in placed], "chains", time.perf_counter() - t0, usable)

    all_chains = tuple(c for *_, chains, _ in placed for c in chains.chains)
    skeleton, starts = build_skeleton(all_chains, plan.head.center)
    method = plan.head.method

    out: list[MeshRig] = []
    first = 0
    for mesh, quads, belts, pillars, chains, seconds in placed:
        mine = starts[first : first + len(chains.chains)]
        first += len(chains.chains)
        with _timed(seconds, "weights"):
            weights = compute_weights(quads, chains, mine, params.weights)
        if len(weights.indices) != mesh.n_points:
            raise AssertionError("weights must cover every original vertex")
        diags = quads.diagnostics + belts.diagnostics + pillars.diagnostics + chains.diagnostics
        diags = tuple(d if d.prim else replace(d, prim=mesh.name) for d in diags)
        out.append(MeshRig(mesh, quads, belts, pillars, chains, weights, seconds, diags))
    # Spring settings per chain for previews and game engines: defaults from each chain's shape,
    # then the command line's, then each prim's own.
    springs = rig_springs(
        all_chains, [m.settings.springs for m in usable], plan.head.center, params.springs, cp.up
    )
    return Rig(tuple(out), skeleton, plan.head.center, method, tuple(diagnostics), springs)
