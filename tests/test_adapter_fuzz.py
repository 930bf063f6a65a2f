"""Fuzzing the adapters: mutated and truncated files give InputError, never another exception."""

from __future__ import annotations

import io
import random
import zipfile
from pathlib import Path

import hairrig_adapters as ha
import numpy as np
import pytest
import trimesh
from hairrig_adapters import mqx

from hairrig_usd.errors import InputError
from tests.fuzzing import mutate
from tests.test_adapter_mqo import STRIP, STRIP_FACES, Obj, mqo_bytes
from tests.test_adapter_obj import QUADS

CASES = 120


def _mqo() -> bytes:
    uvs = [[(0, 0), (1, 0), (1, 1), (0, 1)]] * 2
    return mqo_bytes(
        [
            Obj("前髪マ", STRIP, STRIP_FACES, mirror=1, uvs=uvs, materials=[0, 1], uids=range(6)),
            Obj("ボブ", STRIP, STRIP_FACES, depth=1, bvertex=True),
            Obj("hidden", STRIP, STRIP_FACES, visible=False),
        ],
        materials=("髪", "skin"),
    )


def _mqoz(data: bytes) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("a.mqo", data)
    return buf.getvalue()


def _glb() -> bytes:
    box = trimesh.creation.box()
    box.visual = trimesh.visual.TextureVisuals(
        uv=np.random.default_rng(1).random((8, 2)),
        material=trimesh.visual.material.PBRMaterial(name="hair"),
    )
    return trimesh.Scene([box]).export(file_type="glb")


SOURCES = {
    ".obj": lambda: QUADS.encode(),
    ".mqo": _mqo,
    ".mqoz": lambda: _mqoz(_mqo()),
    ".glb": _glb,
}


@pytest.mark.parametrize("suffix", list(SOURCES))
def test_mutations_only_raise_input_error(tmp_path: Path, suffix: str) -> None:
    base = SOURCES[suffix]()
    ha.load(_put(tmp_path, "ok" + suffix, base))  # the unmutated file loads
    rng = random.Random(7)
    outcomes = {"loaded": 0, "InputError": 0}
    for k in range(CASES):
        kind, data = mutate(base, rng)
        if suffix == ".mqoz" and rng.random() < 0.5:  # also mutate inside the archive
            kind, inner = mutate(_mqo(), rng)
            data = _mqoz(inner)
        p = _put(tmp_path, f"m{k}{suffix}", data)
        try:
            ha.load(p)
            outcomes["loaded"] += 1
        except InputError as e:
            assert e.file == str(p), (kind, e)
            outcomes["InputError"] += 1
    assert outcomes["InputError"] > CASES // 5  # the mutations did break things


def test_mqx_reader_mutations(tmp_path: Path) -> None:
    base = (
        b'<?xml version="1.0" encoding="utf-8"?><MetasequoiaDocument><IncludedBy>a.mqo'
        b'</IncludedBy><Plugin.56A31D20.71F282AB name="Bone"><BoneSet2><Bone id="1" '
        b'name="a" pos="1,2,3"><W obj="1"><V v="1" w="100" /></W></Bone><Bone id="2" '
        b'name="b" parent="1" pos="1,3,3" /></BoneSet2><Obj id="1" />'
        b"</Plugin.56A31D20.71F282AB></MetasequoiaDocument>"
    )
    bones, weights = mqx.read_mqx(_put(tmp_path, "ok.mqx", base))
    assert [b.name for b in bones] == ["a", "b"] and weights == {(1, 1): {1: 1.0}}
    rng = random.Random(11)
    for k in range(CASES):
        _, data = mutate(base, rng)
        try:
            mqx.read_mqx(_put(tmp_path, f"m{k}.mqx", data))
        except InputError:
            pass


def _put(tmp_path: Path, name: str, data: bytes) -> Path:
    p = tmp_path / name
    p.write_bytes(data)
    return p
