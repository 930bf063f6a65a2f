"""MQO adapter: bytes-level parsing (CP932 trail bytes), mirrors, hidden objects, BVertex."""

from __future__ import annotations

import io
import struct
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import hairrig_adapters as ha
import numpy as np
import pytest
from pxr import Usd, UsdGeom, UsdShade

from hairrig_usd.errors import InputError

NL = b"\r\n"


@dataclass
class Obj:
    """A test object in MQO conventions (faces as MQO writes them, UV v top-down)."""

    name: str
    points: np.ndarray
    faces: Sequence[Sequence[int]]
    depth: int = 0
    visible: bool = True
    mirror: int = 0
    mirror_axis: int = 1
    uvs: Sequence[Sequence[float]] | None = None
    materials: Sequence[int] | None = None
    bvertex: bool = False
    uids: Sequence[int] | None = None
    uid: int | None = None
    extra: list[bytes] = field(default_factory=list)


def mqo_bytes(
    objects: Sequence[Obj],
    *,
    materials: Sequence[str] = ("hair",),
    version: str = "1.1",
    utf8: bool = False,
) -> bytes:
    """An .mqo file as Metasequoia lays it out (CRLF, tabs, CP932 unless ``utf8``)."""
    enc = "utf-8" if utf8 else "cp932"
    out = [b"Metasequoia Document", f"Format Text Ver {version}".encode()]
    if utf8:
        out.append(b"CodePage utf8")
    out += [b"", b"Scene {", b"\tpos 0.0000 0.0000 1500.0000", b"\tdirlights 1 {"]
    out += [b"\t\tlight {", b"\t\t\tdir 0.408 0.408 0.816", b"\t\t}", b"\t}", b"}"]
    out.append(f"Material {len(materials)} {{".encode())
    for m in materials:
        out.append(b'\t"' + m.encode(enc) + b'" shader(3) col(0.8 0.6 0.2 1.0) dif(0.8)')
    out.append(b"}")
    for o in objects:
        out.append(b'Object "' + o.name.encode(enc) + b'" {')
        if o.uid is not None:
            out.append(f"\tuid {o.uid}".encode())
        out += [f"\tdepth {o.depth}".encode(), b"\tfolding 0", b"\tscale 1 1 1"]
        out.append(f"\tvisible {15 if o.visible else 0}".encode())
        if o.mirror:
            out += [f"\tmirror {o.mirror}".encode(), f"\tmirror_axis {o.mirror_axis}".encode()]
            out.append(b"\tmirror_dis 1.000")
        out += o.extra
        pts = np.asarray(o.points, np.float32)
        if o.bvertex:
            out.append(f"\tBVertex {len(pts)} {{".encode())
            out.append(f"\t\tVector {len(pts)} [{12 * len(pts)}]".encode())
            out.append(struct.pack(f"<{pts.size}f", *pts.ravel()))
            out.append(b"\t}")
        else:
            out.append(f"\tvertex {len(pts)} {{".encode())
            out += [f"\t\t{x:.4f} {y:.4f} {z:.4f}".encode() for x, y, z in pts]
            out.append(b"\t}")
        if o.uids is not None:
            out += [b"\tvertexattr {", b"\t\tuid {"]
            out += [f"\t\t\t{u}".encode() for u in o.uids]
            out += [b"\t\t}", b"\t}"]
        out.append(f"\tface {len(o.faces)} {{".encode())
        for k, f in enumerate(o.faces):
            line = f"\t\t{len(f)} V({' '.join(map(str, f))})"
            if o.materials is not None:
                line += f" M({o.materials[k]})"
            if o.uvs is not None and len(f) > 2:
                line += " UV(" + " ".join(f"{u:.5f} {v:.5f}" for u, v in o.uvs[k]) + ")"
            out.append(line.encode())
        out += [b"\t}", b"}"]
    out.append(b"Eof")
    return NL.join(out) + NL


# Two Shift-JIS trail bytes that are chunk delimiters in ASCII: マ = 83 7D, ボ = 83 7B.
TRAIL = "前髪マ"
TRAIL2 = "ボブ"
STRIP = np.array([[1, 0, 0], [2, 0, 0], [2, 1, 0], [1, 1, 0], [2, 2, 0], [1, 2, 0]], float)
STRIP_FACES = [[0, 1, 2, 3], [3, 2, 4, 5]]


def _meshes(stage: Usd.Stage) -> dict[str, UsdGeom.Mesh]:
    return {p.GetDisplayName(): UsdGeom.Mesh(p) for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)}


def _normal(mesh: UsdGeom.Mesh) -> np.ndarray:
    p = np.array(mesh.GetPointsAttr().Get())[list(mesh.GetFaceVertexIndicesAttr().Get())[:3]]
    return np.cross(p[1] - p[0], p[2] - p[0])


def _write(tmp_path: Path, data: bytes, name: str = "hair.mqo") -> Path:
    p = tmp_path / name
    p.write_bytes(data)
    return p


def test_cp932_trail_bytes_do_not_end_chunks(tmp_path: Path) -> None:
    assert "マ".encode("cp932")[1:] == b"}" and "ボ".encode("cp932")[1:] == b"{"
    objs = [
        Obj(TRAIL, STRIP, STRIP_FACES, materials=[1, 1]),
        Obj(TRAIL2, STRIP + [0, 0, 1], STRIP_FACES, materials=[0, 1]),
    ]
    stage = ha.load(_write(tmp_path, mqo_bytes(objs, materials=("スキンマ", "髪ボ"))))
    meshes = _meshes(stage)
    assert set(meshes) == {TRAIL, TRAIL2}
    for name, m in meshes.items():
        prim = m.GetPrim()
        assert prim.GetName().isascii() and len(prim.GetName().strip("_")) > 0
        assert prim.GetCustomDataByKey(ha.SOURCE_KEY)["object"] == name
        assert list(m.GetFaceVertexCountsAttr().Get()) == [4, 4]
    assert list(meshes[TRAIL].GetPrim().GetCustomDataByKey(ha.SOURCE_KEY)["materials"]) == ["髪ボ"]
    mat, _ = UsdShade.MaterialBindingAPI(meshes[TRAIL].GetPrim()).ComputeBoundMaterial()
    assert mat.GetPrim().GetDisplayName() == "髪ボ"
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(0.001)


def test_utf8_codepage_and_versions(tmp_path: Path) -> None:
    for version, utf8 in (("1.0", False), ("1.1", False), ("1.2", True)):
        data = mqo_bytes([Obj("髪①", STRIP, STRIP_FACES)], version=version, utf8=utf8)
        (mesh,) = _meshes(ha.load(_write(tmp_path, data))).values()
        assert mesh.GetPrim().GetDisplayName() == "髪①"


def test_winding_reversed_uv_flipped_ngons_edges_dropped(tmp_path: Path) -> None:
    pts = np.array([[0, 0, 0], [1, 0, 0], [1.5, 1, 0], [0.5, 2, 0], [-0.5, 1, 0]], float)
    # Metasequoia winds clockwise seen from the front: a face seen from +Z is 0, 4, 3, 2, 1.
    faces = [[0, 4, 3, 2, 1], [0, 1]]
    uvs = [[(0, 0), (0.1, 0.2), (0.3, 0.4), (0.5, 0.6), (0.7, 0.8)], []]
    stage = ha.load(_write(tmp_path, mqo_bytes([Obj("ngon", pts, faces, uvs=uvs)])))
    (mesh,) = _meshes(stage).values()
    assert list(mesh.GetFaceVertexCountsAttr().Get()) == [5]  # the edge is not a face
    idx = list(mesh.GetFaceVertexIndicesAttr().Get())
    assert idx == [1, 2, 3, 4, 0]
    p = np.array(mesh.GetPointsAttr().Get(), float)[idx]
    normal = np.cross(p[1] - p[0], p[2] - p[0])
    assert normal[2] > 0  # counter-clockwise from +Z: right-handed, facing +Z
    st = np.array(UsdGeom.PrimvarsAPI(mesh).GetPrimvar("st").ComputeFlattened())
    np.testing.assert_allclose(
        st, [(0.7, 0.2), (0.5, 0.4), (0.3, 0.6), (0.1, 0.8), (0, 1)], atol=1e-6
    )
    assert len(mesh.GetPointsAttr().Get()) == 5  # every MQO vertex kept, in order


def test_bvertex_matches_text_vertices(tmp_path: Path) -> None:
    text = ha.load(_write(tmp_path, mqo_bytes([Obj("a", STRIP * 1.25, STRIP_FACES)]), "t.mqo"))
    binary = ha.load(
        _write(tmp_path, mqo_bytes([Obj("a", STRIP * 1.25, STRIP_FACES, bvertex=True)]), "b.mqo")
    )
    (mt,), (mb,) = _meshes(text).values(), _meshes(binary).values()
    np.testing.assert_allclose(mt.GetPointsAttr().Get(), mb.GetPointsAttr().Get())
    assert list(mt.GetFaceVertexIndicesAttr().Get()) == list(mb.GetFaceVertexIndicesAttr().Get())


def test_bvertex_bytes_with_braces_and_newlines(tmp_path: Path) -> None:
    # float32 whose bytes contain '}', '{' and '\n': binary data must not be split into lines
    vals = struct.unpack("<3f", b"}\n{\x3f" + b"\n}\n\x40" + b"{{}\x3e")
    pts = np.array([vals, [0, 0, 0], [1, 0, 0]], float)
    stage = ha.load(_write(tmp_path, mqo_bytes([Obj("b", pts, [[0, 1, 2]], bvertex=True)])))
    (mesh,) = _meshes(stage).values()
    np.testing.assert_allclose(np.array(mesh.GetPointsAttr().Get())[0], vals, rtol=1e-6)


def test_hidden_objects_skipped_unless_asked(tmp_path: Path) -> None:
    objs = [Obj("shown", STRIP, STRIP_FACES), Obj("hidden", STRIP, STRIP_FACES, visible=False)]
    p = _write(tmp_path, mqo_bytes(objs))
    assert set(_meshes(ha.load(p))) == {"shown"}
    both = ha.load(p, ha.AdapterOptions(include_hidden=True))
    assert set(_meshes(both)) == {"shown", "hidden"}
    hidden = _meshes(both)["hidden"].GetPrim()
    assert hidden.GetCustomDataByKey(ha.SOURCE_KEY)["hidden"] is True


def test_depth_tree_becomes_nested_prims(tmp_path: Path) -> None:
    objs = [
        Obj("head", STRIP, STRIP_FACES),
        Obj("bangs", STRIP, STRIP_FACES, depth=1),
        Obj("bangs tip", STRIP, STRIP_FACES, depth=2),
        Obj("hidden group", STRIP[:0], [], depth=1, visible=False),
        Obj("in hidden", STRIP, STRIP_FACES, depth=2),
        Obj("back", STRIP, STRIP_FACES, depth=0),
    ]
    stage = ha.load(_write(tmp_path, mqo_bytes(objs)))
    paths = {m.GetPrim().GetDisplayName(): str(m.GetPath()) for m in _meshes(stage).values()}
    assert paths == {
        "head": "/hair/head/head_mesh",
        "bangs": "/hair/head/bangs/bangs_mesh",
        "bangs tip": "/hair/head/bangs/bangs_tip",
        "in hidden": "/hair/head/hidden_group/in_hidden",
        "back": "/hair/back",
    }
    assert not stage.GetPrimAtPath("/hair/head/hidden_group").IsA(UsdGeom.Mesh)


@pytest.mark.parametrize("mirror", [1, 2])
def test_mirror_generates_named_halves(tmp_path: Path, mirror: int) -> None:
    pts = STRIP + [0.5, 0, 0]  # stored half on +X
    uvs = [[(0, 0), (1, 0), (1, 1), (0, 1)]] * 2
    stage = ha.load(
        _write(tmp_path, mqo_bytes([Obj("tail", pts, STRIP_FACES, mirror=mirror, uvs=uvs)]))
    )
    meshes = _meshes(stage)
    assert set(meshes) == {"tail_L", "tail_R"}
    left, right = meshes["tail_L"], meshes["tail_R"]
    assert left.GetPath().name == "tail_L" and right.GetPath().name == "tail_R"
    pl, pr = np.array(left.GetPointsAttr().Get()), np.array(right.GetPointsAttr().Get())
    np.testing.assert_allclose(pr, pl * [-1, 1, 1])
    # the generated half's faces are the mirror image of the stored ones, outside still outside
    nl, nr = _normal(left), _normal(right)
    np.testing.assert_allclose(nr, nl * [-1, 1, 1])
    assert nl[2] < 0  # MQO's counter-clockwise-from-+Z face looks down -Z in USD
    src = right.GetPrim().GetCustomDataByKey(ha.SOURCE_KEY)
    assert (src["object"], src["mirror"], src["side"], src["kind"]) == (
        "tail",
        "x",
        "R",
        "mqo-mirror",
    )
    assert left.GetPrim().GetCustomDataByKey(ha.SOURCE_KEY)["mirror"] == ""
    stl = np.array(UsdGeom.PrimvarsAPI(left).GetPrimvar("st").ComputeFlattened())
    str_ = np.array(UsdGeom.PrimvarsAPI(right).GetPrimvar("st").ComputeFlattened())
    # the same MQO corner keeps its uv in both halves
    il, ir = (
        list(left.GetFaceVertexIndicesAttr().Get()),
        list(right.GetFaceVertexIndicesAttr().Get()),
    )
    uv_l = {(f, v): tuple(stl[k]) for k, (f, v) in enumerate(zip(np.repeat([0, 1], 4), il))}
    uv_r = {(f, v): tuple(str_[k]) for k, (f, v) in enumerate(zip(np.repeat([0, 1], 4), ir))}
    assert uv_l == uv_r


def test_mirror_two_axes_four_halves(tmp_path: Path) -> None:
    pts = STRIP + [0.5, 0, 3]
    stage = ha.load(
        _write(tmp_path, mqo_bytes([Obj("q", pts, STRIP_FACES, mirror=1, mirror_axis=5)]))
    )
    meshes = _meshes(stage)
    assert set(meshes) == {"q_LF", "q_RF", "q_LB", "q_RB"}
    rb = np.array(meshes["q_RB"].GetPointsAttr().Get())
    np.testing.assert_allclose(rb, pts * [-1, 1, -1])
    # two reflections are a rotation: normals rotate with the points
    np.testing.assert_allclose(_normal(meshes["q_RB"]), _normal(meshes["q_LF"]) * [-1, 1, -1])


def test_mqoz(tmp_path: Path) -> None:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("hair.mqo", mqo_bytes([Obj(TRAIL, STRIP, STRIP_FACES)]))
    stage = ha.load(_write(tmp_path, buf.getvalue(), "hair.mqoz"))
    assert set(_meshes(stage)) == {TRAIL}


def test_units_and_up_axis_options(tmp_path: Path) -> None:
    p = _write(tmp_path, mqo_bytes([Obj("a", STRIP, STRIP_FACES)]))
    stage = ha.load(p, ha.AdapterOptions(meters_per_unit=0.01, up_axis="Z"))
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(0.01)
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z


BASE = mqo_bytes([Obj("a", STRIP, STRIP_FACES, materials=[0, 0])])


def _line_of(data: bytes, needle: bytes) -> int:
    return data[: data.index(needle)].count(b"\n") + 1


@pytest.mark.parametrize(
    ("old", "new", "what"),
    [
        (b"Metasequoia Document", b"Metasequoia Doc", "Metasequoia Document"),
        (b"Format Text Ver 1.1", b"Format Binary Ver 1.1", "Format Text"),
        (b"\t\t4 V(0 1 2 3)", b"\t\t4 V(0 1 2)", "expected 4"),
        (b"\t\t4 V(3 2 4 5)", b"\t\t4 V(3 2 4 9)", "out of range"),
        (b"\t\t2.0000 1.0000 0.0000", b"\t\t2.0000 1.0000 zero", "number"),
        (b"\tvertex 6 {", b"\tvertex 7 {", "7 vertices"),
        (b"\tface 2 {", b"\tface 3 {", "3 faces"),
        (b"\t\t4 V(0 1 2 3) M(0)", b"\t\t4 V(0 1 2 3) M(0) M(1)", "repeats M"),
        (b"\t\t4 V(0 1 2 3) M(0)", b"\t\tfour V(0 1 2 3) M(0)", "face line"),
        (b"\tdepth 0", b"\tdepth zero", "integer depth"),
    ],
)
def test_malformed_names_line(tmp_path: Path, old: bytes, new: bytes, what: str) -> None:
    assert old in BASE
    data = BASE.replace(old, new, 1)
    p = _write(tmp_path, data)
    with pytest.raises(InputError) as e:
        ha.load(p)
    assert e.value.file == str(p)
    line = _line_of(data, new)
    assert f"line {line}:" in str(e.value) and what in str(e.value)


def test_truncated_names_the_open_chunk(tmp_path: Path) -> None:
    data = BASE[: BASE.index(b"\tface")]
    with pytest.raises(InputError, match=f"line {_line_of(data, b'Object')}: .*not closed"):
        ha.load(_write(tmp_path, data))


def test_bad_zip_is_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="zip"):
        ha.load(_write(tmp_path, b"PK\x03\x04garbage", "x.mqoz"))
