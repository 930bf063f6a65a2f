"""Write a rig back into the VRM (a GLB) it came from: hair joints, skin weights, spring bones.

Everything the file had stays as it was: every node, mesh, material, texture, accessor and
extension keeps its index and content; the writer only appends. New:

* one node per hair joint, chain after chain under the head bone (the rig's hair root is the
  head bone itself), with the joint's bind frame as its rest transform;
* the skin of each rigged mesh gets the hair joints (and the head bone, if it lacked it)
  appended, with inverse bind matrices taken against the skin's own bind (the file's node
  pose must be its bind pose, as VRM requires); a mesh with no skin gets one;
* ``JOINTS_0`` / ``WEIGHTS_0`` of the hair vertices, per primitive: only the vertices the rig
  hands to a hair chain (or all of an unskinned mesh) take the new weights (four heaviest,
  renormalised); every other vertex keeps its weights exactly. They are written in place when
  the primitive's accessors can hold them, else into new accessors; primitives sharing their
  vertex accessors are written once;
* springs from the rig's settings (``hairrig_usd.stages.springs.vrm_values``): VRM 1.0
  ``VRMC_springBone`` (a spring per chain, a sphere collider on the head) or, for VRM 0.x,
  ``secondaryAnimation`` bone groups and a collider group (Unity axes: z reversed), appended to
  the springs already there.

The vertex order of a mesh is the adapter's: its triangle primitives' vertices one after
another (``hairrig_adapters.gltf``).
"""

from __future__ import annotations

import json
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from hairrig_usd.errors import InputError, OutputError

from . import gltf as _gltf

if TYPE_CHECKING:
    from hairrig_usd.types import Rig

_U8, _U16, _F32 = 5121, 5123, 5126


@dataclass(frozen=True)
class HairWeights:
    """New skinning for some vertices of one glTF mesh node (the adapter's vertex order).

    ``indices`` / ``weights`` (n, k) rig joint indices and weights; ``mask`` (n,) bool: the
    vertices that take them (the others keep theirs)."""

    node: int
    indices: np.ndarray
    weights: np.ndarray
    mask: np.ndarray


def _quat(r: np.ndarray) -> list[float]:
    """xyzw of a column-vector rotation matrix."""
    m = r
    t = np.trace(m)
    if t > 0:
        s = 2.0 * np.sqrt(t + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = [0.0] * 4
        q[i] = 0.25 * s
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
        q[3] = (m[k, j] - m[j, k]) / s
    q = np.asarray(q) / np.linalg.norm(q)
    return [float(v) for v in (q if q[3] >= 0 else -q)]


def _trs(local: np.ndarray) -> dict:
    """A node's translation/rotation (/scale when not 1) from a column 4x4."""
    r = local[:3, :3]
    scale = np.linalg.norm(r, axis=0)
    node = {"translation": [float(v) for v in local[:3, 3]], "rotation": _quat(r / scale)}
    if np.abs(scale - 1.0).max() > 1e-6:
        node["scale"] = [float(v) for v in scale]
    return node


class _Bin:
    """The GLB binary chunk, grown by appending aligned buffer views."""

    def __init__(self, doc: dict, data: bytes):
        self.doc = doc
        self.data = bytearray(data)

    def view(self, raw: bytes, target: int | None = None) -> int:
        self.data.extend(b"\0" * (-len(self.data) % 16))
        view = {"buffer": 0, "byteOffset": len(self.data), "byteLength": len(raw)}
        if target is not None:
            view["target"] = target
        self.data.extend(raw)
        views = self.doc.setdefault("bufferViews", [])
        views.append(view)
        return len(views) - 1

    def accessor(self, arr: np.ndarray, ctype: int, kind: str, target: int | None = None) -> int:
        dt = {_U8: "u1", _U16: "<u2", _F32: "<f4"}[ctype]
        a = np.ascontiguousarray(arr, dtype=dt)
        acc = {"bufferView": self.view(a.tobytes(), target), "componentType": ctype,
               "count": int(len(a)), "type": kind}  # fmt: skip
        accessors = self.doc.setdefault("accessors", [])
        accessors.append(acc)
        return len(accessors) - 1

    def overwrite(self, acc_i: int, arr: np.ndarray) -> bool:
        """Write ``arr`` over accessor ``acc_i``'s elements in place when its layout allows."""
        acc = self.doc["accessors"][acc_i]
        ctype = acc.get("componentType")
        if "bufferView" not in acc or acc.get("sparse") or acc.get("normalized"):
            return False
        if ctype not in (_U8, _U16, _F32) or acc.get("count") != len(arr):
            return False
        if ctype == _U8 and arr.max(initial=0) > 255:
            return False
        if ctype == _U16 and arr.max(initial=0) > 65535:
            return False
        bv = self.doc["bufferViews"][acc["bufferView"]]
        if bv.get("buffer", 0) != 0:
            return False
        dt = np.dtype({_U8: "u1", _U16: "<u2", _F32: "<f4"}[ctype])
        width = arr.shape[1]
        start = int(bv.get("byteOffset", 0)) + int(acc.get("byteOffset", 0))
        stride = int(bv.get("byteStride", 0)) or dt.itemsize * width
        rows = np.frombuffer(self.data, np.uint8, count=stride * (len(arr) - 1) +
                             dt.itemsize * width, offset=start)  # fmt: skip
        view = np.lib.stride_tricks.as_strided(
            rows, shape=(len(arr), dt.itemsize * width), strides=(stride, 1), writeable=True
        )
        view[:] = np.ascontiguousarray(arr, dtype=dt).view(np.uint8).reshape(len(arr), -1)
        return True


def _glb(doc: dict, binary: bytes) -> bytes:
    text = json.dumps(doc, ensure_ascii=False, separators=(",", ":")).encode("utf-8")
    text += b" " * (-len(text) % 4)
    binary = bytes(binary) + b"\0" * (-len(binary) % 4)
    total = 12 + 8 + len(text) + 8 + len(binary)
    return (
        struct.pack("<4sII", b"glTF", 2, total)
        + struct.pack("<II", len(text), 0x4E4F534A)
        + text
        + struct.pack("<II", len(binary), 0x004E4942)
        + binary
    )


def _triangle_prims(doc: dict, mesh_i: int) -> list[tuple[int, int]]:
    """(primitive index, vertex count) of a mesh's triangle primitives, in the adapter's order."""
    out = []
    for k, prim in enumerate(doc["meshes"][mesh_i].get("primitives", [])):
        if prim.get("mode", 4) in (4, 5, 6):
            out.append((k, int(doc["accessors"][prim["attributes"]["POSITION"]]["count"])))
    return out


def _used(g: _gltf._Gltf, prim: dict, n: int) -> np.ndarray:
    """(n,) bool: the vertices a primitive's faces use."""
    if "indices" not in prim:
        return np.ones(n, bool)
    used = np.zeros(n, bool)
    idx = g.accessor(prim["indices"]).astype(np.int64).ravel()
    used[idx[(idx >= 0) & (idx < n)]] = True
    return used


def write_vrm(
    src: Path,
    out: Path,
    rig: Rig,
    hair: Sequence[HairWeights],
    *,
    meters_per_unit: float = 1.0,
) -> Path:
    """Write ``src`` with ``rig``'s hair joints, ``hair`` weights and springs to ``out``."""
    from hairrig_usd.atomic import atomic_output

    out = Path(out)
    payload = build_vrm(src, rig, hair, meters_per_unit=meters_per_unit)
    with atomic_output(out, "the VRM") as tmp:
        try:
            tmp.write_bytes(payload)
        except OSError as e:
            raise OutputError(f"cannot write: {e.strerror or e}", file=str(out)) from None
    return out


def build_vrm(
    src: Path,
    rig: Rig,
    hair: Sequence[HairWeights],
    *,
    meters_per_unit: float = 1.0,
) -> bytes:
    """The bytes :func:`write_vrm` writes (made before anything is written)."""
    from hairrig_usd.stages.springs import vrm_values

    src = Path(src)
    try:
        data = src.read_bytes()
        doc, binary = _gltf._split_glb(data)
    except OSError as e:
        raise InputError(f"cannot read: {e.strerror or e}", file=str(src)) from None
    except _gltf._Bad as e:
        raise InputError(str(e), file=str(src)) from None
    buffers = doc.get("buffers") or []
    if binary is None or not buffers or "uri" in buffers[0]:
        raise InputError("--vrm needs a GLB whose first buffer is its binary chunk", file=str(src))
    g = _gltf._Gltf(doc, binary, src.parent)
    world, _ = _gltf._world(doc)
    head = _gltf._head(g, world)
    if head is None:
        raise InputError("no head bone (VRM humanoid head or a joint named head)", file=str(src))
    head_node = int(head[0]["node"])
    nodes = doc["nodes"]
    buf = _Bin(doc, binary)

    # Hair joint nodes, each chain under the head bone (rig joint 0, the hair root, is it).
    sk = rig.skeleton
    node_of = {0: head_node}
    for j in range(1, len(sk.joints)):
        parent = node_of[int(sk.parents[j])]
        w = sk.bind[j].T  # column-vector world bind
        local = np.linalg.inv(world[parent]) @ w
        node = {"name": sk.names[j], **_trs(local)}
        nodes.append(node)
        node_of[j] = len(nodes) - 1
        nodes[parent].setdefault("children", []).append(node_of[j])
        world[node_of[j]] = world[parent] @ _local_of(node)

    # Skins and weights.
    skins = doc.setdefault("skins", [])
    slots_of: dict[int, dict[int, int]] = {}
    ibm_of: dict[int, list[np.ndarray]] = {}
    for hw in hair:
        node = nodes[hw.node]
        if "skin" not in node:
            skins.append({"joints": [head_node], "name": f"{node.get('name', 'hair')}_skin"})
            node["skin"] = len(skins) - 1
            ibm_of[node["skin"]] = [np.linalg.inv(world[head_node]) @ world[hw.node]]
            skinned_before = False
        else:
            skinned_before = True
        si = node["skin"]
        skin = skins[si]
        if si not in ibm_of:
            ibm_of[si] = list(_gltf._skin_matrices(g, si, {i: np.eye(4) for i in world}))
            # _skin_matrices with identity worlds gives the inverse bind matrices themselves
        if si not in slots_of:
            joints = skin["joints"]
            ibms = ibm_of[si]
            k_ref = joints.index(head_node) if head_node in joints else 0
            bind_ref = world[joints[k_ref]] @ ibms[k_ref]  # mesh space -> world at bind
            slots = {}
            for j, n in sorted(node_of.items()):
                if n in joints:
                    slots[j] = joints.index(n)
                    continue
                joints.append(n)
                ibms.append(np.linalg.inv(world[n]) @ bind_ref)
                slots[j] = len(joints) - 1
            slots_of[si] = slots
        _write_weights(g, buf, doc, hw, slots_of[si], skinned_before)
    for si, ibms in ibm_of.items():
        mats = np.asarray(ibms).transpose(0, 2, 1).reshape(-1, 16)  # column-major
        skins[si]["inverseBindMatrices"] = buf.accessor(mats, _F32, "MAT4")

    # Springs.
    settings = rig.springs
    if settings is not None:
        _write_springs(doc, rig, node_of, head_node, world, meters_per_unit, vrm_values)

    buffers[0]["byteLength"] = len(buf.data)
    return _glb(doc, buf.data)


def _local_of(node: dict) -> np.ndarray:
    return _gltf._local(node, "new node")


def _write_weights(g, buf: _Bin, doc: dict, hw: HairWeights, slots: Mapping[int, int],
                   skinned_before: bool) -> None:  # fmt: skip
    node = doc["nodes"][hw.node]
    prims = doc["meshes"][node["mesh"]]["primitives"]
    n_total = len(hw.mask)
    order = np.argsort(-hw.weights, axis=1, kind="stable")[:, :4]
    top_w = np.take_along_axis(hw.weights, order, axis=1).astype(np.float64)
    top_j = np.take_along_axis(hw.indices, order, axis=1)
    if top_w.shape[1] < 4:
        pad = 4 - top_w.shape[1]
        top_w = np.pad(top_w, ((0, 0), (0, pad)))
        top_j = np.pad(top_j, ((0, 0), (0, pad)))
    top_w /= np.maximum(top_w.sum(axis=1, keepdims=True), 1e-12)
    lut = np.zeros(max(slots) + 1, np.int64)
    for j, s in slots.items():
        lut[j] = s
    new_j = np.where(top_w > 0, lut[top_j], 0)
    new_w = top_w.astype(np.float32)
    mask = hw.mask if skinned_before else np.ones(n_total, bool)

    offset = 0
    groups: dict[tuple, dict] = {}
    for k, count in _triangle_prims(doc, node["mesh"]):
        prim = prims[k]
        attrs = prim["attributes"]
        rows = slice(offset, offset + count)
        offset += count
        key = (attrs.get("JOINTS_0"), attrs.get("WEIGHTS_0"), attrs["POSITION"])
        if key not in groups:
            if skinned_before and key[0] is not None and key[1] is not None:
                joints = g.accessor(key[0]).astype(np.int64)
                weights = g.accessor(key[1]).astype(np.float32)
            else:
                joints = np.zeros((count, 4), np.int64)
                weights = np.zeros((count, 4), np.float32)
                joints[:, 0] = slots[0]
                weights[:, 0] = 1.0
            groups[key] = {"joints": joints, "weights": weights, "prims": [],
                           "done": np.zeros(count, bool)}  # fmt: skip
        grp = groups[key]
        grp["prims"].append(k)
        take = mask[rows] & _used(g, prim, count) & ~grp["done"]
        grp["joints"][take] = new_j[rows][take]
        grp["weights"][take] = new_w[rows][take]
        grp["done"] |= take
    if offset != n_total:
        raise InputError(
            f"mesh node {hw.node}: the rig has {n_total} vertices, the file's triangle "
            f"primitives {offset}"
        )
    for (ja, wa, _), grp in groups.items():
        joints, weights = grp["joints"], grp["weights"]
        big = joints.max(initial=0) > 255
        if ja is None or not buf.overwrite(ja, joints):
            ja = buf.accessor(joints, _U16 if big else _U8, "VEC4", 34962)
        if wa is None or not buf.overwrite(wa, weights):
            wa = buf.accessor(weights, _F32, "VEC4", 34962)
        for k in grp["prims"]:
            prims[k]["attributes"]["JOINTS_0"] = ja
            prims[k]["attributes"]["WEIGHTS_0"] = wa


def _write_springs(doc, rig, node_of, head_node, world, mpu, vrm_values) -> None:
    ext = doc.setdefault("extensions", {})
    springs = rig.springs
    head_inv = np.linalg.inv(world[head_node])
    center = head_inv @ np.append(springs.collider_center, 1.0)
    radius = float(springs.collider_radius * mpu)
    chains = []
    k = 1
    for c, s in zip(rig.chains, springs.chains):
        joints = list(range(k, k + c.n_joints))
        k += c.n_joints
        chains.append((c, s, joints, vrm_values(s, c.joints, mpu)))
    if "VRMC_vrm" in ext or "VRM" not in ext:
        sb = ext.setdefault("VRMC_springBone", {"specVersion": "1.0"})
        colliders = sb.setdefault("colliders", [])
        colliders.append({"node": head_node, "shape": {"sphere": {
            "offset": [float(v) for v in center[:3]], "radius": radius}}})  # fmt: skip
        groups = sb.setdefault("colliderGroups", [])
        groups.append({"name": "hairrig head", "colliders": [len(colliders) - 1]})
        gi = len(groups) - 1
        out = sb.setdefault("springs", [])
        for c, s, joints, v in chains:
            out.append({
                "name": c.label,
                "joints": [
                    {"node": node_of[j], "hitRadius": float(v["hitRadius"][i]),
                     "stiffness": float(v["stiffness"][i]),
                     "gravityPower": float(v["gravityPower"][i]),
                     "gravityDir": [float(x) for x in s.gravity_dir],
                     "dragForce": float(v["dragForce"][i])}
                    for i, j in enumerate(joints)
                ],
                "colliderGroups": [gi],
            })  # fmt: skip
        used = doc.setdefault("extensionsUsed", [])
        if "VRMC_springBone" not in used:
            used.append("VRMC_springBone")
        return
    # VRM 0.x: Unity's axes (z reversed), one bone group per chain.
    sa = ext["VRM"].setdefault("secondaryAnimation", {})
    cgroups = sa.setdefault("colliderGroups", [])
    cgroups.append({"node": head_node, "colliders": [{"offset": {
        "x": float(center[0]), "y": float(center[1]), "z": -float(center[2])},
        "radius": radius}]})  # fmt: skip
    gi = len(cgroups) - 1
    groups = sa.setdefault("boneGroups", [])
    for c, s, joints, v in chains:
        gx, gy, gz = s.gravity_dir
        groups.append({
            "comment": c.label,
            "stiffiness": float(v["stiffness"][:-1].mean() if len(joints) > 1 else 0.0),
            "gravityPower": float(v["gravityPower"][:-1].mean() if len(joints) > 1 else 0.0),
            "gravityDir": {"x": float(gx), "y": float(gy), "z": -float(gz)},
            "dragForce": float(v["dragForce"][0]),
            "center": -1,
            "hitRadius": float(v["hitRadius"][0]),
            "bones": [node_of[joints[0]]],
            "colliderGroups": [gi],
        })  # fmt: skip
