"""Real consumers of the preview and of VRM out: Blender 5 imports the preview layer and plays
it; the VRM Add-on for Blender (``bpy-vrm-format``) reads the written VRM's spring bones.

Blender runs in a subprocess (``bpy`` bundles its own USD). Skipped where ``bpy`` (or, for the
VRM tests, the add-on) is not installed.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import hairrig_usd
from hairrig_usd.cli import main
from hairrig_usd.testing.synth import make_hair
from hairrig_usd.testing.usdstage import write_stage
from hairrig_usd.testing.vrmgen import write_vrm

pytestmark = pytest.mark.blender

if importlib.util.find_spec("bpy") is None:
    pytest.skip("bpy (Blender as a module, CPython 3.11 only) is not installed",
                allow_module_level=True)  # fmt: skip

HERE = Path(__file__).with_name("blender")
HAS_VRM_ADDON = importlib.util.find_spec("io_scene_vrm") is not None


def _run(script: str, target: Path, tmp_path: Path) -> dict:
    out = tmp_path / f"{Path(script).stem}.json"
    r = subprocess.run([sys.executable, str(HERE / script), str(target), str(out)],
                       capture_output=True, text=True, timeout=300, check=False)  # fmt: skip
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(out.read_text())


def test_blender_plays_the_preview(tmp_path):
    hair = make_hair(("ribbon", "card", "tube"), n_strands=6, seed=11)
    src = write_stage(tmp_path / "char.usda", hair)
    assert main([str(src), "--preview", "turn", "--frames", "24", "-q"]) == 0
    layer = tmp_path / "char.hairrig.preview.usda"
    report = _run("import_preview.py", layer, tmp_path)
    assert len(report["armatures"]) == 1 and report["action"]
    f1, f24 = report["frames"]["1"], report["frames"]["24"]
    result = hairrig_usd.rig(src, dry_run=True)
    chain_bones = [n for n in result.rig.skeleton.names[1:]]
    assert set(chain_bones) <= set(f1)
    tails1 = np.array([f1[b][1] for b in chain_bones])
    tails24 = np.array([f24[b][1] for b in chain_bones])
    moved = np.linalg.norm(tails24 - tails1, axis=1)
    assert moved.max() > 0.05  # metres: the bones move between frames 1 and 24
    # at frame 1 Blender's bones sit where the rig's joints are (the preview starts at rest;
    # Blender turns +Y up into +Z up: (x, y, z) -> (x, -z, y))
    names = result.rig.skeleton.names
    bind = {n: result.rig.skeleton.bind[i][3, :3] for i, n in enumerate(names)}
    heads1 = np.array([f1[b][0] for b in chain_bones])
    joints = np.array([bind[b] for b in chain_bones])
    assert np.abs(heads1 - joints[:, [0, 2, 1]] * [1, -1, 1]).max() < 1e-4


@pytest.mark.skipif(not HAS_VRM_ADDON, reason="the VRM Add-on (bpy-vrm-format) is not installed")
@pytest.mark.parametrize("version", ["0.x", "1.0"])
def test_vrm_addon_reads_the_spring_bones(tmp_path, version):
    src = write_vrm(tmp_path / "model.vrm", version)
    out = tmp_path / "out.vrm"
    assert main([str(src), "--vrm", str(out), "-q"]) == 0
    result = hairrig_usd.rig(src, dry_run=True)
    names = result.rig.skeleton.names
    report = _run("import_vrm.py", out, tmp_path)
    assert report["result"] == ["FINISHED"]
    assert set(names[1:]) <= set(report["bones"])
    firsts = [names[k] for k in range(1, len(names)) if result.rig.skeleton.parents[k] == 0]
    assert all(report["parents"][b] == "head" for b in firsts)
    # the hair mesh is weighted to the hair bones
    (groups,) = [g for m, g in report["vertex_groups"].items() if "Hair" in m]
    assert set(firsts) <= set(groups)
    if version == "1.0":
        assert report["spec"] == "1.0"
        chains = [[n for n in names[1:] if n.startswith(f"{c.label}_")] for c in result.rig.chains]
        assert report["vrm1_springs"] == chains
        assert report["vrm1_colliders"] >= 1
    else:
        assert report["spec"] == "0.0"
        assert report["vrm0_groups"] == [[b] for b in firsts]
        assert report["vrm0_colliders"] >= 1
