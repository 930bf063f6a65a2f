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


# ------------------------------------------------------------------- awkward names, as exported


def _obj_with_groups(path: Path, groups: list[tuple[str, int]]):
    """An OBJ of ribbons, one group per (name, strands): what MMD/PMX converters and Japanese
    tools export (numbered material groups, Japanese and spaced object names)."""
    hair = make_hair(("ribbon",), n_strands=sum(n for _, n in groups), seed=21)
    offsets = np.concatenate([[0], np.cumsum(hair.face_counts)])
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in hair.points]
    owner = hair.face_strand()
    first = 0
    for name, n in groups:
        lines.append(f"g {name}")
        for f in np.flatnonzero((owner >= first) & (owner < first + n)):
            corners = hair.face_indices[offsets[f] : offsets[f + 1]]
            lines.append("f " + " ".join(str(int(i) + 1) for i in corners))
        first += n
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return hair


AWKWARD = [("1_mat1", 2), ("前髪", 1), ("back hair.001", 3)]


@pytest.fixture(scope="module")
def awkward_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("blender_names")
    _obj_with_groups(tmp / "mmd.obj", AWKWARD)
    result = hairrig_usd.rig(tmp / "mmd.obj", all_meshes=True)
    by_prim = dict(zip(result.prims, result.rig.meshes))
    posed = {}  # prim -> the first bone of its first chain, posed in Blender
    for prim in (result.prims[0], result.prims[1]):  # "1_mat1" and "前髪"
        posed[prim] = f"{by_prim[prim].chains.chains[0].label}_0"
    return result, posed, _blender(result.output, ",".join(posed.values()), tmp)


def test_awkward_names_every_joint_is_a_bone(awkward_run):
    result, posed, report = awkward_run
    assert len(report["armatures"]) == 1
    names = result.rig.skeleton.names
    assert len(report["bones"]) == len(names) and sorted(report["bones"]) == sorted(names)
    assert {n.rsplit("_", 2)[0] for n in names[1:]} == {"_1_mat1", "前髪", "back_hair_001"}
    assert sorted(report["posed_bones"]) == sorted(posed.values())


def test_awkward_names_posed_bones_move_their_strands_only(awkward_run):
    result, posed, report = awkward_run
    by_count = {m["vertices"]: m for m in report["meshes"].values()}
    moved = {}
    for prim, mr in zip(result.prims, result.rig.meshes):
        mesh = by_count[mr.mesh.n_points]  # the groups have 2, 1 and 3 ribbons: distinct sizes
        assert mesh["weighted"] == mesh["vertices"] and mesh["armature_modifiers"]
        rest, now = np.asarray(mesh["rest"]), np.asarray(mesh["posed"])
        moved[prim] = float(np.linalg.norm(now - rest, axis=1).max())
    for prim in result.prims:
        if prim in posed:
            assert moved[prim] > 0.02, (prim, moved)
        else:
            assert moved[prim] < 1e-5, (prim, moved)
