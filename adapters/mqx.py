"""Bones back into Metasequoia 4: a ``.mqx`` bone set and a copy of the MQO that includes it.

Layout written (Metasequoia 4 "Bone" plugin, as read by binzume/modelconv and other readers)::

    <MetasequoiaDocument>
      <IncludedBy>hair_rig.mqo</IncludedBy>
      <Plugin.56A31D20.71F282AB name="Bone">
        <BoneSet2>
          <Bone id="1" name="bangs_0_0" pos="x,y,z">            (no parent attribute: a root)
            <W obj="objectUID"><V v="vertexUID" w="percent"/>...</W>
          </Bone>
          <Bone id="2" name="bangs_0_1" parent="1" pos="...">...</Bone>
        </BoneSet2>
        <Obj id="objectUID"/>...
      </Plugin.56A31D20.71F282AB>
    </MetasequoiaDocument>

Bone ids are 1-based in skeleton order, ``pos`` is the joint's bind position in MQO coordinates,
weights are percent. ``obj`` is the object's ``uid`` (the copy gives every object without one a
new ``uid`` line so the reference cannot be misread) and ``v`` the vertex's
``vertexattr { uid }`` entry, or its 1-based index when the object has none.

The input file is never modified: ``<stem>_rig.mqo`` is a byte-for-byte copy (same encoding)
with an ``IncludeXml "<stem>_rig.mqx"`` line, object ``uid`` lines where missing and, for each
rigged mirrored object, the mirror frozen: the generated halves become real vertices (appended
after the stored ones, one block per half in the order the adapter makes its prims) and faces,
and ``mirror 0``, so every vertex Metasequoia shows has its weights. An existing IncludeXml is
replaced (bones already in the file are not carried over).

The rig's coordinates are mapped back to MQO coordinates by a similarity transform fitted
between the rig meshes' points and the MQO vertices they come from (identity when the rig was
made from the adapter's stage as is; it also undoes a scale to metres or an axis change).
"""

from __future__ import annotations

import io
import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from hairrig_usd.atomic import atomic_output
from hairrig_usd.errors import InputError, OutputError

from . import mqo as _mqo
from ._options import AdapterOptions

if TYPE_CHECKING:
    from hairrig_usd.types import Rig

PLUGIN_TAG = "Plugin.56A31D20.71F282AB"


@dataclass(frozen=True)
class MqxBone:
    id: int  # 1-based
    name: str
    parent: int  # 0 = root
    pos: tuple[float, float, float]  # MQO coordinates


# (object uid, vertex id) -> {bone id: weight in 0..1}
MqxWeights = dict[tuple[int, int], dict[int, float]]


@dataclass
class _Target:
    index: int  # object index in the MQO
    copy: int  # which half: position in the object's half order (0 = stored)
    axes: int
    mesh: int  # index into rig.meshes


def _relative(path: str) -> str:
    parts = path.strip("/").split("/", 1)
    return parts[1] if len(parts) > 1 else parts[0]


def _similarity(src: np.ndarray, dst: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """``s, R, t`` with ``dst ≈ s * src @ R.T + t`` (Umeyama, least squares)."""
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    a, b = src - mu_s, dst - mu_d
    var = float((a**2).sum()) / len(src)
    if var <= 0:
        return 1.0, np.eye(3), mu_d - mu_s
    cov = b.T @ a / len(src)
    u, d, vt = np.linalg.svd(cov)
    sign = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        sign[2, 2] = -1
    rot = u @ sign @ vt
    s = float(np.trace(np.diag(d) @ sign)) / var
    return s, rot, mu_d - s * mu_s @ rot.T


def _halves_of(obj: _mqo.MqoObject) -> list[int]:
    return [axes for axes, _, _ in _mqo._halves(obj)]


def _targets(
    doc: _mqo.MqoDocument,
    rig: Rig,
    mqo_path: Path,
    options: AdapterOptions,
    prim_to_object: Mapping[str, str] | None,
) -> list[_Target]:
    tables = []
    for opts in (options, replace(options, include_hidden=True)):
        ns, halves = _mqo.nodes(doc, opts)
        from pxr import Usd

        from . import _stage

        stage = Usd.Stage.CreateInMemory()
        root = stage.DefinePrim("/r")
        paths = _stage.build(stage, root, ns, file=mqo_path)
        tables.append({_relative(paths[k]): v for k, v in halves.items() if k in paths})
    by_name: dict[str, int] = {}
    for i, o in enumerate(doc.objects):
        by_name.setdefault(o.name, i)
    out = []
    for m, mr in enumerate(rig.meshes):
        rel = _relative(mr.mesh.name)
        info = tables[0].get(rel) or tables[1].get(rel)
        if info is None:
            name = (prim_to_object or {}).get(mr.mesh.name)
            if name is None or name not in by_name:
                raise OutputError(
                    f"rig mesh {mr.mesh.name} matches no object of the MQO", file=str(mqo_path)
                )
            info = _mqo.HalfInfo(by_name[name], 0, len(doc.objects[by_name[name]].points))
        obj = doc.objects[info.index]
        n = mr.weights.indices.shape[0]
        if n != len(obj.points):
            raise OutputError(
                f"rig mesh {mr.mesh.name} has weights for {n} vertices, MQO object "
                f"{obj.name!r} has {len(obj.points)}",
                file=str(mqo_path),
            )
        out.append(_Target(info.index, _halves_of(obj).index(info.axes), info.axes, m))
    return out


def _fmt(x: float) -> str:
    return f"{x:.6f}".rstrip("0").rstrip(".") if np.isfinite(x) else "0"


_FIELD = re.compile(rb"(\w+)\(([^)]*)\)")


def _mirror_face_line(line: bytes, offset: int, flip: bool) -> bytes:
    """One MQO face line for a generated half: vertices offset, corners reversed on a flip."""
    m = re.match(rb"(\s*)(\d+)", line)
    if not m:
        return line
    n = int(m.group(2))
    parts = [m.group(1) + m.group(2)]
    for key, body in _FIELD.findall(line[m.end() :]):
        vals = body.split()
        if key == b"UID":
            continue  # face uids must stay unique: Metasequoia assigns new ones
        if key == b"V":
            vals = [str(int(v) + offset).encode() for v in vals]
        per = len(vals) // n if n and key in (b"V", b"UV", b"COL", b"CRS") else 0
        if flip and per and len(vals) == per * n:
            groups = [vals[k * per : (k + 1) * per] for k in range(n)][::-1]
            vals = [v for g in groups for v in g]
        parts.append(key + b"(" + b" ".join(vals) + b")")
    return b" ".join(parts)


def _object_edits(
    doc: _mqo.MqoDocument, index: int, uid_base: int | None
) -> tuple[list[tuple[int, int, bytes]], int]:
    """Byte edits freezing the mirror of object ``index``; returns edits and vertices per half."""
    obj = doc.objects[index]
    nl = doc.newline
    halves = _halves_of(obj)
    n = len(obj.points)
    edits: list[tuple[int, int, bytes]] = []
    if obj.mirror_span:
        edits.append((*obj.mirror_span, b"\tmirror 0" + nl))
    pts = []
    for axes in halves:
        p = obj.points.copy()
        for k in range(3):
            if axes & (1 << k):
                p[:, k] *= -1
        pts.append(p)
    allp = np.concatenate(pts)
    body = [f"\tvertex {len(allp)} {{".encode()]
    body += [f"\t\t{_fmt(x)} {_fmt(y)} {_fmt(z)}".encode() for x, y, z in allp]
    body.append(b"\t}")
    edits.append((*obj.vertex_span, nl.join(body) + nl))
    if obj.vertexattr_span is not None:
        a, b = obj.vertexattr_span
        edits.append((a, b, _vertexattr(doc.data[a:b], obj, len(halves), uid_base, nl)))
    if obj.face_span is not None:
        a, b = obj.face_span
        raw = doc.data[a:b]
        start = raw.find(b"\n") + 1
        end = raw.rfind(b"}")
        lines = [ln.rstrip(b"\r") for ln in raw[start:end].split(b"\n") if ln.strip()]
        out = list(lines)
        for c, axes in enumerate(halves[1:], 1):
            flip = bin(axes).count("1") % 2 == 1
            out += [_mirror_face_line(ln, c * n, flip) for ln in lines]
        face = [f"\tface {len(out)} {{".encode(), *out, b"\t}"]
        edits.append((a, b, nl.join(face) + nl))
    return edits, n


def _vertexattr(
    raw: bytes, obj: _mqo.MqoObject, copies: int, uid_base: int | None, nl: bytes
) -> bytes:
    """The vertexattr chunk for ``copies`` halves: uids extended, sparse lists duplicated."""
    n = len(obj.points)
    out: list[bytes] = []
    lines = raw.split(b"\n")
    k = 0
    sub: bytes | None = None
    while k < len(lines):
        ln = lines[k].rstrip(b"\r")
        s = ln.strip()
        k += 1
        if sub is None:
            if s.endswith(b"{") and not s.startswith(b"vertexattr"):
                sub = s.split()[0]
                out.append(ln)
                entries: list[bytes] = []
                continue
            out.append(ln)
            continue
        if s.startswith(b"}"):
            if sub == b"uid" and obj.vertex_uids is not None and uid_base is not None:
                uids = list(obj.vertex_uids) + list(range(uid_base, uid_base + (copies - 1) * n))
                entries = [f"\t\t\t{u}".encode() for u in uids]
            else:
                extra = []
                for c in range(1, copies):
                    for e in entries:
                        t = e.split(None, 1)
                        if t and t[0].isdigit() and int(t[0]) < n:
                            indent = e[: len(e) - len(e.lstrip())]
                            extra.append(
                                indent + str(int(t[0]) + c * n).encode() + b" " + t[1]
                                if len(t) > 1
                                else e
                            )
                entries = entries + extra
            out += entries
            out.append(ln)
            sub = None
            continue
        entries.append(ln)
    text = nl.join(out)
    return text.rstrip(b"\r\n") + nl


def write_mqx(
    mqo_path: Path,
    rig: Rig,
    out_dir: Path,
    *,
    prim_to_object: Mapping[str, str] | None = None,
    options: AdapterOptions | None = None,
) -> tuple[Path, Path]:
    """Write ``<stem>_rig.mqo`` and ``<stem>_rig.mqx`` into ``out_dir`` (each atomically, after
    both are made: a failure writes neither); returns both paths. See :func:`build_mqx`."""
    files = build_mqx(mqo_path, rig, out_dir, prim_to_object=prim_to_object, options=options)
    try:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputError(f"cannot write: {e.strerror or e}", file=str(out_dir)) from None
    for path, data in files:
        with atomic_output(path, "the bone set") as tmp:
            tmp.write_bytes(data)
    return files[0][0], files[1][0]


def build_mqx(
    mqo_path: Path,
    rig: Rig,
    out_dir: Path,
    *,
    prim_to_object: Mapping[str, str] | None = None,
    options: AdapterOptions | None = None,
) -> list[tuple[Path, bytes]]:
    """``[(<stem>_rig.mqo, bytes), (<stem>_rig.mqx, bytes)]`` for ``out_dir``; writes nothing.

    ``rig.meshes[i].mesh.name`` is the prim path the adapter made (compared below the root
    prim, so a renamed root is fine); a path it did not make is looked up in ``prim_to_object``
    (prim path -> MQO object name) and taken as that object's stored half. ``options`` are the
    adapter options the stage was loaded with (hidden objects are tried both ways).
    """
    mqo_path, out_dir = Path(mqo_path), Path(out_dir)
    options = options or AdapterOptions()
    doc = _mqo.read_document(mqo_path)
    targets = _targets(doc, rig, mqo_path, options, prim_to_object)
    stem = mqo_path.stem
    out_mqo, out_mqx = out_dir / f"{stem}_rig.mqo", out_dir / f"{stem}_rig.mqx"
    if out_mqo.resolve() == mqo_path.resolve():
        raise OutputError("refusing to overwrite the input MQO", file=str(out_mqo))
    # The file name goes into the MQO in the document's own encoding, between quotes.
    try:
        include = f'IncludeXml "{out_mqx.name}"'.encode(doc.encoding)
    except UnicodeEncodeError:
        include = b""
    if not include or '"' in out_mqx.name:
        raise OutputError(
            f"the bone set's name {out_mqx.name!r} cannot be written into a {doc.encoding} MQO "
            "(rename the input)",
            file=str(mqo_path),
        )

    # rig space -> MQO coordinates, fitted on the vertices themselves
    src, dst = [], []
    for t in targets:
        p = doc.objects[t.index].points.copy()
        for k in range(3):
            if t.axes & (1 << k):
                p[:, k] *= -1
        src.append(np.asarray(rig.meshes[t.mesh].mesh.points, float))
        dst.append(p)
    if src:
        s_all, d_all = np.concatenate(src), np.concatenate(dst)
        scale, rot, shift = _similarity(s_all, d_all)
        if np.allclose(s_all, d_all, rtol=0, atol=1e-6 * (1 + np.abs(d_all).max())):
            scale, rot, shift = 1.0, np.eye(3), np.zeros(3)
        resid = np.abs(scale * s_all @ rot.T + shift - d_all).max() if len(s_all) else 0.0
        size = float(np.ptp(d_all, axis=0).max()) if len(d_all) else 1.0
        if resid > 1e-4 * max(size, 1e-12):
            raise OutputError(
                f"rig mesh points do not match the MQO vertices (off by {resid:.3g})",
                file=str(mqo_path),
            )
    else:
        scale, rot, shift = 1.0, np.eye(3), np.zeros(3)

    # object uids: keep, or give new ones
    used_uids = [o.uid for o in doc.objects if o.uid is not None]
    next_uid = max(used_uids, default=0) + 1
    obj_uid: list[int] = []
    edits: list[tuple[int, int, bytes]] = []
    nl = doc.newline
    for o in doc.objects:
        if o.uid is None:
            obj_uid.append(next_uid)
            edits.append((o.header_end, o.header_end, f"\tuid {next_uid}".encode() + nl))
            next_uid += 1
        else:
            obj_uid.append(o.uid)

    # freeze mirrors of rigged mirrored objects; vertex ids per (object, copy)
    rigged = {t.index for t in targets}
    vid_of: dict[tuple[int, int], np.ndarray] = {}
    for i in sorted(rigged):
        o = doc.objects[i]
        n = len(o.points)
        copies = len(_halves_of(o))
        uid_base = int(o.vertex_uids.max()) + 1 if o.vertex_uids is not None and n else None
        if copies > 1:
            ob_edits, _ = _object_edits(doc, i, uid_base)
            edits += ob_edits
        for c in range(copies):
            if o.vertex_uids is not None:
                ids = (
                    o.vertex_uids.astype(np.int64)
                    if c == 0
                    else np.arange(n, dtype=np.int64) + uid_base + (c - 1) * n
                )
            else:
                ids = np.arange(n, dtype=np.int64) + 1 + c * n
            vid_of[(i, c)] = ids

    # IncludeXml: drop existing lines, add ours after the header
    for a, b in doc.include_spans:
        edits.append((a, b, b""))
    edits.append((doc.body_start, doc.body_start, include + nl))
    data = doc.data
    for a, b, rep in sorted(edits, key=lambda e: (e[0], e[1]), reverse=True):
        data = data[:a] + rep + data[b:]

    # bones and weights
    sk = rig.skeleton
    names = _unique_names(sk.names)
    pos = scale * np.asarray(sk.bind, float)[:, 3, :3] @ rot.T + shift if len(sk.joints) else []
    root = ET.Element("MetasequoiaDocument")
    ET.SubElement(root, "IncludedBy").text = out_mqo.name
    plugin = ET.SubElement(root, PLUGIN_TAG, name="Bone")
    bone_set = ET.SubElement(plugin, "BoneSet2")
    per_bone: dict[int, dict[int, list[tuple[int, float]]]] = {}
    for t in targets:
        w = rig.meshes[t.mesh].weights
        idx = np.asarray(w.indices, np.int64)
        ww = np.asarray(w.weights, np.float64)
        rows, cols = np.nonzero(ww > 0)
        ids = vid_of[(t.index, t.copy)][rows]
        joints = idx[rows, cols]
        vals = ww[rows, cols] * 100.0
        order = np.lexsort((ids, joints))
        uid = obj_uid[t.index]
        for j, v, x in zip(joints[order], ids[order], vals[order], strict=True):
            per_bone.setdefault(int(j), {}).setdefault(uid, []).append((int(v), float(x)))
    weighted_objects = set()
    for j in range(len(sk.joints)):
        attrs = {"id": str(j + 1), "name": names[j]}
        if int(sk.parents[j]) >= 0:
            attrs["parent"] = str(int(sk.parents[j]) + 1)
        attrs["pos"] = ",".join(_fmt(float(c)) for c in pos[j])
        bone = ET.SubElement(bone_set, "Bone", attrs)
        for uid, vws in sorted(per_bone.get(j, {}).items()):
            weighted_objects.add(uid)
            wel = ET.SubElement(bone, "W", obj=str(uid))
            for v, x in vws:
                ET.SubElement(wel, "V", v=str(v), w=_fmt(x))
    for uid in sorted(weighted_objects):
        ET.SubElement(plugin, "Obj", id=str(uid))
    ET.indent(root, space="    ")
    xml = io.BytesIO()
    ET.ElementTree(root).write(xml, encoding="utf-8", xml_declaration=True)
    return [(out_mqo, data), (out_mqx, xml.getvalue())]


def _unique_names(names: tuple[str, ...]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for n in names:
        if n in seen:
            seen[n] += 1
            n = f"{n}_{seen[n]}"
        seen.setdefault(n, 0)
        out.append(n)
    return out


def read_mqx(path: Path) -> tuple[list[MqxBone], MqxWeights]:
    """Bones (in file order) and weights of a Metasequoia 4 bone set ``.mqx``."""
    file = str(path)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        raise InputError(f"line {e.position[0]}: not well-formed XML ({e})", file=file) from None
    except (LookupError, UnicodeError, ValueError) as e:  # bad encoding declaration or bytes
        raise InputError(f"not readable XML ({e})", file=file) from None
    except OSError as e:
        raise InputError(f"cannot read: {e.strerror or e}", file=file) from None
    if root.tag != "MetasequoiaDocument":
        raise InputError("expected a <MetasequoiaDocument> root element", file=file)
    bones: list[MqxBone] = []
    weights: MqxWeights = {}
    for plugin in root.iter(PLUGIN_TAG):
        for b in plugin.iter("Bone"):
            try:
                bid = int(b.get("id", ""))
                parent = int(b.get("parent", "0"))
                pos = tuple(float(x) for x in b.get("pos", "0,0,0").split(","))
                if len(pos) != 3:
                    raise ValueError("pos")
                for wel in b.iter("W"):
                    ouid = int(wel.get("obj", ""))
                    for v in wel.iter("V"):
                        key = (ouid, int(v.get("v", "")))
                        weights.setdefault(key, {})[bid] = float(v.get("w", "")) / 100.0
            except ValueError:
                raise InputError(
                    f"bone {b.get('name')!r}: expected integer id/parent/obj/v, number w "
                    f"and pos 'x,y,z'",
                    file=file,
                ) from None
            bones.append(MqxBone(bid, b.get("name", ""), parent, pos))  # type: ignore[arg-type]
    return bones, weights


def dense_weights(
    doc: _mqo.MqoDocument, bones: list[MqxBone], weights: MqxWeights
) -> dict[str, np.ndarray]:
    """Weights per object name as (n_vertices, n_bones) arrays in bone file order."""
    col = {b.id: k for k, b in enumerate(bones)}
    out: dict[str, np.ndarray] = {}
    for i, o in enumerate(doc.objects):
        uid = o.uid if o.uid is not None else i + 1
        ids = o.vertex_uids if o.vertex_uids is not None else np.arange(1, len(o.points) + 1)
        row = {int(v): k for k, v in enumerate(ids)}
        dense = np.zeros((len(o.points), len(bones)))
        hit = False
        for (ouid, vid), ws in weights.items():
            if ouid != uid or vid not in row:
                continue
            hit = True
            for bid, w in ws.items():
                dense[row[vid], col[bid]] = w
        if hit:
            out[o.name] = dense
    return out
