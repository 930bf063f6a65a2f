"""``usdrig batch``: rig a library of assets on a local Dask cluster or an existing one."""

from __future__ import annotations

import argparse
import csv
import io
import json
import logging
import sys
import time
from pathlib import Path

from .atomic import atomic_output
from .errors import HairRigError, OutputError

EXAMPLES = """\
examples:
  usdrig batch assets/ --out-dir rigs/                 every asset below assets/, 1 worker a core
  usdrig batch 'uploads/**/*.vrm' --out-dir rigs/ --timeout 120 --memory-limit 4GB
  usdrig batch assets/ --out-dir rigs/ --resume         only what is missing or stale
  usdrig batch assets/ --out-dir rigs/ --scheduler tcp://farm:8786 --report batch.json

outputs mirror the input tree under --out-dir, named as usdrig names them (<stem>.hairrig.usda),
byte for byte what `usdrig INPUT -o OUT` writes.
exit codes: 0 when no asset failed, else the highest exit class among the failed assets
(2 bad input, 3 no hair, 4 geometry, 5 output, 6 validation, 7 timed out or the worker died
twice); before any asset runs: 1 usage, 2 no inputs found, 8 the cluster cannot be reached.
"""


def _workers(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {text!r}")
    return n


def _seconds(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds, got {text!r}") from None
    if not 0 < v < float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return v


def _memory(text: str) -> int | str:
    from .limits import parse_bytes

    if text == "auto":
        return text
    try:
        return parse_bytes(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def build_parser() -> argparse.ArgumentParser:
    from .cli import _Parser, add_rig_options

    p = _Parser(
        prog="usdrig batch",
        description="Rig many assets at once, one Dask task per asset: on a local cluster of "
        "worker processes, or on an existing Dask cluster.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("inputs", nargs="+", metavar="INPUT", help="files, folders or globs")
    p.add_argument("--out-dir", required=True, metavar="DIR", help="where the outputs go")
    run = p.add_argument_group("running the batch")
    where = run.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=_workers, metavar="N", help="local worker processes (default: CPUs)"
    )
    where.add_argument(
        "--scheduler", metavar="tcp://HOST:PORT", help="submit to an existing Dask cluster"
    )
    run.add_argument(
        "--memory-limit",
        type=_memory,
        default="auto",
        metavar="SIZE",
        help="memory per local worker; a task past it loses its worker and is retried once "
        "(default auto: the machine's memory shared out)",
    )
    run.add_argument("--timeout", type=_seconds, metavar="S", help="seconds per asset")
    run.add_argument(
        "--resume",
        action="store_true",
        help="skip assets whose output was made from the same input bytes and options",
    )
    run.add_argument(
        "--dashboard", metavar="ADDR", help="serve the local cluster's Dask dashboard (:8787)"
    )
    add_rig_options(p)
    p.add_argument(
        "--report",
        action="append",
        default=[],
        metavar="FILE.json|FILE.csv",
        help="per-asset report, JSON or CSV by suffix (repeatable)",
    )
    talk = p.add_mutually_exclusive_group()
    talk.add_argument("-v", "--verbose", action="count", default=0, help="a line per asset")
    talk.add_argument("-q", "--quiet", action="store_true", help="only the summary")
    return p


class _Display:
    """Progress on stderr: a bar on a terminal, a line per asset with -v, failures by default."""

    def __init__(self, verbose: int, quiet: bool, stream=None):
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.verbose, self.quiet = verbose, quiet
        self.last_draw = 0.0
        self.drawn = False

    def __call__(self, p) -> None:
        if self.quiet:
            return
        if p.kind == "done":
            r = p.record
            if r.failed:
                self._line(f"usdrig batch: failed (exit {r.exit_code}): {r.message}")
            elif self.verbose:
                if r.status == "skipped":
                    self._line(f"up to date  {r.rel}")
                else:
                    self._line(
                        f"{r.status:<10}  {r.rel}: {r.chains} chains, {r.joints} joints, "
                        f"{r.faces} faces in {r.seconds:.2f}s -> {r.output}"
                    )
        elif p.kind == "start" and self.verbose > 1:
            self._line(f"start       {p.job.rel} on {p.worker} (pid {p.pid})")
        if self.tty and (p.kind != "tick" or time.monotonic() - self.last_draw > 0.2):
            self._bar(p)

    def _line(self, text: str) -> None:
        if self.tty and self.drawn:
            self.stream.write("\r\033[K")
        self.stream.write(text + "\n")
        self.stream.flush()
        self.drawn = False

    def _bar(self, p) -> None:
        self.last_draw = time.monotonic()
        width = 24
        frac = p.done / p.total if p.total else 1.0
        bar = "#" * int(frac * width) + "-" * (width - int(frac * width))
        rate = 60.0 * p.done / p.elapsed if p.elapsed > 0 else 0.0
        eta = ""
        if 0 < p.done < p.total:
            left = (p.total - p.done) * p.elapsed / p.done
            eta = f"  ETA {int(left // 60)}:{int(left % 60):02d}"
        self.stream.write(
            f"\r\033[K[{bar}] {p.done}/{p.total} done, {p.failed} failed, {p.running} running, "
            f"{rate:.1f}/min{eta}"
        )
        self.stream.flush()
        self.drawn = True

    def close(self) -> None:
        if self.tty and self.drawn:
            self.stream.write("\r\033[K")
            self.stream.flush()


def write_reports(result, paths: list[str]) -> None:
    """``--report``: JSON (the whole report) or CSV (one row per asset) by suffix."""
    from .batch import REPORT_COLUMNS

    for path in map(Path, paths):
        if path.suffix.lower() == ".csv":
            buf = io.StringIO()
            w = csv.writer(buf, lineterminator="\n")
            w.writerow(REPORT_COLUMNS)
            for r in result.records:
                row = [getattr(r, c) for c in REPORT_COLUMNS]
                w.writerow([f"{v:.3f}" if isinstance(v, float) else v for v in row])
            text = buf.getvalue()
        else:
            text = json.dumps(result.report(), indent=2, ensure_ascii=False) + "\n"
        with atomic_output(path, "the report") as tmp:
            tmp.write_text(text, encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    from .cli import _attach_negative_values, check_rig_options, rig_kwargs

    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(_attach_negative_values(parser, argv))
    logging.basicConfig(level=logging.WARNING, format="usdrig batch: %(message)s")
    # Dask narrates its cluster at INFO; a TD wants the assets (and Dask's errors with -vv)
    floor = logging.WARNING if args.verbose > 1 else logging.CRITICAL
    for h in logging.getLogger().handlers:
        h.addFilter(lambda r: not r.name.startswith("distributed") or r.levelno >= floor)
    for r in args.report:
        if Path(r).suffix.lower() not in (".json", ".csv"):
            print(f"usdrig batch: error: --report {r}: expected .json or .csv", file=sys.stderr)
            return 1
    try:
        options = rig_kwargs(args, check_rig_options(args))
    except HairRigError as exc:  # a bad setting: before any asset runs
        print(f"usdrig batch: error: {exc.one_line()}", file=sys.stderr)
        return exc.exit_code
    display = _Display(args.verbose, args.quiet)
    from .batch import _dask, rig_many

    try:
        _dask()  # its import sets tornado's loggers up, so quieten them after it
        # a Ctrl-C inside one of distributed's blocking calls makes tornado log a NameError
        # traceback from distributed's own cancel callback (2026.11): not the batch's failure
        for name in ("tornado", "tornado.application"):
            logging.getLogger(name).setLevel(max(floor, logging.getLogger(name).level))
        result = rig_many(
            args.inputs,
            args.out_dir,
            scheduler=args.scheduler,
            workers=args.workers,
            memory_limit=args.memory_limit,
            timeout=args.timeout,
            resume=args.resume,
            validate=args.validate,
            mqx=args.mqx,
            on_progress=display,
            dashboard=args.dashboard,
            **options,
        )
    except HairRigError as exc:
        display.close()
        print(f"usdrig batch: error: {exc.one_line()}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        display.close()
        print("usdrig batch: interrupted; finished outputs are complete", file=sys.stderr)
        return 130
    display.close()
    try:
        write_reports(result, args.report)
    except OutputError as exc:
        print(f"usdrig batch: error: {exc.one_line()}", file=sys.stderr)
        return exc.exit_code
    print("\n".join(result.summary_lines()))
    return result.exit_code
