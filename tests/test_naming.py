"""Names from real assets: joint names are valid USD paths, readable, unique and stable.

MMD/PMX converters write numbered material groups (``1_mat1``), Japanese tools Japanese object
names, DCCs names with spaces and dots. Every such name must give joints whose tokens parse as
relative ``Sdf.Path`` s (USD reads ``hair_root/1_mat1_0`` as an empty path and Blender then imports
an armature with no bones), keep what a rigger can read, and never collide.
"""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Sdf, Usd, UsdGeom, UsdSkel

import hairrig_usd
from hairrig_usd import pipeline
from hairrig_usd.cli import main
from hairrig_usd.testing.pose import open_rig, pose
from hairrig_usd.testing.synth import make_hair
from hairrig_usd.testing.usdstage import _mesh
from hairrig_usd.usd.validate import validate


def _dcc_errors(tokens: list[str]) -> list[str]:
    """What a DCC trips on, checked here with Sdf alone (not with the code under test): a token
    that does not parse, a parent that is not an earlier joint, a repeated leaf."""
    out, seen, leaves = [], set(), set()
    for t in tokens:
        ok, why = Sdf.Path.IsValidPathString(t)
        if not ok or not all(Sdf.Path.IsValidIdentifier(e) for e in t.split("/")):
            out.append(f"{t}: {why}")
        parent = t.rsplit("/", 1)[0] if "/" in t else None
        if parent is not None and parent not in seen:
            out.append(f"{t}: parent not earlier")
        leaf = t.rsplit("/", 1)[-1]
        if leaf in leaves:
            out.append(f"{t}: leaf repeated")
        seen.add(t)
        leaves.add(leaf)
    return out


# (original name, joint label): the table of the closing note.
NAMES = [
    ("1_mat1", "_1_mat1"),  # MMD/PMX numbered material group
    ("_1_mat1", "_1_mat1"),  # ... as the OBJ adapter names its prim
    ("_0", "_0"),
    ("_3D_hair", "_3D_hair"),
    ("3D hair", "_3D_hair"),
    ("前髪", "前髪"),
    ("後ろ髪 (左)", "後ろ髪_左"),
    ("髪・前", "髪_前"),  # katakana middle dot: pinned invalid on every Python
    ("髪（左）", "髪_左"),  # full-width brackets
    ("１番髪", "_１番髪"),  # full-width digit first
    ("Hair Front.001", "Hair_Front_001"),
    ("hair.L", "hair_L"),
    ("hair-back", "hair_back"),
    ("mixamorig:Hair", "mixamorig_Hair"),
    ("Hair/Bangs", "Hair_Bangs"),
    ("café", "café"),
    ("cafe\u0301", "café"),  # NFD spelling: the same name as NFC
    ("", "hair"),
    ("   ", "hair"),
    ("..", "hair"),
    ("💇\u200d♀️", "hair"),  # emoji with a zero-width joiner
    ("💇 bangs", "bangs"),
    ("hair__L_", "hair_L"),
]


@pytest.mark.parametrize(("name", "label"), NAMES)
def test_joint_label_table(name, label):
    from hairrig_usd import naming

    got = naming.joint_label(name)
    assert got == label
    assert Sdf.Path.IsValidIdentifier(got)
    assert Sdf.Path.IsValidPathString(f"hair_root/{got}_12_3")[0]
    assert naming.joint_label(got) == got  # a label is its own label: stable


@pytest.mark.parametrize("name", ["a" * 200, "前髪" * 40, "x" * 39 + "前", "1" * 100])
def test_long_names_are_cut_with_a_hash_and_stay_distinct(name):
    from hairrig_usd import naming

    got = naming.joint_label(name)
    assert len(got.encode("utf-8")) <= naming.JOINT_LABEL_BYTES
    assert Sdf.Path.IsValidIdentifier(got)
    # Blender keeps 63 bytes of a bone name: the longest leaf the rig makes still fits.
    assert len(f"{got}9_9999_999".encode()) <= 63
    assert naming.joint_label(name) == got
    assert naming.joint_label(name + "x") != got


def test_every_code_point_gives_a_usd_identifier():
    """The Python rule is a subset of USD's over every code point, so no name can slip: each
    character kept first is a valid first character for USD, and every run of characters
    (chunks of 4096 code points) gives a valid identifier."""
    from hairrig_usd import naming

    chars = [chr(cp) for cp in range(0x110000) if not 0xD800 <= cp <= 0xDFFF]
    starts = [c for c in chars if naming.is_identifier(c)]
    assert len(starts) > 100_000
    assert all(Sdf.Path.IsValidIdentifier(c) for c in starts)
    for k in range(0, len(chars), 4096):
        got = naming.identifier("x" + "".join(chars[k : k + 4096]), fallback="hair")
        assert Sdf.Path.IsValidIdentifier(got), hex(k)


def test_ascii_prim_names_keep_the_adapters_spelling():
    from hairrig_usd import naming

    assert naming.identifier("前髪_L", ascii_only=True) == "u524d_9aea_L"
    assert naming.identifier("1_mat1", ascii_only=True) == "_1_mat1"
    assert naming.identifier("Hair.001", ascii_only=True) == "Hair_001"
    assert naming.identifier("", fallback="obj", ascii_only=True) == "obj"


# ---------------------------------------------------------------------------------------------
# through the rigger


def _strands(hair, first: int, stop: int):
    """Points, face counts and (renumbered) indices of strands ``first..stop-1`` of ``hair``."""
    a, b = hair.strands[first], hair.strands[stop - 1]
    offsets = np.concatenate([[0], np.cumsum(hair.face_counts)])
    counts = hair.face_counts[a.faces[0] : b.faces[1]]
    idx = hair.face_indices[offsets[a.faces[0]] : offsets[b.faces[1]]] - a.vertices[0]
    return hair.points[a.vertices[0] : b.vertices[1]], counts, idx


def _awkward_stage(path, names: list[tuple[str, str | None]]):
    """One hair mesh (two ribbons each) per (prim name, displayName) under /Char/Geo."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.Xform.Define(stage, "/Char")
    UsdGeom.Xform.Define(stage, "/Char/Geo")
    stage.SetDefaultPrim(stage.GetPrimAtPath("/Char"))
    hair = make_hair(("ribbon",), n_strands=2 * len(names), seed=5)
    for k, (prim, display) in enumerate(names):
        pts, counts, idx = _strands(hair, 2 * k, 2 * k + 2)
        mesh = _mesh(stage, f"/Char/Geo/{prim}", pts, counts, idx)
        if display is not None:
            mesh.GetPrim().SetDisplayName(display)
    stage.GetRootLayer().Save()
    return path, hair


AWKWARD = [
    ("_1_mat1", None),
    ("_0", None),
    ("_3D_hair", None),
    ("前髪", None),
    ("u5f8c_9aea", "後ろ髪 (左)"),
    ("strand", "Hair Front.001"),
    ("strand2", "1_mat1"),
    ("strand3", "💇"),
    ("strand4", ""),
]


@pytest.fixture
def awkward(tmp_path):
    return _awkward_stage(tmp_path / "awkward.usda", AWKWARD)


def test_awkward_names_give_joints_a_dcc_can_read(awkward):
    path, _ = awkward
    result = hairrig_usd.rig(path, all_meshes=True)
    joints = list(result.rig.skeleton.joints)
    assert _dcc_errors(joints) == []
    stage = Usd.Stage.Open(str(result.output))
    skel = UsdSkel.Skeleton(stage.GetPrimAtPath("/Char/Geo/HairSkeleton"))
    written = [str(t) for t in skel.GetJointsAttr().Get()]
    assert written == joints
    assert all(Sdf.Path.IsValidPathString(t)[0] for t in written)
    ok, why = UsdSkel.Topology([Sdf.Path(t) for t in written]).Validate()
    assert ok, why
    assert validate(stage) == []
    leaves = [t.rsplit("/", 1)[-1] for t in written]
    assert len(set(leaves)) == len(leaves)
    labels = {c.label.rsplit("_", 1)[0] for c in result.rig.chains}
    # readable: the prim or display name survives (Japanese kept), digits first get a "_"
    assert {"_1_mat1", "_0", "_3D_hair", "前髪", "後ろ髪_左", "Hair_Front_001"} <= labels
    # a repeated name is deduped; an emoji name falls back to "hair", an empty display name to
    # the prim name
    assert {"_1_mat12", "hair", "strand4"} <= labels


def test_awkward_names_pose_through_usdskel(awkward):
    path, _ = awkward
    result = hairrig_usd.rig(path, all_meshes=True)
    view = open_rig(result.output)
    first = result.rig.chains[0]
    j = result.rig.skeleton.joints.index(
        next(t for t in result.rig.skeleton.joints if t.endswith(f"/{first.label}_0"))
    )
    posed = pose(view, {j: ((0.0, 0.0, 1.0), 40.0)})
    moved = [p for p, pts in posed.items() if np.abs(pts - view.rest_world[p]).max() > 1e-4]
    assert moved == [result.prims[0]]


def test_joint_names_are_stable_across_runs_and_reordering(tmp_path):
    a, _ = _awkward_stage(tmp_path / "a.usda", AWKWARD[:5])
    b, _ = _awkward_stage(tmp_path / "b.usda", AWKWARD[:5][::-1])
    ra = hairrig_usd.rig(a, all_meshes=True, dry_run=True)
    ra2 = hairrig_usd.rig(a, all_meshes=True, dry_run=True)
    rb = hairrig_usd.rig(b, all_meshes=True, dry_run=True)
    assert ra.rig.skeleton.joints == ra2.rig.skeleton.joints

    def by_prim(r):
        return {p: sorted(c.label for c in m.chains.chains) for p, m in zip(r.prims, r.rig.meshes)}

    assert by_prim(ra) == by_prim(rb)


def _write_obj(path, groups: list[tuple[str, int]], seed: int = 3):
    """An OBJ with one group per (name, strands), ribbons, 1-based faces."""
    hair = make_hair(("ribbon",), n_strands=sum(n for _, n in groups), seed=seed)
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in hair.points]
    first = 0
    for name, n in groups:
        lines.append(f"g {name}")
        _, counts, idx = _strands(hair, first, first + n)
        idx = idx + hair.strands[first].vertices[0]
        at = np.concatenate([[0], np.cumsum(counts)])
        lines += ["f " + " ".join(str(int(i) + 1) for i in idx[a:b]) for a, b in zip(at, at[1:])]
        first += n
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path, hair


def test_mmd_numbered_groups_through_the_cli(tmp_path, capsys):
    src, _ = _write_obj(tmp_path / "mmd.obj", [("1_mat1", 2), ("2_mat2", 1), ("前髪", 1)])
    assert main([str(src), "--all", "--validate"]) == 0, capsys.readouterr().err
    out = tmp_path / "mmd.hairrig.usda"
    stage = Usd.Stage.Open(str(out))
    (skel,) = [p for p in stage.Traverse() if p.IsA(UsdSkel.Skeleton)]
    tokens = [str(t) for t in UsdSkel.Skeleton(skel).GetJointsAttr().Get()]
    assert _dcc_errors(tokens) == []
    leaves = {t.rsplit("/", 1)[-1].rsplit("_", 2)[0] for t in tokens[1:]}
    assert leaves == {"_1_mat1", "_2_mat2", "前髪"}  # the OBJ group names, readable
    assert "Ill-formed" not in capsys.readouterr().err


def test_writer_refuses_joints_that_would_not_parse(tmp_path, monkeypatch):
    """The last guard: whatever makes the labels, an ill-formed token is never written."""
    from hairrig_usd.errors import ValidationError

    path, _ = _awkward_stage(tmp_path / "h.usda", [("hair", None)])
    monkeypatch.setattr(pipeline, "joint_label", lambda name: "1bad")
    with pytest.raises(ValidationError, match="1bad"):
        hairrig_usd.rig(path, all_meshes=True)
    assert not (tmp_path / "h.hairrig.usda").exists()
    assert main([str(path), "--all"]) == 6
    assert not (tmp_path / "h.hairrig.usda").exists()
