"""``--validate`` checks what a DCC needs of every skeleton, and a failed check writes nothing.

The layers below are written by hand, the way a broken exporter (or an older rigger) leaves
them: joint tokens that do not parse as paths, parents after children, leaf names twice, bind
arrays of the wrong length. ``usdrig --validate`` over such an asset must exit 6 without writing
the rig, in memory with ``--dry-run`` too.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd

from hairrig_usd.cli import main

# A hand-made ribbon: 2 x 6 points, 5 quads, hanging from y = 1.6 to 1.1 beside a head at y = 1.5.
_POINTS = ", ".join(f"({x}, {1.6 - 0.1 * r:.1f}, 0.09)" for r in range(6) for x in (-0.01, 0.01))
_FACES = ", ".join(f"{2 * r}, {2 * r + 1}, {2 * r + 3}, {2 * r + 2}" for r in range(5))
_EYE = "( (1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1) )"

ASSET = """#usda 1.0
(
    defaultPrim = "Char"
    metersPerUnit = 1
    upAxis = "Y"
)

def SkelRoot "Char"
{{
    def Skeleton "Body"
    {{
        uniform token[] joints = [{joints}]
        uniform matrix4d[] bindTransforms = [{bind}]
        uniform matrix4d[] restTransforms = [{rest}]
    }}

    def Xform "Geo"
    {{
        def Mesh "hair"
        {{
            int[] faceVertexCounts = [4, 4, 4, 4, 4]
            int[] faceVertexIndices = [{faces}]
            point3f[] points = [{points}]
            uniform token subdivisionScheme = "none"
        }}
    }}
}}
"""


def _asset(path: Path, joints: list[str], n_bind: int | None = None) -> Path:
    def eyes(n: int) -> str:
        return ", ".join([_EYE] * n)

    n = len(joints) if n_bind is None else n_bind
    text = ASSET.format(
        joints=", ".join(f'"{j}"' for j in joints), bind=eyes(n), rest=eyes(len(joints)),
        faces=_FACES, points=_POINTS,
    )  # fmt: skip
    path.write_text(text, encoding="utf-8")
    return path


GOOD = ["hips", "hips/spine", "hips/spine/head"]
BAD = {
    "ill-formed token": (["hair_root", "hair_root/1_mat1_0", "hair_root/1_mat1_0/1_mat1_1"], None),
    "parent after child": (["hips/spine", "hips"], None),
    "parent missing": (["hips", "chest/spine"], None),
    "leaf twice": (["hips", "hips/l", "hips/l/x", "hips/r", "hips/r/x"], None),
    "bindTransforms short": (GOOD, 2),
}
RIG = ["--all", "--head-center", "0,1.5,0"]


def _err(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


def test_the_hand_written_asset_rigs_and_validates(tmp_path, capsys):
    src = _asset(tmp_path / "char.usda", GOOD)
    assert main([str(src), *RIG, "--validate"]) == 0, _err(capsys)
    assert "(validated)" in capsys.readouterr().out
    assert (tmp_path / "char.hairrig.usda").exists()


@pytest.mark.parametrize("case", sorted(BAD))
@pytest.mark.parametrize("mode", [[], ["--dry-run"], ["--no-sublayer"]])
def test_a_bad_skeleton_fails_validate_and_nothing_is_written(tmp_path, capsys, case, mode):
    joints, n_bind = BAD[case]
    src = _asset(tmp_path / "char.usda", joints, n_bind)
    report = tmp_path / "report.json"
    assert main([str(src), *RIG, "--validate", "--report", str(report), *mode]) == 6
    err = _err(capsys)
    assert "/Char/Body" in err and "nothing written" in err
    assert not (tmp_path / "char.hairrig.usda").exists()
    data = json.loads(report.read_text())
    assert data["validation_errors"] and data["output"] == ""


def test_dry_run_validate_checks_the_layer_in_memory(tmp_path, capsys):
    src = _asset(tmp_path / "char.usda", GOOD)
    assert main([str(src), *RIG, "--validate", "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "dry run" in out and "(validated)" in out
    assert not (tmp_path / "char.hairrig.usda").exists()


def test_a_failed_validation_keeps_the_previous_output(tmp_path):
    src = _asset(tmp_path / "char.usda", GOOD)
    assert main([str(src), *RIG, "-q"]) == 0
    out = tmp_path / "char.hairrig.usda"
    before = out.read_bytes()
    _asset(src, *BAD["ill-formed token"])
    assert main([str(src), *RIG, "--validate", "-q"]) == 6
    assert out.read_bytes() == before


def test_validate_finds_what_the_old_writer_left(tmp_path):
    """A rig layer as the rigger wrote it for a prim named ``_1_mat1`` before names were
    checked: the validator reports every ill-formed token, by skeleton."""
    from hairrig_usd.usd.validate import validate

    _asset(tmp_path / "char.usda", GOOD)
    (tmp_path / "old.hairrig.usda").write_text(
        "#usda 1.0\n(\n    subLayers = [@./char.usda@]\n)\n\n"
        'over "Char"\n{\n    def Skeleton "HairSkeleton"\n    {\n'
        '        uniform token[] joints = ["hair_root", "hair_root/1_mat1_136_0"]\n'
        f"        uniform matrix4d[] bindTransforms = [{_EYE}, {_EYE}]\n"
        f"        uniform matrix4d[] restTransforms = [{_EYE}, {_EYE}]\n    }}\n}}\n",
        encoding="utf-8",
    )
    errors = validate(Usd.Stage.Open(str(tmp_path / "old.hairrig.usda")))
    assert any("/Char/HairSkeleton" in e and "1_mat1_136_0" in e for e in errors), errors


@pytest.mark.parametrize(
    ("joints", "problem"),
    [
        (["a", "a/1b"], "not a valid relative prim path"),
        (["/a"], "relative prim path"),
        (["a", "a.b"], "relative prim path"),
        (["a", "a/.."], "not a valid relative prim path"),
        ([""], "not a valid relative prim path"),
        (["a/b", "a"], "not an earlier joint"),
        (["a", "a"], "repeats joint 0"),
        (["a", "a/x", "b", "b/x"], "leaf name 'x'"),
        (["a", "a/前髪_0", "a/前髪_0/前髪_1"], None),
    ],
)
def test_joint_errors(joints, problem):
    from hairrig_usd.usd.validate import joint_errors

    errors = joint_errors(joints)
    if problem is None:
        assert errors == []
    else:
        assert errors and problem in errors[0], errors


def test_joint_errors_agree_with_the_path_parser():
    """Random skeletons of good and bad tokens (children of bad parents, repeats, bad
    leaves, a character's joints before ``first``): the same messages, in the same order, as
    when every token goes through USD's path parser."""
    from hairrig_usd.usd.validate import joint_errors

    rng = np.random.default_rng(3)
    leaves = ["a", "b", "x", "前髪_0", "1b", "a.b", "..", "", "c d", "_k", "b[0]", "v{x=y}"]
    for case in range(300):
        joints: list[str] = []
        for _ in range(int(rng.integers(1, 12))):
            leaf = leaves[int(rng.integers(len(leaves)))]
            if joints and rng.random() < 0.8:
                joints.append(joints[int(rng.integers(len(joints)))] + "/" + leaf)
            else:
                joints.append(("/" if rng.random() < 0.1 else "") + leaf)
        first = int(rng.integers(0, 3)) if case % 3 == 0 else 0
        got = joint_errors(joints, first)
        assert got == joint_errors(joints, first, shortcut=False), joints
