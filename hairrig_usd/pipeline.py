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
from .params import RigParams
from .stages.belts import find_belts
from .stages.chains import place_chains
from .stages.pillars import find_pillars
from .stages.preprocess import preprocess
from .stages.roots import estimate_head_center
from .stages.skeleton import build_skeleton
from .stages.strands import find_strands
from .stages.weights import compute_weights
from .types import Diagnostic, HairMesh, MeshRig, Rig


@contextmanager
def _timed(seconds: dict[str, float], phase: str):
    t0 = time.perf_counter()
    yield
    seconds[phase] = seconds.get(phase, 0.0) + time.perf_counter() - t0


def check_mesh(mesh: HairMesh) -> None:
    """Reject geometry no phase can work with, naming the prim."""
    pts = mesh.points
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise GeometryError(f"points must be (n, 3), got {pts.shape}", prim=mesh.name)
    bad = ~np.isfinite(pts).all(axis=1)
    if bad.any():
        raise GeometryError(
            f"{int(bad.sum())} point(s) are NaN or infinite (first: {int(np.argmax(bad))})",
            prim=mesh.name,
        )
    if int(mesh.face_counts.sum()) != len(mesh.face_indices):
        raise GeometryError(
            f"faceVertexCounts sum to {int(mesh.face_counts.sum())} but there are "
            f"{len(mesh.face_indices)} faceVertexIndices",
            prim=mesh.name,
        )
    if (mesh.face_counts < 0).any():
        raise GeometryError("faceVertexCounts has a negative count", prim=mesh.name)
    if len(mesh.face_indices) and (
        mesh.face_indices.min() < 0 or mesh.face_indices.max() >= mesh.n_points
    ):
        raise GeometryError(
            f"faceVertexIndices reach outside the {mesh.n_points} points", prim=mesh.name
        )


def _label(mesh: HairMesh, taken: set[str]) -> str:
    """A readable joint-name stem from the prim name, unique across the rig."""
    leaf = mesh.name.rstrip("/").rsplit("/", 1)[-1] or "hair"
    stem = "".join(ch if ch.isalnum() else "_" for ch in leaf).strip("_") or "hair"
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

    # Phases 1-3 per mesh, independent of where the head is.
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
                quads, belts, pillars, sheet_max_aspect=params.chains.sheet_max_aspect
            )
        staged.append((mesh, quads, belts, pillars, strands, seconds))

    # The head: a user hint, a per-prim hint, or estimated from every strand's ends.
    hints = [m.settings.root_hint for m in usable if m.settings.root_hint is not None]
    if params.chains.head_center is not None:
        head, method = np.asarray(params.chains.head_center, float), "head-center option"
    elif hints:
        head, method = np.mean(np.asarray(hints, float), axis=0), "HairRigAPI rootHint"
    else:
        ends = [
            np.stack([s.centerline[0], s.centerline[-1]])
            for *_, strands, _ in staged
            for s in strands
            if len(s.centerline) > 1
        ]
        head = estimate_head_center(np.asarray(ends).reshape(-1, 2, 3), all_pts)
        method = "estimated from the hair"

    taken: set[str] = set()
    placed = []
    for i, (mesh, quads, belts, pillars, strands, seconds) in enumerate(staged):
        with _timed(seconds, "chains"):
            cp = params.chains
            if mesh.settings.bone_length:
                cp = replace(cp, bone_length=mesh.settings.bone_length)
            chains = place_chains(i, quads, belts, strands, head, cp, diag, _label(mesh, taken))
            chains = replace(chains, root_method=method)
        placed.append((mesh, quads, belts, pillars, chains, seconds))

    all_chains = tuple(c for *_, chains, _ in placed for c in chains.chains)
    skeleton, starts = build_skeleton(all_chains, head)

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
    return Rig(tuple(out), skeleton, head, method, tuple(diagnostics))
