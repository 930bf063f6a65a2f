"""``usdrig``: rig the hair of a USD stage (or an MQO / OBJ / glTF file) into an override layer."""

from __future__ import annotations

import argparse
import re
import sys
from typing import TYPE_CHECKING

from .errors import HairRigError, OutputError, UsageError
from .naming import DEFAULT_MATCH, USD_SUFFIXES, default_output, match_pattern

if TYPE_CHECKING:
    from collections.abc import Sequence
    from pathlib import Path

# Only argparse and the two small modules above load before the arguments are parsed, so
# ``usdrig --help`` and usage errors stay fast; the rest is imported where it is used.

EXAMPLES = """\
examples:
  usdrig character.usda                      writes character.hairrig.usda beside it
  usdrig character.usda -o shot/hair_rig.usda --no-sublayer
                                             a pure override layer for a shot to stack
  usdrig character.usd --prim /Char/Geo/Bangs --prim /Char/Geo/Tail
  usdrig shot.usda --head-joint J_Bip_C_Head  the chains hang from this joint of the shot's
                                             character (its animation moves the hair)
  usdrig hair.obj --all --up-axis Z --units cm
  usdrig hair.mqo --mqx                      also write a Metasequoia 4 bone set (.mqx)
  usdrig character.usda --max-chains 40 --tolerance 0.5% --report rig.json
  usdrig batch assets/ --out-dir rigs/ --report batch.json
                                             a whole library (see usdrig batch --help)

lengths (--tolerance, --bone-length) are scene units, or N% of the hair's bounding-box diagonal.
exit codes: 0 ok, 1 usage, 2 bad input, 3 no hair found, 4 geometry, 5 output, 6 validation.
"""


def _vec3(text: str) -> tuple[float, float, float]:
    try:
        x, y, z = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y,Z, got {text!r}") from None
    return (x, y, z)


def _length(text: str) -> float | str:
    t = text.strip()
    try:
        value = float(t[:-1] if t.endswith("%") else t)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a length or N%, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text!r}")
    return t if t.endswith("%") else value


def _checked(cast, expected: str, ok, requirement: str):
    """An argparse ``type`` that casts and then checks, with one-line messages."""

    def parse(text: str):
        try:
            value = cast(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
        if not ok(value):
            raise argparse.ArgumentTypeError(f"{requirement}, got {text!r}")
        return value

    return parse


_positive_int = _checked(int, "a whole number", lambda v: v >= 1, "must be at least 1")
_non_negative_int = _checked(int, "a whole number", lambda v: v >= 0, "must not be negative")
_chain_joints = _checked(int, "a whole number", lambda v: v >= 2, "must be at least 2")
_positive_float = _checked(
    float, "a number", lambda v: 0 < v < float("inf"), "must be a positive number"
)


_UNITS = {"mm": 0.001, "cm": 0.01, "m": 1.0, "in": 0.0254}


def _byte_size(text: str) -> int:
    from .limits import parse_bytes

    try:
        return parse_bytes(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _units(text: str) -> float:
    if text in _UNITS:
        return _UNITS[text]
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected mm, cm, m, in or metres per unit, got {text!r}"
        ) from None
    if value <= 0:
        raise argparse.ArgumentTypeError("metres per unit must be positive")
    return value


# A value argparse would take for an option because of its leading minus: -1, -.5, -1e-3,
# -1,2,-3, -inf, -nan.
_NEGATIVE = re.compile(r"-(\d|\.\d|inf|nan)", re.IGNORECASE)


def _attach_negative_values(parser: argparse.ArgumentParser, argv: Sequence[str]) -> list[str]:
    """``--opt -1,2,-3`` -> ``--opt=-1,2,-3`` for every option taking a number (one with a
    ``type``): argparse reads a value with a leading minus as an option ("expected one
    argument") unless it looks like a plain negative number."""
    numeric = {o for a in parser._actions if a.type is not None for o in a.option_strings}
    longs = {o for a in parser._actions for o in a.option_strings if o.startswith("--")}
    out: list[str] = []
    k = 0
    while k < len(argv):
        tok = argv[k]
        if tok == "--":
            out.extend(argv[k:])
            break
        name = tok
        if tok.startswith("--") and tok not in longs and "=" not in tok:
            prefixed = [o for o in longs if o.startswith(tok)]  # argparse's abbreviations
            name = prefixed[0] if len(prefixed) == 1 else tok
        if name in numeric and k + 1 < len(argv) and _NEGATIVE.match(argv[k + 1]):
            out.append(f"{tok}={argv[k + 1]}")
            k += 2
            continue
        out.append(tok)
        k += 1
    return out


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error exits 1: exit 2 means bad input here (see EXAMPLES)."""

    def error(self, message: str):
        self.print_usage(sys.stderr)
        self.exit(1, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="usdrig",
        description="Place bone chains in polygon hair and write them, with skin weights, as a "
        "UsdSkel override layer over the untouched asset.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("input", help="USD stage (.usd/.usda/.usdc/.usdz), or .mqo/.mqoz/.obj/.glb/.vrm")
    p.add_argument("-o", "--output", help="output layer (default: <input stem>.hairrig.usda)")
    add_rig_options(p, outputs=True)
    p.add_argument("--report", metavar="FILE.json", help="write a JSON report")
    talk = p.add_mutually_exclusive_group()
    talk.add_argument("-v", "--verbose", action="count", default=0, help="print diagnostics")
    talk.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    return p


def add_rig_options(p: argparse.ArgumentParser, *, outputs: bool = False) -> None:
    """The options of one rig, shared by ``usdrig`` and ``usdrig batch``; ``outputs``: also the
    extra files of a single run (``--preview``, ``--vrm``), which a batch does not write."""
    from .limits import DEFAULT_MAX_INPUT_BYTES, format_bytes

    sel = p.add_argument_group("choosing the hair")
    sel.add_argument(
        "--prim",
        action="append",
        default=[],
        metavar="PATH",
        help="rig this prim (or the meshes below it); repeatable; overrides the rest",
    )
    sel.add_argument(
        "--match",
        default=DEFAULT_MATCH,
        metavar="REGEX",
        help="meshes whose path or name matches (case-insensitive; default: %(default)s)",
    )
    sel.add_argument("--all", action="store_true", help="every visible mesh is hair")
    sel.add_argument(
        "--head-joint",
        metavar="NAME",
        help="the character's head joint (leaf name or joint path): the chains hang from it "
        "(default: found by name, the file's humanoid head, or the joint the hair is skinned "
        "to most)",
    )
    sel.add_argument(
        "--own-skeleton",
        action="store_true",
        help="write the chains in a HairSkeleton of their own, even when the character has a "
        "skeleton (default: appended to the character's skeleton under its head joint)",
    )
    sel.add_argument("--time", type=float, default=None, help="time code to read points at")
    rig = p.add_argument_group("the rig")
    rig.add_argument(
        "--head-center",
        type=_vec3,
        metavar="X,Y,Z",
        help="world point inside the head; roots are the strand ends nearest it",
    )
    rig.add_argument(
        "--head-near",
        type=_vec3,
        metavar="X,Y,Z",
        help="roughly where the head is (a head bone, a guess): its centre is estimated from "
        "the hair within a quarter of the hair's size of this point",
    )
    rig.add_argument(
        "--tolerance",
        type=_length,
        metavar="LEN",
        help="largest distance from chain to the lock's centre line (fewer joints; default 1%% "
        "of the hair's size, or half the lock's median edge or a fifth of its width where that "
        "is more)",
    )
    rig.add_argument(
        "--max-bone-length",
        type=_length,
        metavar="LEN",
        help="no bone longer than this (default 15%% of the hair's size)",
    )
    rig.add_argument(
        "--bone-length", type=_length, metavar="LEN", help="even bones of about this length"
    )
    rig.add_argument(
        "--max-joints", type=_chain_joints, metavar="N", help="joints per chain (at least 2)"
    )
    rig.add_argument("--max-chains", type=_positive_int, metavar="N", help="chains in the rig")
    rig.add_argument(
        "--smooth",
        type=_non_negative_int,
        default=0,
        metavar="N",
        help="smoothing passes over each chain's joints (default %(default)s)",
    )
    rig.add_argument(
        "--sheet-aspect",
        type=_positive_float,
        default=0.5,
        metavar="F",
        help="a card narrower than F x its length gets one chain, a wider one several "
        "(default %(default)s)",
    )
    rig.add_argument(
        "--blobs",
        choices=("bone", "rigid"),
        default="bone",
        help="closed round pieces (hair balls, buns): one bone each, or ride rigidly on the "
        "hair root joint (default %(default)s)",
    )
    rig.add_argument(
        "--max-influences",
        type=_positive_int,
        default=4,
        metavar="K",
        help="joints per vertex (default %(default)s)",
    )
    rig.add_argument(
        "--weld-tolerance",
        type=float,
        metavar="F",
        help="weld distance as a fraction of the bounding-box diagonal",
    )
    rig.add_argument(
        "--no-uv-seams",
        action="store_true",
        help="weld across UV seams too (by default cards side by side, each its own UV island, "
        "stay apart)",
    )
    rig.add_argument("--no-pillars", action="store_true", help="do not merge belts into pillars")
    rig.add_argument(
        "--pillar-engine",
        choices=("auto", "triangle", "earclip"),
        default="auto",
        help="constrained Delaunay engine (default %(default)s)",
    )
    out = p.add_argument_group("output")
    out.add_argument(
        "--no-sublayer",
        action="store_true",
        help="write a pure override layer (no sublayer of the input)",
    )
    out.add_argument("--dry-run", action="store_true", help="rig and report, write nothing")
    out.add_argument(
        "--validate",
        action="store_true",
        help="check the layer over the input with UsdValidation and UsdSkel before writing it; "
        "exit 6 (and write nothing) on error; with --dry-run, check it in memory",
    )
    _add_motion_options(p, outputs)
    fmt = p.add_argument_group("other formats")
    fmt.add_argument("--up-axis", choices=("Y", "Z"), help="up axis of an OBJ/MQO file")
    fmt.add_argument(
        "--units",
        type=_units,
        metavar="U",
        help="units of an OBJ/MQO file: mm, cm, m, in or metres per unit",
    )
    fmt.add_argument("--include-hidden", action="store_true", help="MQO: rig hidden objects too")
    fmt.add_argument("--merge-groups", action="store_true", help="OBJ: groups become one mesh")
    fmt.add_argument(
        "--mqx",
        action="store_true",
        help="MQO: also write a Metasequoia 4 bone set (.mqx) and an MQO naming it",
    )
    lim = p.add_argument_group("limits (hostile or broken files)")
    lim.add_argument(
        "--max-input-bytes",
        type=_byte_size,
        default=DEFAULT_MAX_INPUT_BYTES,
        metavar="SIZE",
        help="largest input after decompression: the file, an archive member, a buffer, the "
        "arrays a file declares (e.g. 512MB, 2GiB; default "
        f"{format_bytes(DEFAULT_MAX_INPUT_BYTES)})",
    )


_non_negative_float = _checked(
    float, "a number", lambda v: 0 <= v < float("inf"), "must not be negative"
)
_frames = _checked(int, "a whole number", lambda v: v >= 2, "must be at least 2")
PREVIEW_MOTIONS = ("auto", "turn", "nod", "walk", "shake", "still", "shot")


def _add_motion_options(p: argparse.ArgumentParser, outputs: bool = True) -> None:
    """Springs, the baked preview and VRM out: their own group (see the README); the preview
    and VRM options only with ``outputs``."""
    g = p.add_argument_group(
        "springs, preview and VRM" if outputs else "springs",
        "spring settings for every chain (a prim's HairRigAPI settings win; defaults follow "
        "each chain's kind, length and thickness)",
    )
    g.add_argument("--stiffness", type=_non_negative_float, metavar="K",
                   help="spring stiffness in 1/s^2 (frequency sqrt(K)/2pi Hz)")  # fmt: skip
    g.add_argument("--damping", type=_non_negative_float, metavar="C", help="damping in 1/s")
    g.add_argument("--gravity", type=_non_negative_float, metavar="G",
                   help="gravity factor (1 = 9.81 m/s^2)")  # fmt: skip
    g.add_argument("--gravity-dir", type=_vec3, metavar="X,Y,Z",
                   help="direction of gravity (default: the stage's down)")  # fmt: skip
    g.add_argument("--collision-radius", type=_non_negative_float, metavar="R",
                   help="collision radius of the joints in scene units")  # fmt: skip
    if not outputs:
        return
    g.add_argument(
        "--preview",
        nargs="?",
        const="auto",
        choices=PREVIEW_MOTIONS,
        metavar="MOTION",
        help="also write a baked secondary-motion preview <stem>.hairrig.preview.usda: the head "
        "does MOTION (turn, nod, walk, shake, still; shot: the shot's own animation; default "
        "auto: the shot's when it has one, else turn) and the hair springs",
    )
    g.add_argument("--preview-output", metavar="PATH", help="where to write the preview layer")
    g.add_argument("--fps", type=_positive_float, metavar="F",
                   help="preview frames per second (default 24, or the shot's)")  # fmt: skip
    g.add_argument("--frames", type=_frames, metavar="N",
                   help="preview length in frames (default 72, or the shot's)")  # fmt: skip
    g.add_argument("--vrm", metavar="OUT.vrm",
                   help="for a .vrm input: write the model with the hair joints, weights and "
                   "spring bones (VRMC_springBone, or secondaryAnimation for VRM 0.x)")  # fmt: skip


def _spring_overrides(args: argparse.Namespace):
    from .params import SpringOverrides

    return SpringOverrides(
        stiffness=args.stiffness,
        damping=args.damping,
        gravity=args.gravity,
        gravity_dir=args.gravity_dir,
        radius=args.collision_radius,
    )


def _params(args: argparse.Namespace):
    from dataclasses import replace

    from .params import RigParams

    params = RigParams()
    given = {
        k: v
        for k, v in (("tolerance", args.tolerance), ("max_bone_length", args.max_bone_length))
        if v is not None  # else the accuracy-set default stands
    }
    chains = replace(
        params.chains,
        **given,
        head_center=args.head_center,
        head_near=args.head_near,
        bone_length=args.bone_length,
        max_joints=args.max_joints,
        max_chains=args.max_chains,
        smooth=args.smooth,
        sheet_max_aspect=args.sheet_aspect,
        blobs=args.blobs,
    )
    pre = params.preprocess
    if args.weld_tolerance is not None:
        pre = replace(pre, weld_tolerance=args.weld_tolerance)
    if args.no_uv_seams:
        pre = replace(pre, uv_seams=False)
    return replace(
        params,
        preprocess=pre,
        chains=chains,
        pillars=replace(params.pillars, enabled=not args.no_pillars, engine=args.pillar_engine),
        weights=replace(params.weights, max_influences=args.max_influences),
        springs=replace(params.springs, overrides=_spring_overrides(args)),
    )


def _adapter_options(args: argparse.Namespace):
    try:
        from hairrig_adapters import AdapterOptions
    except ImportError:  # pragma: no cover
        return None
    return AdapterOptions(
        up_axis=args.up_axis,
        meters_per_unit=args.units,
        include_hidden=args.include_hidden,
        merge_groups=args.merge_groups,
        max_input_bytes=args.max_input_bytes,
    )


def rig_kwargs(args: argparse.Namespace, params=None, adapters: bool = True) -> dict:
    """``api.rig`` keyword arguments from parsed rig options (see :func:`add_rig_options`);
    ``params``: the RigParams already made from them (by :func:`check_rig_options`).
    ``adapters`` false: no adapter options (a USD input opens without them; importing the
    adapters would cost a fresh ``usdrig`` 12 ms for nothing)."""
    return dict(
        params=params if params is not None else _params(args),
        prims=args.prim,
        match=args.match,
        all_meshes=args.all,
        time_code=args.time,
        sublayer=not args.no_sublayer,
        head_joint=args.head_joint,
        own_skeleton=args.own_skeleton,
        dry_run=args.dry_run,
        adapter_options=_adapter_options(args) if adapters else None,
        max_input_bytes=args.max_input_bytes,
    )


def _write_json(path: Path, data: dict) -> None:
    import json

    from .atomic import atomic_output

    with atomic_output(path, "the report") as tmp:
        tmp.write_text(json.dumps(data, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")


# Options that only mean something for some input formats (suffixes; None: any non-USD file).
_FORMAT_ONLY: dict[str, tuple[str, tuple[str, ...] | None]] = {
    "mqx": ("--mqx", (".mqo", ".mqoz")),
    "include_hidden": ("--include-hidden", (".mqo", ".mqoz")),
    "merge_groups": ("--merge-groups", (".obj",)),
    "up_axis": ("--up-axis", None),
    "units": ("--units", None),
    "vrm": ("--vrm", (".vrm", ".glb")),
}


def check_rig_options(args: argparse.Namespace):
    """The checks of :func:`add_rig_options`' values that need no input (shared with ``usdrig
    batch``): the regex and the parameters (each ``*Params`` checks itself). Returns the
    RigParams; raises UsageError (exit 1)."""
    match_pattern(args.match)
    return _params(args)


def check_request(args: argparse.Namespace):
    """Everything about the request that can be checked without reading the input: the
    parameters (each ``*Params`` checks itself), the regex, options that do not apply to this
    input's format (``--vrm`` among them), the report's and the VRM's paths. Returns the
    RigParams; raises UsageError (exit 1), or OutputError (5) for an output over the input."""
    from pathlib import Path

    suffix = Path(args.input).suffix.lower()
    for key, (flag, suffixes) in _FORMAT_ONLY.items():
        value = getattr(args, key)
        if value in (None, False):
            continue
        applies = suffix not in USD_SUFFIXES if suffixes is None else suffix in suffixes
        if not applies:
            kinds = "MQO/OBJ/glTF" if suffixes is None else "/".join(suffixes)
            raise UsageError(f"{flag} is for {kinds} inputs, not {suffix or 'this file'}",
                             file=args.input)  # fmt: skip
    params = check_rig_options(args)
    if args.vrm:
        from .api import check_vrm_output

        check_vrm_output(Path(args.input), Path(args.vrm))
    if args.report:
        report = Path(args.report).resolve()
        output = Path(args.output) if args.output else default_output(Path(args.input))
        if report == Path(args.input).resolve():
            raise OutputError("refusing to write the report over the input", file=args.report)
        if report == output.resolve():
            raise UsageError("--report names the output layer", file=args.report)
    return params


# glibc's mallopt parameters (malloc.h)
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3


def keep_freed_memory(mmap_below: int = 64 << 20, trim_above: int = 256 << 20) -> bool:
    """Let glibc's malloc keep what the process frees for its next arrays (True when set).

    By default glibc maps arrays over 128 KB (a threshold it raises, up to 32 MB, as they are
    freed) to pages of their own and gives them back to the kernel when freed, and trims the
    heap's free top; the phases allocate and free such arrays over and over, and each new page
    costs a fault and a zero fill: 56k page faults in a fresh 100k-face rig, 34k with this
    (0.19 s of kernel time against 0.11 s). Arrays under ``mmap_below`` come from the heap, and
    freed memory goes back only past ``trim_above``; the peak memory stays what it was. Only
    for the ``usdrig`` process: a library must not retune its host's allocator.
    """
    import os

    try:
        if not (os.confstr("CS_GNU_LIBC_VERSION") or "").startswith("glibc"):
            return False
        import ctypes

        mallopt = ctypes.CDLL(None).mallopt
    except (ValueError, OSError, AttributeError):  # not glibc: its allocator is left as it is
        return False
    return bool(mallopt(_M_MMAP_THRESHOLD, mmap_below)) and bool(
        mallopt(_M_TRIM_THRESHOLD, trim_above)
    )


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["batch"]:
        from .batch_cli import main as batch_main

        return batch_main(argv[1:])
    parser = build_parser()
    args = parser.parse_args(_attach_negative_values(parser, argv))
    if args.preview is None and (args.preview_output or args.fps or args.frames):
        parser.error("--preview-output, --fps and --frames need --preview")
    import logging
    from pathlib import Path

    logging.basicConfig(level=logging.WARNING, format="usdrig: %(message)s")
    keep_freed_memory()
    try:
        params = check_request(args)
        from . import api

        usd_input = Path(args.input).suffix.lower() in USD_SUFFIXES
        kwargs = rig_kwargs(args, params, adapters=not usd_input)
        dry_run = kwargs.pop("dry_run")
        result = api.prepare(
            args.input, args.output, will_write=not dry_run, validate=args.validate, **kwargs
        )
        errors = list(result.validation_errors)
        preview_path = None
        if not (args.dry_run or errors):
            extra = list(_mqx_files(args, result)) if args.mqx else []
            if args.preview is not None:
                preview_path, preview_layer = _preview_file(args, result)
                extra.append((preview_path, preview_layer))
            if args.vrm:
                extra.append(_vrm_file(args, result))
            result = api.commit(result, extra)
        if args.report:
            report = dict(
                result.report,
                input=args.input,
                output=str(result.output or ""),
                validation_errors=errors,
            )
            _write_json(Path(args.report), report)
    except HairRigError as exc:
        print(f"usdrig: error: {exc.one_line()}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("usdrig: interrupted; nothing written", file=sys.stderr)
        return 130
    if errors:
        for e in errors:
            print(f"usdrig: validation: {e}", file=sys.stderr)
        print("usdrig: validation failed; nothing written", file=sys.stderr)
        return 6
    if not args.quiet:
        if args.verbose:
            for d in result.diagnostics:
                print(f"usdrig: {d.severity}: {d.prim or ''}: {d.message}", file=sys.stderr)
        checked = " (validated)" if args.validate else ""
        print(("dry run: " if args.dry_run else "") + result.summary() + checked)
        if preview_path is not None:
            print(f"preview -> {preview_path}")
        if args.vrm and not args.dry_run:
            print(f"vrm -> {args.vrm}")
    return 0


def _preview_file(args: argparse.Namespace, result):
    """The preview layer ``--preview`` writes beside the rig, made before anything is written."""
    from pathlib import Path

    from . import api

    src = Path(args.input)
    # Below a --no-sublayer rig, the asset itself (an adapter's is carried inside the rig).
    extra = [src] if args.no_sublayer and src.suffix.lower() in USD_SUFFIXES else []
    return api.preview_file(
        result,
        args.preview_output,
        motion=args.preview,
        fps=args.fps,
        frames=args.frames,
        extra_sublayers=extra,
        input_path=src,
    )


def _vrm_file(args: argparse.Namespace, result):
    """The VRM ``--vrm`` writes, made before anything is written."""
    from pathlib import Path

    from . import api

    return api.vrm_file(result, Path(args.input), Path(args.vrm))


def _mqx_files(args: argparse.Namespace, result) -> list[tuple[Path, bytes]]:
    from pathlib import Path

    return mqx_files(Path(args.input), result, _adapter_options(args))


def mqx_files(src: Path, result, adapter_options=None) -> list[tuple[Path, bytes]]:
    """The MQO copy and bone set ``--mqx`` writes beside the layer, made before anything is
    written (``usdrig`` and ``usdrig batch`` pass them to ``api.commit``)."""
    from hairrig_adapters import mqx

    out_dir = (result.target or src).parent
    return mqx.build_mqx(
        src, result.rig, out_dir, prim_to_object=_prim_objects(result), options=adapter_options
    )


def _prim_objects(result) -> dict[str, str]:
    """Prim path -> source object name, from the customData adapters write."""
    out: dict[str, str] = {}
    from pxr import Usd

    stage = Usd.Stage.Open(result.layer)
    for path in result.prims:
        src = stage.GetPrimAtPath(path).GetCustomDataByKey("hairrig:source") or {}
        if src.get("object"):
            out[path] = str(src["object"])
    return out
