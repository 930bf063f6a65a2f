"""Metasequoia ``.mqo`` / ``.mqoz`` -> USD stage.

Parsed as bytes: CP932 trail bytes include ``{ } \\ | [`` (マ is ``83 7D``, ボ is ``83 7B``), so
only quoted strings are decoded (CP932, or UTF-8 where ``CodePage utf8`` says so) and ``}`` ends a
chunk only at the start of a stripped line. ``Format Text Ver 1.0 / 1.1 / 1.2``; ``vertex`` and
``BVertex`` (little-endian float32); faces of any size (2-vertex faces are edges and are not
authored); ``vertexattr { uid { } }`` kept for the MQX bone writer.

Conventions of the stage (see also :mod:`hairrig_adapters`):

* points are the file's coordinates unchanged (no axis swap, no scaling, and an object's
  ``scale`` / ``rotation`` / ``translation`` lines are not applied: vertices are taken as stored,
  which is where Metasequoia shows them); default ``upAxis`` Y and
  ``metersPerUnit`` 0.001 (1 unit = 1 mm: the format defines no unit, so this is a choice; pass
  ``meters_per_unit`` for models made in cm (0.01) or other scales);
* every vertex of an object is a point of its prim, in file order, referenced or not, so prim
  point ``i`` is MQO vertex ``i`` (needed to write weights back);
* faces are reversed (Metasequoia winds the other way) and ``st = (u, 1 - v)``;
* objects keep their ``depth`` tree: an object with children is an Xform whose own faces are a
  child Mesh ``<name>_mesh``; hidden objects (``visible 0``) are skipped unless
  ``include_hidden`` (a hidden object with visible children stays as an empty Xform);
* a mirrored object (``mirror 1|2``, ``mirror_axis`` bits X=1, Y=2, Z=4) becomes one prim per
  half: the stored half and each generated reflection, as sibling prims with a side suffix:
  ``_L`` / ``_R`` for the +X / -X half (a character facing +Z, glTF/VRM style, has its left on
  +X), ``_U`` / ``_D`` for +Y / -Y and ``_F`` / ``_B`` for +Z / -Z. The stored half's side is the
  sign of its vertices' mean coordinate. Each half's ``customData["hairrig:source"]`` has
  ``object`` (exact name), ``mirror`` (the axes reflected: ``""`` for the stored half, ``"x"``,
  ``"xz"`` ...) and ``side`` (``"L"``, ``"R"``, ...). A connected mirror (``mirror 2``) is
  generated like a separate one: vertices on the plane are duplicated, one per half.
"""

from __future__ import annotations

import re
import zipfile
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hairrig_usd.errors import InputError
from hairrig_usd.limits import DEFAULT_MAX_INPUT_BYTES, check_file_size, read_member

from . import _stage
from ._options import AdapterOptions

SUFFIXES = (".mqo", ".mqoz")
DEFAULT_UP = "Y"
DEFAULT_METERS_PER_UNIT = 0.001

_AXES = ((1, "x", ("L", "R")), (2, "y", ("U", "D")), (4, "z", ("F", "B")))


@dataclass
class MqoObject:
    """One ``Object`` chunk, in the file's conventions (MQO winding, UV v top-down)."""

    name: str
    line: int  # 1-based line of the ``Object`` line
    uid: int | None = None
    depth: int = 0
    visible: bool = True
    mirror: int = 0
    mirror_axis: int = 1
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (n, 3) float64
    vertex_uids: np.ndarray | None = None  # (n,) int64 from vertexattr uid
    counts: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))  # (m,) all faces
    indices: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))  # (sum,)
    material: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))  # (m,) -1 none
    uv: np.ndarray | None = None  # (sum, 2) float64 per corner, 0 where a face has none
    has_uv: np.ndarray | None = None  # (m,) bool
    # byte spans [start, end) in the decompressed file, for the MQX copy
    span: tuple[int, int] = (0, 0)
    header_end: int = 0  # end of the ``Object "..." {`` line
    vertex_span: tuple[int, int] | None = None
    vertexattr_span: tuple[int, int] | None = None
    face_span: tuple[int, int] | None = None
    mirror_span: tuple[int, int] | None = None  # the ``mirror n`` line

    @property
    def mirror_axes(self) -> int:
        return self.mirror_axis & 7 if self.mirror else 0


@dataclass
class MqoDocument:
    file: str
    version: str
    encoding: str
    data: bytes  # the decompressed file
    materials: list[_stage.MaterialInfo]
    objects: list[MqoObject]
    include_xml: list[str]
    include_spans: list[tuple[int, int]]
    body_start: int  # first byte after the header lines (Metasequoia, Format, CodePage)
    newline: bytes
    diagnostics: dict[str, str]


class _Reader:
    def __init__(self, data: bytes, file: str):
        self.data = data
        self.file = file
        self.pos = 0

    def line_no(self, offset: int) -> int:
        return self.data.count(b"\n", 0, offset) + 1

    def error(self, offset: int, message: str) -> InputError:
        return InputError(f"line {self.line_no(offset)}: {message}", file=self.file)

    def next_line(self) -> tuple[int, bytes] | None:
        """(start offset, stripped content) of the next line, or None at the end."""
        if self.pos >= len(self.data):
            return None
        start = self.pos
        end = self.data.find(b"\n", start)
        end = len(self.data) if end < 0 else end + 1
        self.pos = end
        return start, self.data[start:end].strip()

    def block(self, what: str, opened_at: int) -> tuple[int, bytes]:
        """Raw bytes from here to the next ``}`` (a chunk holding only numbers / ASCII)."""
        start = self.pos
        end = self.data.find(b"}", start)
        if end < 0:
            raise self.error(opened_at, f"{what} chunk is not closed: expected '}}'")
        nl = self.data.find(b"\n", end)
        self.pos = len(self.data) if nl < 0 else nl + 1
        return start, self.data[start:end]

    def chunk_lines(self, opened_at: int, what: str) -> Iterator[tuple[int, bytes]]:
        """The lines of a chunk whose opening line has been read, up to its closing ``}``.

        A nested chunk's lines come through too: callers skip what they do not read. The
        reader may be moved on between lines (binary vertex data).
        """
        while True:
            ln = self.next_line()
            if ln is None:
                raise self.error(opened_at, f"{what} is not closed: expected '}}'")
            if ln[1].startswith(b"}"):
                return
            yield ln

    def skip_chunk(self, opened_at: int, what: str) -> None:
        """Skip a chunk whose opening line has been read (nested chunks included)."""
        depth = 1
        while depth:
            ln = self.next_line()
            if ln is None:
                raise self.error(opened_at, f"{what} chunk is not closed: expected '}}'")
            s = ln[1]
            if s.startswith(b"}"):
                depth -= 1
            elif s.endswith(b"{"):
                depth += 1


def _int(r: _Reader, tok: bytes, offset: int, what: str) -> int:
    try:
        return int(tok)
    except ValueError:
        raise r.error(offset, f"expected an integer {what}, got {_show(tok)}") from None


def _float(r: _Reader, tok: bytes, offset: int, what: str) -> float:
    try:
        v = float(tok)
    except ValueError:
        raise r.error(offset, f"expected a number for {what}, got {_show(tok)}") from None
    if not np.isfinite(v):
        raise r.error(offset, f"non-finite {what}")
    return v


def _show(tok: bytes) -> str:
    return repr(tok.decode("ascii", "replace")[:40])


def _quoted(r: _Reader, line: bytes, offset: int, what: str) -> bytes:
    a = line.find(b'"')
    b = line.rfind(b'"')
    if a < 0 or b <= a:
        raise r.error(offset, f"expected a quoted {what} name")
    return line[a + 1 : b]


def _decode(raw: bytes, encoding: str, diagnostics: dict[str, str]) -> str:
    for enc in (encoding, "utf-8" if encoding == "cp932" else "cp932"):
        try:
            return raw.decode(enc)
        except UnicodeDecodeError:
            pass
    diagnostics["name-encoding"] = f"names not valid {encoding}: undecodable bytes replaced"
    return raw.decode(encoding, "replace")


def _numbers(r: _Reader, start: int, block: bytes, dtype: type, what: str) -> np.ndarray:
    toks = block.split()
    try:
        out = np.array(list(map(dtype, toks)), dtype) if toks else np.zeros(0, dtype)
    except OverflowError:
        raise r.error(start, f"number out of range in {what}") from None
    except ValueError:
        for k, t in enumerate(toks):
            try:
                dtype(t)
            except ValueError:
                off = start + _nth_token_offset(block, k)
                raise r.error(off, f"expected a number in {what}, got {_show(t)}") from None
        raise  # pragma: no cover
    if dtype is float and not np.all(np.isfinite(out)):
        k = int(np.flatnonzero(~np.isfinite(out))[0])
        raise r.error(start + _nth_token_offset(block, k), f"non-finite number in {what}")
    return out


def _nth_token_offset(block: bytes, k: int) -> int:
    for i, m in enumerate(re.finditer(rb"\S+", block)):
        if i == k:
            return m.start()
    return len(block)


_FIELD = {key: re.compile(rb"(?<![A-Za-z])" + key + rb"\(([^)]*)\)") for key in (b"V", b"M", b"UV")}
_COUNT = re.compile(rb"(?m)^[ \t]*(-?\d+)(?=[ \t]|$)")


_SHAPE_DELETE = b"0123456789.-+eE \t\r"
_FAST_FIELDS = {b"V", b"M", b"UV", b"COL", b"CRS", b"UID"}
_FIELD_NAME = re.compile(rb"([A-Z]+)\(\)")


def _faces_fast(
    block: bytes, n_faces: int, n_verts: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None] | None:
    """The usual face chunk, parsed group by group of lines with the same layout.

    Returns None whenever anything is unusual; the general parser then finds and reports it.
    """
    lines = [ln for ln in block.split(b"\n") if ln.strip()]
    if len(lines) != n_faces:
        return None
    groups: dict[tuple[bytes, bytes], list[int]] = {}
    for i, ln in enumerate(lines):
        groups.setdefault((ln.split(None, 1)[0], ln.translate(None, _SHAPE_DELETE)), []).append(i)
    counts = np.zeros(n_faces, np.int64)
    parsed = []
    for (head, shape), rows in groups.items():
        if not head.isdigit():
            return None
        c = int(head)
        fields = _FIELD_NAME.findall(shape)
        if (
            c < 1
            or b"".join(f + b"()" for f in fields) != shape
            or len(set(fields)) != len(fields)
            or not set(fields) <= _FAST_FIELDS
            or b"V" not in fields
        ):
            return None
        widths = {b"V": c, b"M": 1, b"UV": 2 * c, b"COL": c, b"CRS": c, b"UID": 1}
        width = 1 + sum(widths[f] for f in fields)
        joined = b" ".join(lines[i] for i in rows)
        for f in sorted(fields, key=len, reverse=True):  # "UV(" before "V("
            joined = joined.replace(f + b"(", b" ")
        toks = joined.replace(b")", b" ").split()
        if len(toks) != width * len(rows):
            return None
        table = np.array(toks, dtype=object).reshape(len(rows), width)
        cols, at = {}, 1
        for f in fields:
            cols[f] = table[:, at : at + widths[f]]
            at += widths[f]
        idx = np.asarray(rows)
        counts[idx] = c
        parsed.append((idx, c, cols))
    offsets = np.cumsum(counts) - counts
    indices = np.zeros(int(counts.sum()), np.int64)
    material = np.full(n_faces, -1, np.int64)
    uv = has_uv = None
    try:
        for idx, c, cols in parsed:
            where = (offsets[idx][:, None] + np.arange(c)).ravel()
            indices[where] = np.array(list(map(int, cols[b"V"].ravel())), np.int64)
            if b"M" in cols:
                material[idx] = np.array(list(map(int, cols[b"M"].ravel())), np.int64)
            if b"UV" in cols:
                if uv is None:
                    uv = np.zeros((len(indices), 2))
                    has_uv = np.zeros(n_faces, bool)
                vals = np.array(list(map(float, cols[b"UV"].ravel())), np.float64)
                uv[where] = vals.reshape(-1, 2)
                has_uv[idx] = True
    except (ValueError, OverflowError):
        return None
    if len(indices) and (indices.min() < 0 or indices.max() >= n_verts):
        return None
    if uv is not None and not np.all(np.isfinite(uv)):
        return None
    return counts, indices, material, uv, has_uv


def _faces(
    r: _Reader, start: int, block: bytes, n_faces: int, n_verts: int, obj: str, opened_at: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Vectorised parse of a ``face`` chunk body: counts, indices, material, uv, has_uv."""
    got = _faces_fast(block, n_faces, n_verts)
    if got is not None:
        return got
    nl = np.flatnonzero(np.frombuffer(block, np.uint8) == 10)
    nonblank = [m for m in re.finditer(rb"(?m)^[ \t]*(\S)", block)]
    cm = [m for m in _COUNT.finditer(block)]
    if len(nonblank) != len(cm):
        bad = next(
            (a for a, b in zip(nonblank, cm, strict=False) if a.start() != b.start()), nonblank[-1]
        )
        raise r.error(start + bad.start(1), f"object {obj}: expected 'n V(...)' face line")
    if len(cm) != n_faces:
        raise r.error(opened_at, f"object {obj}: face chunk says {n_faces} faces, holds {len(cm)}")
    counts = _numbers(r, start, b" ".join(m.group(1) for m in cm), int, "face vertex counts")
    face_line = np.searchsorted(nl, np.array([m.start() for m in cm], np.int64))

    def where(face: int) -> int:
        return start + cm[face].start()

    if np.any(counts < 1):
        f = int(np.flatnonzero(counts < 1)[0])
        raise r.error(where(f), f"object {obj}: face {f} has {counts[f]} vertices")

    def field(key: bytes) -> tuple[np.ndarray, list[bytes]]:
        ms = list(_FIELD[key].finditer(block))
        lines = np.searchsorted(nl, np.array([m.start() for m in ms], np.int64))
        face = np.searchsorted(face_line, lines)
        ok = (face < len(face_line)) & (face_line[np.minimum(face, len(face_line) - 1)] == lines)
        if len(ms) and not ok.all():  # pragma: no cover - every line with a field has a count
            raise r.error(start + ms[int(np.flatnonzero(~ok)[0])].start(), "stray face field")
        if len(np.unique(face)) != len(face):
            f = int(face[np.flatnonzero(np.diff(face) == 0)[0]])
            raise r.error(where(f), f"object {obj}: face {f} repeats {key.decode()}()")
        return face, [m.group(1) for m in ms]

    vf, vc = field(b"V")
    if len(vf) != n_faces:
        missing = np.setdiff1d(np.arange(n_faces), vf)
        f = int(missing[0])
        raise r.error(where(f), f"object {obj}: face {f} has no V(...)")
    per = np.array([len(c.split()) for c in vc], np.int64) if vc else np.zeros(0, np.int64)
    bad = np.flatnonzero(per != counts)
    if len(bad):
        f = int(bad[0])
        raise r.error(
            where(f), f"object {obj}: face {f} V() has {per[f]} indices, expected {counts[f]}"
        )
    indices = _numbers(r, start + cm[0].start() if cm else start, b" ".join(vc), int, "V()")
    if len(indices) and (indices.min() < 0 or indices.max() >= n_verts):
        k = int(np.flatnonzero((indices < 0) | (indices >= n_verts))[0])
        f = int(np.searchsorted(np.cumsum(counts), k, side="right"))
        raise r.error(
            where(f),
            f"object {obj}: face {f} vertex index {indices[k]} out of range 0..{n_verts - 1}",
        )

    material = np.full(n_faces, -1, np.int64)
    mf, mc = field(b"M")
    if len(mf):
        vals = [c.split() for c in mc]
        if any(len(v) != 1 for v in vals):
            f = int(mf[next(k for k, v in enumerate(vals) if len(v) != 1)])
            raise r.error(where(f), f"object {obj}: face {f} M() expects one material index")
        material[mf] = _numbers(r, where(int(mf[0])), b" ".join(mc), int, "M()")

    uv = has_uv = None
    uf, uc = field(b"UV")
    if len(uf):
        per_uv = np.array([len(c.split()) for c in uc], np.int64)
        bad = np.flatnonzero(per_uv != 2 * counts[uf])
        if len(bad):
            f = int(uf[bad[0]])
            raise r.error(
                where(f),
                f"object {obj}: face {f} UV() has {per_uv[bad[0]]} numbers, "
                f"expected {2 * counts[f]}",
            )
        vals = _numbers(r, where(int(uf[0])), b" ".join(uc), float, "UV()").reshape(-1, 2)
        offsets = np.concatenate([[0], np.cumsum(counts)])
        uv = np.zeros((int(counts.sum()), 2))
        has_uv = np.zeros(n_faces, bool)
        has_uv[uf] = True
        c = counts[uf]
        rel = np.arange(int(c.sum())) - np.repeat(np.cumsum(c) - c, c)
        uv[np.repeat(offsets[uf], c) + rel] = vals
    return counts, indices, material, uv, has_uv


def _bvertex(r: _Reader, n: int, opened_at: int, obj: str) -> np.ndarray:
    points = None
    for off, s in r.chunk_lines(opened_at, f"object {obj}: BVertex chunk"):
        if s.startswith(b"Vector"):
            m = re.match(rb"Vector\s+(\d+)\s*\[\s*(\d+)\s*\]", s)
            if not m:
                raise r.error(off, f"object {obj}: expected 'Vector n [bytes]'")
            count, size = int(m.group(1)), int(m.group(2))
            if count != n or size != 12 * n:
                raise r.error(
                    off,
                    f"object {obj}: Vector {count} [{size}] does not match BVertex {n} "
                    f"(expected Vector {n} [{12 * n}])",
                )
            if r.pos + size > len(r.data):
                raise r.error(off, f"object {obj}: file ends inside {size} bytes of vertex data")
            raw = np.frombuffer(r.data, "<f4", count=3 * n, offset=r.pos)
            points = raw.astype(np.float64).reshape(n, 3)
            if not np.all(np.isfinite(points)):
                raise r.error(off, f"object {obj}: non-finite BVertex coordinate")
            r.pos += size
        elif s.endswith(b"{"):
            r.skip_chunk(off, "BVertex sub")
    if points is None:
        raise r.error(opened_at, f"object {obj}: BVertex without 'Vector n [bytes]' data")
    return points


def _object(r: _Reader, name_raw: bytes, opened_at: int, doc_enc: str, diag: dict) -> MqoObject:
    name_shown = _show(name_raw)
    obj = MqoObject(name="", line=r.line_no(opened_at))
    obj.header_end = r.pos
    obj.name = _decode(name_raw, doc_enc, diag)
    n_faces_decl = 0
    for off, s in r.chunk_lines(opened_at, f"object {name_shown}"):
        if not s:
            continue
        toks = s.split()
        key = toks[0]
        arg = toks[1] if len(toks) > 1 else b""
        if key in (b"uid", b"depth", b"visible", b"mirror", b"mirror_axis"):
            v = _int(r, arg, off, key.decode())
            if key == b"uid":
                obj.uid = v
            elif key == b"depth":
                obj.depth = v
            elif key == b"visible":
                obj.visible = v != 0
            else:
                if key == b"mirror":
                    obj.mirror = v
                    obj.mirror_span = (off, r.pos)
                else:
                    obj.mirror_axis = v
        elif key == b"vertex" and s.endswith(b"{"):
            n = _int(r, arg, off, "vertex count")
            bstart, block = r.block("vertex", off)
            vals = _numbers(r, bstart, block, float, "vertex")
            if len(vals) != 3 * n:
                raise r.error(
                    off,
                    f"object {name_shown}: vertex chunk says {n} vertices, "
                    f"holds {len(vals)} numbers (expected {3 * n})",
                )
            obj.points = vals.reshape(n, 3)
            obj.vertex_span = (off, r.pos)
        elif key == b"BVertex" and s.endswith(b"{"):
            n = _int(r, arg, off, "BVertex count")
            obj.points = _bvertex(r, n, off, name_shown)
            obj.vertex_span = (off, r.pos)
        elif key == b"vertexattr" and s.endswith(b"{"):
            for soff, ss in r.chunk_lines(off, "vertexattr chunk"):
                if ss.startswith(b"uid") and ss.endswith(b"{"):
                    bstart, block = r.block("uid", soff)
                    obj.vertex_uids = _numbers(r, bstart, block, int, "vertexattr uid")
                elif ss.endswith(b"{"):
                    r.skip_chunk(soff, "vertexattr")
            obj.vertexattr_span = (off, r.pos)
        elif key == b"face" and s.endswith(b"{"):
            n_faces_decl = _int(r, arg, off, "face count")
            bstart, block = r.block("face", off)
            face_data = (bstart, block, off)
            obj.face_span = (off, r.pos)
        elif s.endswith(b"{"):
            r.skip_chunk(off, key.decode("ascii", "replace"))
    obj.span = (opened_at, r.pos)
    if obj.face_span is not None:
        bstart, block, fopen = face_data
        obj.counts, obj.indices, obj.material, obj.uv, obj.has_uv = _faces(
            r, bstart, block, n_faces_decl, len(obj.points), name_shown, fopen
        )
    if obj.vertex_uids is not None and len(obj.vertex_uids) != len(obj.points):
        raise r.error(
            obj.vertexattr_span[0] if obj.vertexattr_span else opened_at,
            f"object {name_shown}: vertexattr uid has {len(obj.vertex_uids)} entries, "
            f"expected {len(obj.points)}",
        )
    return obj


_MAT_COL = re.compile(rb"(?<![A-Za-z_])col\(([^)]*)\)")
_MAT_DIF = re.compile(rb"(?<![A-Za-z_])dif\(([^)]*)\)")


def _materials(r: _Reader, opened_at: int, enc: str, diag: dict) -> list[_stage.MaterialInfo]:
    out: list[_stage.MaterialInfo] = []
    for off, s in r.chunk_lines(opened_at, "Material chunk"):
        if not s.startswith(b'"'):
            if s.endswith(b"{"):
                r.skip_chunk(off, "Material")
            continue
        end = s.find(b'"', 1)
        if end < 0:
            raise r.error(off, "expected a quoted material name")
        name = _decode(s[1:end], enc, diag)
        rest = s[end + 1 :]
        color = opacity = None
        m = _MAT_COL.search(rest)
        if m:
            vals = [_float(r, t, off, "col()") for t in m.group(1).split()]
            if len(vals) >= 3:
                dm = _MAT_DIF.search(rest)
                dif = _float(r, dm.group(1).strip(), off, "dif()") if dm else 1.0
                color = tuple(float(np.clip(v * dif, 0.0, 1.0)) for v in vals[:3])
                opacity = vals[3] if len(vals) > 3 else None
        out.append(_stage.MaterialInfo(name, color, opacity))
    return out


def parse(data: bytes, file: str) -> MqoDocument:
    """Parse the bytes of an ``.mqo`` file (raises InputError with the line on malformed input)."""
    r = _Reader(data, file)
    diag: dict[str, str] = {}
    first = r.next_line()
    if first is None or not first[1].lstrip(b"\xef\xbb\xbf").startswith(b"Metasequoia Document"):
        raise InputError("line 1: expected 'Metasequoia Document'", file=file)
    second = r.next_line()
    m = re.match(rb"Format\s+(\w+)\s+Ver\s+(\S+)", second[1]) if second else None
    if not m:
        raise InputError("line 2: expected 'Format Text Ver 1.x'", file=file)
    if m.group(1) != b"Text":
        raise InputError(
            f"line 2: only 'Format Text' is supported, not {_show(m.group(1))}", file=file
        )
    version = m.group(2).decode("ascii", "replace")
    if version not in ("1.0", "1.1", "1.2"):
        if not version.startswith("1."):
            raise InputError(f"line 2: unsupported format version {version!r}", file=file)
        diag["mqo-version"] = f"format version {version} read as 1.2"
    newline = b"\r\n" if b"\r\n" in data[: r.pos] else b"\n"
    encoding = "cp932"
    body_start = r.pos
    materials: list[_stage.MaterialInfo] = []
    objects: list[MqoObject] = []
    include: list[str] = []
    include_spans: list[tuple[int, int]] = []
    eof = False
    while True:
        ln = r.next_line()
        if ln is None:
            break
        off, s = ln
        if not s:
            continue
        key = s.split()[0]
        if key == b"CodePage":
            cp = s.split()[1].lower() if len(s.split()) > 1 else b""
            encoding = "utf-8" if cp in (b"utf8", b"utf-8", b"65001") else "cp932"
            if not objects and not materials:
                body_start = r.pos
        elif key == b"IncludeXml":
            include.append(_decode(_quoted(r, s, off, "IncludeXml"), encoding, diag))
            include_spans.append((off, r.pos))
        elif key == b"Material" and s.endswith(b"{"):
            materials = _materials(r, off, encoding, diag)
        elif key == b"Object":
            if not s.endswith(b"{"):
                raise r.error(off, "expected 'Object \"name\" {'")
            objects.append(_object(r, _quoted(r, s, off, "object"), off, encoding, diag))
        elif key == b"Eof":
            eof = True
            break
        elif s.endswith(b"{"):
            r.skip_chunk(off, key.decode("ascii", "replace"))
        elif s.startswith(b"}"):
            raise r.error(off, "unexpected '}' outside any chunk")
    if not eof:
        diag["mqo-no-eof"] = "file ends without 'Eof' (truncated?)"
    return MqoDocument(
        file=file,
        version=version,
        encoding=encoding,
        data=data,
        materials=materials,
        objects=objects,
        include_xml=include,
        include_spans=include_spans,
        body_start=body_start,
        newline=newline,
        diagnostics=diag,
    )


def read_bytes(path: Path, max_input_bytes: int = DEFAULT_MAX_INPUT_BYTES) -> bytes:
    """The ``.mqo`` bytes of ``path`` (the first ``.mqo`` member of a ``.mqoz`` zip).

    A ``.mqoz`` member is inflated under the limits of :func:`hairrig_usd.limits.read_member`.
    """
    file = str(path)
    try:
        check_file_size(path, max_input_bytes)
        raw = path.read_bytes()
    except OSError as e:
        raise InputError(f"cannot read: {e.strerror or e}", file=file) from None
    if path.suffix.lower() != ".mqoz":
        return raw
    try:
        import io

        with zipfile.ZipFile(io.BytesIO(raw)) as z:
            names = [n for n in z.namelist() if n.lower().endswith(".mqo")]
            if not names:
                raise InputError("the .mqoz archive holds no .mqo file", file=file)
            return read_member(z, z.getinfo(names[0]), max_input_bytes, file)
    except InputError:
        raise
    except (zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error, EOFError, OSError) as e:
        raise InputError(f"not a readable .mqoz (zip) archive: {e}", file=file) from None
    except (NotImplementedError, RuntimeError, ValueError) as e:  # compression, encryption
        raise InputError(f"cannot extract the .mqo from the archive: {e}", file=file) from None


def read_document(path: Path, max_input_bytes: int = DEFAULT_MAX_INPUT_BYTES) -> MqoDocument:
    return parse(read_bytes(path, max_input_bytes), str(path))


@dataclass(frozen=True)
class HalfInfo:
    """Where a generated prim's points come from: object ``index``, reflected ``axes`` bits."""

    index: int
    axes: int
    n_points: int


def _reflect(
    obj: MqoObject, axes: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """Points, USD-wound faces and st of ``obj`` reflected across the planes in ``axes``.

    MQO winding is reversed for USD; each reflection flips orientation once more.
    """
    pts = obj.points.copy()
    flips = 0
    for k, (bit, _, _) in enumerate(_AXES):
        if axes & bit:
            pts[:, k] *= -1
            flips += 1
    counts = obj.counts
    offsets = np.cumsum(counts) - counts
    rel = np.arange(int(counts.sum())) - np.repeat(offsets, counts)
    if flips % 2 == 0:  # reverse MQO winding: corner k -> count - 1 - k
        order = np.repeat(offsets + counts - 1, counts) - rel
    else:
        order = np.arange(int(counts.sum()))
    indices = obj.indices[order]
    uv = None
    if obj.uv is not None:
        uv = obj.uv[order].copy()
        uv[:, 1] = 1.0 - uv[:, 1]
    return pts, indices, order, uv


def _mesh(obj: MqoObject, axes: int, materials: list[str], diag: dict) -> _stage.MeshData:
    pts, indices, _, uv = _reflect(obj, axes)
    counts = obj.counts
    keep = counts >= 3
    if not keep.all():
        diag["mqo-edges"] = "2-vertex faces (edges) and 1-vertex faces are not authored"
    corner_keep = np.repeat(keep, counts)
    mat = obj.material[keep]
    bad = (mat >= len(materials)) | (mat < -1)
    if bad.any():
        diag["mqo-material-index"] = "faces with a material index past the Material chunk"
        mat = np.where(bad, -1, mat)
    uv_data = uv_idx = None
    if uv is not None and obj.has_uv is not None and obj.has_uv[keep].any():
        if not obj.has_uv[keep].all():
            diag["mqo-uv-partial"] = "some faces have no UV(): st is (0, 1) there"
        uv_data, uv_idx = _stage.unique_rows_f32(uv[corner_keep])
    return _stage.MeshData(
        points=pts,
        counts=counts[keep],
        indices=indices[corner_keep],
        uv=uv_data,
        uv_indices=uv_idx,
        face_material=mat if np.any(mat >= 0) else None,
        materials=materials,
    )


def _halves(obj: MqoObject) -> list[tuple[int, str, str]]:
    """(axes bits, mirror axes text, side suffix) for the stored half and each reflection."""
    bits = obj.mirror_axes
    if not bits:
        return [(0, "", "")]
    mean = obj.points.mean(axis=0) if len(obj.points) else np.zeros(3)
    out = []
    for s in range(8):
        if s & ~bits:
            continue
        text, side = "", []
        for k, (bit, name, (pos, neg)) in enumerate(_AXES):
            if not bits & bit:
                continue
            stored_positive = mean[k] >= 0
            positive = stored_positive != bool(s & bit)
            side.append(pos if positive else neg)
            if s & bit:
                text += name
        out.append((s, text, "".join(side)))
    return out


def nodes(
    doc: MqoDocument, options: AdapterOptions
) -> tuple[list[_stage.Node], dict[int, HalfInfo]]:
    """Nodes for :func:`_stage.build` and, keyed by ``id(node)``, the half each mesh holds."""
    diag = doc.diagnostics
    materials = [m.name for m in doc.materials]
    roots: list[_stage.Node] = []
    stack: list[tuple[int, _stage.Node | None]] = []  # (depth, node or None if skipped)
    halves: dict[int, HalfInfo] = {}
    hidden: set[int] = set()
    for i, obj in enumerate(doc.objects):
        depth = max(obj.depth, 0)
        if stack and depth > stack[-1][0] + 1:
            diag["mqo-depth"] = "object depth jumps by more than one: attached to the last object"
            depth = stack[-1][0] + 1
        elif not stack and depth > 0:
            depth = 0
        while stack and stack[-1][0] >= depth:
            stack.pop()
        parent = stack[-1][1] if stack else None
        siblings = parent.children if parent is not None else roots
        base_extra: dict[str, object] = {"index": i}
        if obj.uid is not None:
            base_extra["uid"] = obj.uid
        if not obj.visible and not options.include_hidden:
            # an Xform placeholder: dropped again below unless a visible child lands in it
            node = _stage.Node(
                name=obj.name, kind="mqo-object", extra={**base_extra, "hidden": True}
            )
            hidden.add(id(node))
            siblings.append(node)
            stack.append((depth, node))
            continue
        if not obj.visible:
            base_extra["hidden"] = True
        halves_of = _halves(obj)
        first: _stage.Node | None = None
        for axes, text, side in halves_of:
            mesh = _mesh(obj, axes, materials, diag) if obj.face_span is not None else None
            extra = dict(base_extra)
            if obj.mirror_axes:
                extra.update(mirror=text, side=side)
            suffix = f"_{side}" if side else ""
            node = _stage.Node(
                name=obj.name,
                kind="mqo-object" if not axes else "mqo-mirror",
                mesh=mesh,
                extra=extra,
                display_name=obj.name + suffix,
                prim_name=_stage.ascii_name(obj.name) + suffix,
            )
            halves[id(node)] = HalfInfo(i, axes, len(obj.points))
            siblings.append(node)
            if first is None:
                first = node
        stack.append((depth, first))

    def prune(ns: list[_stage.Node]) -> list[_stage.Node]:
        out = []
        for n in ns:
            n.children = prune(n.children)
            if id(n) in hidden and not n.children:
                continue
            out.append(n)
        return out

    return prune(roots), halves


def load(path: Path, options: AdapterOptions):  # -> Usd.Stage
    """Read ``path`` into a new in-memory stage (see the module docstring for conventions)."""
    stage, _ = load_with_halves(path, options)
    return stage


def load_with_halves(path: Path, options: AdapterOptions):
    """The stage and, by prim path, the object half each Mesh holds (for the MQX writer)."""
    doc = read_document(path, options.max_input_bytes)
    ns, halves = nodes(doc, options)
    up = (options.up_axis or DEFAULT_UP).upper()
    mpu = options.meters_per_unit or DEFAULT_METERS_PER_UNIT
    stage, root = _stage.new_stage(path, fmt=f"mqo {doc.version}", up_axis=up, meters_per_unit=mpu)
    paths = _stage.build(stage, root, ns, file=path, materials=doc.materials)
    _stage.set_diagnostics(root, doc.diagnostics)
    by_path = {paths[k]: v for k, v in halves.items() if k in paths}
    return stage, by_path
