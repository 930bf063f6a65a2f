"""A tiny rig layer pinned byte for byte (regenerate with HAIRRIG_UPDATE_GOLDEN=1 after an
intended change, and read the diff)."""

from __future__ import annotations

import os
from pathlib import Path

from pxr import Usd, UsdGeom, Vt

import hairrig_usd

GOLDEN = Path(__file__).with_name("golden") / "tiny.hairrig.usda"


def _tiny_asset(path: Path) -> Path:
    """Two straight ribbons of three quads hanging from a head at the origin."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    root = UsdGeom.Xform.Define(stage, "/Char")
    stage.SetDefaultPrim(root.GetPrim())
    for k, x in enumerate((-2.0, 2.0)):
        pts = [(x + dx, 10.0 - 3.0 * i, 1.0) for i in range(4) for dx in (-0.5, 0.5)]
        faces = [v for i in range(3) for v in (2 * i, 2 * i + 1, 2 * i + 3, 2 * i + 2)]
        mesh = UsdGeom.Mesh.Define(stage, f"/Char/hair_{k}")
        mesh.CreatePointsAttr(Vt.Vec3fArray(pts))
        mesh.CreateFaceVertexCountsAttr([4, 4, 4])
        mesh.CreateFaceVertexIndicesAttr(faces)
    stage.GetRootLayer().Save()
    return path


def test_tiny_rig_layer_matches_golden(tmp_path):
    src = _tiny_asset(tmp_path / "tiny.usda")
    params = hairrig_usd.RigParams(chains=hairrig_usd.ChainParams(head_center=(0.0, 12.0, 0.0)))
    out = hairrig_usd.rig(src, params=params).output
    text = out.read_text()
    if os.environ.get("HAIRRIG_UPDATE_GOLDEN"):
        GOLDEN.write_text(text)
    assert text == GOLDEN.read_text()
