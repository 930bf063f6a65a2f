"""Synthetic VRM files for tests: a humanoid skeleton, a skinned body and a separate hair mesh.

Written as raw glTF JSON and a binary chunk (no third-party writer), VRM 0.x (``VRM``
extension, humanoid bones as a list) or VRM 1.0 (``VRMC_vrm``, humanoid bones by name). The
hair is ``n_strands`` ribbons hanging from the back of the head, skinned wholly to the head bone
(``hair_skinned``) or an unskinned mesh node.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np

# name, parent, world position (metres, +Y up)
BONES = (
    ("hips", None, (0.0, 0.95, 0.0)),
    ("spine", "hips", (0.0, 1.05, 0.0)),
    ("chest", "spine", (0.0, 1.2, 0.0)),
    ("neck", "chest", (0.0, 1.4, 0.0)),
    ("head", "neck", (0.0, 1.48, 0.0)),
    ("leftUpperArm", "chest", (0.18, 1.35, 0.0)),
    ("leftLowerArm", "leftUpperArm", (0.45, 1.35, 0.0)),
    ("leftHand", "leftLowerArm", (0.7, 1.35, 0.0)),
    ("rightUpperArm", "chest", (-0.18, 1.35, 0.0)),
    ("rightLowerArm", "rightUpperArm", (-0.45, 1.35, 0.0)),
    ("rightHand", "rightLowerArm", (-0.7, 1.35, 0.0)),
    ("leftUpperLeg", "hips", (0.09, 0.9, 0.0)),
    ("leftLowerLeg", "leftUpperLeg", (0.09, 0.5, 0.0)),
    ("leftFoot", "leftLowerLeg", (0.09, 0.08, 0.0)),
    ("rightUpperLeg", "hips", (-0.09, 0.9, 0.0)),
    ("rightLowerLeg", "rightUpperLeg", (-0.09, 0.5, 0.0)),
    ("rightFoot", "rightLowerLeg", (-0.09, 0.08, 0.0)),
)
HEAD_CENTER = (0.0, 1.58, 0.0)


class _Pack:
    def __init__(self) -> None:
        self.data = bytearray()
        self.views: list[dict] = []
        self.accessors: list[dict] = []

    def add(self, arr: np.ndarray, ctype: int, kind: str, target: int | None = None,
            minmax: bool = False) -> int:  # fmt: skip
        dt = {5121: "u1", 5123: "<u2", 5125: "<u4", 5126: "<f4"}[ctype]
        a = np.ascontiguousarray(arr, dtype=dt)
        self.data.extend(b"\0" * (-len(self.data) % 4))
        view = {"buffer": 0, "byteOffset": len(self.data), "byteLength": a.nbytes}
        if target:
            view["target"] = target
        self.data.extend(a.tobytes())
        self.views.append(view)
        acc = {"bufferView": len(self.views) - 1, "componentType": ctype,
               "count": int(len(a)), "type": kind}  # fmt: skip
        if minmax:
            acc["min"] = [float(v) for v in a.reshape(len(a), -1).min(axis=0)]
            acc["max"] = [float(v) for v in a.reshape(len(a), -1).max(axis=0)]
        self.accessors.append(acc)
        return len(self.accessors) - 1


def _ribbons(n: int, length: float, segments: int) -> tuple[np.ndarray, np.ndarray]:
    center = np.array(HEAD_CENTER)
    pts, tris = [], []
    for i in range(n):
        ang = np.pi * (0.25 + 0.5 * i / max(n - 1, 1))  # around the back of the head
        out = np.array([np.cos(ang), 0.0, -np.sin(ang)])
        root = center + 0.105 * out + np.array([0.0, 0.03, 0.0])
        side = np.cross(out, [0.0, 1.0, 0.0])
        base = len(pts) * 0
        k0 = sum(len(p) for p in pts)
        rows = []
        for s in range(segments + 1):
            t = s / segments
            c = root + np.array([0.0, -length * t, 0.0]) + out * 0.02 * np.sin(np.pi * t)
            rows.extend([c - 0.006 * side, c + 0.006 * side])
        pts.append(np.asarray(rows))
        for s in range(segments):
            a = k0 + base + 2 * s
            tris.extend([(a, a + 1, a + 3), (a, a + 3, a + 2)])
    return np.concatenate(pts), np.asarray(tris)


def _box(lo, hi) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    c = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    pts = lo + c * (hi - lo)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = [(a, b, c_) for a, b, c_, d in quads] + [(a, c_, d) for a, b, c_, d in quads]
    return pts, np.asarray(tris)


def write_vrm(
    path: str | Path,
    version: str = "0.x",
    *,
    n_strands: int = 6,
    length: float = 0.25,
    segments: int = 6,
    hair_skinned: bool = True,
) -> Path:
    """Write a synthetic VRM (``version`` "0.x" or "1.0") to ``path`` and return it."""
    path = Path(path)
    pack = _Pack()
    names = [b[0] for b in BONES]
    nodes: list[dict] = []
    world = {}
    for name, parent, pos in BONES:
        p = np.asarray(pos)
        local = p - (world[parent] if parent else 0.0)
        world[name] = p
        nodes.append({"name": name, "translation": [float(v) for v in local]})
    for i, (_, parent, _) in enumerate(BONES):
        if parent:
            nodes[names.index(parent)].setdefault("children", []).append(i)
    head = names.index("head")

    # Body: a box on the spine, skinned to hips and chest.
    bp, bt = _box((-0.15, 0.9, -0.1), (0.15, 1.4, 0.1))
    bj = np.zeros((len(bp), 4), np.uint8)
    bj[:, 0] = np.where(bp[:, 1] > 1.15, 2, 0)  # skin joint slots: 0 hips, 2 chest
    bw = np.zeros((len(bp), 4), np.float32)
    bw[:, 0] = 1.0
    skin_joints = list(range(len(BONES)))
    ibm = np.repeat(np.eye(4)[None], len(BONES), axis=0)
    for k, name in enumerate(names):
        ibm[k][:3, 3] = -world[name]  # column-vector, stored column-major below
    ibm_acc = pack.add(ibm.transpose(0, 2, 1).reshape(-1, 16), 5126, "MAT4")
    meshes = [{"name": "BodyMesh", "primitives": [{
        "attributes": {"POSITION": pack.add(bp, 5126, "VEC3", 34962, True),
                       "JOINTS_0": pack.add(bj, 5121, "VEC4", 34962),
                       "WEIGHTS_0": pack.add(bw, 5126, "VEC4", 34962)},
        "indices": pack.add(bt.reshape(-1), 5125, "SCALAR", 34963), "material": 0}]}]  # fmt: skip
    hp, ht = _ribbons(n_strands, length, segments)
    hair_attrs = {}
    if hair_skinned:
        hj = np.zeros((len(hp), 4), np.uint8)
        hj[:, 0] = head
        hw = np.zeros((len(hp), 4), np.float32)
        hw[:, 0] = 1.0
        hair_attrs = {"JOINTS_0": pack.add(hj, 5121, "VEC4", 34962),
                      "WEIGHTS_0": pack.add(hw, 5126, "VEC4", 34962)}  # fmt: skip
        hair_pts = hp
    else:
        hair_pts = hp - world["head"]  # a child node of the head: local coordinates
    meshes.append({"name": "HairMesh", "primitives": [{
        "attributes": {"POSITION": pack.add(hair_pts, 5126, "VEC3", 34962, True), **hair_attrs},
        "indices": pack.add(ht.reshape(-1), 5125, "SCALAR", 34963), "material": 1}]})  # fmt: skip
    nodes.append({"name": "Body", "mesh": 0, "skin": 0})
    hair_node = {"name": "Hair", "mesh": 1}
    if hair_skinned:
        hair_node["skin"] = 0
    nodes.append(hair_node)
    roots = [0, len(nodes) - 2]
    if hair_skinned:
        roots.append(len(nodes) - 1)
    else:
        nodes[head].setdefault("children", []).append(len(nodes) - 1)
    doc: dict = {
        "asset": {"version": "2.0", "generator": "hairrig_usd tests"},
        "scene": 0,
        "scenes": [{"nodes": roots}],
        "nodes": nodes,
        "meshes": meshes,
        "skins": [{"joints": skin_joints, "inverseBindMatrices": ibm_acc, "skeleton": 0}],
        "materials": [
            {"name": "Body", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.7, 0.6, 1]}},
            {
                "name": "Hair",
                "pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.1, 0.05, 1]},
                "extensions": {"KHR_materials_unlit": {}},
            },
        ],
        "extensionsUsed": ["KHR_materials_unlit"],
    }
    if version == "1.0":
        doc["extensionsUsed"].append("VRMC_vrm")
        doc["extensions"] = {"VRMC_vrm": {
            "specVersion": "1.0",
            "meta": {"name": "hairrig synthetic", "version": "1", "authors": ["hairrig tests"],
                     "licenseUrl": "https://vrm.dev/licenses/1.0/",
                     "avatarPermission": "onlyAuthor", "commercialUsage": "personalNonProfit",
                     "allowRedistribution": False, "modification": "prohibited"},
            "humanoid": {"humanBones": {n: {"node": i} for i, n in enumerate(names)}},
            "lookAt": {"offsetFromHeadBone": [0.0, 0.06, 0.0]},
        }}  # fmt: skip
    else:
        doc["extensionsUsed"].append("VRM")
        doc["extensions"] = {"VRM": {
            "exporterVersion": "hairrig tests", "specVersion": "0.0",
            "meta": {"title": "hairrig synthetic", "version": "1", "author": "hairrig tests",
                     "allowedUserName": "OnlyAuthor", "licenseName": "Redistribution_Prohibited"},
            "humanoid": {"humanBones": [{"bone": n, "node": i, "useDefaultValues": True}
                                        for i, n in enumerate(names)]},
            "firstPerson": {"firstPersonBone": head,
                            "firstPersonBoneOffset": {"x": 0, "y": 0.06, "z": 0}},
            "blendShapeMaster": {"blendShapeGroups": []},
            "secondaryAnimation": {"boneGroups": [], "colliderGroups": []},
            "materialProperties": [],
        }}  # fmt: skip
    doc["buffers"] = [{"byteLength": len(pack.data)}]
    doc["bufferViews"] = pack.views
    doc["accessors"] = pack.accessors
    text = json.dumps(doc, separators=(",", ":")).encode("utf-8")
    text += b" " * (-len(text) % 4)
    binary = bytes(pack.data) + b"\0" * (-len(pack.data) % 4)
    total = 12 + 8 + len(text) + 8 + len(binary)
    path.write_bytes(
        struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<II", len(text), 0x4E4F534A)
        + text + struct.pack("<II", len(binary), 0x004E4942) + binary
    )  # fmt: skip
    return path
