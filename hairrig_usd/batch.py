"""Rig a whole asset library: one Dask task per asset, on a local cluster or an existing one.

Above the API: every asset goes through :func:`hairrig_usd.api.prepare` and
:func:`~hairrig_usd.api.commit` exactly as ``usdrig`` runs it (same options, the layer checked
in memory before anything is written, same atomic writes, same layer bytes), inside a worker
process. Dask (``pip install "hairrig_usd[batch]"``) is imported only here, and only when a
batch runs.

Failure rules (what a TD can rely on):

* an asset fails alone: its exit class (2 bad input, 3 no hair, 4 geometry, 5 output,
  6 validation, 7 resource) and one-line message go to its record; the others go on;
* a worker that dies mid-task (killed, over its memory limit) has its task run once more on
  another worker; dying again makes it a failure of class 7. Dask's own retry count is set to
  match on a local cluster; on an existing cluster a third start is cancelled by the client;
* ``timeout`` seconds per asset (counted from the task's start on its worker): the task is
  cancelled, its worker restarted (the only way to stop a running thread), class 7;
* nothing partial: outputs are written atomically by the same code as single runs.

The batch's exit code (:attr:`BatchResult.exit_code`): 0 when no asset failed; otherwise the
highest exit class among the failed assets. Batch-level problems stop before any asset runs:
1 usage, 2 no inputs, 8 the cluster cannot be started or reached.
"""

from __future__ import annotations

import glob
import hashlib
import logging
import os
import queue
import threading
import time
import uuid
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import HairRigError, InputError

EXIT_RESOURCE = 7  # timed out, or the worker died twice running the asset
EXIT_CLUSTER = 8  # the Dask cluster could not be started or reached
TOPIC = "hairrig-batch"
_RIG_SUFFIX = ".hairrig"
_USD = (".usd", ".usda", ".usdc", ".usdz")

log = logging.getLogger(__name__)


class ClusterError(HairRigError):
    """The Dask cluster could not be started or reached (or Dask is not installed)."""

    exit_code = EXIT_CLUSTER


@dataclass(frozen=True)
class Job:
    """One asset: its input, the output a single run would write there, and its tree path."""

    input: str
    output: str
    rel: str  # input path relative to the batch root, '/'-separated (names it in reports)
    size: int = 0


@dataclass
class AssetRecord:
    """What became of one asset (a row of the report)."""

    input: str
    output: str
    rel: str
    status: str  # "rigged", "skipped" (up to date), "dry-run" or "failed"
    exit_code: int = 0
    error: str = ""  # the error's class name ("InputError", "Timeout", "KilledWorker", ...)
    message: str = ""
    chains: int = 0
    joints: int = 0
    faces: int = 0
    prims: int = 0
    seconds: float = 0.0
    attempts: int = 0
    worker: str = ""
    # which run of the task made this record: its start event carries the same id, so a
    # rerun's result is counted even when it reaches the client before that event
    run: str = field(default="", repr=False, compare=False)

    @property
    def failed(self) -> bool:
        return self.status == "failed"


REPORT_COLUMNS = (
    "rel",
    "input",
    "output",
    "status",
    "exit_code",
    "error",
    "message",
    "chains",
    "joints",
    "faces",
    "prims",
    "seconds",
    "attempts",
    "worker",
)


@dataclass
class BatchResult:
    """Every asset's record, in input order, and how the batch went."""

    records: list[AssetRecord]
    wall_seconds: float
    workers: int
    scheduler: str = ""
    options: dict[str, Any] = field(default_factory=dict)

    def count(self, status: str) -> int:
        return sum(r.status == status for r in self.records)

    @property
    def failed(self) -> list[AssetRecord]:
        return [r for r in self.records if r.failed]

    @property
    def exit_code(self) -> int:
        """0 if no asset failed, else the highest exit class among the failed ones."""
        return max((r.exit_code for r in self.failed), default=0)

    @property
    def assets_per_minute(self) -> float:
        done = len(self.records) - self.count("skipped")
        return 60.0 * done / self.wall_seconds if self.wall_seconds > 0 else 0.0

    def slowest(self, n: int = 5) -> list[AssetRecord]:
        ran = [r for r in self.records if r.seconds > 0 and r.status != "skipped"]
        return sorted(ran, key=lambda r: -r.seconds)[:n]

    def summary_lines(self, max_failures: int = 10) -> list[str]:
        n = len(self.records)
        parts = [f"{self.count('rigged')} rigged"]
        if self.count("dry-run"):
            parts.append(f"{self.count('dry-run')} dry-run")
        parts += [f"{self.count('skipped')} up to date", f"{len(self.failed)} failed"]
        lines = [
            f"usdrig batch: {n} asset(s) in {self.wall_seconds:.1f}s on {self.workers} "
            f"worker(s), {self.assets_per_minute:.1f} assets/min: " + ", ".join(parts)
        ]
        slow = self.slowest()
        if slow:
            lines.append("slowest: " + ", ".join(f"{r.rel} {r.seconds:.2f}s" for r in slow))
        for r in self.failed[:max_failures]:
            lines.append(f"failed (exit {r.exit_code}): {r.message}")
        if len(self.failed) > max_failures:
            lines.append(f"... and {len(self.failed) - max_failures} more failed (see --report)")
        return lines

    def report(self) -> dict[str, Any]:
        """The JSON report: counts, timing, options, and one record per asset."""
        from . import __version__

        return {
            "version": __version__,
            "scheduler": self.scheduler,
            "workers": self.workers,
            "wall_seconds": round(self.wall_seconds, 3),
            "assets_per_minute": round(self.assets_per_minute, 2),
            "exit_code": self.exit_code,
            "counts": {
                "assets": len(self.records),
                "rigged": self.count("rigged"),
                "dry_run": self.count("dry-run"),
                "skipped": self.count("skipped"),
                "failed": len(self.failed),
            },
            "slowest": [r.rel for r in self.slowest()],
            "options": self.options,
            "assets": [{c: getattr(r, c) for c in REPORT_COLUMNS} for r in self.records],
        }


# -- finding the assets ----------------------------------------------------------------------


def known_suffixes() -> tuple[str, ...]:
    """Suffixes a folder or glob is searched for: USD and every adapter's."""
    try:
        import hairrig_adapters

        extra = hairrig_adapters.suffixes()
    except ImportError:  # pragma: no cover - installed with the package
        extra = ()
    return tuple(dict.fromkeys(_USD + tuple(extra)))


def _is_output(p: Path) -> bool:
    """A rig layer (ours) or a temp file: never an asset to rig."""
    stem = p.name[: -len(p.suffix)] if p.suffix else p.name
    return stem.endswith(_RIG_SUFFIX) or p.name.startswith(".")


def _glob_root(pattern: str) -> Path:
    parts = Path(pattern).parts
    keep = []
    for part in parts:
        if glob.has_magic(part):
            break
        keep.append(part)
    return Path(*keep) if keep else Path(".")


def discover(
    inputs: Iterable[str | os.PathLike], out_dir: str | os.PathLike
) -> tuple[list[Job], list[AssetRecord]]:
    """The jobs for ``inputs`` (files, folders searched recursively, globs) and the records of
    inputs that fail before rigging (missing, or an output another input already takes).

    Outputs mirror the input tree under ``out_dir``: paths are taken relative to the common
    folder of the inputs (a folder input is its own root), and named as single runs name them.
    """
    from .usd.write import default_output

    out = Path(out_dir).resolve()
    suffixes = known_suffixes()
    found: list[tuple[Path, Path]] = []  # (file, root it was found under)
    missing: list[str] = []
    for spec in map(str, inputs):
        p = Path(spec)
        if p.is_dir():
            files = sorted(f for f in p.rglob("*") if f.is_file() and f.suffix.lower() in suffixes)
            found += [(f, p) for f in files]
        elif glob.has_magic(spec):
            files = sorted(Path(f) for f in glob.glob(spec, recursive=True))
            root = _glob_root(spec)
            found += [(f, root) for f in files if f.is_file() and f.suffix.lower() in suffixes]
        elif p.is_file():
            found.append((p, p.parent))
        else:
            missing.append(spec)
    kept: list[tuple[Path, Path]] = []
    seen: set[Path] = set()
    for f, root in found:
        real = f.resolve()
        if real in seen or _is_output(f) or out in real.parents:
            continue
        seen.add(real)
        kept.append((real, root.resolve()))
    records = [
        AssetRecord(
            input=s,
            output="",
            rel=s,
            status="failed",
            exit_code=InputError.exit_code,
            error="InputError",
            message=f"{s}: no such file, folder or matching glob",
        )
        for s in missing
    ]
    if not kept:
        return [], records
    roots = {r for _, r in kept}
    try:
        common = Path(os.path.commonpath([str(r) for r in roots]))
    except ValueError:  # different drives: mirror under each root's own name
        common = Path(os.path.commonpath([str(f) for f, _ in kept]) if len(kept) > 1 else "/")
    jobs: list[Job] = []
    taken: dict[Path, str] = {}
    for f, _ in kept:
        rel = f.relative_to(common)
        target = out / default_output(rel)
        rel_text = rel.as_posix()
        if target in taken:
            records.append(
                AssetRecord(
                    input=str(f),
                    output=str(target),
                    rel=rel_text,
                    status="failed",
                    exit_code=5,
                    error="OutputError",
                    message=f"{target}: {rel_text} would write the output of {taken[target]}",
                )
            )
            continue
        taken[target] = rel_text
        jobs.append(Job(str(f), str(target), rel_text, f.stat().st_size))
    return jobs, records


# -- one asset (runs in a worker) ------------------------------------------------------------


def _event(**msg: Any) -> str:
    """Tell the client about the running task (its key, worker, pid and run id); the worker's
    address."""
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):  # run outside a worker (tests, a debugger)
        return ""
    key = worker.get_current_task()
    worker.log_event(TOPIC, dict(msg, key=key, worker=worker.address, pid=os.getpid()))
    return worker.address


def up_to_date(job: Job, rig_options: dict[str, Any]) -> bool:
    """True when ``job.output`` was written by this version from the same input bytes (and
    composed files) and the same options: what ``--resume`` skips."""
    from pxr import Sdf

    from . import __version__, api

    out = Path(job.output)
    if not out.is_file():
        return False
    try:
        layer = Sdf.Layer.OpenAsAnonymous(str(out), metadataOnly=True)
    except Exception:  # unreadable or half-foreign file: rig again
        return False
    data = dict(layer.customLayerData) if layer else {}
    if data.get(api.VERSION_KEY) != __version__:
        return False
    in_path = Path(job.input)
    if data.get(api.OPTIONS_KEY) != api.options_digest(in_path, **_digest_options(rig_options)):
        return False
    if data.get(api.INPUT_KEY) != api.file_sha256(in_path):
        return False
    deps = data.get(api.DEPENDENCIES_KEY)
    if deps is None:
        return api.DEPENDENCY_FILES_KEY not in data
    try:
        return deps == api.files_digest(in_path, list(data.get(api.DEPENDENCY_FILES_KEY) or ()))
    except OSError:
        return False


def _digest_options(rig_options: dict[str, Any]) -> dict[str, Any]:
    from .params import RigParams

    keys = ("prims", "match", "all_meshes", "time_code", "sublayer", "adapter_options",
            "head_joint", "own_skeleton")  # fmt: skip
    out = {k: rig_options[k] for k in keys if k in rig_options}
    out["params"] = rig_options.get("params") or RigParams()
    return out


def rig_one(
    job: Job,
    rig_options: dict[str, Any],
    resume: bool = False,
    validate: bool = False,
    mqx: bool = False,
) -> AssetRecord:
    """Rig one asset as ``usdrig job.input -o job.output [options]`` would; never raises for
    the asset's own faults (they become a failed record with their exit class)."""
    run = uuid.uuid4().hex
    worker = _event(event="start", rel=job.rel, run=run)
    rec = AssetRecord(job.input, job.output, job.rel, status="rigged", worker=worker, run=run)
    t0 = time.perf_counter()
    try:
        if resume and up_to_date(job, rig_options):
            rec.status = "skipped"
            return rec
        from . import api

        if mqx and Path(job.input).suffix.lower() not in (".mqo", ".mqoz"):
            raise InputError("--mqx needs an .mqo or .mqoz input", file=job.input)
        # As usdrig runs it: prepared (and validated in memory), then every file committed at
        # once, so a failed check or a bad bone set leaves nothing of this asset written.
        options = dict(rig_options)
        dry_run = bool(options.pop("dry_run", False))
        Path(job.output).parent.mkdir(parents=True, exist_ok=True)
        result = api.prepare(
            job.input, job.output, will_write=not dry_run, validate=validate, **options
        )
        rec.chains = int(result.report.get("chains", 0))
        rec.joints = int(result.report.get("joints", 0))
        rec.faces = int(result.report.get("faces", 0))
        rec.prims = len(result.prims)
        errors = result.validation_errors
        if errors:
            more = f" (+{len(errors) - 1} more)" if len(errors) > 1 else ""
            _fail(rec, 6, "ValidationError", f"{job.output}: validation: {errors[0]}{more}")
        elif dry_run:
            rec.status = "dry-run"
        else:
            from .cli import mqx_files

            adapter_options = options.get("adapter_options")
            extra = mqx_files(Path(job.input), result, adapter_options) if mqx else ()
            api.commit(result, extra)
    except HairRigError as exc:
        _fail(rec, exc.exit_code, type(exc).__name__, exc.one_line())
    except MemoryError:
        _fail(rec, EXIT_RESOURCE, "MemoryError", f"{job.input}: out of memory")
    except Exception as exc:  # a bug: still this asset's failure alone, on one line
        text = " ".join(str(exc).split())[:300]
        _fail(rec, 1, type(exc).__name__, f"{job.input}: internal error: {text}")
    finally:
        rec.seconds = time.perf_counter() - t0
    return rec


def _fail(rec: AssetRecord, code: int, error: str, message: str) -> None:
    rec.status, rec.exit_code, rec.error, rec.message = "failed", code, error, message


# -- the batch (runs in the client) ----------------------------------------------------------


@dataclass(frozen=True)
class Progress:
    """What ``on_progress`` is told: ``kind`` is "start", "done" or "tick"."""

    kind: str
    total: int
    done: int
    failed: int
    running: int
    elapsed: float
    record: AssetRecord | None = None
    job: Job | None = None
    pid: int | None = None
    worker: str = ""


def _dask():
    try:
        import dask
        import distributed
    except ImportError:
        raise ClusterError('batch rigging needs Dask: pip install "hairrig_usd[batch]"') from None
    return dask, distributed


def _cluster_config() -> dict[str, Any]:
    # One retry after a worker death, and no task queued behind a running one on a worker
    # (a death would count against it too); workers quiet unless something is wrong.
    return {
        "distributed.scheduler.allowed-failures": 1,
        "distributed.scheduler.worker-saturation": 1.0,
        "distributed.worker.daemon": False,
        "distributed.admin.system-monitor.gil.enabled": False,
    }


def start_client(
    scheduler: str | None = None,
    workers: int | None = None,
    memory_limit: str | int | None = None,
    dashboard: str | None = None,
):
    """A Dask client: to ``scheduler`` (``tcp://host:port``), or to a new local cluster of
    ``workers`` processes (one thread each) with ``memory_limit`` per worker. The caller
    closes it (and ``client.cluster`` when it made one)."""
    dask, distributed = _dask()
    try:
        if scheduler:
            return distributed.Client(scheduler, timeout="20s")
        n = workers or os.cpu_count() or 1
        with dask.config.set(_cluster_config()):
            cluster = distributed.LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                memory_limit=memory_limit if memory_limit is not None else "auto",
                # the scheduler serves HTTP anyway: a free loopback port unless asked
                dashboard_address=dashboard or "127.0.0.1:0",
                silence_logs=logging.CRITICAL,  # worker processes: failures come back as records
            )
            return distributed.Client(cluster)
    except (OSError, TimeoutError) as exc:
        where = scheduler or "a local cluster"
        raise ClusterError(f"cannot reach {where}: {exc}") from None


def rig_many(
    inputs: Sequence[str | os.PathLike] | str | os.PathLike,
    out_dir: str | os.PathLike,
    client: Any | None = None,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    memory_limit: str | int | None = None,
    dashboard: str | None = None,
    timeout: float | None = None,
    resume: bool = False,
    validate: bool = False,
    mqx: bool = False,
    on_progress: Callable[[Progress], None] | None = None,
    **rig_options: Any,
) -> BatchResult:
    """Rig every asset of ``inputs`` into ``out_dir`` (the tree mirrored), one Dask task each.

    Parameters
    ----------
    inputs : files, folders (searched for USD and every adapter's suffix) or globs.
    out_dir : where the outputs go, named as single runs name them (``<stem>.hairrig.usda``).
    client : a ``distributed.Client`` to run on; None starts a local cluster of ``workers``
        processes (default: the CPU count) with ``memory_limit`` each (default: Dask's, the
        machine's memory shared out; a dashboard at ``dashboard``, e.g. ``":8787"``), or
        connects to ``scheduler``. Only what this call starts is closed again.
    timeout : seconds an asset may run before it is cancelled and its worker restarted.
    resume : skip assets whose output was made from the same input bytes and options.
    validate, mqx : as ``usdrig --validate`` / ``--mqx`` for every asset.
    on_progress : called in this thread as assets start and finish (and about 5 times a
        second while they run).
    **rig_options : what :func:`hairrig_usd.rig` takes (``params``, ``prims``, ``match``,
        ``all_meshes``, ``time_code``, ``sublayer``, ``dry_run``, ``adapter_options``,
        ``head_joint``, ``own_skeleton``,
        ``max_input_bytes``).

    Returns
    -------
    BatchResult : per-asset records in input order; ``exit_code`` follows the module's rule.
    """
    if isinstance(inputs, (str, os.PathLike)):
        inputs = [inputs]
    bad = set(rig_options) - {
        "params",
        "prims",
        "match",
        "all_meshes",
        "time_code",
        "sublayer",
        "dry_run",
        "adapter_options",
        "max_input_bytes",
        "head_joint",
        "own_skeleton",
    }
    if bad:
        raise TypeError(f"rig_many() got unexpected options {sorted(bad)}")
    if timeout is not None and not timeout > 0:
        raise HairRigError(f"timeout must be positive, not {timeout!r}")
    t_start = time.perf_counter()
    out = Path(out_dir)
    jobs, early = discover(inputs, out)
    if not jobs and not early:
        raise InputError("no assets found in the inputs (files, folders or globs)")
    if jobs:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            from .errors import OutputError

            raise OutputError(
                f"cannot make the folder: {exc.strerror or exc}", file=str(out)
            ) from None
    own = client is None
    if own:
        client = start_client(scheduler, workers, memory_limit, dashboard)
    try:
        records, n_workers, address = _run(
            client, jobs, rig_options, resume, validate, mqx, timeout, on_progress
        )
    finally:
        if own:
            cluster = getattr(client, "cluster", None)
            client.close()
            if cluster is not None:
                cluster.close()
    by_input = {r.input: r for r in records}
    ordered = [by_input[j.input] for j in jobs] + early
    opts = {k: _plain(v) for k, v in rig_options.items()}
    opts.update(timeout=timeout, resume=resume, validate=validate, mqx=mqx)
    return BatchResult(ordered, time.perf_counter() - t_start, n_workers, address, opts)


def _plain(value: Any) -> Any:
    from .api import _plain as plain

    return plain(value)


def _run(client, jobs, rig_options, resume, validate, mqx, timeout, on_progress):
    _, distributed = _dask()
    events: queue.Queue = queue.Queue()
    client.subscribe_topic(TOPIC, lambda ev: events.put(ev[1] if isinstance(ev, tuple) else ev))
    tag = uuid.uuid4().hex[:8]
    futures = {}
    job_of = {}
    for i, job in enumerate(jobs):
        key = f"hairrig-{tag}-{i}-{hashlib.sha1(job.rel.encode()).hexdigest()[:8]}"
        # biggest first: the long poles start early and the batch ends sooner
        f = client.submit(
            rig_one,
            job,
            rig_options,
            resume,
            validate,
            mqx,
            key=key,
            pure=False,
            priority=job.size,
            retries=0,
        )
        futures[key] = f
        job_of[key] = job
    n_workers = len(client.scheduler_info(n_workers=-1).get("workers", {})) if jobs else 0
    address = getattr(client, "scheduler", None)
    address = getattr(address, "address", "") or ""
    done: dict[str, AssetRecord] = {}
    started: dict[str, float] = {}  # key -> start of its current attempt (client clock)
    runs: dict[str, set[str]] = {}  # key -> the run ids its start events named: its attempts
    where: dict[str, str] = {}
    pending = set(futures.values())
    t0 = time.perf_counter()

    def progress(kind: str, **kw) -> None:
        if on_progress is None:
            return
        failed = sum(r.failed for r in done.values())
        on_progress(
            Progress(
                kind, len(jobs), len(done), failed, len(started), time.perf_counter() - t0, **kw
            )
        )

    def finish(key: str, rec: AssetRecord) -> None:
        rec.attempts = max(len(runs.get(key, ())), rec.attempts)
        rec.worker = rec.worker or where.get(key, "")
        done[key] = rec
        started.pop(key, None)
        progress("done", record=rec)

    def stop(key: str, code: int, error: str, message: str) -> None:
        f = futures[key]
        pending.discard(f)
        f.cancel()
        job = job_of[key]
        rec = AssetRecord(job.input, job.output, job.rel, status="failed")
        _fail(rec, code, error, message)
        if key in started:
            rec.seconds = time.perf_counter() - t0 - started[key]
        finish(key, rec)

    try:
        while pending:
            try:
                distributed.wait(list(pending), timeout=0.2, return_when="FIRST_COMPLETED")
            except (TimeoutError, distributed.TimeoutError):
                pass
            while True:
                try:
                    msg = events.get_nowait()
                except queue.Empty:
                    break
                key = msg.get("key") if isinstance(msg, dict) else None
                if key not in futures or key in done:
                    continue
                runs.setdefault(key, set()).add(msg.get("run", ""))
                started[key] = time.perf_counter() - t0
                where[key] = msg.get("worker", "")
                progress("start", job=job_of[key], pid=msg.get("pid"), worker=where[key])
                if len(runs[key]) > 2:  # an existing cluster that retries more than once
                    stop(key, EXIT_RESOURCE, "KilledWorker", _killed_message(job_of[key]))
            for f in [f for f in pending if f.done()]:
                pending.discard(f)
                key = f.key
                if f.status == "finished":
                    rec = f.result()
                    # its own start event may come later than its result
                    rec.attempts = len(runs.get(key, set()) | {rec.run})
                elif f.status == "error":
                    exc = f.exception()
                    if isinstance(exc, distributed.KilledWorker):
                        rec = _failed(
                            job_of[key], EXIT_RESOURCE, "KilledWorker", _killed_message(job_of[key])
                        )
                    else:
                        text = " ".join(str(exc).split())[:300]
                        rec = _failed(
                            job_of[key], 1, type(exc).__name__, f"{job_of[key].input}: {text}"
                        )
                else:  # cancelled behind our back (the cluster went away)
                    rec = _failed(
                        job_of[key],
                        EXIT_CLUSTER,
                        "Cancelled",
                        f"{job_of[key].input}: the task was cancelled",
                    )
                finish(key, rec)
            if timeout is not None:
                now = time.perf_counter() - t0
                for key in [k for k, s in started.items() if now - s > timeout and k not in done]:
                    worker = where.get(key, "")
                    stop(
                        key,
                        EXIT_RESOURCE,
                        "Timeout",
                        f"{job_of[key].input}: still running after {timeout:g}s (--timeout)",
                    )
                    if worker:
                        _restart(client, worker)
            progress("tick")
    except KeyboardInterrupt:
        for f in pending:
            f.cancel()
        raise
    finally:
        try:
            client.unsubscribe_topic(TOPIC)
        except Exception:  # the client may already be gone
            pass
    return list(done.values()), n_workers, address


def _failed(job: Job, code: int, error: str, message: str) -> AssetRecord:
    rec = AssetRecord(job.input, job.output, job.rel, status="failed")
    _fail(rec, code, error, message)
    return rec


def _killed_message(job: Job) -> str:
    return (
        f"{job.input}: the worker died twice running it (killed, or over its memory limit; "
        "see the workers' logs)"
    )


def _restart(client, worker: str) -> None:
    """Restart a worker stuck in a timed-out task, without holding up the batch."""

    def go() -> None:
        try:
            client.restart_workers([worker], raise_for_error=False)
        except Exception as exc:  # no nanny, or already gone: it keeps the thread, we go on
            log.warning("could not restart %s after a timeout: %s", worker, exc)

    threading.Thread(target=go, name="hairrig-restart", daemon=True).start()
