"""OBJ adapter: faces kept as they are, groups as prims, indices in every form."""

from __future__ import annotations

from pathlib import Path

import hairrig_adapters as ha
import numpy as np
import pytest
from pxr import Usd, UsdGeom, UsdShade

from hairrig_usd.errors import InputError
from hairrig_usd.testing.data import need

QUADS = """\
# two groups: a quad strip and a pentagon, mixed corner forms
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 2 0
v 1 2 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
g strip
usemtl hair_mat
f 1/1 2/2 3/3 4/4
f -3/4/1 -4/3/1 6/2/1 5/1/1
g cap
usemtl skin
v 2 0 0
v 3 0 0
v 3 1 0
v 2.5 1.5 \\
 0
v 2 1 0
f -5//1 -4//1 -3//1 -2//1 -1//1
"""


def _write(tmp_path: Path, text: str, name: str = "hair.obj") -> Path:
    p = tmp_path / name
    p.write_bytes(text.encode())
    return p


def _meshes(stage: Usd.Stage) -> dict[str, UsdGeom.Mesh]:
    return {p.GetName(): UsdGeom.Mesh(p) for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)}


def test_quads_ngons_groups_negative_indices(tmp_path: Path) -> None:
    stage = ha.load(_write(tmp_path, QUADS))
    root = stage.GetDefaultPrim()
    assert root.GetPath() == "/hair"
    meshes = _meshes(stage)
    assert set(meshes) == {"strip", "cap"}
    strip, cap = meshes["strip"], meshes["cap"]
    assert list(strip.GetFaceVertexCountsAttr().Get()) == [4, 4]
    # -3/-4 on line 13 are vertices 3 and 2 of the six defined so far
    assert list(strip.GetFaceVertexIndicesAttr().Get()) == [0, 1, 2, 3, 3, 2, 5, 4]
    assert list(cap.GetFaceVertexCountsAttr().Get()) == [5]
    pts = np.array(cap.GetPointsAttr().Get())
    np.testing.assert_allclose(pts[3], [2.5, 1.5, 0.0])  # the continued line
    np.testing.assert_allclose(pts[cap.GetFaceVertexIndicesAttr().Get()[0]], [2, 0, 0])
    assert strip.GetOrientationAttr().Get() == UsdGeom.Tokens.rightHanded
    st = UsdGeom.PrimvarsAPI(strip).GetPrimvar("st")
    assert st.GetInterpolation() == UsdGeom.Tokens.faceVarying
    flat = np.array(st.ComputeFlattened())
    np.testing.assert_allclose(flat[4], [0, 1])  # -3/4: vt 4
    assert not UsdGeom.PrimvarsAPI(cap).GetPrimvar("st").IsDefined()  # v//vn: no uv
    src = strip.GetPrim().GetCustomDataByKey(ha.SOURCE_KEY)
    assert src["object"] == "strip" and src["kind"] == "obj-group"
    assert list(src["materials"]) == ["hair_mat"]
    mat, _ = UsdShade.MaterialBindingAPI(cap.GetPrim()).ComputeBoundMaterial()
    assert mat.GetPrim().GetDisplayName() == "skin"
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y


def test_merge_groups_and_units(tmp_path: Path) -> None:
    opts = ha.AdapterOptions(merge_groups=True, up_axis="Z", meters_per_unit=0.01)
    stage = ha.load(_write(tmp_path, QUADS), opts)
    meshes = _meshes(stage)
    assert len(meshes) == 1
    (mesh,) = meshes.values()
    assert list(mesh.GetFaceVertexCountsAttr().Get()) == [4, 4, 5]
    assert len(mesh.GetPointsAttr().Get()) == 11
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(0.01)
    # two materials on one mesh: bound per face through subsets
    per_face = UsdGeom.PrimvarsAPI(mesh).GetPrimvar("hairrig:material").ComputeFlattened()
    assert list(per_face) == ["hair_mat", "hair_mat", "skin"]
    subsets = UsdShade.MaterialBindingAPI(mesh.GetPrim()).GetMaterialBindSubsets()
    faces = {s.GetPrim().GetName(): list(s.GetIndicesAttr().Get()) for s in subsets}
    assert faces == {"hair_mat": [0, 1], "skin": [2]}


def test_object_names_stay_exact(tmp_path: Path) -> None:
    text = "o 前髪 left\nv 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n"
    stage = ha.load(_write(tmp_path, text, "かみ.obj"))
    (mesh,) = _meshes(stage).values()
    prim = mesh.GetPrim()
    assert prim.GetName().isascii() and prim.GetName() != "_"
    assert prim.GetDisplayName() == "前髪 left"
    assert prim.GetCustomDataByKey(ha.SOURCE_KEY)["object"] == "前髪 left"
    assert stage.GetDefaultPrim().GetName().isascii()


@pytest.mark.parametrize(
    ("text", "line", "what"),
    [
        ("v 0 0 0\nv 1 0\n", 2, "v x y z"),
        ("v 0 0 0\nv 1 0 x\n", 2, "numbers"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", 4, "out of range"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n", 4, "out of range"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", 4, "out of range"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 a\n", 4, "integer"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3/1/1/1\n", 4, "v/vt/vn"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/2 2 3\n", 4, "texture index"),
    ],
)
def test_malformed_names_line(tmp_path: Path, text: str, line: int, what: str) -> None:
    p = _write(tmp_path, text)
    with pytest.raises(InputError) as e:
        ha.load(p)
    assert e.value.file == str(p)
    assert f"line {line}" in str(e.value) and what in str(e.value)


@pytest.mark.real
@pytest.mark.parametrize(("stem", "groups"), [("godette", 1), ("seedsan", 2)])
def test_real_objs_load(stem: str, groups: int, real_data: Path) -> None:
    path = need(real_data / f"{stem}.hair.obj")
    text = path.read_text()
    stage = ha.load(path)
    meshes = _meshes(stage)
    assert len(meshes) == groups
    n_faces = sum(len(m.GetFaceVertexCountsAttr().Get()) for m in meshes.values())
    assert n_faces == sum(1 for ln in text.splitlines() if ln.startswith("f "))
    n_v = sum(len(m.GetPointsAttr().Get()) for m in meshes.values())
    assert n_v == sum(1 for ln in text.splitlines() if ln.startswith("v "))
