"""The real consumer: Blender 5 imports the rig layer, and posing a bone moves its strand.

Blender runs in a subprocess (``bpy`` bundles its own USD; it is kept out of this process,
which has usd-core loaded). Skipped only where ``bpy`` is not installed.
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
from hairrig_usd.testing.synth import make_hair
from hairrig_usd.testing.usdstage import write_stage

pytestmark = pytest.mark.blender

if importlib.util.find_spec("bpy") is None:
    pytest.skip("bpy (Blender as a module, CPython 3.11 only) is not installed",
                allow_module_level=True)  # fmt: skip

SCRIPT = Path(__file__).with_name("blender") / "import_rig.py"


def _blender(layer: Path, bone: str, tmp_path: Path) -> dict:
    out = tmp_path / "blender.json"
    r = subprocess.run([sys.executable, str(SCRIPT), str(layer), bone, str(out)],
                       capture_output=True, text=True, timeout=300, check=False)  # fmt: skip
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(out.read_text())


@pytest.fixture(scope="module")
def blender_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("blender")
    hair = make_hair(("ribbon", "card", "tube"), n_strands=6, seed=11, triangulate=True,
                     split_seams=True)  # fmt: skip
    src = write_stage(tmp / "char.usda", hair)
    result = hairrig_usd.rig(src)
    chain = result.rig.chains[0]
    bone = f"{chain.label}_0"
    return hair, result, bone, _blender(result.output, bone, tmp)


def test_one_bone_per_joint(blender_run):
    _, result, _, report = blender_run
    assert len(report["armatures"]) == 1
    assert sorted(report["bones"]) == sorted(result.rig.skeleton.names)


def test_every_hair_vertex_in_a_group_with_an_armature_modifier(blender_run):
    hair, _, _, report = blender_run
    (mesh,) = [m for m in report["meshes"].values() if m["vertices"] == len(hair.points)]
    assert mesh["weighted"] == mesh["vertices"]
    assert mesh["armature_modifiers"]


def test_posed_bone_deforms_its_strand_only(blender_run):
    hair, result, _, report = blender_run
    (mesh,) = [m for m in report["meshes"].values() if m["vertices"] == len(hair.points)]
    rest, posed = np.asarray(mesh["rest"]), np.asarray(mesh["posed"])
    moved = np.linalg.norm(posed - rest, axis=1)
    # The strand the posed chain runs through: the one nearest its first joint.
    first = result.rig.chains[0].joints[0]
    strand = int(np.argmin([np.linalg.norm(s.centerline - first, axis=1).min()
                            if len(s.centerline) else np.inf for s in hair.strands]))  # fmt: skip
    owner = hair.vertex_strand()
    mine = owner == strand
    length = hair.strands[strand].length
    assert moved[mine].max() > 0.2 * length
    assert moved[~mine].max() < 1e-4 * length
