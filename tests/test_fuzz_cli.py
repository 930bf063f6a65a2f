"""Thousands of mutated USDA, OBJ and MQO files through the CLI: only the project's own errors
come out, within a time limit, the input is never changed and no partial output is left."""

from __future__ import annotations

import os
import random
import signal
from collections import Counter
from pathlib import Path

import pytest

from hairrig_usd.cli import main
from hairrig_usd.testing.synth import make_hair
from hairrig_usd.testing.usdstage import write_stage

from .fuzzing import mutate

CASES = int(os.environ.get("HAIRRIG_FUZZ_CASES", "1000"))  # per format; CI runs the default
LIMIT_S = 20
OK_CODES = {0, 2, 3, 4, 5}
SUMMARY: Counter = Counter()

OBJ = """# two strips
o bangs
v 0 1.6 0.1
v 0.01 1.6 0.1
v 0 1.5 0.1
v 0.01 1.5 0.1
v 0 1.4 0.1
v 0.01 1.4 0.1
vt 0 0
vt 1 0
f 1/1 2/2 4 3
f 3 4 6 5
g tail
v 0.05 1.6 -0.1
v 0.06 1.6 -0.1
v 0.05 1.5 -0.1
v 0.06 1.5 -0.1
f -4 -3 -1 -2
"""

MQO = """Metasequoia Document
Format Text Ver 1.0

Scene {
	pos 0 0 1500
}
Object "hair" {
	depth 0
	visible 15
	mirror 0
	vertex 6 {
		0 160 10
		1 160 10
		0 150 10
		1 150 10
		0 140 10
		1 140 10
	}
	face 2 {
		4 V(0 2 3 1)
		4 V(2 4 5 3)
	}
}
Eof
"""


class _Timeout(Exception):
    pass


def _alarm(signum, frame):
    raise _Timeout


def _run_cases(tmp_path: Path, name: str, seed_bytes: bytes, extra: list[str]) -> Counter:
    rng = random.Random(f"hairrig-fuzz-{name}")
    codes: Counter = Counter()
    old = signal.signal(signal.SIGALRM, _alarm)
    try:
        for case in range(CASES):
            kind, data = mutate(seed_bytes, rng)
            d = tmp_path / f"c{case}"
            d.mkdir()
            src = d / name
            src.write_bytes(data)
            signal.alarm(LIMIT_S)
            try:
                code = main([str(src), "-q", *extra])
            except _Timeout:
                pytest.fail(f"{name} case {case} ({kind}) took over {LIMIT_S}s")
            finally:
                signal.alarm(0)
            assert code in OK_CODES, f"{name} case {case} ({kind}) exit {code}"
            assert src.read_bytes() == data, f"{name} case {case}: input changed"
            left = sorted(p.name for p in d.iterdir() if p.name != name)
            if code == 0:
                assert left == [src.name.rsplit(".", 1)[0] + ".hairrig.usda"], left
            else:
                assert left == [], f"{name} case {case} ({kind}) left {left}"
            codes[(kind, code)] += 1
            SUMMARY[f"{name.rsplit('.', 1)[1]}:{kind}"] += 1
            for p in d.iterdir():
                p.unlink()
            d.rmdir()
    finally:
        signal.signal(signal.SIGALRM, old)
    return codes


@pytest.fixture(scope="module")
def usda_bytes(tmp_path_factory) -> bytes:
    tmp = tmp_path_factory.mktemp("seed")
    hair = make_hair(("ribbon", "tube"), n_strands=2, seed=9, segments=4, sides=(4, 4))
    return write_stage(tmp / "seed.usda", hair).read_bytes()


def test_fuzz_usda(tmp_path, usda_bytes, capsys):
    codes = _run_cases(tmp_path, "hair.usda", usda_bytes, [])
    assert sum(codes.values()) == CASES
    assert any(code != 0 for _, code in codes)  # the mutations do reach the error paths


def test_fuzz_obj(tmp_path):
    codes = _run_cases(tmp_path, "hair.obj", OBJ.encode(), ["--all"])
    assert sum(codes.values()) == CASES


def test_fuzz_mqo(tmp_path):
    codes = _run_cases(tmp_path, "hair.mqo", MQO.encode(), ["--all"])
    assert sum(codes.values()) == CASES


def test_seeds_rig_cleanly(tmp_path, usda_bytes):
    """The unmutated seeds must succeed, or the fuzz cases prove nothing."""
    for name, data, extra in (("a.usda", usda_bytes, []), ("b.obj", OBJ.encode(), ["--all"]),
                              ("c.mqo", MQO.encode(), ["--all"])):  # fmt: skip
        (tmp_path / name).write_bytes(data)
        assert main([str(tmp_path / name), "-q", *extra]) == 0, name
