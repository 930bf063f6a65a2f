"""VRM out: the written model read back through our own glTF adapter (hair joints, weights,
springs), everything else kept; godette (VRM 0.x, hair inside her face and body meshes) with the
body rigged whole (``--prim``), and by default, where the skin says which faces are hair."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from hairrig_adapters import gltf

import hairrig_usd
from hairrig_usd.cli import main
from hairrig_usd.testing.data import need
from hairrig_usd.testing.vrmgen import write_vrm


def _doc(path: Path) -> tuple[dict, bytes]:
    return gltf._split_glb(path.read_bytes())


def _attr(doc: dict, binary: bytes, path: Path, node: int, name: str) -> np.ndarray:
    g = gltf._Gltf(doc, binary, path.parent)
    mesh = doc["meshes"][doc["nodes"][node]["mesh"]]
    return np.concatenate([g.accessor(p["attributes"][name]) for p in mesh["primitives"]])


def _node(doc: dict, name: str) -> int:
    return next(i for i, n in enumerate(doc["nodes"]) if n.get("name") == name)


def _posed_points(doc: dict, binary: bytes, path: Path, tmp: Path, turns: dict) -> dict:
    """Mesh points as our adapter reads them after turning some nodes (name -> degrees about
    their local x): the adapter skins meshes by the file's node pose."""
    doc = copy.deepcopy(doc)
    for name, deg in turns.items():
        n = doc["nodes"][_node(doc, name)]
        a = np.radians(deg) / 2
        n["rotation"] = _mul_quat(n.get("rotation", [0, 0, 0, 1]), [np.sin(a), 0, 0, np.cos(a)])
    out = tmp / f"posed_{len(list(tmp.iterdir()))}.glb"
    from hairrig_adapters.vrm_out import _glb

    out.write_bytes(_glb(doc, binary))
    nodes, _, _ = gltf.read(out, None)
    return {n.name: n.mesh.points for n in nodes}


def _mul_quat(a, b):
    x1, y1, z1, w1 = a
    x2, y2, z2, w2 = b
    return [
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
    ]


@pytest.mark.parametrize("version", ["0.x", "1.0"])
@pytest.mark.parametrize("skinned", [True, False])
def test_synthetic_vrm_round_trip(tmp_path, version, skinned):
    src = write_vrm(tmp_path / "model.vrm", version, hair_skinned=skinned)
    out = tmp_path / "out.vrm"
    assert main([str(src), "--vrm", str(out), "-q"]) == 0
    before, bin0 = _doc(src)
    after, bin1 = _doc(out)
    result = hairrig_usd.rig(src, dry_run=True)
    sk = result.rig.skeleton

    # every original entry kept: nodes, meshes, materials, extensions as they were
    n0 = len(before["nodes"])
    head = _node(after, "head")
    for i, node in enumerate(before["nodes"]):
        mine = dict(after["nodes"][i])
        if i == head:
            assert mine.pop("children")[: len(node.get("children", []))] == node.get("children", [])
            node = {k: v for k, v in node.items() if k != "children"}
        if "skin" in mine and "skin" not in node:
            mine.pop("skin")
        assert mine == node
    assert after["materials"] == before["materials"]
    assert after["accessors"][: len(before["accessors"])][0] == before["accessors"][0]
    assert bin1[: len(bin0)][:64] == bin0[:64]
    # hair joints: one node per joint, chains hanging from the head bone
    new = after["nodes"][n0:]
    assert [n["name"] for n in new] == list(sk.names[1:])
    firsts = [n0 + k - 1 for k in range(1, len(sk.joints)) if sk.parents[k] == 0]
    assert sorted(after["nodes"][head]["children"][-len(firsts) :]) == firsts
    # the adapter reads the model back unchanged at rest ...
    rest_before = {n.name: n.mesh.points for n in gltf.read(src, None)[0]}
    rest_after = _posed_points(after, bin1, out, tmp_path, {})
    for name, pts in rest_before.items():
        assert np.abs(rest_after[name] - pts).max() < 1e-5, name
    # ... and turning a chain's first joint moves its own strand's vertices, not the body
    chain = result.rig.chains[0]
    posed = _posed_points(after, bin1, out, tmp_path, {f"{chain.label}_0": 40.0})
    moved = np.linalg.norm(posed["Hair"] - rest_before["Hair"], axis=1)
    weights = result.rig.meshes[0].weights
    own = ((weights.indices >= 1) & (weights.indices <= chain.n_joints)
           & (weights.weights > 0.5)).any(axis=1)  # fmt: skip
    assert moved[own].max() > 0.02
    assert np.abs(posed["Body"] - rest_before["Body"]).max() < 1e-6
    # springs: one per chain, their joints the chain's nodes, a collider on the head
    ext = after["extensions"]
    if version == "1.0":
        sb = ext["VRMC_springBone"]
        assert "VRMC_springBone" in after["extensionsUsed"]
        assert len(sb["springs"]) == len(result.rig.chains)
        assert [j["node"] for j in sb["springs"][0]["joints"]] == list(
            range(n0, n0 + chain.n_joints)
        )
        assert sb["colliders"][0]["node"] == head
        assert sb["colliders"][0]["shape"]["sphere"]["radius"] > 0.05
        assert all(0 < j["stiffness"] <= 4 for s in sb["springs"] for j in s["joints"])
    else:
        sa = ext["VRM"]["secondaryAnimation"]
        assert [g["bones"] for g in sa["boneGroups"]] == [[f] for f in firsts]
        assert sa["colliderGroups"][0]["node"] == head
        assert all(0 < g["dragForce"] < 1 for g in sa["boneGroups"])
    # a re-run replaces its own output
    assert main([str(src), "--vrm", str(out), "-q"]) == 0


def test_vrm_out_refuses_bad_requests(tmp_path, capsys):
    src = write_vrm(tmp_path / "model.vrm")
    assert main([str(src), "--vrm", str(src), "-q"]) == 5
    usda = tmp_path / "x.usda"
    assert main([str(src), "-o", str(usda), "-q"]) == 0
    capsys.readouterr()
    # an option for another input format: a usage error before the input is read
    assert main([str(usda), "--vrm", str(tmp_path / "o.vrm"), "-q"]) == 1
    assert "--vrm is for .vrm/.glb inputs" in capsys.readouterr().err
    assert not (tmp_path / "o.vrm").exists() and not (tmp_path / "x.hairrig.usda").exists()
    assert main([str(src), "--vrm", str(tmp_path / "o.usda"), "-q"]) == 5  # before reading
    assert "must end in .vrm or .glb" in capsys.readouterr().err
    assert not (tmp_path / "model.hairrig.usda").exists()


@pytest.mark.real
def test_godette_body_as_hair_keeps_other_weights(tmp_path, characters):
    godette = need(characters / "godette.vrm")
    out = tmp_path / "godette.vrm"
    code = main([str(godette), "--prim", "/godette/Body", "-o", str(tmp_path / "g.usda"),
                 "--vrm", str(out), "-q"])  # fmt: skip
    assert code == 0
    before, bin0 = _doc(godette)
    after, bin1 = _doc(out)
    body = _node(before, "Body")
    # BodyMesh's three primitives share one set of vertex accessors: written once, in place
    prims = after["meshes"][before["nodes"][body]["mesh"]]["primitives"]
    assert len({p["attributes"]["JOINTS_0"] for p in prims}) == 1
    assert len(after["accessors"]) == len(before["accessors"]) + 1  # the grown skin's matrices
    g0, g1 = gltf._Gltf(before, bin0, godette.parent), gltf._Gltf(after, bin1, out.parent)
    acc = prims[0]["attributes"]
    j0, w0 = g0.accessor(acc["JOINTS_0"]), g0.accessor(acc["WEIGHTS_0"])
    j1, w1 = g1.accessor(acc["JOINTS_0"]), g1.accessor(acc["WEIGHTS_0"])
    n_old = len(before["skins"][0]["joints"])
    changed = (j1 != j0).any(axis=1) | (w1 != w0).any(axis=1)
    on_hair = (j1 >= n_old).any(axis=1)
    assert on_hair.any() and (~changed).any()
    assert (changed <= on_hair).all()  # only vertices handed to hair chains changed
    # the face keeps its weights byte for byte; authored springs are kept first
    face = after["meshes"][before["nodes"][_node(before, "Face")]["mesh"]]["primitives"][0]
    assert np.array_equal(g1.accessor(face["attributes"]["JOINTS_0"]),
                          g0.accessor(face["attributes"]["JOINTS_0"]))  # fmt: skip
    groups0 = before["extensions"]["VRM"]["secondaryAnimation"]["boneGroups"]
    groups1 = after["extensions"]["VRM"]["secondaryAnimation"]["boneGroups"]
    assert groups1[: len(groups0)] == groups0 and len(groups1) > len(groups0)
    for key in ("materials", "textures", "images", "samplers"):
        assert after[key] == before[key]
    assert json.dumps(after["extensions"]["VRM"]["meta"]) == json.dumps(
        before["extensions"]["VRM"]["meta"]
    )
    # the adapter reads it back, at rest where it was
    pts0 = {n.name: n.mesh.points for n in gltf.read(godette, None)[0]}
    pts1 = {n.name: n.mesh.points for n in gltf.read(out, None)[0]}
    for name in pts0:
        assert np.abs(pts1[name] - pts0[name]).max() < 1e-5


@pytest.mark.real
def test_godette_by_default_only_hair_vertices_change(tmp_path, characters):
    """The default choice reaches Godette's hair inside her face and body meshes (the skin
    says which faces): the VRM written back changes the weights of hair vertices only."""
    godette = need(characters / "godette.vrm")
    out = tmp_path / "godette.vrm"
    assert main([str(godette), "-o", str(tmp_path / "g.usda"), "--vrm", str(out), "-q"]) == 0
    result = hairrig_usd.rig(godette, dry_run=True)
    before, bin0 = _doc(godette)
    after, bin1 = _doc(out)
    g0, g1 = gltf._Gltf(before, bin0, godette.parent), gltf._Gltf(after, bin1, out.parent)
    for name in ("Face", "Body"):
        node = before["nodes"][_node(before, name)]
        hp = result.hair_prims[f"/godette/{name}"]
        assert hp.faces is not None  # some of its faces, not all
        prims = before["meshes"][node["mesh"]]["primitives"]
        counts = [int(before["accessors"][p["attributes"]["POSITION"]]["count"]) for p in prims]
        hair = np.zeros(sum(counts), bool)
        hair[hp.vertices] = True
        offset, rows = 0, {}
        for p0, p1 in zip(before["meshes"][node["mesh"]]["primitives"],
                          after["meshes"][node["mesh"]]["primitives"]):  # fmt: skip
            n = int(before["accessors"][p0["attributes"]["POSITION"]]["count"])
            key = (p0["attributes"]["JOINTS_0"], p1["attributes"]["JOINTS_0"],
                   p0["attributes"]["WEIGHTS_0"], p1["attributes"]["WEIGHTS_0"])  # fmt: skip
            mine = rows.setdefault(key, np.zeros(n, bool))
            mine |= hair[offset : offset + n]  # primitives sharing accessors share rows
            offset += n
        changed_any = False
        for (ja0, ja1, wa0, wa1), mine in rows.items():
            changed = (g0.accessor(ja0) != g1.accessor(ja1)).any(axis=1) | (
                g0.accessor(wa0) != g1.accessor(wa1)).any(axis=1)  # fmt: skip
            assert (changed <= mine).all(), name  # no vertex but the hair's changed
            changed_any |= bool(changed.any())
        assert changed_any, name
