"""MQX bone sets: written from a Rig, read back, compared with the Rig (bones and weights)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hairrig_adapters import AdapterOptions, mqo, mqx
from pxr import UsdGeom

from hairrig_usd.errors import InputError, OutputError
from hairrig_usd.types import (
    Belts,
    Chains,
    HairMesh,
    Locks,
    MeshRig,
    Pillars,
    QuadMesh,
    Rig,
    Skeleton,
    Weights,
)
from tests.test_adapter_mqo import STRIP, STRIP_FACES, Obj, mqo_bytes

BANGS = "前髪マ"  # 83 7D trail byte


def _model(tmp_path: Path) -> Path:
    wide = np.vstack([STRIP, STRIP + [1, 0, 0]]) + [0.5, 0, 0]
    faces = [*STRIP_FACES, [6, 7, 8, 9], [9, 8, 10, 11], [0, 6]]  # an edge too
    uvs = [[(0, 0), (1, 0), (1, 1), (0, 1)]] * 4 + [[]]
    objs = [
        Obj(
            BANGS,
            wide,
            faces,
            mirror=1,
            uvs=uvs,
            uid=7,
            uids=[100 + 3 * k for k in range(12)],
            materials=[0] * 5,
        ),
        Obj("tail", STRIP + [0, -3, 1], STRIP_FACES, bvertex=True),
        Obj("skin", STRIP + [0, 0, -1], STRIP_FACES),
    ]
    p = tmp_path / "model.mqo"
    p.write_bytes(mqo_bytes(objs))
    return p


def _rig(stage, prims: list[str], scale: float = 1.0, seed: int = 3) -> Rig:
    """A hand-built rig: one 3-joint chain per prim, two influences per vertex."""
    rng = np.random.default_rng(seed)
    joints, parents, bind, meshes = ["hair_root"], [-1], [np.eye(4)], []
    for k, path in enumerate(prims):
        mesh = UsdGeom.Mesh(stage.GetPrimAtPath(path))
        pts = np.array(mesh.GetPointsAttr().Get(), float) * scale
        first = len(joints)
        for s in range(3):
            joints.append(f"{joints[first - 1] if s else 'hair_root'}/c{k}_{s}")
            parents.append(first + s - 1 if s else 0)
            m = np.eye(4)
            m[3, :3] = pts.mean(axis=0) + [0, 0.5 * s * scale, 0]
            bind.append(m)
        n = len(pts)
        idx = np.stack([first + rng.integers(0, 3, n), np.zeros(n, int)], axis=1)
        w = rng.uniform(0.5, 1.0, n)
        wts = np.stack([w, 1 - w], axis=1).astype(np.float32)
        counts = np.array(mesh.GetFaceVertexCountsAttr().Get(), np.int64)
        hm = HairMesh(path, pts, counts, np.array(mesh.GetFaceVertexIndicesAttr().Get()))
        z = np.zeros(0, np.int64)
        meshes.append(
            MeshRig(
                mesh=hm,
                quads=QuadMesh(
                    np.zeros((0, 3)), np.zeros((0, 4), int), z, np.zeros((0, 2), int), z, z
                ),
                belts=Belts((), z),
                pillars=Pillars((), z),
                locks=Locks((), z, z, z),
                chains=Chains((), z, "test"),
                weights=Weights(idx.astype(np.int32), wts),
                seconds={},
            )
        )
    # joint paths must be unique: make them proper paths
    joints = [j if "/" not in j else "hair_root/" + j.split("/", 1)[1] for j in joints]
    sk = Skeleton(tuple(joints), np.array(parents), np.array(bind))
    return Rig(tuple(meshes), sk, np.zeros(3), "test")


def _dense(mr: MeshRig, n_joints: int) -> np.ndarray:
    d = np.zeros((mr.weights.indices.shape[0], n_joints))
    np.add.at(d, (np.arange(len(d))[:, None], mr.weights.indices), mr.weights.weights)
    return d


@pytest.mark.parametrize("scale", [1.0, 0.001])
def test_round_trip_bones_and_weights(tmp_path: Path, scale: float) -> None:
    src = _model(tmp_path)
    before = src.read_bytes()
    stage, halves = mqo.load_with_halves(src, AdapterOptions())
    prims = sorted(p for p in halves if "skin" not in p)
    assert len(prims) == 3  # bangs L and R, tail
    rig = _rig(stage, prims, scale)
    out = tmp_path / "out"
    copy, bones_file = mqx.write_mqx(src, rig, out)
    assert src.read_bytes() == before  # input untouched
    assert copy.name == "model_rig.mqo" and bones_file.name == "model_rig.mqx"
    assert f'IncludeXml "{bones_file.name}"'.encode() in copy.read_bytes()

    bones, weights = mqx.read_mqx(bones_file)
    sk = rig.skeleton
    assert [b.name for b in bones] == list(sk.names)
    assert [b.parent - 1 for b in bones] == list(sk.parents)
    pos = np.array([b.pos for b in bones])
    np.testing.assert_allclose(pos, sk.bind[:, 3, :3] / scale, atol=1e-4)  # MQO units again

    doc = mqo.read_document(copy)
    dense = mqx.dense_weights(doc, bones, weights)
    by_obj = {mr.mesh.name: mr for mr in rig.meshes}
    for path, info in halves.items():
        if path not in by_obj:
            continue
        obj = doc.objects[info.index]
        half = [a for a, _, _ in mqo._halves(mqo.read_document(src).objects[info.index])]
        c = half.index(info.axes)
        n = info.n_points
        got = dense[obj.name][c * n : (c + 1) * n]
        np.testing.assert_allclose(got, _dense(by_obj[path], len(bones)), atol=1e-5)
    assert "skin" not in dense


def test_copy_freezes_the_mirror_same_geometry(tmp_path: Path) -> None:
    src = _model(tmp_path)
    stage, halves = mqo.load_with_halves(src, AdapterOptions())
    prims = sorted(halves)
    copy, _ = mqx.write_mqx(src, _rig(stage, prims), tmp_path)
    stage2, halves2 = mqo.load_with_halves(copy, AdapterOptions())
    doc = mqo.read_document(copy)
    frozen = next(o for o in doc.objects if o.name == BANGS)
    assert frozen.mirror == 0 and frozen.uid == 7
    assert len(frozen.vertex_uids) == 24 and len(set(frozen.vertex_uids)) == 24
    assert all(o.uid is not None for o in doc.objects)  # uids given where missing
    left = next(p for p in prims if p.endswith("_L"))
    right = next(p for p in prims if p.endswith("_R"))
    (merged,) = [p for p, h in halves2.items() if doc.objects[h.index].name == BANGS]
    m = UsdGeom.Mesh(stage2.GetPrimAtPath(merged))
    ml, mr = (UsdGeom.Mesh(stage.GetPrimAtPath(p)) for p in (left, right))
    pts = np.array(m.GetPointsAttr().Get())
    np.testing.assert_allclose(
        pts, np.vstack([ml.GetPointsAttr().Get(), mr.GetPointsAttr().Get()]), atol=1e-5
    )
    idx = list(m.GetFaceVertexIndicesAttr().Get())
    n = len(ml.GetPointsAttr().Get())
    expect = list(ml.GetFaceVertexIndicesAttr().Get())
    expect += [i + n for i in mr.GetFaceVertexIndicesAttr().Get()]
    assert idx == expect  # same faces, same winding as the two generated halves
    st = UsdGeom.PrimvarsAPI(m).GetPrimvar("st").ComputeFlattened()
    st_l = UsdGeom.PrimvarsAPI(ml).GetPrimvar("st").ComputeFlattened()
    st_r = UsdGeom.PrimvarsAPI(mr).GetPrimvar("st").ComputeFlattened()
    np.testing.assert_allclose(np.array(st), np.vstack([st_l, st_r]), atol=1e-5)


def test_mismatched_rig_is_refused(tmp_path: Path) -> None:
    src = _model(tmp_path)
    stage, halves = mqo.load_with_halves(src, AdapterOptions())
    rig = _rig(stage, sorted(halves))
    moved = rig.meshes[0]
    bad = replace(moved.mesh, points=moved.mesh.points + 5.0)

    rig2 = replace(rig, meshes=(replace(moved, mesh=bad), *rig.meshes[1:]))
    with pytest.raises(OutputError, match="do not match"):
        mqx.write_mqx(src, rig2, tmp_path / "o")
    unknown = replace(rig, meshes=(replace(moved, mesh=replace(moved.mesh, name="/x/nothing")),))
    with pytest.raises(OutputError, match="matches no object"):
        mqx.write_mqx(src, unknown, tmp_path / "o")


def test_read_mqx_malformed(tmp_path: Path) -> None:
    p = tmp_path / "x.mqx"
    p.write_text("<MetasequoiaDocument><Plugin.56A31D20.71F282AB><BoneSet2>")
    with pytest.raises(InputError, match="line 1"):
        mqx.read_mqx(p)
    p.write_text(
        '<MetasequoiaDocument><Plugin.56A31D20.71F282AB name="Bone"><BoneSet2>'
        '<Bone id="1" name="a" pos="1,2"/></BoneSet2></Plugin.56A31D20.71F282AB>'
        "</MetasequoiaDocument>"
    )
    with pytest.raises(InputError, match="pos"):
        mqx.read_mqx(p)


# ---------------------------------------------------------- file names written into the MQO


def test_include_line_is_in_the_documents_encoding(tmp_path: Path) -> None:
    """The bone set's file name goes into the MQO as CP932 when the document is CP932: a UTF-8
    name there is one Metasequoia cannot find."""
    src = _model(tmp_path).rename(tmp_path / "髪モデル.mqo")
    stage, halves = mqo.load_with_halves(src, AdapterOptions())
    rig = _rig(stage, sorted(p for p in halves if "skin" not in p))
    copy, bones = mqx.write_mqx(src, rig, tmp_path / "out")
    assert bones.name == "髪モデル_rig.mqx"
    assert b'IncludeXml "' + bones.name.encode("cp932") + b'"' in copy.read_bytes()


def test_a_name_the_document_cannot_spell_writes_nothing(tmp_path: Path, capsys) -> None:
    from hairrig_usd.cli import main

    src = _model(tmp_path).rename(tmp_path / "hair💇.mqo")
    stage, halves = mqo.load_with_halves(src, AdapterOptions())
    rig = _rig(stage, sorted(p for p in halves if "skin" not in p))
    with pytest.raises(OutputError, match="cannot be written into a cp932 MQO"):
        mqx.write_mqx(src, rig, tmp_path / "out")
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())
    # through the CLI: the MQX files are made before anything is written, so the layer is not
    # (the head given: this model's four strips lie far apart for their size, as hairstyles
    # side by side would, and would be refused before any MQX is made)
    assert main([str(src), "--mqx", "-q", "--head-near", "0,0,0"]) == 5
    assert "cp932" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir() if p.is_file()) == ["hair💇.mqo"]
