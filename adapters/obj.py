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


def _columns(
    rests: list[str], width: int, minimum: int, lines: np.ndarray, expected: str, file: str
) -> np.ndarray:
    """Rows of numbers after a keyword -> (n, width) float; extra columns dropped, missing 0."""
    if not rests:
        return np.zeros((0, width))
    toks = " ".join(rests).split()
    if len(toks) == width * len(rests):  # the usual case: exactly ``width`` numbers a line
        try:
            out = np.array(list(map(float, toks)), np.float64).reshape(-1, width)
        except (ValueError, OverflowError):
            out = None
        if out is not None and np.all(np.isfinite(out)):
            return out
    rows = [r.split() for r in rests]
    for r, ln in zip(rows, lines, strict=True):
        if len(r) < minimum:
            raise InputError(f"line {int(ln)}: expected '{expected}'", file=file)
    return _floats(rows, width, [int(x) for x in lines], expected.split()[0], file)


def _corners(
    corners: list[str], corner_line: np.ndarray, file: str
) -> tuple[np.ndarray, np.ndarray]:
    """Vertex and texture indices (0 = none) of ``v``, ``v/vt``, ``v//vn``, ``v/vt/vn`` corners."""
    n = len(corners)
    if not n:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    big = " ".join(corners)
    slashes = big.count("/")
    try:  # one form throughout: C-speed conversion of the whole face list
        if slashes == 0:
            return np.array(list(map(int, corners)), np.int64), np.zeros(n, np.int64)
        if slashes in (n, 2 * n):
            width = 2 if slashes == n else 3
            arr = np.array(corners)
            doubles = big.count("//")
            nums = big.replace("//", "/0/").replace("/", " ").split()
            if len(nums) == width * n and np.all(np.char.count(arr, "/") == width - 1):
                a = np.array(list(map(int, nums)), np.int64).reshape(n, width)
                if np.all(a[:, 0] != 0) and int((a[:, 1] == 0).sum()) == doubles:
                    return a[:, 0], a[:, 1]
    except (ValueError, OverflowError):
        pass
    split = [c.split("/") for c in corners]
    if any(len(s) > 3 for s in split):
        k = next(k for k, s in enumerate(split) if len(s) > 3)
        raise InputError(
            f"line {int(corner_line[k])}: expected v, v/vt, v//vn or v/vt/vn, got {corners[k]!r}",
            file=file,
        )
    if any(not s[0] for s in split):
        k = next(k for k, s in enumerate(split) if not s[0])
        raise InputError(
            f"line {int(corner_line[k])}: missing vertex index in {corners[k]!r}", file=file
        )
    vi = _ints([s[0] for s in split], "vertex", corner_line, file)
    ti = _ints([s[1] if len(s) > 1 else "" for s in split], "texture", corner_line, file)
    return vi, ti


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
    text = _decode(data)
    lines, numbers = _logical_lines(text)
    if "#" in text:
        lines = [ln.split("#", 1)[0] if "#" in ln else ln for ln in lines]
    diagnostics: dict[str, str] = {}
    heads = [ln.split(None, 1) for ln in lines]  # one split a line: keyword, rest
    keys = np.array([h[0] if h else "" for h in heads])
    rests = [h[1] if len(h) > 1 else "" for h in heads]
    line_no = np.asarray(numbers, np.int64)

    known = {"v", "vt", "vn", "f", "o", "g", "usemtl", "vp", "s", "mtllib", "usemap", "maplib"}
    ignored = {str(k) for k in np.unique(keys)} - known - {""}
    if ignored:
        diagnostics["statements-ignored"] = "ignored statements: " + ", ".join(sorted(ignored))

    v_at = np.flatnonzero(keys == "v")
    vt_at = np.flatnonzero(keys == "vt")
    points = _columns([rests[i] for i in v_at], 3, 3, line_no[v_at], "v x y z", file)
    uvs = _columns([rests[i] for i in vt_at], 2, 1, line_no[vt_at], "vt u [v]", file)
    n_v, n_vt = len(points), len(uvs)

    f_at = np.flatnonzero(keys == "f")
    f_tok = [rests[i].split() for i in f_at]
    counts = np.array([len(t) for t in f_tok], dtype=np.int64)
    if np.any(counts < 3):
        keep = counts >= 3
        diagnostics["faces-dropped"] = (
            f"{int((~keep).sum())} faces with fewer than 3 corners ignored"
        )
        f_at, counts = f_at[keep], counts[keep]
        f_tok = [t for t, k in zip(f_tok, keep, strict=True) if k]

    # parts (o / g) and materials (usemtl): few statements, faces mapped by line order
    parts: dict[tuple[str, str], int] = {}
    part_order: list[tuple[str, str]] = []

    def start_part(kind: str, name: str) -> int:
        key = ("obj-merged", "") if options.merge_groups else (kind, name)
        if key not in parts:
            parts[key] = len(part_order)
            part_order.append(key)
        return parts[key]

    og_at = np.flatnonzero((keys == "o") | (keys == "g"))
    if len(f_at) and (not len(og_at) or f_at[0] < og_at[0]):
        start_part("obj-default", "default")
    og_part = np.array(
        [
            start_part(
                "obj-object" if keys[i] == "o" else "obj-group",
                " ".join(rests[i].split()) or "default",
            )
            for i in og_at
        ],
        dtype=np.int64,
    )
    k = np.searchsorted(og_at, f_at, side="right") - 1
    face_part = np.where(k >= 0, og_part[np.maximum(k, 0)] if len(og_at) else 0, 0)
    materials: dict[str, int] = {}
    mt_at = np.flatnonzero(keys == "usemtl")
    mt_names = [" ".join(rests[i].split()) for i in mt_at]
    mt_id = np.array([materials.setdefault(n, len(materials)) if n else -1 for n in mt_names])
    k = np.searchsorted(mt_at, f_at, side="right") - 1
    face_mat = np.where(k >= 0, mt_id[np.maximum(k, 0)] if len(mt_at) else -1, -1)

    corners = [c for t in f_tok for c in t]
    corner_face = np.repeat(np.arange(len(f_at)), counts)
    corner_line = line_no[f_at][corner_face] if len(corners) else np.zeros(0, np.int64)
    vi, ti = _corners(corners, corner_line, file)
    defined_v = np.searchsorted(v_at, f_at)[corner_face] if len(corners) else np.zeros(0, int)
    defined_t = np.searchsorted(vt_at, f_at)[corner_face] if len(corners) else np.zeros(0, int)
    vi = _resolve(vi, defined_v, n_v, "vertex", corner_line, file)
    has_t = ti != 0
    ti_res = np.full(ti.shape, -1, np.int64)
    if has_t.any():
        ti_res[has_t] = _resolve(
            ti[has_t], defined_t[has_t], n_vt, "texture", corner_line[has_t], file
        )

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
