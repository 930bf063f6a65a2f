"""``rig()``: the Python entry point, usable on a path or on a stage open in a DCC.

``rig()`` is :func:`prepare` (everything but writing, the layer checked when asked) followed by
:func:`commit` (the writes); a caller with more files to write (the CLI's ``--mqx``) makes them
between the two, so a failure anywhere leaves the previous outputs or none.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, is_dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from pxr import Ar, Sdf, Usd, Vt

from .atomic import atomic_output
from .character import avoid_names
from .errors import HairRigError, InputError, OutputError
from .limits import DEFAULT_MAX_INPUT_BYTES
from .naming import DEFAULT_MATCH
from .params import RigParams
from .types import Diagnostic, Rig
from .usd import read, write
from .usd.schema import register


@dataclass(frozen=True)
class RigResult:
    """What ``rig()`` made: the rig, its override layer, where it went, and a report."""

    rig: Rig
    layer: Sdf.Layer
    output: Path | None  # None when nothing was written (a stage in, a dry run, a failed check)
    prims: tuple[str, ...]
    report: dict[str, Any] = field(default_factory=dict)
    target: Path | None = None  # where the layer goes (None: a stage in without ``output``)
    validation_errors: tuple[str, ...] = ()  # from ``validate=True``; non-empty: not written
    # The asset's root layer file the layer is built over (None: carried inside the layer).
    asset: str | None = None
    # The rigged prims as read (by path): which faces are hair when only some are.
    hair_prims: dict[str, Any] | None = None

    @property
    def diagnostics(self) -> tuple[Diagnostic, ...]:
        return self.rig.diagnostics + tuple(d for m in self.rig.meshes for d in m.diagnostics)

    def summary(self) -> str:
        r = self.report
        where = f" -> {self.output}" if self.output else ""
        return (
            f"rigged {len(self.prims)} prim(s): {r['chains']} chains, {r['joints']} joints, "
            f"{r['faces']} faces in {r['seconds']:.2f}s{where}"
        )


# Keys of the output layer's customLayerData that say what it was made from (``--resume``).
VERSION_KEY = "hairrig:version"
INPUT_KEY = "hairrig:inputSha256"
DEPENDENCY_FILES_KEY = "hairrig:dependencies"
DEPENDENCIES_KEY = "hairrig:dependenciesSha256"
OPTIONS_KEY = "hairrig:optionsSha256"


def uses_adapter(path: Path) -> bool:
    """True when ``path`` is read by an adapter (not opened by USD itself)."""
    return path.suffix.lower() not in read.USD_SUFFIXES and path.exists()


def _load(source: str | Path, adapter_options: Any | None, limit: int) -> tuple[Usd.Stage, Path]:
    path = Path(source)
    if not uses_adapter(path):
        return read.open_stage(path, max_input_bytes=limit), path
    try:
        import hairrig_adapters
    except ImportError:  # pragma: no cover - installed with the package
        raise InputError("no adapter for this file type", file=str(path)) from None
    if path.suffix.lower() not in hairrig_adapters.suffixes():
        raise InputError(
            f"unknown file type (expected USD or one of {', '.join(hairrig_adapters.suffixes())})",
            file=str(path),
        )
    register()
    options = adapter_options or hairrig_adapters.AdapterOptions()
    if options.max_input_bytes != limit:
        options = replace(options, max_input_bytes=limit)
    return hairrig_adapters.load(path, options), path


def _plain(value: Any) -> Any:
    if is_dataclass(value) and not isinstance(value, type):
        return _plain(asdict(value))
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def options_digest(
    path: Path,
    *,
    params: RigParams,
    prims: Sequence[str] = (),
    match: str = DEFAULT_MATCH,
    all_meshes: bool = False,
    time_code: float | None = None,
    sublayer: bool = True,
    adapter_options: Any | None = None,
    head_joint: str | None = None,
    own_skeleton: bool = False,
) -> str:
    """SHA-256 of every option that can change the layer rigged from ``path``.

    Limits, reports and where the layer goes are left out (they change nothing inside it);
    adapter options count only for files an adapter reads.
    """
    data: dict[str, Any] = {
        "params": _plain(params),
        "prims": list(prims),
        "match": match,
        "all_meshes": bool(all_meshes),
        "time_code": time_code,
        "sublayer": bool(sublayer),
    }
    if head_joint is not None or own_skeleton:  # absent when unset: older digests still match
        data["head_joint"] = head_joint
        data["own_skeleton"] = bool(own_skeleton)
    if uses_adapter(path):
        if adapter_options is None:
            import hairrig_adapters

            adapter_options = hairrig_adapters.AdapterOptions()
        opts = _plain(adapter_options)
        opts.pop("max_input_bytes", None)
        data["adapter_options"] = opts
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), default=repr)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with Path(path).open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def dependency_files(stage: Usd.Stage, in_path: Path) -> list[str]:
    """The other files the stage composes (sublayers, references, payloads), as sorted paths
    relative to the input's folder; layers inside the input's own ``.usdz`` are the input."""
    here = in_path.resolve()
    rels = set()
    for layer in stage.GetUsedLayers():
        real = layer.realPath
        if layer.anonymous or not real:
            continue
        outer = Path(Ar.SplitPackageRelativePathOuter(real)[0]).resolve()
        if outer != here:
            rels.add(os.path.relpath(outer, here.parent).replace(os.sep, "/"))
    return sorted(rels)


def files_digest(in_path: Path, rels: Sequence[str]) -> str:
    """SHA-256 over ``rels`` (paths relative to the input's folder) and their contents."""
    base = Path(in_path).parent
    text = "\n".join(f"{rel}\0{file_sha256(base / rel)}" for rel in rels)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def provenance(stage: Usd.Stage, in_path: Path, options_sha: str) -> dict[str, Any]:
    """The customLayerData keys a written layer carries (what ``--resume`` compares)."""
    from . import __version__

    out: dict[str, Any] = {VERSION_KEY: __version__, INPUT_KEY: file_sha256(in_path)}
    rels = dependency_files(stage, in_path)
    if rels:
        out[DEPENDENCY_FILES_KEY] = Vt.StringArray(rels)
        out[DEPENDENCIES_KEY] = files_digest(in_path, rels)
    out[OPTIONS_KEY] = options_sha
    return out


def _report(rig: Rig, prims: Sequence[str], seconds: dict[str, float]) -> dict[str, Any]:
    per_prim = []
    for path, m in zip(prims, rig.meshes):
        per_prim.append(
            {
                "prim": path,
                "points": m.mesh.n_points,
                "faces": m.mesh.n_faces,
                "quads": m.quads.n_quads,
                "belts": len(m.belts.belts),
                "sheets": len(m.belts.sheets),
                "pillars": len(m.pillars.pillars),
                "chains": len(m.chains.chains),
                "joints": sum(c.n_joints for c in m.chains.chains),
                "preprocess": dict(m.quads.stats),
                "belt_stats": dict(m.belts.stats),
                "pillar_stats": dict(m.pillars.stats),
                "chain_stats": dict(m.chains.stats),
                "warnings": [
                    {"code": d.code, "severity": d.severity, "message": d.message}
                    for d in m.diagnostics
                ],
                "seconds": dict(m.seconds),
            }
        )
    return {
        "prims": per_prim,
        "faces": sum(p["faces"] for p in per_prim),
        "chains": len(rig.chains),
        "joints": len(rig.skeleton.joints),
        "root_method": rig.root_method,
        "warnings": [
            {"code": d.code, "severity": d.severity, "message": d.message, "prim": d.prim}
            for d in rig.diagnostics
        ],
        "head_center": [float(v) for v in rig.head_center],
        "seconds": sum(seconds.values()),
        "phase_seconds": seconds,
    }


def rig(
    source: str | Path | Usd.Stage,
    output: str | Path | None = None,
    *,
    params: RigParams | None = None,
    prims: Sequence[str] = (),
    match: str = DEFAULT_MATCH,
    all_meshes: bool = False,
    time_code: float | None = None,
    sublayer: bool = True,
    dry_run: bool = False,
    validate: bool = False,
    adapter_options: Any | None = None,
    max_input_bytes: int | None = None,
    head_joint: str | None = None,
    own_skeleton: bool = False,
) -> RigResult:
    """Rig the hair of ``source`` and write the override layer.

    ``source`` is a path (USD, or a format an adapter reads) or an open ``Usd.Stage``. For a
    path the layer is written to ``output`` (default ``<stem>.hairrig.usda`` beside it) unless
    ``dry_run``; for a stage it is written only when ``output`` is given, and is always returned
    as ``result.layer`` (insert it into the stage's session layer to see the rig there).
    ``validate`` checks the layer over its asset in memory first (UsdValidation and the UsdSkel
    checks of :mod:`hairrig_usd.usd.validate`); any error lands in
    ``result.validation_errors`` and nothing is written.

    ``max_input_bytes`` bounds what a file may cost once decompressed (default
    ``adapter_options.max_input_bytes``, else 1 GiB; see :mod:`hairrig_usd.limits`): past it,
    or when a file declares more than its bytes hold, a ``LimitError`` before the memory goes.
    A layer rigged from a path records in its customLayerData the SHA-256 of the input's bytes
    (and of the files it composes), of the options and the version (``hairrig:*`` keys).

    When the hair sits under a SkelRoot whose Skeleton has a head joint (``head_joint`` names
    it; else found by name, the file's humanoid head or the hair's skin), the chains are
    appended to that Skeleton under the head joint and the hair bound to it
    (:mod:`hairrig_usd.character`); ``own_skeleton`` writes a separate ``HairSkeleton`` instead,
    as happens anyway without a character skeleton.
    """
    result = prepare(
        source,
        output,
        params=params,
        prims=prims,
        match=match,
        all_meshes=all_meshes,
        time_code=time_code,
        sublayer=sublayer,
        will_write=not dry_run,
        validate=validate,
        adapter_options=adapter_options,
        max_input_bytes=max_input_bytes,
        head_joint=head_joint,
        own_skeleton=own_skeleton,
    )
    if dry_run or result.validation_errors:
        return result
    return commit(result)


def prepare(
    source: str | Path | Usd.Stage,
    output: str | Path | None = None,
    *,
    params: RigParams | None = None,
    prims: Sequence[str] = (),
    match: str = DEFAULT_MATCH,
    all_meshes: bool = False,
    time_code: float | None = None,
    sublayer: bool = True,
    will_write: bool = True,
    validate: bool = False,
    adapter_options: Any | None = None,
    max_input_bytes: int | None = None,
    head_joint: str | None = None,
    own_skeleton: bool = False,
) -> RigResult:
    """Everything :func:`rig` does but the writing: ``result.target`` is where :func:`commit`
    will write (checked to be writable first when ``will_write``)."""
    params = params or RigParams()
    if max_input_bytes is None:
        max_input_bytes = getattr(adapter_options, "max_input_bytes", DEFAULT_MAX_INPUT_BYTES)
    user_params = params
    seconds: dict[str, float] = {}
    t0 = time.perf_counter()
    if isinstance(source, Usd.Stage):
        stage, in_path = source, None
        real = stage.GetRootLayer().realPath
        name = real or stage.GetRootLayer().identifier
        out_path = Path(output) if output is not None else None
        inputs = [Path(real)] if real else []
    else:
        stage, in_path = _load(source, adapter_options, max_input_bytes)
        name = str(source)
        out_path = Path(output) if output is not None else write.default_output(in_path)
        inputs = [in_path]
    if out_path is not None and will_write:
        write.check_output(out_path, inputs)
    seconds["open"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    # Without --time, each attribute's first sample (its default when it has no samples): a
    # DCC's shot authors transforms as samples only, and their default would be identity.
    tc = Usd.TimeCode.EarliestTime() if time_code is None else Usd.TimeCode(time_code)
    selection = read.Selection(
        prims=tuple(prims), match=match, all_meshes=all_meshes, head_joint=head_joint
    )
    hair, choice = read.choose_hair(stage, selection, tc, name)
    character, notes = _character(choice, hair, own_skeleton)
    if character is None:
        hair, more = _own_layout(hair, choice, name)
        notes += more

    # What the stage knows about the head: its up axis, and a head joint if a Skeleton has one.
    cp = params.chains
    found = None
    if cp.head_joint is None and choice.character is not None:
        c = choice.character
        found = (f"{c.leaves[c.head]} ({c.head_method})", choice.head_position)
    if found is None and cp.head_joint is None:
        found = read.head_joint(stage)
    if found is None and cp.head_joint is None:
        found = read.file_head_bone(stage)  # a glTF/VRM humanoid's head, kept by the adapter
    if found is not None:
        cp = replace(cp, head_joint=tuple(map(float, found[1])), head_joint_name=found[0])
    springs = params.springs
    mpu = read.meters_per_unit(stage)
    if 0 < mpu < float("inf"):  # a broken metersPerUnit (0, negative, nan) is not used
        springs = replace(springs, meters_per_unit=mpu)
    params = replace(params, chains=replace(cp, up=cp.up or read.up_vector(stage)), springs=springs)
    seconds["read"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    # the phases (scipy, Triangle, potpourri3d) load only now: a file refused while it is read
    # costs no more than the reading. Timed apart: a fixed cost that no size of hair changes.
    from . import pipeline

    seconds["load"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    try:
        result = pipeline.run([h.mesh for h in hair], params)
    except HairRigError as exc:
        exc.file = exc.file or name  # the phases know prims, not files
        raise
    seconds["pipeline"] = time.perf_counter() - t0
    found_in_file = read.source_diagnostics(stage) + notes
    if found_in_file:
        result = replace(result, diagnostics=result.diagnostics + found_in_file)
    if character is not None:  # the character's leaf names are taken (Blender: bone names)
        result = replace(result, skeleton=avoid_names(result.skeleton, character.leaves))
    kept = [h for h in hair if h.mesh.n_faces and h.mesh.n_points]  # as pipeline.run keeps
    paths = tuple(h.path for h in kept)

    t0 = time.perf_counter()
    made_from = None
    if in_path is not None:
        digest = options_digest(
            in_path,
            params=user_params,
            prims=prims,
            match=match,
            all_meshes=all_meshes,
            time_code=time_code,
            sublayer=sublayer,
            adapter_options=adapter_options,
            head_joint=head_joint,
            own_skeleton=own_skeleton,
        )
        made_from = provenance(stage, in_path, digest)
    layer = write.build_layer(
        stage, kept, result, output=out_path, sublayer=sublayer, source=name, custom=made_from,
        character=character, time=tc,
    )  # fmt: skip
    seconds["write"] = time.perf_counter() - t0
    errors: tuple[str, ...] = ()
    if validate:
        t0 = time.perf_counter()
        from .usd.validate import validate as check

        errors = tuple(check(write.composed(layer, stage)))
        seconds["validate"] = time.perf_counter() - t0
    report = _report(result, paths, seconds)
    if character is not None:  # the joints the rig wrote: its hair_root is the head joint
        report["joints"] = len(result.skeleton.joints) - 1
    report["selection"] = [v.as_dict() for v in choice.verdicts]
    report["skeleton"] = _skeleton_report(result, character, choice, own_skeleton)
    asset = write.asset_file(stage)
    return RigResult(result, layer, None, paths, report, out_path, errors, asset,
                     {h.path: h for h in kept})  # fmt: skip


def _character(choice, hair, own_skeleton: bool):
    """The character skeleton the rig goes into (None: a skeleton of its own) and notes on why
    not, as Diagnostics."""
    notes = [Diagnostic("no-head-joint", n, "info") for n in choice.notes]
    c = choice.character
    if c is None:
        return None, tuple(notes)
    if own_skeleton:
        notes.append(Diagnostic("own-skeleton", f"--own-skeleton: the chains go into a "
                                f"HairSkeleton of their own, not {c.path}", "info"))  # fmt: skip
        return None, tuple(notes)
    from .usd.character import skel_root_of

    roots = {h.path: skel_root_of(r.prim) for h, (r, _) in zip(hair, choice.chosen)}
    skel_root = skel_root_of(choice.chosen[0][0].prim.GetStage().GetPrimAtPath(c.path))
    outside = [p for p, r in roots.items() if r is None or r != skel_root]
    if outside:
        notes.append(Diagnostic(
            "outside-skelroot",
            f"{outside[0]} is not under the SkelRoot of {c.path}: the rig gets a skeleton of "
            "its own", "warning", prim=outside[0]))  # fmt: skip
        return None, tuple(notes)
    return c, tuple(notes)


def _own_layout(hair, choice, source: str):
    """The prims for a skeleton of the rig's own: one whose other faces are skinned cannot keep
    their weights there, so a prim named as hair is rigged whole, as before (a note says so),
    and one whose hair faces its materials or skin chose is refused (rigging all of it, a face
    or a body, would be wrong)."""
    out, notes = [], []
    for hp, (_, v) in zip(hair, choice.chosen):
        if hp.faces is None or hp.skin is None:
            out.append(hp)
            continue
        if v.rule != "name":
            raise InputError(
                f"only {v.n_hair} of its {v.n_faces} faces are hair and the others are skinned "
                f"to {hp.skin.skeleton}: on a skeleton of the rig's own they cannot keep their "
                "weights (rig into the character's skeleton: drop --own-skeleton, or name the "
                "head joint with --head-joint)",
                file=source, prim=hp.path,
            )  # fmt: skip
        out.append(read.whole_prim(hp))
        notes.append(Diagnostic(
            "whole-mesh", f"on a skeleton of the rig's own, all {v.n_faces} faces are rigged "
            f"({v.n_faces - v.n_hair} not hair: their weights could not be kept)", "warning",
            prim=hp.path))  # fmt: skip
    return out, tuple(notes)


def _skeleton_report(rig: Rig, character, choice, own_skeleton: bool) -> dict[str, Any]:
    if character is None:
        out: dict[str, Any] = {"mode": "own", "joints": len(rig.skeleton.joints)}
        if choice.character is not None:
            out["character"] = choice.character.path
            out["why"] = "--own-skeleton" if own_skeleton else "hair outside its SkelRoot"
        return out
    return {
        "mode": "character",
        "path": character.path,
        "head_joint": character.head_path,
        "head_found_by": character.head_method,
        "joints_before": len(character.joints),
        "hair_joints_start": len(character.joints),
        "joints": len(character.joints) + len(rig.skeleton.joints) - 1,
        "rest_transforms": "kept" if character.rest_authored else "derived from the binds",
    }


def commit(result: RigResult, extra: Sequence[tuple[Path, bytes | Sdf.Layer]] = ()) -> RigResult:
    """Write what :func:`prepare` made: the layer to ``result.target`` (if any), then each
    ``(path, bytes or layer)`` of ``extra`` (an ``--mqx`` bone set, a :func:`preview_file`, a
    :func:`vrm_file`), every file atomically. Refuses a result whose validation failed, and two
    outputs at one path. Returns the result with ``output`` set."""
    if result.validation_errors:
        raise HairRigError("refusing to write a rig that failed validation")
    targets = [result.target] if result.target is not None else []
    seen: set[Path] = set()
    for path in [*targets, *(Path(p) for p, _ in extra)]:  # before anything is written
        if path.resolve() in seen:
            raise OutputError("two outputs of this run would go to the same file", file=str(path))
        seen.add(path.resolve())
        parent = path.resolve().parent
        if not parent.is_dir():
            raise OutputError("folder does not exist", file=str(parent))
        if not os.access(parent, os.W_OK):
            raise OutputError("folder is not writable", file=str(parent))
    t0 = time.perf_counter()
    if result.target is not None:
        write.export_atomically(result.layer, result.target)
    for path, data in extra:
        if isinstance(data, Sdf.Layer):
            write.export_atomically(data, Path(path))
            continue
        with atomic_output(Path(path), "the output") as tmp:
            tmp.write_bytes(data)
    spent = time.perf_counter() - t0
    report = dict(result.report, seconds=result.report["seconds"] + spent)
    report["phase_seconds"] = dict(report["phase_seconds"])
    report["phase_seconds"]["write"] = report["phase_seconds"].get("write", 0.0) + spent
    return replace(result, output=result.target, report=report)


def preview(
    rig_layer: str | Path,
    output: str | Path | None = None,
    *,
    motion: str = "auto",
    fps: float | None = None,
    frames: int | None = None,
    substeps: int | None = None,
    extra_sublayers: Sequence[str | Path] = (),
    input_path: str | Path | None = None,
) -> Path:
    """Write a baked secondary-motion preview of the rig layer file ``rig_layer``.

    The layer (default ``<stem>.hairrig.preview.usda`` beside the rig layer) sublayers the rig
    and adds a ``SkelAnimation`` bound through ``skel:animationSource``: the head follows
    ``motion`` (``turn``, ``nod``, ``walk``, ``shake``, ``still``; ``shot`` follows the shot's
    own animation, ``auto`` does so when there is one, else ``turn``) and the hair a damped
    spring simulation (see :mod:`hairrig_usd.preview.solver`). Returns the path written.
    For a rig not yet written, :func:`preview_file` makes the same layer for :func:`commit`.
    """
    from .usd import preview as usd_preview

    rig_path = Path(rig_layer)
    out = _preview_output(rig_path, output, input_path, extra_sublayers)
    layer = usd_preview.build_preview_layer(
        rig_path, out, motion=motion, fps=fps, frames=frames, substeps=substeps,
        extra_sublayers=extra_sublayers, source=str(rig_path),
    )  # fmt: skip
    write.export_atomically(layer, out)
    return out


def preview_file(
    result: RigResult,
    output: str | Path | None = None,
    *,
    motion: str = "auto",
    fps: float | None = None,
    frames: int | None = None,
    substeps: int | None = None,
    extra_sublayers: Sequence[str | Path] = (),
    input_path: str | Path | None = None,
) -> tuple[Path, Sdf.Layer]:
    """``(path, layer)``: the preview :func:`preview` would write once ``result`` (from
    :func:`prepare`) is written at ``result.target``, made now, from the layer over its asset in
    memory, for :func:`commit` to write with it (a failed preview then writes nothing)."""
    from .usd import preview as usd_preview

    if result.target is None:
        raise OutputError("a preview needs the rig layer's path: give the rig an output")
    rig_path = Path(result.target)
    out = _preview_output(rig_path, output, input_path, extra_sublayers)
    if out.resolve() == rig_path.resolve():
        raise OutputError("refusing to write the preview over the rig layer", file=str(out))
    over_asset = write.composed(result.layer, result.asset)  # held while the preview is built
    layer = usd_preview.build_preview_layer(
        over_asset.GetRootLayer(), out, motion=motion, fps=fps, frames=frames, substeps=substeps,
        extra_sublayers=extra_sublayers, source=str(rig_path), rig_path=rig_path,
    )  # fmt: skip
    return out, layer


def _preview_output(
    rig_path: Path,
    output: str | Path | None,
    input_path: str | Path | None,
    extra_sublayers: Sequence[str | Path],
) -> Path:
    from .usd import preview as usd_preview

    out = (
        Path(output)
        if output is not None
        else usd_preview.default_output(rig_path, Path(input_path) if input_path else None)
    )
    inputs = [rig_path, *(Path(p) for p in extra_sublayers)]
    write.check_output(out, inputs + ([Path(input_path)] if input_path else []))
    return out


def export_vrm(result: RigResult, source: str | Path, output: str | Path) -> Path:
    """Write the VRM (or GLB) ``source`` the rig was made from to ``output`` with the hair
    joints under its head bone, the hair vertices' new weights and spring bones from the rig's
    spring settings (see :mod:`hairrig_adapters.vrm_out`). A vertex takes the new weights when
    the rig gives it any weight on a hair chain; the others keep theirs."""
    out, data = vrm_file(result, source, output)
    with atomic_output(out, "the VRM") as tmp:
        tmp.write_bytes(data)
    return out


def vrm_file(result: RigResult, source: str | Path, output: str | Path) -> tuple[Path, bytes]:
    """``(path, bytes)``: what :func:`export_vrm` writes, made before anything is written (for
    :func:`commit`)."""
    from hairrig_adapters.vrm_out import HairWeights, build_vrm
    from pxr import UsdGeom

    src, out = Path(source), Path(output)
    check_vrm_output(src, out)
    from .character import blend_factors

    stage = Usd.Stage.Open(result.layer)
    hair = []
    for path, mr in zip(result.prims, result.rig.meshes):
        info = stage.GetPrimAtPath(path).GetCustomDataByKey("hairrig:source") or {}
        if "node" not in info:
            raise InputError("prim was not read from this glTF file", file=str(src), prim=path)
        w = mr.weights
        on_chain = ((w.indices > 0) & (w.weights > 0)).any(axis=1)
        idx, wts = w.indices, w.weights
        whole = result.hair_prims.get(path) if result.hair_prims else None
        if whole is not None and whole.faces is not None:
            # Hair faces inside a bigger mesh: the file's vertex order is the whole mesh's; its
            # hair vertices take the rig's weights where the USD layer gives them all of them
            # (the ring blending into the other faces keeps the file's weights).
            f = whole.whole
            n = len(f.points)
            alpha, _ = blend_factors(f.points, f.face_counts, f.face_indices, whole.faces)
            idx = np.zeros((n, w.influences), w.indices.dtype)
            wts = np.zeros((n, w.influences), w.weights.dtype)
            idx[whole.vertices], wts[whole.vertices] = w.indices, w.weights
            mask = np.zeros(n, bool)
            mask[whole.vertices] = on_chain & (alpha[whole.vertices] >= 1.0)
            on_chain = mask
        hair.append(HairWeights(int(info["node"]), idx, wts, on_chain))
    mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
    return out, build_vrm(src, result.rig, hair, meters_per_unit=mpu)


def check_vrm_output(source: Path, output: Path) -> None:
    """The VRM output's name: a ``.vrm`` or ``.glb``, not the input (OutputError)."""
    if output.suffix.lower() not in (".vrm", ".glb"):
        raise OutputError("the VRM output must end in .vrm or .glb", file=str(output))
    if output.resolve() == source.resolve():
        raise OutputError("refusing to write the VRM over the input", file=str(output))
