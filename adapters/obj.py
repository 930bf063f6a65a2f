"""Wavefront OBJ -> USD stage, faces kept as they are (quads and n-gons are not triangulated).

Read directly rather than through trimesh, which triangulates. Supported: ``v`` (extra columns
such as ``w`` or vertex colours ignored), ``vt``, ``vn`` (parsed, not authored), ``f`` with
``v``, ``v/vt``, ``v//vn`` and ``v/vt/vn`` corners, negative (relative) indices, ``o`` and ``g``
(each starts a prim; repeated names join the same prim; ``merge_groups`` makes one prim),
``usemtl`` (material names kept, bound by GeomSubsets), ``#`` comments and ``\\`` line
continuation. ``l``, ``p``, ``s``, ``mtllib`` and free-form geometry are ignored.

Units and axes: OBJ defines neither. Defaults are +Y up and 1 unit = 1 m; ``up_axis="Z"`` sets
``upAxis = "Z"`` on the stage (points are not rotated: that is how USD describes a Z-up asset),
``meters_per_unit`` sets ``metersPerUnit`` (0.01 for centimetres).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hairrig_usd.errors import InputError

from . import _stage
from ._options import AdapterOptions

SUFFIXES = (".obj",)
DEFAULT_UP = "Y"
DEFAULT_METERS_PER_UNIT = 1.0


def _decode(data: bytes) -> str:
    # UTF-8 first; Metasequoia and older Japanese tools write CP932; latin-1 never fails.
    for enc in ("utf-8", "cp932"):
        try:
            return data.decode(enc)
        except UnicodeDecodeError:
            pass
    return data.decode("latin-1")


def _logical_lines(text: str) -> tuple[list[str], list[int]]:
    """Lines with ``\\`` continuations joined, and the 1-based number each starts on."""
    raw = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    if "\\\n" not in text.replace("\r\n", "\n") and not text.rstrip().endswith("\\"):
        return raw, list(range(1, len(raw) + 1))
    lines: list[str] = []
    numbers: list[int] = []
    buf: list[str] = []
    start = 1
    for i, ln in enumerate(raw, 1):
        if not buf:
            start = i
        if ln.endswith("\\"):
            buf.append(ln[:-1])
            continue
        buf.append(ln)
        lines.append(" ".join(buf))
        numbers.append(start)
        buf = []
    if buf:
        lines.append(" ".join(buf))
        numbers.append(start)
    return lines, numbers


def _floats(
    rows: list[list[str]], width: int, lines: list[int], what: str, file: str
) -> np.ndarray:
    """``rows`` of string tokens -> (n, width) float; missing trailing columns are 0."""
    if not rows:
        return np.zeros((0, width))
    try:
        flat = [r[k] if k < len(r) else "0" for r in rows for k in range(width)]
        out = np.array(flat, dtype=np.float64).reshape(-1, width)
    except ValueError:
        for r, ln in zip(rows, lines, strict=True):
            try:
                [float(t) for t in r[:width]]
            except ValueError:
                raise InputError(
                    f"line {ln}: expected {width} numbers after '{what}', got {' '.join(r)!r}",
                    file=file,
                ) from None
        raise  # pragma: no cover - the loop above always finds the bad row
    if not np.all(np.isfinite(out)):
        bad = int(np.flatnonzero(~np.isfinite(out).all(axis=1))[0])
        raise InputError(f"line {lines[bad]}: non-finite '{what}' value", file=file)
    return out


def _ints(tokens: list[str], what: str, corner_line: np.ndarray, file: str) -> np.ndarray:
    try:
        return np.array([int(t) if t else 0 for t in tokens], dtype=np.int64)
    except OverflowError:
        big = next(k for k, t in enumerate(tokens) if t and abs(int(t)) > 2**62)
        raise InputError(
            f"line {int(corner_line[big])}: {what} index {tokens[big][:20]} out of range", file=file
        ) from None
    except ValueError:
        for k, t in enumerate(tokens):
            try:
                int(t) if t else 0
            except ValueError:
                raise InputError(
                    f"line {int(corner_line[k])}: expected an integer {what} index, got {t!r}",
                    file=file,
                ) from None
        raise  # pragma: no cover


def _resolve(
    idx: np.ndarray, defined: np.ndarray, total: int, what: str, lines: np.ndarray, file: str
) -> np.ndarray:
    """1-based / negative OBJ indices -> 0-based, checked against what is defined so far."""
    out = np.where(idx < 0, defined + idx, idx - 1)
    bad = (idx == 0) | (out < 0) | (out >= total)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise InputError(
            f"line {int(lines[k])}: {what} index {int(idx[k])} out of range "
            f"(expected 1..{total} or -1..-{int(defined[k])})",
            file=file,
        )
    return out


def read(path: Path, options: AdapterOptions) -> tuple[list[_stage.Node], dict[str, str]]:
    """Parse an OBJ file into nodes (one per group/object) and diagnostics."""
    file = str(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise InputError(f"cannot read: {e.strerror or e}", file=file) from None
    return parse(data, file, options)


def parse(
    data: bytes, file: str, options: AdapterOptions
) -> tuple[list[_stage.Node], dict[str, str]]:
    lines, numbers = _logical_lines(_decode(data))
    diagnostics: dict[str, str] = {}
    toks = [ln.split("#", 1)[0].split() for ln in lines]
    keys = [t[0] if t else "" for t in toks]

    v_rows, v_ln, vt_rows, vt_ln = [], [], [], []
    n_v = 0
    n_vt = 0
    # per face: corner tokens, line, vertices/uvs defined so far, part, material
    f_tokens: list[list[str]] = []
    f_ln: list[int] = []
    f_nv: list[int] = []
    f_nvt: list[int] = []
    f_part: list[int] = []
    f_mat: list[int] = []
    parts: dict[tuple[str, str], int] = {}
    part_order: list[tuple[str, str]] = []
    materials: dict[str, int] = {}
    cur_part = -1
    cur_mat = -1
    dropped = 0
    ignored: set[str] = set()

    def start_part(kind: str, name: str) -> int:
        key = ("obj-merged", "") if options.merge_groups else (kind, name)
        if key not in parts:
            parts[key] = len(part_order)
            part_order.append(key)
        return parts[key]

    for i, key in enumerate(keys):
        if not key:
            continue
        t = toks[i]
        if key == "v":
            v_rows.append(t[1:4])
            v_ln.append(numbers[i])
            if len(t) < 4:
                raise InputError(f"line {numbers[i]}: expected 'v x y z'", file=file)
            n_v += 1
        elif key == "vt":
            if len(t) < 2:
                raise InputError(f"line {numbers[i]}: expected 'vt u [v]'", file=file)
            vt_rows.append(t[1:3])
            vt_ln.append(numbers[i])
            n_vt += 1
        elif key == "f":
            if len(t) < 4:
                dropped += 1
                continue
            if cur_part < 0:
                cur_part = start_part("obj-default", "default")
            f_tokens.append(t[1:])
            f_ln.append(numbers[i])
            f_nv.append(n_v)
            f_nvt.append(n_vt)
            f_part.append(cur_part)
            f_mat.append(cur_mat)
        elif key in ("o", "g"):
            name = " ".join(lines[i].split("#", 1)[0].split()[1:]) or "default"
            cur_part = start_part("obj-object" if key == "o" else "obj-group", name)
        elif key == "usemtl":
            name = " ".join(lines[i].split("#", 1)[0].split()[1:])
            if name:
                cur_mat = materials.setdefault(name, len(materials))
        elif key in ("vn", "vp", "s", "mtllib", "l", "p", "usemap", "maplib", "lod", "bevel"):
            if key in ("l", "p"):
                ignored.add(key)
        else:
            ignored.add(key)

    if dropped:
        diagnostics["faces-dropped"] = f"{dropped} faces with fewer than 3 corners ignored"
    if ignored:
        diagnostics["statements-ignored"] = "ignored statements: " + ", ".join(sorted(ignored))

    points = _floats(v_rows, 3, v_ln, "v", file)
    uvs = _floats(vt_rows, 2, vt_ln, "vt", file)

    counts = np.array([len(c) for c in f_tokens], dtype=np.int64)
    corners = [c for cs in f_tokens for c in cs]
    split = [c.split("/") for c in corners]
    corner_face = np.repeat(np.arange(len(f_tokens)), counts)
    corner_line = np.asarray(f_ln, np.int64)[corner_face] if len(corners) else np.zeros(0, int)
    if any(len(s) > 3 for s in split):
        k = next(k for k, s in enumerate(split) if len(s) > 3)
        raise InputError(
            f"line {int(corner_line[k])}: expected v, v/vt, v//vn or v/vt/vn, got {corners[k]!r}",
            file=file,
        )
    vi = _ints([s[0] for s in split], "vertex", corner_line, file)
    if np.any(vi == 0) and any(not s[0] for s in split):
        k = next(k for k, s in enumerate(split) if not s[0])
        raise InputError(
            f"line {int(corner_line[k])}: missing vertex index in {corners[k]!r}", file=file
        )
    ti = _ints([s[1] if len(s) > 1 else "" for s in split], "texture", corner_line, file)
    defined_v = np.asarray(f_nv, np.int64)[corner_face] if len(corners) else np.zeros(0, int)
    defined_t = np.asarray(f_nvt, np.int64)[corner_face] if len(corners) else np.zeros(0, int)
    vi = _resolve(vi, defined_v, n_v, "vertex", corner_line, file)
    has_t = ti != 0
    ti_res = np.full(ti.shape, -1, np.int64)
    if has_t.any():
        ti_res[has_t] = _resolve(
            ti[has_t], defined_t[has_t], n_vt, "texture", corner_line[has_t], file
        )

    face_part = np.asarray(f_part, np.int64)
    face_mat = np.asarray(f_mat, np.int64)
    mat_names = list(materials)
    offsets = np.concatenate([[0], np.cumsum(counts)])
    nodes: list[_stage.Node] = []
    for p, (kind, name) in enumerate(part_order):
        faces = np.flatnonzero(face_part == p)
        if not len(faces):
            continue
        c = counts[faces]
        corner_sel = _corner_range(offsets, faces, c)
        used, local = np.unique(vi[corner_sel], return_inverse=True)
        tsel = ti_res[corner_sel]
        uv = uv_idx = None
        if np.all(tsel >= 0):
            tused, tlocal = np.unique(tsel, return_inverse=True)
            uv, uv_idx = uvs[tused], tlocal
        elif np.any(tsel >= 0):
            diagnostics["uv-partial"] = "some faces have no texture coordinates: st not authored"
        fm = face_mat[faces]
        if options.merge_groups:
            kind, name = "obj-merged", Path(file).stem
        nodes.append(
            _stage.Node(
                name=name,
                kind=kind,
                mesh=_stage.MeshData(
                    points=points[used],
                    counts=c,
                    indices=local.reshape(-1),
                    uv=uv,
                    uv_indices=None if uv_idx is None else uv_idx.reshape(-1),
                    face_material=fm if np.any(fm >= 0) else None,
                    materials=mat_names,
                ),
                extra={"index": p},
            )
        )
    return nodes, diagnostics


def _corner_range(offsets: np.ndarray, faces: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Corner indices of ``faces`` (vectorised concatenation of ranges)."""
    starts = offsets[faces]
    rel = np.arange(int(c.sum())) - np.repeat(np.cumsum(c) - c, c)
    return np.repeat(starts, c) + rel


def load(path: Path, options: AdapterOptions):  # -> Usd.Stage
    """Read ``path`` into a new in-memory stage (see :mod:`hairrig_adapters`)."""
    nodes, diagnostics = read(path, options)
    up = (options.up_axis or DEFAULT_UP).upper()
    mpu = options.meters_per_unit or DEFAULT_METERS_PER_UNIT
    stage, root = _stage.new_stage(path, fmt="obj", up_axis=up, meters_per_unit=mpu)
    _stage.build(stage, root, nodes, file=path)
    _stage.set_diagnostics(root, diagnostics)
    return stage
