"""``rig()``: the Python entry point, usable on a path or on a stage open in a DCC."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from pxr import Sdf, Usd

from . import pipeline
from .errors import HairRigError, InputError, OutputError
from .params import RigParams
from .types import Diagnostic, Rig
from .usd import read, write
from .usd.schema import register


@dataclass(frozen=True)
class RigResult:
    """What ``rig()`` made: the rig, its override layer, where it went, and a report."""

    rig: Rig
    layer: Sdf.Layer
    output: Path | None  # None when nothing was written (a stage in, or a dry run)
    prims: tuple[str, ...]
    report: dict[str, Any] = field(default_factory=dict)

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


def _load(source: str | Path, adapter_options: Any | None) -> tuple[Usd.Stage, Path]:
    path = Path(source)
    if path.suffix.lower() in read.USD_SUFFIXES or not path.exists():
        return read.open_stage(path), path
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
    return hairrig_adapters.load(path, options), path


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
    match: str = read.DEFAULT_MATCH,
    all_meshes: bool = False,
    time_code: float | None = None,
    sublayer: bool = True,
    dry_run: bool = False,
    adapter_options: Any | None = None,
) -> RigResult:
    """Rig the hair of ``source`` and write the override layer.

    ``source`` is a path (USD, or a format an adapter reads) or an open ``Usd.Stage``. For a
    path the layer is written to ``output`` (default ``<stem>.hairrig.usda`` beside it) unless
    ``dry_run``; for a stage it is written only when ``output`` is given, and is always returned
    as ``result.layer`` (insert it into the stage's session layer to see the rig there).
    """
    params = params or RigParams()
    seconds: dict[str, float] = {}
    t0 = time.perf_counter()
    if isinstance(source, Usd.Stage):
        stage, in_path = source, None
        real = stage.GetRootLayer().realPath
        name = real or stage.GetRootLayer().identifier
        out_path = Path(output) if output is not None else None
        inputs = [Path(real)] if real else []
    else:
        stage, in_path = _load(source, adapter_options)
        name = str(source)
        out_path = Path(output) if output is not None else write.default_output(in_path)
        inputs = [in_path]
    if out_path is not None and not dry_run:
        write.check_output(out_path, inputs)
    seconds["open"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    tc = Usd.TimeCode.Default() if time_code is None else Usd.TimeCode(time_code)
    selection = read.Selection(prims=tuple(prims), match=match, all_meshes=all_meshes)
    hair = read.read_hair(stage, selection, tc, name)

    # What the stage knows about the head: its up axis, and a head joint if a Skeleton has one.
    cp = params.chains
    found = read.head_joint(stage) if cp.head_joint is None else None
    if found is None and cp.head_joint is None:
        found = read.file_head_bone(stage)  # a glTF/VRM humanoid's head, kept by the adapter
    if found is not None:
        cp = replace(cp, head_joint=tuple(map(float, found[1])), head_joint_name=found[0])
    params = replace(
        params,
        chains=replace(cp, up=cp.up or read.up_vector(stage)),
        springs=replace(params.springs, meters_per_unit=read.meters_per_unit(stage)),
    )
    seconds["read"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    try:
        result = pipeline.run([h.mesh for h in hair], params)
    except HairRigError as exc:
        exc.file = exc.file or name  # the phases know prims, not files
        raise
    seconds["pipeline"] = time.perf_counter() - t0
    found_in_file = read.source_diagnostics(stage)
    if found_in_file:
        result = replace(result, diagnostics=result.diagnostics + found_in_file)
    kept = [h for h in hair if h.mesh.n_faces and h.mesh.n_points]  # as pipeline.run keeps
    paths = tuple(h.path for h in kept)

    t0 = time.perf_counter()
    layer = write.build_layer(stage, kept, result, output=out_path, sublayer=sublayer, source=name)
    written = None
    if out_path is not None and not dry_run:
        write.export_atomically(layer, out_path)
        written = out_path
    seconds["write"] = time.perf_counter() - t0
    return RigResult(result, layer, written, paths, _report(result, paths, seconds))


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
    """
    from .usd import preview as usd_preview

    rig_path = Path(rig_layer)
    out = (
        Path(output)
        if output is not None
        else usd_preview.default_output(rig_path, Path(input_path) if input_path else None)
    )
    write.check_output(out, [rig_path, *(Path(p) for p in extra_sublayers)])
    layer = usd_preview.build_preview_layer(
        rig_path, out, motion=motion, fps=fps, frames=frames, substeps=substeps,
        extra_sublayers=extra_sublayers, source=str(rig_path),
    )  # fmt: skip
    write.export_atomically(layer, out)
    return out


def export_vrm(result: RigResult, source: str | Path, output: str | Path) -> Path:
    """Write the VRM (or GLB) ``source`` the rig was made from to ``output`` with the hair
    joints under its head bone, the hair vertices' new weights and spring bones from the rig's
    spring settings (see :mod:`hairrig_adapters.vrm_out`). A vertex takes the new weights when
    the rig gives it any weight on a hair chain; the others keep theirs."""
    from hairrig_adapters.vrm_out import HairWeights, write_vrm
    from pxr import UsdGeom

    src, out = Path(source), Path(output)
    if out.suffix.lower() not in (".vrm", ".glb"):
        raise OutputError("the VRM output must end in .vrm or .glb", file=str(out))
    if out.resolve() == src.resolve():
        raise OutputError("refusing to write the VRM over the input", file=str(out))
    stage = Usd.Stage.Open(result.layer)
    hair = []
    for path, mr in zip(result.prims, result.rig.meshes):
        info = stage.GetPrimAtPath(path).GetCustomDataByKey("hairrig:source") or {}
        if "node" not in info:
            raise InputError("prim was not read from this glTF file", file=str(src), prim=path)
        w = mr.weights
        on_chain = ((w.indices > 0) & (w.weights > 0)).any(axis=1)
        hair.append(HairWeights(int(info["node"]), w.indices, w.weights, on_chain))
    mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
    return write_vrm(src, out, result.rig, hair, meters_per_unit=mpu)
