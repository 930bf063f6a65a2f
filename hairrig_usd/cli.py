"""``usdrig``: rig the hair of a USD stage (or an MQO / OBJ / glTF file) into an override layer."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from dataclasses import replace
from pathlib import Path

from .atomic import atomic_output
from .errors import HairRigError, InputError, OutputError

EXAMPLES = """\
examples:
  usdrig character.usda                      writes character.hairrig.usda beside it
  usdrig character.usda -o shot/hair_rig.usda --no-sublayer
                                             a pure override layer for a shot to stack
  usdrig character.usd --prim /Char/Geo/Bangs --prim /Char/Geo/Tail
  usdrig hair.obj --all --up-axis Z --units cm
  usdrig hair.mqo --mqx                      also write a Metasequoia 4 bone set (.mqx)
  usdrig character.usda --max-chains 40 --tolerance 0.5% --report rig.json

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
_positive_float = _checked(
    float, "a number", lambda v: 0 < v < float("inf"), "must be a positive number"
)


_UNITS = {"mm": 0.001, "cm": 0.01, "m": 1.0, "in": 0.0254}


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


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error exits 1: exit 2 means bad input here (see EXAMPLES)."""

    def error(self, message: str):
        self.print_usage(sys.stderr)
        self.exit(1, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    from .usd.read import DEFAULT_MATCH

    p = _Parser(
        prog="usdrig",
        description="Place bone chains in polygon hair and write them, with skin weights, as a "
        "UsdSkel override layer over the untouched asset.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("input", help="USD stage (.usd/.usda/.usdc/.usdz), or .mqo/.mqoz/.obj/.glb/.vrm")
    p.add_argument("-o", "--output", help="output layer (default: <input stem>.hairrig.usda)")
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
    sel.add_argument("--time", type=float, default=None, help="time code to read points at")
    rig = p.add_argument_group("the rig")
    rig.add_argument(
        "--head-center",
        type=_vec3,
        metavar="X,Y,Z",
        help="world point inside the head; roots are the strand ends nearest it",
    )
    rig.add_argument(
        "--tolerance",
        type=_length,
        metavar="LEN",
        help="largest distance from chain to the lock's centre line (fewer joints; default 1%% "
        "of the hair's size)",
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
    rig.add_argument("--max-joints", type=_positive_int, metavar="N", help="joints per chain")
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
    out.add_argument("--report", metavar="FILE.json", help="write a JSON report")
    out.add_argument("--dry-run", action="store_true", help="rig and report, write nothing")
    out.add_argument(
        "--validate",
        action="store_true",
        help="check the written layer with UsdValidation and UsdSkel; exit 6 on error",
    )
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
    talk = p.add_mutually_exclusive_group()
    talk.add_argument("-v", "--verbose", action="count", default=0, help="print diagnostics")
    talk.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    return p


def _params(args: argparse.Namespace):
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
    return replace(
        params,
        preprocess=pre,
        chains=chains,
        pillars=replace(params.pillars, enabled=not args.no_pillars, engine=args.pillar_engine),
        weights=replace(params.weights, max_influences=args.max_influences),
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
    )


def _write_json(path: Path, data: dict) -> None:
    with atomic_output(path, "the report") as tmp:
        tmp.write_text(json.dumps(data, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="usdrig: %(message)s")
    from . import api

    try:
        if args.report and Path(args.report).resolve() == Path(args.input).resolve():
            raise OutputError("refusing to write the report over the input", file=args.report)
        result = api.rig(
            args.input,
            args.output,
            params=_params(args),
            prims=args.prim,
            match=args.match,
            all_meshes=args.all,
            time_code=args.time,
            sublayer=not args.no_sublayer,
            dry_run=args.dry_run,
            adapter_options=_adapter_options(args),
        )
        if args.mqx:
            _write_mqx(args, result)
        errors: list[str] = []
        if args.validate and result.output is not None:
            from pxr import Usd

            from .usd.validate import validate

            errors = validate(Usd.Stage.Open(str(result.output)))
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
    if not args.quiet:
        if args.verbose:
            for d in result.diagnostics:
                print(f"usdrig: {d.severity}: {d.prim or ''}: {d.message}", file=sys.stderr)
        print(("dry run: " if args.dry_run else "") + result.summary())
    if errors:
        for e in errors:
            print(f"usdrig: validation: {e}", file=sys.stderr)
        return 6
    return 0


def _write_mqx(args: argparse.Namespace, result) -> None:
    src = Path(args.input)
    if src.suffix.lower() not in (".mqo", ".mqoz"):
        raise InputError("--mqx needs an .mqo or .mqoz input", file=args.input)
    if args.dry_run:
        return
    from hairrig_adapters import mqx

    out_dir = (result.output or src).parent
    mqx.write_mqx(src, result.rig, out_dir, prim_to_object=_prim_objects(result))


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
