"""Hostile files for the input-limit tests and ``benchmarks/bombs.py``: each is small on disk
and would cost gigabytes (or tens of seconds) if its declared sizes were believed."""

from __future__ import annotations

import json
import struct
import zipfile
import zlib
from pathlib import Path

import numpy as np

_MQO_HEAD = b"Metasequoia Document\r\nFormat Text Ver 1.0\r\n\r\n"


def _deflate_repeated(chunk: bytes, times: int) -> tuple[bytes, int]:
    """Raw deflate of ``chunk`` x ``times`` without holding the inflated text; (data, crc)."""
    comp = zlib.compressobj(9, zlib.DEFLATED, -15)
    crc, parts = 0, []
    for _ in range(times):
        parts.append(comp.compress(chunk))
        crc = zlib.crc32(chunk, crc)
    parts.append(comp.flush())
    return b"".join(parts), crc


def _zip_one(path: Path, name: str, data: bytes, crc: int, declared: int) -> Path:
    """A one-member deflated zip whose headers say ``declared`` bytes inflated."""
    fname = name.encode()
    local = struct.pack(
        "<4sHHHHHIIIHH", b"PK\x03\x04", 20, 0, 8, 0, 0, crc, len(data), declared, len(fname), 0
    )
    central = struct.pack(
        "<4sHHHHHHIIIHHHHHII",
        b"PK\x01\x02", 20, 20, 0, 8, 0, 0, crc, len(data), declared, len(fname), 0, 0, 0, 0, 0, 0,
    )  # fmt: skip
    body = local + fname + data
    cd = central + fname
    end = struct.pack("<4sHHHHIIH", b"PK\x05\x06", 0, 0, 1, 1, len(cd), len(body), 0)
    path.write_bytes(body + cd + end)
    return path


def mqoz_bomb(path: Path, inflated_mb: int = 200, lie: bool = False) -> Path:
    """A ``.mqoz`` whose ``.mqo`` inflates to ``inflated_mb`` MB of text from ~1/1000 of that.

    ``lie``: the headers claim 1 MB inflated (a reader trusting them would stop there; one that
    trusts the stream would inflate it all).
    """
    chunk = _MQO_HEAD + b" " * ((1 << 20) - len(_MQO_HEAD))
    data, _ = _deflate_repeated(b" " * (1 << 20), inflated_mb - 1)
    head = zlib.compressobj(9, zlib.DEFLATED, -15)
    first = head.compress(chunk) + head.flush(zlib.Z_SYNC_FLUSH)
    crc = zlib.crc32(b" " * (1 << 20) * (inflated_mb - 1), zlib.crc32(chunk))
    size = inflated_mb << 20
    return _zip_one(path, "bomb.mqo", first + data, crc, (1 << 20) if lie else size)


def _crate_with(path: Path) -> bytes:
    from pxr import Usd, UsdGeom, Vt

    tmp = path.with_name(path.stem + ".src.usdc")
    stage = Usd.Stage.CreateNew(str(tmp))
    UsdGeom.Xform.Define(stage, "/Char")
    mesh = UsdGeom.Mesh.Define(stage, "/Char/hair")
    pts = np.random.default_rng(0).random((400, 3)).astype(np.float32)
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(pts))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([4] * 100))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray(list(range(400))))
    stage.GetRootLayer().Save()
    data = tmp.read_bytes()
    tmp.unlink()
    return data


def usdc_lying(path: Path, what: str = "specs", count: int = 300_000_000) -> Path:
    """A 10 KB crate that declares ``count`` specs (``what="specs"``: USD took 20+ GB on it)
    or a face-index array of ``count`` entries (``what="array"``: USD read 1.2 GB)."""
    from ..usd.guard import _Crate

    data = bytearray(_crate_with(path))
    crate = _Crate(memoryview(data), 1 << 30, str(path))
    if what == "specs":
        start, _ = crate.section_starts()["SPECS"]
        struct.pack_into("<Q", data, start, count)
    else:
        ints = [off for off, kind, compressed in crate.array_sizes() if kind == 3 and compressed]
        struct.pack_into("<Q", data, ints[-1], count)
    del crate
    path.write_bytes(bytes(data))
    return path


def usdz_lying(path: Path, what: str = "specs") -> Path:
    """A ``.usdz`` (stored, as the format requires) holding a lying crate."""
    inner = usdc_lying(path.with_name(path.stem + ".inner.usdc"), what)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as z:
        z.write(inner, "hair.usdc")
    inner.unlink()
    return path


def glb_lying(path: Path, mode: str = "count") -> Path:
    """A ``.glb`` whose POSITION accessor declares 2**31 vertices (``mode="count"``, held by no
    buffer) or overlapping 1-byte strides (``mode="stride"``)."""
    # One quad of two triangles, built here (trimesh, which could write it, is a test extra).
    indices = np.array([0, 1, 2, 0, 2, 3], "<u4").tobytes()
    points = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], "<f4").tobytes()
    binary = indices + points
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "hair", "mesh": 0}],
        "meshes": [{"name": "hair", "primitives": [
            {"attributes": {"POSITION": 1}, "indices": 0, "mode": 4}]}],
        "accessors": [
            {"componentType": 5125, "type": "SCALAR", "bufferView": 0, "count": 6,
             "min": [0], "max": [3]},
            {"componentType": 5126, "type": "VEC3", "bufferView": 1, "count": 4,
             "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]},
        ],
        "buffers": [{"byteLength": len(binary)}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": len(indices)},
            {"buffer": 0, "byteOffset": len(indices), "byteLength": len(points)},
        ],
    }  # fmt: skip
    binary = struct.pack("<II", len(binary), 0x004E4942) + binary
    pos = doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
    acc = doc["accessors"][pos]
    if mode == "count":
        acc.pop("bufferView", None)
        acc["count"] = 1 << 31
    else:
        view = doc["bufferViews"][acc["bufferView"]]
        view["byteStride"] = 4  # 12-byte elements 4 bytes apart: 3x the elements the bytes hold
        acc["count"] = (view["byteLength"] - 12) // 4 + 1
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    body = struct.pack("<II", len(text), 0x4E4F534A) + text + binary
    path.write_bytes(struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body)
    return path
