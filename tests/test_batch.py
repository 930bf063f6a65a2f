"""``usdrig batch`` / ``rig_many`` on a real Dask scheduler and two workers on loopback, started
as subprocesses the way a farm starts them (``dask scheduler`` / ``dask worker``)."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hairrig_usd import cli
from hairrig_usd.testing import bombs
from hairrig_usd.testing.synth import make_hair, scaled_hair
from hairrig_usd.testing.usdstage import write_stage

try:
    import distributed
except ImportError:  # pragma: no cover
    if os.environ.get("CI"):
        raise  # CI installs the batch extra: these tests must run there
    pytest.skip("Dask is not installed (pip install '.[batch]')", allow_module_level=True)

KINDS = (("ribbon",), ("card",), ("tube",), ("ribbon", "tube"))


def _asset(path: Path, i: int, n_strands: int = 3, segments: int = 10) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    hair = make_hair(KINDS[i % len(KINDS)], n_strands=n_strands, seed=i, segments=segments)
    return write_stage(path, hair)


def _no_hair(path: Path) -> Path:
    path.write_text(
        '#usda 1.0\ndef Xform "Char" {\n  def Mesh "torso" {\n'
        "    int[] faceVertexCounts = [3]\n    int[] faceVertexIndices = [0, 1, 2]\n"
        "    point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0)]\n  }\n}\n"
    )
    return path


def _single(src: Path, out: Path) -> bytes:
    """What ``usdrig SRC -o OUT`` writes (the same entry point the console script runs)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    assert cli.main([str(src), "-o", str(out), "-q"]) == 0
    return out.read_bytes()


def _temps(folder: Path) -> list[Path]:
    return [p for p in folder.rglob(".*") if ".tmp" in p.name]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """tcp address of a scheduler with two single-thread workers (nannies restart them)."""
    d = tmp_path_factory.mktemp("dask")
    env = dict(
        os.environ,
        DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES="1",
        DASK_DISTRIBUTED__SCHEDULER__WORKER_SATURATION="1.0",
    )
    sched_file = d / "scheduler.json"
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
             "--port", "0", "--dashboard-address", "127.0.0.1:0",
             "--scheduler-file", str(sched_file)],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )
    ]  # fmt: skip
    deadline = time.monotonic() + 60
    while not sched_file.exists():
        assert time.monotonic() < deadline, "scheduler did not start"
        time.sleep(0.1)
    time.sleep(0.2)
    address = json.loads(sched_file.read_text())["address"]
    for k in range(2):
        procs.append(
            subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                 "--no-dashboard", "--name", f"w{k}", "--memory-limit", "4GB",
                 "--local-directory", str(d / f"w{k}")],
                env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            )
        )  # fmt: skip
    with distributed.Client(address, timeout="30s") as c:
        c.wait_for_workers(2, timeout=90)
    yield address
    for p in reversed(procs):
        p.send_signal(signal.SIGTERM)
    for p in reversed(procs):
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def _wait_workers(address: str, n: int = 2, quiet: float = 1.0) -> None:
    """Wait for ``n`` idle workers whose set has not changed for ``quiet`` seconds: a worker
    the last test killed or restarted may still be leaving or coming back, and a task sent to
    it would die without ever starting."""
    deadline = time.monotonic() + 120
    with distributed.Client(address, timeout="30s") as c:
        c.wait_for_workers(n, timeout=90)
        seen, since = None, time.monotonic()
        while True:
            assert time.monotonic() < deadline, "workers did not settle"
            workers = frozenset(c.scheduler_info()["workers"])
            if workers != seen or any(c.processing().values()):
                seen, since = workers, time.monotonic()
            elif len(workers) >= n and time.monotonic() - since >= quiet:
                return
            time.sleep(0.1)


def test_batch_on_a_scheduler_matches_single_runs(cluster, tmp_path):
    lib = tmp_path / "lib"
    inputs = [_asset(lib / f"set{i % 3}" / f"char{i:02d}.usda", i) for i in range(20)]
    corrupt = lib / "set0" / "corrupt.usda"
    corrupt.write_text('#usda 1.0\ndef Mesh "x" {{{ broken\n')
    _no_hair(lib / "set1" / "body.usda")
    out = tmp_path / "rigs"
    run = subprocess.run(
        [sys.executable, "-m", "hairrig_usd", "batch", str(lib), "--out-dir", str(out),
         "--scheduler", cluster, "--report", str(tmp_path / "b.json"),
         "--report", str(tmp_path / "b.csv")],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    # exit code: the highest class among the failed assets (3 no hair over 2 bad input)
    assert run.returncode == 3, run.stderr
    assert "Traceback" not in run.stderr
    report = json.loads((tmp_path / "b.json").read_text())
    assert report["counts"] == {
        "assets": 22, "rigged": 20, "dry_run": 0, "skipped": 0, "failed": 2
    }  # fmt: skip
    failed = {Path(a["input"]).name: a for a in report["assets"] if a["status"] == "failed"}
    assert failed["corrupt.usda"]["exit_code"] == 2
    assert failed["corrupt.usda"]["error"] == "InputError"
    assert failed["body.usda"]["exit_code"] == 3
    assert "no hair prims found" in failed["body.usda"]["message"]
    for a in failed.values():
        assert "\n" not in a["message"] and not Path(a["output"]).exists()
    rows = list(csv.DictReader((tmp_path / "b.csv").read_text().splitlines()))
    assert len(rows) == 22 and {r["status"] for r in rows} == {"rigged", "failed"}
    # both reports carry the same columns, and nothing private (a run's id) besides
    assert all(list(a) == list(rows[0]) for a in report["assets"])
    assert "run" not in rows[0] and {"attempts", "worker"} <= set(rows[0])
    assert all(int(r["chains"]) > 0 for r in rows if r["status"] == "rigged")
    # the summary: counts, wall time, rate, the slowest five
    lines = run.stdout.splitlines()
    assert "22 asset(s)" in lines[0] and "20 rigged" in lines[0] and "2 failed" in lines[0]
    assert "assets/min" in lines[0] and lines[1].startswith("slowest: ")
    assert lines[1].count("s,") == 4
    # every output byte for byte what `usdrig INPUT -o OUTPUT` writes, the tree mirrored
    for src in inputs:
        rel = src.relative_to(lib)
        got = out / rel.parent / f"{src.stem}.hairrig.usda"
        assert got.read_bytes() == _single(src, tmp_path / "single" / rel.parent / got.name)
    assert not _temps(out)


def test_killed_worker_task_is_retried_once(cluster, tmp_path):
    from hairrig_usd import rig_many

    lib = tmp_path / "lib"
    # about a second of rigging: far longer than the client takes to see it start and kill it,
    # so the kill lands while it runs rather than after its result is home
    big = _asset(lib / "big.usda", 3, n_strands=40, segments=60)
    rest = [_asset(lib / f"a{i}.usda", i) for i in range(5)]
    killed: list[int] = []

    def kill_first(p) -> None:
        # the biggest asset starts first; kill the worker process running it, once
        if p.kind == "start" and not killed and p.job.rel == "big.usda":
            killed.append(p.pid)
            os.kill(p.pid, signal.SIGKILL)

    with distributed.Client(cluster, timeout="30s") as client:
        result = rig_many([lib], tmp_path / "out", client=client, on_progress=kill_first)
    assert killed, "the big asset never started"
    assert result.exit_code == 0 and result.count("rigged") == 6
    rec = next(r for r in result.records if r.rel == "big.usda")
    assert rec.attempts == 2 and rec.status == "rigged"
    for src in [big, *rest]:
        got = tmp_path / "out" / f"{src.stem}.hairrig.usda"
        assert got.read_bytes() == _single(src, tmp_path / "single" / got.name)
    assert not _temps(tmp_path / "out")
    _wait_workers(cluster)  # the nanny brings the killed worker back


def test_bombs_in_a_batch_are_refused_and_the_rest_done(cluster, tmp_path):
    lib = tmp_path / "uploads"
    good = [_asset(lib / f"ok{i}.usda", i) for i in range(4)]
    hostile = {
        "bomb.mqoz": bombs.mqoz_bomb(lib / "bomb.mqoz", 200),
        "specs.usdz": bombs.usdz_lying(lib / "specs.usdz"),
        "array.usdz": bombs.usdz_lying(lib / "array.usdz", "array"),
        "count.glb": bombs.glb_lying(lib / "count.glb"),
    }
    out = tmp_path / "out"
    args = [str(lib), "--out-dir", str(out), "--scheduler", cluster, "-q", "--timeout", "120"]
    args += ["--report", str(tmp_path / "r.json")]
    from hairrig_usd.batch_cli import main

    assert main(args) == 2
    report = json.loads((tmp_path / "r.json").read_text())
    by_name = {Path(a["input"]).name: a for a in report["assets"]}
    for name in hostile:
        a = by_name[name]
        assert a["status"] == "failed" and a["exit_code"] == 2 and a["error"] == "LimitError"
        assert "limit" in a["message"] or "element count" in a["message"]
    assert by_name["bomb.mqoz"]["message"].count("inflate-ratio limit") == 1
    for src in good:
        assert by_name[src.name]["status"] == "rigged"
        assert (out / f"{src.stem}.hairrig.usda").is_file()
    assert report["counts"]["rigged"] == 4 and report["counts"]["failed"] == 4


def test_resume_after_an_interrupted_batch_redoes_only_missing_or_stale(cluster, tmp_path):
    lib = tmp_path / "lib"
    inputs = [_asset(lib / f"c{i:02d}.usda", i) for i in range(10)]
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "hairrig_usd", "batch", str(lib), "--out-dir", str(out),
           "--scheduler", cluster]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 300
    while len(list(out.glob("*.hairrig.usda"))) < 3 and proc.poll() is None:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode in (130, 0), err  # 0 if it finished before the interrupt landed
    assert "Traceback" not in err
    assert not _temps(out)
    _wait_workers(cluster)
    # stale: one input changed since, one output rigged with other options
    write_stage(inputs[0], make_hair(("tube",), n_strands=2, seed=99))
    _single(inputs[1], out / "c01.hairrig.usda")
    assert cli.main([str(inputs[1]), "-o", str(out / "c01.hairrig.usda"), "--max-chains", "1",
                     "-q"]) == 0  # fmt: skip
    done_before = {p.name for p in out.glob("*.hairrig.usda")} - {"c00.hairrig.usda"}
    done_before.discard("c01.hairrig.usda")
    report = tmp_path / "resume.json"
    run = subprocess.run(
        [*cmd, "--resume", "-v", "--report", str(report)], capture_output=True, text=True,
        timeout=600,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    assets = json.loads(report.read_text())["assets"]
    skipped = {Path(a["output"]).name for a in assets if a["status"] == "skipped"}
    rigged = {Path(a["output"]).name for a in assets if a["status"] == "rigged"}
    assert skipped == done_before
    assert rigged == {f"c{i:02d}.hairrig.usda" for i in range(10)} - done_before
    assert {"c00.hairrig.usda", "c01.hairrig.usda"} <= rigged
    # -v: one line per asset on stderr, no progress bar when not on a terminal
    assert sum(ln.startswith(("rigged", "up to date")) for ln in run.stderr.splitlines()) == 10
    assert "\r" not in run.stderr
    for src in inputs:
        got = out / f"{src.stem}.hairrig.usda"
        assert got.read_bytes() == _single(src, tmp_path / "single" / got.name)


def test_quiet_and_default_output(cluster, tmp_path, capsys):
    from hairrig_usd.batch_cli import main

    lib = tmp_path / "lib"
    _asset(lib / "a.usda", 0)
    (lib / "bad.usda").write_text("nope")
    common = [str(lib), "--out-dir", str(tmp_path / "out"), "--scheduler", cluster]
    assert main([*common, "-q"]) == 2
    cap = capsys.readouterr()
    assert cap.err == ""
    assert cap.out.splitlines()[0].startswith("usdrig batch: 2 asset(s)")
    assert "failed (exit 2): " in cap.out
    assert main(common) == 2
    cap = capsys.readouterr()
    # by default, not on a terminal: only each failure, as it happens, on one line
    (line,) = cap.err.strip().splitlines()
    assert line.startswith("usdrig batch: failed (exit 2): ") and "bad.usda" in line


def test_progress_bar_only_on_a_terminal():
    import io

    from hairrig_usd.batch import AssetRecord, Job, Progress
    from hairrig_usd.batch_cli import _Display

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    rec = AssetRecord("a.usda", "o/a.hairrig.usda", "a.usda", "rigged", chains=3, seconds=0.5)
    events = [
        Progress("start", 2, 0, 0, 1, 0.1, job=Job("a.usda", "o", "a.usda"), pid=1),
        Progress("done", 2, 1, 0, 0, 1.0, record=rec),
        Progress("tick", 2, 1, 0, 1, 1.5),
    ]
    for stream, bar in ((Tty(), True), (io.StringIO(), False)):
        show = _Display(verbose=1, quiet=False, stream=stream)
        for e in events:
            show(e)
        show.close()
        text = stream.getvalue()
        assert ("[" in text and "1/2 done" in text and "ETA" in text) == bar
        assert "rigged      a.usda: 3 chains" in text


def test_discovery_mirrors_the_tree_and_skips_outputs(tmp_path):
    from hairrig_usd.batch import discover

    lib = tmp_path / "lib"
    a = _asset(lib / "x" / "a.usda", 0)
    (lib / "x" / "a.hairrig.usda").write_text("#usda 1.0\n")  # a rig layer, not an asset
    (lib / "x" / "notes.txt").write_text("hi")
    _asset(lib / "y" / "a.usdc", 1)
    clash = lib / "y" / "a.usda"
    clash.write_text("#usda 1.0\n")
    out = lib / "rigs"  # inside the input folder: never scanned
    _asset(out / "old.usda", 2)
    jobs, early = discover([str(lib), str(lib / "x" / "*.usda"), str(tmp_path / "nope")], out)
    assert [j.rel for j in jobs] == ["x/a.usda", "y/a.usda"]
    assert jobs[0].output == str(out.resolve() / "x" / "a.hairrig.usda")
    assert jobs[0].input == str(a.resolve())
    codes = sorted((r.exit_code, Path(r.input).name) for r in early)
    assert codes == [(2, "nope"), (5, "a.usdc")]


def test_timeout_fails_the_asset_alone_and_frees_its_worker(cluster, tmp_path):
    from hairrig_usd import rig_many

    lib = tmp_path / "lib"
    slow = lib / "slow.usda"
    lib.mkdir()
    # 400k faces: about 5 s of rigging here, so past the timeout on a machine twice as fast
    # too (a 47k-face asset stopped being slow enough once the phases got faster); the quick
    # ones take a few hundredths of a second
    write_stage(slow, scaled_hair(400_000, seed=1))
    quick = [_asset(lib / f"q{i}.usda", i) for i in range(3)]
    with distributed.Client(cluster, timeout="30s") as client:
        result = rig_many([lib], tmp_path / "out", client=client, timeout=2.0)
        rec = next(r for r in result.records if r.rel == "slow.usda")
        assert rec.status == "failed" and rec.exit_code == 7 and rec.error == "Timeout"
        assert "--timeout" in rec.message
        assert result.exit_code == 7 and result.count("rigged") == 3
        for src in quick:
            assert (tmp_path / "out" / f"{src.stem}.hairrig.usda").is_file()
        # the stuck worker is restarted, not left computing: both are free again
        client.wait_for_workers(2, timeout=90)
        deadline = time.monotonic() + 60
        while any(client.processing().values()):
            assert time.monotonic() < deadline, client.processing()
            time.sleep(0.1)


def test_a_task_that_kills_its_worker_twice_fails_alone_with_class_7(cluster, tmp_path):
    """What a task over the workers' memory limit does (the nanny kills the worker): one retry,
    then a failure of its own, not a retry loop."""
    from hairrig_usd import rig_many

    lib = tmp_path / "lib"
    # long enough (about a second) to still be rigging when the kill sent on its start event
    # arrives: a rig of a few tenths of a second can finish first and count as rigged
    _asset(lib / "killer.usda", 2, n_strands=40, segments=60)
    others = [_asset(lib / f"a{i}.usda", i) for i in range(3)]
    kills: list[int] = []
    _wait_workers(cluster)  # the timeout test's restart may still be under way

    def kill_each_start(p) -> None:
        if p.kind == "start" and p.job.rel == "killer.usda":
            kills.append(p.pid)
            os.kill(p.pid, signal.SIGKILL)

    with distributed.Client(cluster, timeout="30s") as client:
        result = rig_many([lib], tmp_path / "out", client=client, on_progress=kill_each_start)
    rec = next(r for r in result.records if r.rel == "killer.usda")
    assert len(kills) == 2
    assert rec.status == "failed" and rec.exit_code == 7 and rec.error == "KilledWorker"
    assert "died twice" in rec.message and not Path(rec.output).exists()
    assert result.exit_code == 7 and result.count("rigged") == len(others)
    _wait_workers(cluster)


def test_a_bad_setting_stops_the_batch_before_any_asset(tmp_path, capsys):
    """The rig options are checked as ``usdrig`` checks them (each ``*Params`` itself, the
    regex), before a cluster starts or the output folder is made: exit 1, one line."""
    _asset(tmp_path / "lib" / "a.usda", 0)
    out = tmp_path / "out"
    for bad in (["--weld-tolerance", "5"], ["--match", "("]):
        assert cli.main(["batch", str(tmp_path / "lib"), "--out-dir", str(out), *bad]) == 1
        err = capsys.readouterr().err
        assert "usdrig batch: error:" in err and "Traceback" not in err
    assert not out.exists()


def test_validate_in_a_batch_checks_in_memory_and_writes_nothing(tmp_path):
    """``--validate`` in a batch is ``usdrig --validate``: a layer that fails the checks is a
    class-6 failure of its asset and nothing of it is written (run here outside a worker)."""
    from hairrig_usd.batch import Job, rig_one
    from hairrig_usd.params import ChainParams, RigParams
    from tests.test_validate import BAD
    from tests.test_validate import _asset as skeleton_asset

    src = skeleton_asset(tmp_path / "char.usda", *BAD["ill-formed token"])
    job = Job(str(src), str(tmp_path / "out" / "char.hairrig.usda"), "char.usda")
    params = RigParams(chains=ChainParams(head_center=(0.0, 1.5, 0.0)))
    rec = rig_one(job, {"params": params, "all_meshes": True}, validate=True)
    assert (rec.status, rec.exit_code, rec.error) == ("failed", 6, "ValidationError")
    assert "validation:" in rec.message and "/Char/Body" in rec.message
    assert not Path(job.output).exists() and not _temps(tmp_path)
    rec = rig_one(job, {"params": params, "all_meshes": True}, validate=False)
    assert rec.status == "rigged" and Path(job.output).exists()
