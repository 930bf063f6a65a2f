"""glTF / GLB / VRM adapter: world points from node transforms, materials, the VRM head."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import hairrig_adapters as ha
import numpy as np
import pytest
import trimesh
from pxr import Gf, UsdGeom, UsdShade

from hairrig_usd.errors import InputError


def _scene() -> tuple[trimesh.Scene, np.ndarray, trimesh.Trimesh]:
    box = trimesh.creation.box(extents=(1, 2, 3))
    uv = np.random.default_rng(0).random((len(box.vertices), 2))
    mat = trimesh.visual.material.PBRMaterial(name="hair_mat", baseColorFactor=[200, 100, 50, 255])
    box.visual = trimesh.visual.TextureVisuals(uv=uv, material=mat)
    tf = trimesh.transformations
    xf = tf.translation_matrix([5, 0, 0]) @ tf.rotation_matrix(np.pi / 2, [0, 0, 1])
    sc = trimesh.Scene()
    sc.add_geometry(box, node_name="bangs", geom_name="bangs_geom", transform=xf)
    sc.add_geometry(trimesh.creation.icosphere(subdivisions=1), node_name="head", geom_name="h")
    return sc, xf, box


def _meshes(stage) -> dict[str, UsdGeom.Mesh]:
    return {p.GetName(): UsdGeom.Mesh(p) for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)}


def _rows(a) -> set[tuple[float, ...]]:
    return {tuple(np.round(r, 5)) for r in np.asarray(a, float)}


def test_glb_from_trimesh_world_points_and_materials(tmp_path: Path) -> None:
    sc, xf, box = _scene()
    p = tmp_path / "model.glb"
    p.write_bytes(sc.export(file_type="glb"))
    stage = ha.load(p)
    meshes = _meshes(stage)
    assert set(meshes) == {"bangs", "head"}
    bangs = meshes["bangs"]
    world = trimesh.transform_points(box.vertices, xf)
    assert _rows(bangs.GetPointsAttr().Get()) == _rows(world)
    assert len(bangs.GetFaceVertexCountsAttr().Get()) == len(box.faces)
    pts = np.array(bangs.GetPointsAttr().Get(), float)
    tri = np.array(bangs.GetFaceVertexIndicesAttr().Get()).reshape(-1, 3)
    normals = np.cross(pts[tri[:, 1]] - pts[tri[:, 0]], pts[tri[:, 2]] - pts[tri[:, 0]])
    centre = pts.mean(axis=0)
    outward = np.einsum("ij,ij->i", normals, pts[tri].mean(axis=1) - centre)
    assert np.all(outward > 0)  # right-handed winding, faces out
    mat, _ = UsdShade.MaterialBindingAPI(bangs.GetPrim()).ComputeBoundMaterial()
    assert mat.GetPrim().GetDisplayName() == "hair_mat"
    src = bangs.GetPrim().GetCustomDataByKey(ha.SOURCE_KEY)
    assert src["kind"] == "gltf-mesh" and src["object"] == "bangs"
    st = UsdGeom.PrimvarsAPI(bangs).GetPrimvar("st")
    # trimesh writes glTF's top-down v; st is USD's bottom-up v again: the uv trimesh was given
    flat = np.array(st.ComputeFlattened(), float).reshape(-1, 3, 2)
    order = [int(np.argmin(np.abs(world - q).sum(axis=1))) for q in pts]
    np.testing.assert_allclose(flat, box.visual.uv[np.array(order)[tri]], atol=1e-6)


def test_gltf_with_data_uri_equals_glb(tmp_path: Path) -> None:
    sc, _, _ = _scene()
    (tmp_path / "a.glb").write_bytes(sc.export(file_type="glb"))
    files = sc.export(file_type="gltf")
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    gltf = next(tmp_path / n for n in files if n.endswith(".gltf"))
    stages = ha.load(tmp_path / "a.glb"), ha.load(gltf)  # held: prims die with their stage
    a, b = _meshes(stages[0]), _meshes(stages[1])
    assert set(a) == set(b)
    for k in a:
        np.testing.assert_allclose(a[k].GetPointsAttr().Get(), b[k].GetPointsAttr().Get())


def _glb(doc: dict, binary: bytes) -> bytes:
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    binary += b"\0" * (-len(binary) % 4)
    body = (
        struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(binary), 0x004E4942)
    )
    body += binary
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


def _split(data: bytes) -> tuple[dict, bytes]:
    (jlen,) = struct.unpack_from("<I", data, 12)
    doc = json.loads(data[20 : 20 + jlen])
    (blen,) = struct.unpack_from("<I", data, 20 + jlen)
    return doc, data[28 + jlen : 28 + jlen + blen]


@pytest.mark.parametrize("version", [0, 1])
def test_vrm_head_bone_recorded(tmp_path: Path, version: int) -> None:
    sc, _, _ = _scene()
    doc, binary = _split(sc.export(file_type="glb"))
    hips = len(doc["nodes"])
    doc["nodes"] += [
        {"name": "Hips", "translation": [0, 1.0, 0], "children": [hips + 1]},
        {"name": "Head", "translation": [0, 0.5, 0.1]},
    ]
    doc["scenes"][0]["nodes"].append(hips)
    if version == 0:
        doc["extensions"] = {
            "VRM": {
                "humanoid": {
                    "humanBones": [
                        {"bone": "hips", "node": hips},
                        {"bone": "head", "node": hips + 1},
                    ]
                },
                "firstPerson": {"firstPersonBoneOffset": {"x": 0, "y": 0.06, "z": 0}},
            }
        }
    else:
        doc["extensions"] = {
            "VRMC_vrm": {
                "humanoid": {"humanBones": {"head": {"node": hips + 1}}},
                "lookAt": {"offsetFromHeadBone": [0, 0.06, 0]},
            }
        }
    p = tmp_path / "avatar.vrm"
    p.write_bytes(_glb(doc, binary))
    stage = ha.load(p)
    root = stage.GetDefaultPrim()
    head = root.GetCustomDataByKey("hairrig:headBone")
    assert head["name"] == "Head"
    assert Gf.IsClose(head["position"], Gf.Vec3d(0, 1.5, 0.1), 1e-9)
    assert Gf.IsClose(root.GetCustomDataByKey(ha.HEAD_CENTER_KEY), Gf.Vec3d(0, 1.56, 0.1), 1e-9)
    assert set(_meshes(stage)) == {"bangs", "head"}


def test_no_head_no_key(tmp_path: Path) -> None:
    sc, _, _ = _scene()
    p = tmp_path / "m.glb"
    p.write_bytes(sc.export(file_type="glb"))
    assert ha.load(p).GetDefaultPrim().GetCustomDataByKey(ha.HEAD_CENTER_KEY) is None


@pytest.mark.parametrize(
    ("mutate", "what"),
    [
        (lambda d: d["accessors"][0].update(count=10**6), "run past"),
        (lambda d: d["meshes"][0]["primitives"][0].update(material=9), "out of range"),
        (lambda d: d["accessors"][0].update(componentType=1), "componentType"),
        (lambda d: d.update(asset={"version": "1.0"}), "glTF 2"),
        (lambda d: d["nodes"][0].update(mesh=42), "out of range"),
    ],
)
def test_malformed_gltf(tmp_path: Path, mutate, what: str) -> None:
    sc, _, _ = _scene()
    doc, binary = _split(sc.export(file_type="glb"))
    mutate(doc)
    p = tmp_path / "bad.glb"
    p.write_bytes(_glb(doc, binary))
    with pytest.raises(InputError, match=what) as e:
        ha.load(p)
    assert e.value.file == str(p)


def test_truncated_glb_names_byte(tmp_path: Path) -> None:
    sc, _, _ = _scene()
    data = sc.export(file_type="glb")
    p = tmp_path / "cut.glb"
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError, match="byte"):
        ha.load(p)
