"""glTF 2.0 (``.gltf``, ``.glb``) and VRM (``.vrm``: a GLB) -> USD stage.

Read from the JSON and buffers directly (no third-party loader). One Mesh prim per scene node
that carries a mesh, named after the node (else the mesh), with all its primitives merged and
their materials bound per face; points are in world space: the node's world transform is baked
in (winding reversed under a mirroring transform) and skinned meshes are posed by their skin at
the file's rest pose, as glTF renders them. Triangle strips and fans become triangles; points and
lines are skipped. ``TEXCOORD_0`` becomes ``st = (u, 1 - v)``. Defaults: +Y up, metres.

A humanoid head, when the file states one, is recorded on the root prim's customData:

* ``hairrig:headBone``: ``{"name", "node", "position"}``, the head joint's world position (VRM
  0.x ``extensions.VRM.humanoid.humanBones[bone="head"]``, VRM 1.0
  ``extensions.VRMC_vrm.humanoid.humanBones.head``, else a skin joint named ``head`` /
  ``J_Bip_C_Head``);
* ``hairrig:headCenter``: ``Gf.Vec3d``, the head joint plus the VRM's eye offset
  (``firstPerson.firstPersonBoneOffset`` / ``lookAt.offsetFromHeadBone``) when present: the best
  head centre the file states (the head joint itself sits at the base of the skull).

The skin comes in as UsdSkel, so a rig can hang the hair from the file's own head bone: the
root prim becomes a ``SkelRoot`` holding one ``Skeleton`` (``Skeleton``) of every skin's joints
(and the nodes between two joints), joint names the nodes' names made identifiers (unique leaf
names), ``bindTransforms`` the node pose the points are posed in (so the rest pose skins every
point where it is) and ``restTransforms`` the nodes' local transforms; each skinned mesh gets
its ``JOINTS_0`` / ``WEIGHTS_0`` (normalised; an unweighted point rides on the mesh's joint) and
an unskinned mesh under a joint node rides rigidly on that joint. The Skeleton's customData
holds the file's spring-bone joints (``hairrig:springJoints``: VRM 1.0 ``VRMC_springBone``,
VRM 0.x ``secondaryAnimation`` bone groups with their descendants), the humanoid head joint
(``hairrig:humanoidHead``) and each joint's glTF node (``hairrig:jointNodes``).
"""

from __future__ import annotations

import base64
import json
import re
import struct
from pathlib import Path
from typing import Any

import numpy as np

from hairrig_usd.errors import InputError
from hairrig_usd.limits import DEFAULT_MAX_INPUT_BYTES, too_big
from hairrig_usd.naming import identifier

from . import _stage
from ._options import AdapterOptions

SUFFIXES = (".gltf", ".glb", ".vrm")
DEFAULT_UP = "Y"
DEFAULT_METERS_PER_UNIT = 1.0

_COMPONENTS = {5120: "i1", 5121: "u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_NORM = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}
_HEAD_NAME = re.compile(r"^(j_bip_c_)?head$", re.IGNORECASE)


class _Bad(Exception):
    """Malformed content; turned into InputError with the file name at the top."""


def _obj(d: Any, key: str, where: str) -> Any:
    if not isinstance(d, dict) or key not in d:
        raise _Bad(f"{where}: expected '{key}'")
    return d[key]


def _idx(seq: Any, i: Any, where: str) -> Any:
    if not isinstance(seq, list) or not isinstance(i, int) or isinstance(i, bool):
        raise _Bad(f"{where}: expected an index, got {i!r}")
    if not 0 <= i < len(seq):
        raise _Bad(f"{where}: index {i} out of range (0..{len(seq) - 1})")
    return seq[i]


def _split_glb(data: bytes) -> tuple[dict, bytes | None]:
    if len(data) < 20:
        raise _Bad("byte 0: file too short for a GLB header")
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    if magic != b"glTF":
        raise _Bad("byte 0: expected the GLB magic 'glTF'")
    if version != 2:
        raise _Bad(f"byte 4: expected GLB version 2, got {version}")
    if length > len(data):
        raise _Bad(f"byte 8: header says {length} bytes, file has {len(data)} (truncated?)")
    pos, doc, binary = 12, None, None
    while pos + 8 <= length:
        clen, ctype = struct.unpack_from("<II", data, pos)
        body = data[pos + 8 : pos + 8 + clen]
        if len(body) != clen:
            raise _Bad(f"byte {pos}: chunk of {clen} bytes runs past the end of the file")
        if ctype == 0x4E4F534A and doc is None:
            doc = _json(body, pos + 8)
        elif ctype == 0x004E4942 and binary is None:
            binary = body
        pos += 8 + clen + (-clen % 4 if pos + 8 + clen < length else 0)
    if doc is None:
        raise _Bad("byte 12: expected a JSON chunk first")
    return doc, binary


def _json(raw: bytes, offset: int = 0) -> dict:
    try:
        doc = json.loads(raw.decode("utf-8-sig"))
    except UnicodeDecodeError as e:
        raise _Bad(f"byte {offset + e.start}: JSON is not UTF-8") from None
    except json.JSONDecodeError as e:
        raise _Bad(f"line {e.lineno} column {e.colno}: {e.msg}") from None
    except RecursionError:
        raise _Bad("JSON nested too deeply") from None
    if not isinstance(doc, dict):
        raise _Bad("expected a JSON object at the top level")
    return doc


class _Gltf:
    """Buffers and accessors of one document, decoded under ``limit`` bytes in all.

    ``decoded`` counts the bytes every accessor read declares (count x element size, at the
    file's own component size), so elements that no bytes hold (an accessor without a buffer
    view, a mesh instanced by many nodes) cannot cost more than the limit either.
    """

    def __init__(
        self,
        doc: dict,
        binary: bytes | None,
        base: Path,
        limit: int = DEFAULT_MAX_INPUT_BYTES,
        file: str = "",
    ):
        self.doc = doc
        self.binary = binary
        self.base = base
        self.limit = limit
        self.file = file
        self.decoded = 0
        self._buffers: dict[int, bytes] = {}

    def _spend(self, nbytes: int, where: str) -> None:
        self.decoded += nbytes
        if self.decoded > self.limit:
            what = f"{where}: declared array data"
            raise too_big(what, self.decoded, self.limit, self.file)

    def buffer(self, i: int) -> bytes:
        if i in self._buffers:
            return self._buffers[i]
        buf = _idx(self.doc.get("buffers"), i, "buffers")
        uri = buf.get("uri") if isinstance(buf, dict) else None
        if uri is None:
            if i != 0 or self.binary is None:
                raise _Bad(f"buffers[{i}]: no uri and no GLB binary chunk")
            data = self.binary
        elif not isinstance(uri, str):
            raise _Bad(f"buffers[{i}]: uri must be a string")
        elif uri.startswith("data:"):
            try:
                data = base64.b64decode(uri.split(",", 1)[1], validate=False)
            except (IndexError, ValueError):
                raise _Bad(f"buffers[{i}]: malformed data URI") from None
        else:
            from urllib.parse import unquote

            p = self.base / unquote(uri)
            try:
                size = p.stat().st_size
                if size > self.limit:
                    raise too_big(f"buffers[{i}] ({p.name})", size, self.limit, self.file)
                data = p.read_bytes()
            except OSError as e:
                raise _Bad(f"buffers[{i}]: cannot read {p}: {e.strerror or e}") from None
        n = buf.get("byteLength", len(data))
        if not isinstance(n, int) or len(data) < n:
            raise _Bad(f"buffers[{i}]: expected {n} bytes, found {len(data)}")
        self._buffers[i] = data
        return data

    def accessor(self, i: int) -> np.ndarray:
        """(count, width) float64 (integers stay exact) of accessor ``i``."""
        where = f"accessors[{i}]"
        acc = _idx(self.doc.get("accessors"), i, "accessors")
        ctype = _obj(acc, "componentType", where)
        if ctype not in _COMPONENTS:
            raise _Bad(f"{where}: unknown componentType {ctype!r}")
        kind = _obj(acc, "type", where)
        if kind not in _WIDTH:
            raise _Bad(f"{where}: unknown type {kind!r}")
        count = _obj(acc, "count", where)
        if not isinstance(count, int) or count < 0:
            raise _Bad(f"{where}: count must be a non-negative integer")
        width = _WIDTH[kind]
        dt = np.dtype(_COMPONENTS[ctype])
        self._spend(count * width * dt.itemsize, where)
        if "bufferView" in acc:
            bv = _idx(self.doc.get("bufferViews"), acc["bufferView"], f"{where}.bufferView")
            data = self.buffer(_obj(bv, "buffer", "bufferView"))
            start = int(bv.get("byteOffset", 0)) + int(acc.get("byteOffset", 0))
            stride = int(bv.get("byteStride", 0)) or dt.itemsize * width
            if stride < dt.itemsize * width:
                # overlapping elements would let a few bytes declare any number of them
                raise _Bad(
                    f"{where}: byteStride {stride} is smaller than its "
                    f"{dt.itemsize * width}-byte elements"
                )
            view_end = int(bv.get("byteOffset", 0)) + int(_obj(bv, "byteLength", "bufferView"))
            need = start + stride * (count - 1) + dt.itemsize * width if count else start
            if start < 0 or need > min(view_end, len(data)):
                raise _Bad(f"{where}: {count} elements run past the end of their buffer view")
            if count:
                raw = np.lib.stride_tricks.as_strided(
                    np.frombuffer(data, np.uint8, count=need - start, offset=start),
                    shape=(count, dt.itemsize * width),
                    strides=(stride, 1),
                )
                out = np.ascontiguousarray(raw).view(dt).reshape(count, width).astype(np.float64)
            else:
                out = np.zeros((0, width))
        else:
            out = np.zeros((count, width))
        if acc.get("normalized") and ctype in _NORM:
            out = np.maximum(out / _NORM[ctype], -1.0)
        sparse = acc.get("sparse")
        if sparse:
            n = _obj(sparse, "count", f"{where}.sparse")
            ind, val = _obj(sparse, "indices", where), _obj(sparse, "values", where)
            fake_i = {"componentType": _obj(ind, "componentType", where), "type": "SCALAR"}
            fake_v = {"componentType": ctype, "type": kind, "normalized": acc.get("normalized")}
            idx = self._inline(fake_i, ind, n).astype(np.int64).ravel()
            vals = self._inline(fake_v, val, n)
            if len(idx) and (idx.min() < 0 or idx.max() >= count):
                raise _Bad(f"{where}.sparse: index out of range")
            out = out.copy()
            out[idx] = vals
        if not np.all(np.isfinite(out)):
            raise _Bad(f"{where}: non-finite values")
        return out

    def _inline(self, fake: dict, part: dict, n: int) -> np.ndarray:
        acc = {**fake, "count": n, "bufferView": _obj(part, "bufferView", "sparse")}
        if "byteOffset" in part:
            acc["byteOffset"] = part["byteOffset"]
        accessors = self.doc.setdefault("accessors", [])
        accessors.append(acc)
        try:
            return self.accessor(len(accessors) - 1)
        finally:
            accessors.pop()


def _local(node: dict, where: str) -> np.ndarray:
    """Column-vector 4x4 local transform of a node."""
    if "matrix" in node:
        m = np.asarray(node["matrix"], float)
        if m.shape != (16,):
            raise _Bad(f"{where}.matrix: expected 16 numbers")
        return m.reshape(4, 4).T
    t = np.asarray(node.get("translation", [0, 0, 0]), float)
    q = np.asarray(node.get("rotation", [0, 0, 0, 1]), float)
    s = np.asarray(node.get("scale", [1, 1, 1]), float)
    if t.shape != (3,) or q.shape != (4,) or s.shape != (3,):
        raise _Bad(f"{where}: translation/rotation/scale of the wrong size")
    x, y, z, w = q / (np.linalg.norm(q) or 1.0)
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    m = np.eye(4)
    m[:3, :3] = r * s
    m[:3, 3] = t
    return m


def _world(doc: dict) -> tuple[dict[int, np.ndarray], list[int]]:
    """World matrices of the nodes reachable from the scene, and the nodes in visiting order."""
    nodes = doc.get("nodes", [])
    if not isinstance(nodes, list):
        raise _Bad("nodes: expected a list")
    scenes = doc.get("scenes")
    if isinstance(scenes, list) and scenes:
        scene = _idx(scenes, doc.get("scene", 0), "scene")
        roots = scene.get("nodes", []) if isinstance(scene, dict) else []
    else:  # no scene: every node that is nobody's child
        kids = {c for n in nodes if isinstance(n, dict) for c in n.get("children", [])}
        roots = [i for i in range(len(nodes)) if i not in kids]
    world: dict[int, np.ndarray] = {}
    order: list[int] = []
    stack = [(r, np.eye(4)) for r in reversed(roots)]
    while stack:
        i, parent = stack.pop()
        node = _idx(nodes, i, "scene nodes")
        if i in world:
            raise _Bad(f"nodes[{i}]: reached twice (the node graph is not a tree)")
        world[i] = parent @ _local(node, f"nodes[{i}]")
        order.append(i)
        for c in reversed(node.get("children", [])):
            stack.append((c, world[i]))
    # skin joints outside the scene still need a world matrix
    for i, node in enumerate(nodes):
        if i not in world and isinstance(node, dict):
            world[i] = _local(node, f"nodes[{i}]")
    return world, order


def _primitive(g: _Gltf, prim: dict, where: str) -> tuple[np.ndarray, ...] | None:
    attrs = _obj(prim, "attributes", where)
    mode = prim.get("mode", 4)
    if mode not in (4, 5, 6):
        return None  # points and lines
    pos = g.accessor(_obj(attrs, "POSITION", f"{where}.attributes"))
    if pos.shape[1] != 3:
        raise _Bad(f"{where}: POSITION must be VEC3")
    n = len(pos)
    if "indices" in prim:
        idx = g.accessor(prim["indices"]).astype(np.int64).ravel()
    else:
        idx = np.arange(n, dtype=np.int64)
    if len(idx) and (idx.min() < 0 or idx.max() >= n):
        raise _Bad(f"{where}: index out of range 0..{n - 1}")
    if mode == 4:
        tri = idx[: len(idx) // 3 * 3].reshape(-1, 3)
    elif mode == 5:  # strip: every other triangle flips
        k = np.arange(max(len(idx) - 2, 0))
        tri = np.stack([idx[k], idx[k + 1], idx[k + 2]], axis=1)
        odd = k % 2 == 1
        tri[odd] = tri[odd][:, [1, 0, 2]]
    else:  # fan
        k = np.arange(1, max(len(idx) - 1, 1))
        tri = np.stack([np.full(len(k), idx[0] if len(idx) else 0), idx[k], idx[k + 1]], axis=1)
        tri = tri[: max(len(idx) - 2, 0)]
    uv = None
    if "TEXCOORD_0" in attrs:
        uv = g.accessor(attrs["TEXCOORD_0"])
        if uv.shape != (n, 2):
            raise _Bad(f"{where}: TEXCOORD_0 must be VEC2 with one entry per vertex")
        uv = np.column_stack([uv[:, 0], 1.0 - uv[:, 1]])
    joints = weights = None
    if "JOINTS_0" in attrs and "WEIGHTS_0" in attrs:
        joints = g.accessor(attrs["JOINTS_0"]).astype(np.int64)
        weights = g.accessor(attrs["WEIGHTS_0"])
        if joints.shape != (n, 4) or weights.shape != (n, 4):
            raise _Bad(f"{where}: JOINTS_0/WEIGHTS_0 must be VEC4 per vertex")
    return pos, tri, uv, joints, weights


def _skin_matrices(g: _Gltf, skin_i: int, world: dict[int, np.ndarray]) -> np.ndarray:
    skin = _idx(g.doc.get("skins"), skin_i, "skins")
    joints = _obj(skin, "joints", f"skins[{skin_i}]")
    if not isinstance(joints, list):
        raise _Bad(f"skins[{skin_i}].joints: expected a list")
    if "inverseBindMatrices" in skin:
        ibm = g.accessor(skin["inverseBindMatrices"])
        if ibm.shape != (len(joints), 16):
            raise _Bad(f"skins[{skin_i}]: one MAT4 inverse bind matrix per joint expected")
        ibm = ibm.reshape(-1, 4, 4).transpose(0, 2, 1)
    else:
        ibm = np.repeat(np.eye(4)[None], len(joints), axis=0)
    mats = []
    for k, j in enumerate(joints):
        _idx(g.doc.get("nodes"), j, f"skins[{skin_i}].joints")
        mats.append(world[j] @ ibm[k])
    return np.asarray(mats).reshape(-1, 4, 4)


def _head(g: _Gltf, world: dict[int, np.ndarray]) -> tuple[dict, np.ndarray] | None:
    nodes = g.doc.get("nodes", [])
    ext = g.doc.get("extensions") or {}
    node = offset = None
    vrm0, vrm1 = ext.get("VRM"), ext.get("VRMC_vrm")
    if isinstance(vrm1, dict):
        hb = ((vrm1.get("humanoid") or {}).get("humanBones") or {}).get("head") or {}
        node = hb.get("node")
        offset = (vrm1.get("lookAt") or {}).get("offsetFromHeadBone")
    if node is None and isinstance(vrm0, dict):
        for hb in (vrm0.get("humanoid") or {}).get("humanBones") or []:
            if isinstance(hb, dict) and hb.get("bone") == "head":
                node = hb.get("node")
        fp = (vrm0.get("firstPerson") or {}).get("firstPersonBoneOffset")
        if isinstance(fp, dict) and offset is None:
            # stored in Unity's axes; UniVRM 0.x writes glTF with z reversed
            offset = [fp.get("x", 0.0), fp.get("y", 0.0), -float(fp.get("z", 0.0))]
    if node is None:
        skins = g.doc.get("skins") or []
        joints = {j for s in skins if isinstance(s, dict) for j in s.get("joints", [])}
        for j in sorted(x for x in joints if isinstance(x, int) and 0 <= x < len(nodes)):
            if _HEAD_NAME.match(str(nodes[j].get("name", ""))):
                node = j
                break
    if not isinstance(node, int) or isinstance(node, bool) or node not in world:
        return None
    pos = world[node][:3, 3].copy()
    center = pos.copy()
    if offset is not None:
        try:
            off = np.asarray(offset, float).reshape(3)
        except (TypeError, ValueError):
            raise _Bad("VRM head offset: expected three numbers") from None
        center = pos + world[node][:3, :3] @ off  # offsets are in the head joint's frame
    name = str(nodes[node].get("name", f"node_{node}"))
    return {"name": name, "node": node, "position": pos}, center


def _parents(nodes: list) -> dict[int, int]:
    parent: dict[int, int] = {}
    for i, n in enumerate(nodes):
        for c in n.get("children", []) if isinstance(n, dict) else ():
            if isinstance(c, int) and 0 <= c < len(nodes):
                parent.setdefault(c, i)
    return parent


def _spring_nodes(doc: dict, parent: dict[int, int]) -> set[int]:
    """Nodes of the file's spring bones: VRM 1.0 ``VRMC_springBone`` springs' joints, VRM 0.x
    ``secondaryAnimation`` bone groups (each bone a root: its descendants swing too)."""
    ext = doc.get("extensions") or {}
    out: set[int] = set()
    sb = ext.get("VRMC_springBone")
    if isinstance(sb, dict):
        for spring in sb.get("springs") or []:
            for j in (spring.get("joints") or []) if isinstance(spring, dict) else ():
                if isinstance(j, dict) and isinstance(j.get("node"), int):
                    out.add(j["node"])
    vrm0 = ext.get("VRM")
    sa = vrm0.get("secondaryAnimation") if isinstance(vrm0, dict) else None
    if isinstance(sa, dict):
        roots = {b for g in sa.get("boneGroups") or [] if isinstance(g, dict)
                 for b in g.get("bones") or [] if isinstance(b, int)}  # fmt: skip
        children: dict[int, list[int]] = {}
        for c, p in parent.items():
            children.setdefault(p, []).append(c)
        stack = list(roots)
        while stack:
            n = stack.pop()
            if n in out:
                continue
            out.add(n)
            stack.extend(children.get(n, ()))
    return out


def _skeleton(
    doc: dict,
    world: dict[int, np.ndarray],
    order: list[int],
    mesh_skins: dict[int, tuple[int, list]],
    head: tuple[dict, np.ndarray] | None,
) -> tuple[_stage.SkeletonData, dict[int, _stage.SkinData]] | None:
    """The skins' joints as one skeleton, with the nodes between two joints (a tree needs
    them); every skinned mesh's weights on it, and unskinned meshes under a joint riding on
    that joint. Binds are the node pose the points were posed in (rest skins in place)."""
    nodes = doc.get("nodes", [])
    skins = doc.get("skins") or []
    joints = {j for s in skins if isinstance(s, dict) for j in s.get("joints", [])
              if isinstance(j, int) and 0 <= j < len(nodes)}  # fmt: skip
    if not joints:
        return None
    parent = _parents(nodes)
    for j in list(joints):  # the nodes between a joint and a joint above it are joints
        between, p, seen = [], parent.get(j), {j}
        while p is not None and p not in joints and p not in seen:
            seen.add(p)
            between.append(p)
            p = parent.get(p)
        if p in joints:
            joints.update(between)
    rank = {n: k for k, n in enumerate(order)}
    roots = sorted((j for j in joints if parent.get(j) not in joints),
                   key=lambda j: (rank.get(j, len(order) + j)))  # fmt: skip
    ordered: list[int] = []
    stack = list(reversed(roots))
    while stack:  # depth first: parents before children
        j = stack.pop()
        ordered.append(j)
        kids = [c for c in nodes[j].get("children", []) if c in joints and c not in ordered]
        stack.extend(reversed(kids))
    index = {n: k for k, n in enumerate(ordered)}
    parents = np.array([index.get(parent.get(j, -1), -1) for j in ordered], dtype=np.int64)
    taken: set[str] = set()
    names = []
    for j in ordered:
        base = identifier(nodes[j].get("name") or f"joint_{j}", fallback="joint")
        name, k = base, 1
        while name in taken:
            k += 1
            name = f"{base}_{k}"
        taken.add(name)
        names.append(name)
    bind = np.stack([world[j].T for j in ordered])
    rest = np.stack([
        (world[j] if p < 0 else np.linalg.inv(world[ordered[p]]) @ world[j]).T
        for j, p in zip(ordered, parents)
    ])  # fmt: skip
    springs = sorted(index[n] for n in _spring_nodes(doc, parent) if n in index)
    head_joint = index.get(int(head[0]["node"])) if head is not None else None
    data = _stage.SkeletonData(names, parents, bind, rest, springs, head_joint, ordered)

    def anchor(i: int) -> int | None:
        p, seen = i, set()
        while p is not None and p not in index and p not in seen:
            seen.add(p)
            p = parent.get(p)
        return index.get(p) if p is not None else None

    out: dict[int, _stage.SkinData] = {}
    for key, (i, rows) in mesh_skins.items():
        rigid = anchor(i)
        skin_i = nodes[i].get("skin")
        if skin_i is None:
            if rigid is not None:
                out[key] = _stage.SkinData(rigid=rigid)
            continue
        lut = np.array([index[j] for j in skins[skin_i]["joints"]], dtype=np.int64)
        fallback = rigid if rigid is not None else int(lut[0]) if len(lut) else 0
        idx_parts, w_parts = [], []
        for jts, wts, n in rows:
            if jts is None:  # a primitive without JOINTS_0 rides on the mesh's joint
                jts, wts = np.zeros((n, 4), np.int64), np.zeros((n, 4))
            else:
                jts = lut[jts]
            total = wts.sum(axis=1)
            lone = total <= 1e-8  # unweighted points were left in place: they ride along
            wts = np.where(lone[:, None], 0.0, wts / np.where(lone, 1.0, total)[:, None])
            jts = np.where(wts > 0, jts, 0)
            jts[lone, 0] = fallback
            wts[lone, 0] = 1.0
            idx_parts.append(jts)
            w_parts.append(wts)
        idx = np.concatenate(idx_parts) if idx_parts else np.zeros((0, 4), np.int64)
        w = np.concatenate(w_parts) if w_parts else np.zeros((0, 4))
        out[key] = _stage.SkinData(idx, w)
    return data, out


def _material(m: Any, k: int) -> _stage.MaterialInfo:
    if not isinstance(m, dict):
        return _stage.MaterialInfo(f"material_{k}")
    name = str(m.get("name") or f"material_{k}")
    pbr = m.get("pbrMetallicRoughness") or {}
    f = pbr.get("baseColorFactor") if isinstance(pbr, dict) else None
    if isinstance(f, list) and len(f) == 4 and all(isinstance(x, (int, float)) for x in f):
        return _stage.MaterialInfo(name, (float(f[0]), float(f[1]), float(f[2])), float(f[3]))
    return _stage.MaterialInfo(name)


def read(path: Path, options: AdapterOptions | None) -> tuple[list[_stage.Node], list, Any]:
    """The file's mesh nodes (points posed at its rest pose, world space), materials and head
    (see :func:`read_model`, which also returns the skeleton)."""
    nodes, infos, head, _ = read_model(path, options)
    return nodes, infos, head


def read_model(
    path: Path, options: AdapterOptions | None
) -> tuple[list[_stage.Node], list, Any, tuple | None]:
    """:func:`read` and the skin: ``(SkeletonData, {id(node): SkinData})`` or None when the
    file has no skin."""
    file = str(path)
    limit = DEFAULT_MAX_INPUT_BYTES if options is None else options.max_input_bytes
    try:
        data = path.read_bytes()
    except OSError as e:
        raise InputError(f"cannot read: {e.strerror or e}", file=file) from None
    try:
        return _read(data, path, limit)
    except _Bad as e:
        raise InputError(str(e), file=file) from None
    except (KeyError, IndexError, TypeError, ValueError, AttributeError, OverflowError) as e:
        # structure the checks above did not foresee: still the file's fault
        raise InputError(f"malformed glTF ({type(e).__name__}: {e})", file=file) from None


def _read(
    data: bytes, path: Path, limit: int = DEFAULT_MAX_INPUT_BYTES
) -> tuple[list[_stage.Node], list, Any, tuple | None]:
    if data[:4] == b"glTF":
        doc, binary = _split_glb(data)
    else:
        doc, binary = _json(data), None
    asset = doc.get("asset")
    version = str(asset.get("version", "")) if isinstance(asset, dict) else ""
    if not version.startswith("2"):
        raise _Bad(f"asset.version: expected glTF 2.x, got {version or 'none'!r}")
    g = _Gltf(doc, binary, path.parent, limit, str(path))
    world, order = _world(doc)
    infos = [_material(m, k) for k, m in enumerate(doc.get("materials") or [])]
    materials = [m.name for m in infos]
    meshes = doc.get("meshes") or []
    nodes_out: list[_stage.Node] = []
    mesh_skins: dict[int, tuple[int, list]] = {}  # id(Node) -> (glTF node, rows per primitive)
    for i in order:
        node = doc["nodes"][i]
        if "mesh" not in node:
            continue
        mi = node["mesh"]
        mesh = _idx(meshes, mi, f"nodes[{i}].mesh")
        skin_mats = _skin_matrices(g, node["skin"], world) if "skin" in node else None
        pts_all, tri_all, uv_all, mat_all = [], [], [], []
        skin_rows: list[tuple[np.ndarray | None, np.ndarray | None]] = []
        has_uv = True
        base = 0
        for k, prim in enumerate(_obj(mesh, "primitives", f"meshes[{mi}]")):
            got = _primitive(g, prim, f"meshes[{mi}].primitives[{k}]")
            if got is None:
                continue
            pos, tri, uv, joints, weights = got
            homo = np.column_stack([pos, np.ones(len(pos))])
            if skin_mats is not None and joints is not None:
                if len(joints) and (joints.min() < 0 or joints.max() >= len(skin_mats)):
                    raise _Bad(f"meshes[{mi}].primitives[{k}]: JOINTS_0 past the skin's joints")
                skin_rows.append((joints, weights, len(pos)))
                blend = np.einsum("nk,nkij->nij", weights, skin_mats[joints])
                total = weights.sum(axis=1)
                rigid = total <= 1e-8  # unweighted vertices stay where they are
                blend[rigid] = world[i]
                blend[~rigid] /= total[~rigid, None, None]
                p = np.einsum("nij,nj->ni", blend, homo)[:, :3]
            else:
                p = homo @ world[i].T
                p = p[:, :3]
                skin_rows.append((None, None, len(pos)))
            pts_all.append(p)
            tri_all.append(tri + base)
            uv_all.append(uv)
            has_uv &= uv is not None
            mat = prim.get("material", -1)
            if not isinstance(mat, int) or not -1 <= mat < len(materials):
                raise _Bad(f"meshes[{mi}].primitives[{k}].material: index out of range")
            mat_all.append(np.full(len(tri), mat, np.int64))
            base += len(p)
        if not pts_all:
            continue
        pts = np.concatenate(pts_all)
        tris = np.concatenate(tri_all)
        if skin_mats is None and np.linalg.det(world[i][:3, :3]) < 0:
            tris = tris[:, ::-1]  # a mirroring transform turns faces inside out
        fm = np.concatenate(mat_all)
        uv = np.concatenate(uv_all) if has_uv else None
        name = node.get("name") or mesh.get("name") or f"mesh_{mi}"
        nodes_out.append(
            _stage.Node(
                name=str(name),
                kind="gltf-mesh",
                mesh=_stage.MeshData(
                    points=pts,
                    counts=np.full(len(tris), 3, np.int64),
                    indices=tris.reshape(-1),
                    uv=uv,
                    uv_indices=tris.reshape(-1) if uv is not None else None,
                    face_material=fm if np.any(fm >= 0) else None,
                    materials=materials,
                ),
                extra={"index": len(nodes_out), "node": i, "mesh": int(mi)},
            )
        )
        mesh_skins[id(nodes_out[-1])] = (i, skin_rows)
    head = _head(g, world)
    return nodes_out, infos, head, _skeleton(doc, world, order, mesh_skins, head)


def load(path: Path, options: AdapterOptions):  # -> Usd.Stage
    """Read ``path`` into a new in-memory stage (see the module docstring)."""
    from pxr import Gf

    nodes, materials, head, skin = read_model(path, options)
    up = (options.up_axis or DEFAULT_UP).upper()
    mpu = options.meters_per_unit or DEFAULT_METERS_PER_UNIT
    fmt = "vrm" if path.suffix.lower() == ".vrm" else "gltf"
    stage, root = _stage.new_stage(path, fmt=fmt, up_axis=up, meters_per_unit=mpu)
    paths = _stage.build(stage, root, nodes, file=path, materials=materials)
    if skin is not None:
        skeleton, skins = skin
        _stage.build_skeleton(stage, root, skeleton,
                              {paths[k]: v for k, v in skins.items() if k in paths})  # fmt: skip
    if head is not None:
        info, center = head
        root.SetCustomDataByKey(_stage.HEAD_CENTER_KEY, Gf.Vec3d(*center.tolist()))
        root.SetCustomDataByKey(
            "hairrig:headBone",
            {
                "name": info["name"],
                "node": int(info["node"]),
                "position": Gf.Vec3d(*info["position"].tolist()),
            },
        )
    return stage
