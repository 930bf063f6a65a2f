"""The same hair as USD, OBJ and MQO rigs to the same chains; the MQX carries the USD rig."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hairrig_adapters import mqo, mqx
from pxr import Usd, UsdGeom, UsdSkel

from hairrig_usd import api, cli
from hairrig_usd.testing.synth import make_hair
from hairrig_usd.testing.usdstage import write_stage
from tests.test_adapter_mqo import Obj, mqo_bytes


def _faces(hair) -> list[list[int]]:
    split = np.cumsum(hair.face_counts)[:-1]
    return [list(map(int, f)) for f in np.split(hair.face_indices, split)]


def _write_all(tmp_path: Path, hair) -> dict[str, Path]:
    usd = write_stage(tmp_path / "hair.usda", hair, mesh_name="hair")
    obj = tmp_path / "hair.obj"
    lines = ["o hair"] + [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in hair.points]
    lines += ["f " + " ".join(str(i + 1) for i in f) for f in _faces(hair)]
    obj.write_text("\n".join(lines) + "\n")
    m = tmp_path / "hair.mqo"
    # in millimetres, 4 decimals, as Metasequoia writes; it winds the other way: reversed
    # faces are the same surface
    mm = hair.points * 1000.0
    m.write_bytes(mqo_bytes([Obj("hair", mm, [f[::-1] for f in _faces(hair)])]))
    return {"usd": usd, "obj": obj, "mqo": m}


def _chains(result) -> list[np.ndarray]:
    return sorted((c.joints for c in result.rig.chains), key=lambda j: tuple(np.round(j[0], 6)))


def test_usd_obj_mqo_rig_to_the_same_chains(tmp_path: Path) -> None:
    hair = make_hair(("ribbon", "card", "tube"), n_strands=6, seed=4)
    files = _write_all(tmp_path, hair)
    results = {k: api.rig(p, dry_run=True) for k, p in files.items()}
    ref = _chains(results["usd"])
    assert len(ref) >= 6
    for kind, scale in (("obj", 1.0), ("mqo", 0.001)):  # MQO: 1 unit = 1 mm by default
        got = _chains(results[kind])
        assert len(got) == len(ref), kind
        for a, b in zip(got, ref, strict=True):
            np.testing.assert_allclose(a * scale, b, atol=1e-5 * hair.head_radius)


def _usd_weights(stage: Usd.Stage, mesh_path: str, n_joints: int) -> np.ndarray:
    prim = stage.GetPrimAtPath(mesh_path)
    b = UsdSkel.BindingAPI(prim)
    idx = np.asarray(b.GetJointIndicesPrimvar().Get())
    w = np.asarray(b.GetJointWeightsPrimvar().Get())
    k = b.GetJointIndicesPrimvar().GetElementSize()
    n = len(UsdGeom.Mesh(prim).GetPointsAttr().Get())
    dense = np.zeros((n, n_joints))
    np.add.at(dense, (np.repeat(np.arange(n), k), idx), w)
    return dense


def test_cli_mqx_matches_the_usd_layer(tmp_path: Path) -> None:
    hair = make_hair(("ribbon", "tube"), n_strands=4, seed=2)
    pts = hair.points + [0.02, 0, 0]  # stored half on +X, mirrored by Metasequoia
    src = tmp_path / "hair.mqo"
    faces = [f[::-1] for f in _faces(hair)]
    src.write_bytes(mqo_bytes([Obj("髪マ", pts, faces, mirror=1, uids=range(5, 5 + len(pts)))]))
    out = tmp_path / "hair.hairrig.usda"
    assert cli.main([str(src), "--mqx", "-o", str(out), "-q"]) == 0
    copy, bones_file = tmp_path / "hair_rig.mqo", tmp_path / "hair_rig.mqx"
    assert copy.exists() and bones_file.exists()
    stage = Usd.Stage.Open(str(out))
    skel = next(UsdSkel.Skeleton(p) for p in stage.Traverse() if p.IsA(UsdSkel.Skeleton))
    joints = [str(j) for j in skel.GetJointsAttr().Get()]
    bind = np.asarray(skel.GetBindTransformsAttr().Get(), float)
    bones, weights = mqx.read_mqx(bones_file)
    assert [b.name for b in bones] == [j.rsplit("/", 1)[-1] for j in joints]
    parents = UsdSkel.Topology(joints).GetParentIndices()
    assert [b.parent - 1 for b in bones] == list(parents)
    np.testing.assert_allclose([b.pos for b in bones], bind[:, 3, :3], atol=1e-4)
    dense = mqx.dense_weights(mqo.read_document(copy), bones, weights)["髪マ"]
    n = len(pts)
    halves = {
        str(p.GetPath()): p.GetCustomDataByKey("hairrig:source")
        for p in stage.Traverse()
        if p.IsA(UsdGeom.Mesh)
    }
    assert {s["side"] for s in halves.values()} == {"L", "R"}
    by_mirror = {s["mirror"]: path for path, s in halves.items()}
    for c, mirror in enumerate(("", "x")):  # stored half first, then the generated one
        usd = _usd_weights(stage, by_mirror[mirror], len(joints))
        np.testing.assert_allclose(dense[c * n : (c + 1) * n], usd, atol=1e-5)


@pytest.mark.real
def test_real_objs_rig_with_only_all_and_up_axis(real_data: Path, tmp_path: Path) -> None:
    for stem, extra in (("godette", []), ("seedsan", ["--up-axis", "Z"])):
        out = tmp_path / f"{stem}.usda"
        args = [str(real_data / f"{stem}.hair.obj"), "--all", *extra, "-o", str(out), "-q"]
        assert cli.main(args) == 0
        assert out.exists()
