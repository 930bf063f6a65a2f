"""Into the character: on a shot whose character has a skeleton and an animated head, the chains
are appended to that skeleton under its head joint, every other prim is left as it was, and the
shot still animates; hair is chosen by names, materials, skin and shape, never an accessory;
hair faces inside bigger meshes get chains while every other vertex keeps its weights.

Judged through real UsdSkel on hand-built shots (``hairrig_usd.testing.character``)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pxr import Sdf, Usd, UsdSkel, Vt

import hairrig_usd
from hairrig_usd.cli import main
from hairrig_usd.testing.character import (
    SHOT_BODY,
    SHOT_HEAD,
    Part,
    issue_scene,
    mixed_scene,
    write_shot,
)
from hairrig_usd.testing.pose import follow_error, open_rig, pose, skinned_over_time
from hairrig_usd.usd.validate import joint_errors, validate

FRAMES = range(1, 25)
HAIR = ("hair_front", "hair_back", "tail", "tail_bottom")
OTHERS = ("body", "head", "hairband", "hair_accce")


@pytest.fixture(scope="module")
def issue(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("issue13")
    parts, extra, hair = issue_scene()
    src = write_shot(tmp / "shot.usda", parts, extra)
    report = tmp / "rig.json"
    assert main([str(src), "--report", str(report), "--validate", "-q"]) == 0
    out = tmp / "shot.hairrig.usda"
    return src, out, json.loads(report.read_text()), parts, hair


def _verdicts(report: dict) -> dict[str, dict]:
    return {v["prim"].rsplit("/", 1)[-1]: v for v in report["selection"]}


def test_the_four_hair_meshes_and_no_accessory_are_chosen(issue):
    _, _, report, _, _ = issue
    v = _verdicts(report)
    assert {k for k, x in v.items() if x["chosen"]} == set(HAIR)
    assert "matches --match" in v["hair_front"]["reasons"][0]
    assert "skinned mostly to hair joints (tail_1" in v["tail"]["reasons"][0]
    assert "hangs from" in v["tail_bottom"]["reasons"][0]
    for acc in ("hairband", "hair_accce"):
        assert "accessory" in v[acc]["reasons"][0], v[acc]
    assert "not skinned to hair joints" in v["head"]["reasons"][0]
    assert report["skeleton"]["mode"] == "character"
    assert report["skeleton"]["head_found_by"] == "by name"


def test_chains_extend_the_characters_skeleton(issue):
    src, out, report, _, _ = issue
    src_stage = Usd.Stage.Open(str(src))  # held: prims die with their stage
    before = UsdSkel.Skeleton(src_stage.GetPrimAtPath("/Char/Skel"))
    stage = Usd.Stage.Open(str(out))
    skel = UsdSkel.Skeleton(stage.GetPrimAtPath("/Char/Skel"))
    j0 = list(before.GetJointsAttr().Get())
    joints = list(skel.GetJointsAttr().Get())
    n = len(j0)
    assert joints[:n] == j0 and len(joints) == report["skeleton"]["joints"] > n
    for name in ("GetBindTransformsAttr", "GetRestTransformsAttr"):
        a = np.asarray(getattr(before, name)().Get())
        b = np.asarray(getattr(skel, name)().Get())
        assert len(b) == len(joints) and np.array_equal(b[:n], a)  # kept exactly
    head = SHOT_BODY[SHOT_HEAD]
    assert all(j.startswith(head + "/") for j in joints[n:])
    assert joint_errors(joints) == []
    assert not [p for p in stage.Traverse() if p.IsA(UsdSkel.Skeleton) and p != skel.GetPrim()]
    prim = skel.GetPrim()
    assert prim.GetCustomDataByKey("hairrig:headJoint") == head
    assert prim.GetCustomDataByKey("hairrig:hairJointsStart") == n
    firsts = list(prim.GetAttribute("hairRig:springs:chains").Get())
    assert len(firsts) == sum(p["chains"] for p in report["prims"])
    assert all(joints.index(f) >= n for f in firsts)
    assert validate(stage) == []


def test_every_other_prim_is_untouched(issue):
    src, out, _, _, _ = issue
    layer = Sdf.Layer.FindOrOpen(str(out))
    for name in OTHERS:
        assert layer.GetPrimAtPath(f"/Char/{name}") is None, name  # no opinion at all
    assert layer.GetPrimAtPath("/Char/Skel/Shot") is None  # the animation is the shot's
    a, b = Usd.Stage.Open(str(src)), Usd.Stage.Open(str(out))
    for name in OTHERS:
        pa, pb = a.GetPrimAtPath(f"/Char/{name}"), b.GetPrimAtPath(f"/Char/{name}")
        for attr in pa.GetAttributes():
            va, vb = attr.Get(), pb.GetAttribute(attr.GetName()).Get()
            assert va == vb, (name, attr.GetName())


def test_the_shot_animates_hair_with_the_head_and_the_body_as_before(issue):
    src, out, _, _, _ = issue
    pa, ja = skinned_over_time(Usd.Stage.Open(str(src)), FRAMES)
    pb, jb = skinned_over_time(Usd.Stage.Open(str(out)), FRAMES)
    for name in OTHERS:
        assert np.array_equal(pa[f"/Char/{name}"], pb[f"/Char/{name}"]), name
    head = jb["/Char/Skel"][1][:, SHOT_HEAD]
    rig = hairrig_usd.rig(src, dry_run=True)
    roots = {m.mesh.name: np.stack([c.joints[0] for c in m.chains.chains]) for m in rig.rig.meshes}
    for name in HAIR:
        pts = pb[f"/Char/{name}"]
        # the root rows: the vertices nearest each chain's root joint
        d = np.linalg.norm(pts[0][:, None] - roots[f"/Char/{name}"][None], axis=2)
        rows = np.unique(np.argsort(d, axis=0)[:4].ravel())
        err, disp = follow_error(pts[:, rows], head)
        assert disp[-1] > 0.02  # the head turned them by centimetres ...
        assert (err <= 0.01 * disp + 1e-6).all(), (name, err.max(), disp.max())
        # ... and the whole mesh rides on the head at rest (no animation names the new joints)
        err_all, disp_all = follow_error(pts, head)
        assert (err_all <= 0.01 * disp_all + 1e-6).all(), name
        moved = np.linalg.norm(pts[-1] - pts[0], axis=1).mean()
        assert moved > 0.02  # the hair no longer stays in the air
    # the new joints take their rest transforms: their local transforms never change
    cache = UsdSkel.Cache()
    stage = Usd.Stage.Open(str(out))
    cache.Populate(UsdSkel.Root(stage.GetPrimAtPath("/Char")), Usd.PrimDefaultPredicate)
    query = cache.GetSkelQuery(UsdSkel.Skeleton(stage.GetPrimAtPath("/Char/Skel")))
    rest = np.asarray(UsdSkel.Skeleton(stage.GetPrimAtPath("/Char/Skel")).GetRestTransformsAttr()
                      .Get())  # fmt: skip
    n = len(ja["/Char/Skel"][0])
    for t in (1, 12, 24):
        local = np.asarray(query.ComputeJointLocalTransforms(Usd.TimeCode(t)))
        assert np.allclose(local[n:], rest[n:], atol=1e-9)


def test_posing_a_chain_moves_only_its_strand(issue):
    _, out, _, _, hair = issue
    rig = hairrig_usd.rig(issue[0], dry_run=True)
    view = open_rig(str(out))
    rest = pose(view, {})
    back = next(m for m in rig.rig.meshes if m.mesh.name.endswith("hair_back"))
    synth = hair["hair_back"]
    owner = synth.vertex_strand()
    joints = list(view.joints)
    for chain in back.chains.chains[:2]:
        token = next(j for j in joints if j.endswith("/" + f"{chain.label}_0"))
        posed = pose(view, {joints.index(token): ((1.0, 0.0, 0.0), 40.0)})
        moved = np.linalg.norm(posed["/Char/hair_back"] - rest["/Char/hair_back"], axis=1)
        strand = owner[np.argmax(moved)]
        assert moved[owner == strand].max() > 0.2 * synth.strands[strand].length
        assert moved[owner != strand].max() < 1e-6
        for mesh, p in posed.items():
            if mesh != "/Char/hair_back":
                assert np.abs(p - rest[mesh]).max() < 1e-6, mesh


def test_a_rerun_writes_the_same_bytes(issue):
    src, out, _, _, _ = issue
    again = src.with_name("again.hairrig.usda")
    assert main([str(src), "-o", str(again), "-q"]) == 0
    assert again.read_bytes() == out.read_bytes()


def test_own_skeleton_keeps_the_old_layout(issue, tmp_path):
    src, _, _, _, _ = issue
    out = tmp_path / "own.usda"
    report = tmp_path / "own.json"
    assert main([str(src), "-o", str(out), "--own-skeleton", "--report", str(report), "-q"]) == 0
    layer = Sdf.Layer.FindOrOpen(str(out))
    assert layer.GetPrimAtPath("/Char/Skel") is None  # the character's skeleton untouched
    assert layer.GetPrimAtPath("/Char/HairSkeleton") is not None
    data = json.loads(report.read_text())
    assert data["skeleton"] == {"mode": "own", "joints": data["joints"], "character": "/Char/Skel",
                                "why": "--own-skeleton"}  # fmt: skip
    stage = Usd.Stage.Open(str(out))
    root = UsdSkel.BindingAPI(stage.GetPrimAtPath("/Char/hair_front")).GetSkeletonRel()
    assert root.GetTargets() == [Sdf.Path("/Char/HairSkeleton")]


def test_head_joint_option_and_its_errors(issue, tmp_path, capsys):
    src, _, _, _, _ = issue
    out = tmp_path / "neck.usda"
    assert main([str(src), "-o", str(out), "--head-joint", "neck", "-q"]) == 0
    neck_stage = Usd.Stage.Open(str(out))
    joints = list(UsdSkel.Skeleton(neck_stage.GetPrimAtPath("/Char/Skel")).GetJointsAttr().Get())
    neck = SHOT_BODY[SHOT_HEAD - 1]
    new = joints[len(SHOT_BODY) + 7 :]  # after the shot's own hair and tail joints
    assert new and all(j.startswith(neck + "/") and not j.startswith(neck + "/head/")
                       for j in new)  # fmt: skip
    capsys.readouterr()
    assert main([str(src), "-o", str(tmp_path / "x.usda"), "--head-joint", "Kopf", "-q"]) == 2
    err = capsys.readouterr().err
    assert "--head-joint 'Kopf': no such joint" in err and "/Char/Skel" in err
    assert not (tmp_path / "x.usda").exists()


def test_the_head_is_the_joint_the_hair_is_skinned_to_most(tmp_path):
    from hairrig_usd.testing.synth import make_hair

    hair = make_hair(("card",), n_strands=4, seed=2)
    n = len(hair.points)
    parts = [
        Part(
            "hair",
            hair.points,
            hair.face_counts,
            hair.face_indices,
            joints=np.full((n, 1), SHOT_HEAD + 1),
            weights=np.ones((n, 1), np.float32),
        )
    ]
    extra = [(f"{SHOT_BODY[SHOT_HEAD]}/Bone_007", (0.0, 1.55, 0.0))]
    src = write_shot(tmp_path / "bones.usda", parts, extra)
    # rename the head joint so that no name says "head": the hair's skin must
    stage = Usd.Stage.Open(str(src))
    skel = UsdSkel.Skeleton(stage.GetPrimAtPath("/Char/Skel"))
    renamed = [j.replace("head", "Bone_006") for j in skel.GetJointsAttr().Get()]
    skel.GetJointsAttr().Set(renamed)
    UsdSkel.Animation(stage.GetPrimAtPath("/Char/Skel/Shot")).GetJointsAttr().Set(renamed)
    stage.GetRootLayer().Save()
    result = hairrig_usd.rig(src, dry_run=True)
    sk = result.report["skeleton"]
    assert sk["head_found_by"] == "the joint the hair is skinned to most"
    assert sk["head_joint"].endswith("Bone_007")


def test_leaf_names_stay_unique_across_the_characters_joints(tmp_path):
    from hairrig_usd.testing.synth import make_hair

    hair = make_hair(("ribbon",), n_strands=3, seed=4)
    parts = [Part("hair", hair.points, hair.face_counts, hair.face_indices, rigid=SHOT_HEAD)]
    # the character already has joints named as ours would be
    extra = [(f"{SHOT_BODY[SHOT_HEAD]}/hair_0_0", (0.0, 1.7, 0.0)),
             (f"{SHOT_BODY[SHOT_HEAD]}/hair_0_0/hair_0_1", (0.0, 1.72, 0.0))]  # fmt: skip
    src = write_shot(tmp_path / "clash.usda", parts, extra)
    result = hairrig_usd.rig(src)
    out_stage = Usd.Stage.Open(str(result.output))
    joints = list(UsdSkel.Skeleton(out_stage.GetPrimAtPath("/Char/Skel")).GetJointsAttr().Get())
    leaves = [j.rsplit("/", 1)[-1] for j in joints]
    assert len(set(leaves)) == len(leaves)
    assert "hair_0_0_2" in leaves  # ours, renamed
    assert set(result.rig.skeleton.names[1:]) <= set(leaves)  # the rig says the same names


# ------------------------------------------------------------------ hair inside other meshes


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("mixed")
    parts, extra, hair = mixed_scene()
    src = write_shot(tmp / "mixed.usda", parts, extra)
    result = hairrig_usd.rig(src, validate=True)
    assert not result.validation_errors, result.validation_errors
    return src, result, {p.name: p for p in parts}, hair


def _weights(stage: Usd.Stage, path: str) -> tuple[np.ndarray, np.ndarray]:
    """A mesh's joint tokens (n, k) and weights (n, k), through its skel:joints if any."""
    prim = stage.GetPrimAtPath(path)
    b = UsdSkel.BindingAPI(prim)
    k = b.GetJointIndicesPrimvar().GetElementSize()
    idx = np.asarray(b.GetJointIndicesPrimvar().Get()).reshape(-1, k)
    w = np.asarray(b.GetJointWeightsPrimvar().Get()).reshape(-1, k)
    order = b.GetJointsAttr().Get() if b.GetJointsAttr().HasAuthoredValue() else None
    skel = UsdSkel.Skeleton(stage.GetPrimAtPath(b.GetSkeletonRel().GetTargets()[0]))
    tokens = np.asarray([str(j) for j in (order or skel.GetJointsAttr().Get())], dtype=object)
    return tokens[idx], w


def test_only_the_hair_faces_get_chains(mixed):
    _, result, parts, _ = mixed
    v = {x["prim"]: x for x in result.report["selection"]}
    assert v["/Char/Body"]["hair_faces"] == len(parts["Body"].subsets[1][1])
    assert "hair material 'Hair'" in v["/Char/Body"]["reasons"][0]
    assert "skinned mostly to hair joints (髪_1" in v["/Char/model"]["reasons"][0]
    body = next(m for m in result.rig.meshes if m.mesh.name == "/Char/Body")
    assert body.mesh.n_faces == v["/Char/Body"]["hair_faces"] and len(body.chains.chains) == 3


def test_every_other_vertex_keeps_its_weights_exactly(mixed):
    src, result, _, _ = mixed
    before, after = Usd.Stage.Open(str(src)), Usd.Stage.Open(str(result.output))
    n_old = len(UsdSkel.Skeleton(before.GetPrimAtPath("/Char/Skel")).GetJointsAttr().Get())
    for name in ("Body", "model"):
        hp = result.hair_prims[f"/Char/{name}"]
        j0, w0 = _weights(before, f"/Char/{name}")  # model: through its own skel:joints order
        j1, w1 = _weights(after, f"/Char/{name}")
        k0 = j0.shape[1]
        hair = np.zeros(len(j0), bool)
        hair[hp.vertices] = True
        keep = ~hair
        # the same joints with the same weights, to the bit
        assert (j1[keep, :k0] == j0[keep]).all() and np.array_equal(w1[keep, :k0], w0[keep])
        assert (w1[keep, k0:] == 0).all()
        assert np.abs(w1.sum(axis=1) - 1).max() < 1e-5
        new = {str(j) for j in UsdSkel.Skeleton(after.GetPrimAtPath("/Char/Skel"))
               .GetJointsAttr().Get()[n_old:]}  # fmt: skip
        assert any(j in new for j in j1[hair].ravel())  # the hair took chains
    joints = UsdSkel.BindingAPI(after.GetPrimAtPath("/Char/model")).GetJointsAttr()
    assert joints.GetResolveInfo().ValueIsBlocked()  # indices now address the whole skeleton


def test_shared_and_seam_vertices_do_not_crack(mixed):
    _, result, parts, _ = mixed
    body = parts["Body"]
    pts = np.asarray(body.points)
    # vertices lying on one another: the scalp's edge row and the strips' copies of it
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    pairs = np.argwhere(np.triu(d < 1e-9, 1))
    assert len(pairs) >= 6
    view = open_rig(str(result.output))
    joints = list(view.joints)
    n = len(SHOT_BODY) + 3
    for j in (n, n + 3, len(joints) - 2):  # turn hair joints, and the head
        posed = pose(view, {j: ((1.0, 0.0, 0.0), 40.0), SHOT_HEAD: ((0.0, 1.0, 0.0), 30.0)})
        p = posed["/Char/Body"]
        gap = np.linalg.norm(p[pairs[:, 0]] - p[pairs[:, 1]], axis=1)
        assert gap.max() < 1e-6, gap.max()
    # and the strips still swing below their roots
    b = next(m for m in result.rig.meshes if m.mesh.name == "/Char/Body")
    first = joints.index(next(t for t in joints if t.endswith(f"/{b.chains.chains[0].label}_0")))
    rest = pose(view, {})["/Char/Body"]
    moved = np.linalg.norm(pose(view, {first: ((1.0, 0.0, 0.0), 40.0)})["/Char/Body"] - rest,
                           axis=1)  # fmt: skip
    hp = result.hair_prims["/Char/Body"]
    scalp = np.setdiff1d(np.arange(len(pts)), hp.vertices)
    assert moved.max() > 0.05 and moved[scalp].max() < 1e-6


def test_the_mixed_meshes_follow_the_head_through_the_shot(mixed):
    src, result, _, _ = mixed
    pa, _ = skinned_over_time(Usd.Stage.Open(str(src)), FRAMES)
    pb, jb = skinned_over_time(Usd.Stage.Open(str(result.output)), FRAMES)
    head = jb["/Char/Skel"][1][:, SHOT_HEAD]
    for name in ("/Char/Body", "/Char/model"):
        hp = result.hair_prims[name]
        err, disp = follow_error(pb[name][:, hp.vertices], head)
        assert (err <= 0.01 * disp + 1e-6).all() and disp.max() > 0.02
        other = np.setdiff1d(np.arange(pa[name].shape[1]), hp.vertices)
        assert np.array_equal(pa[name][:, other], pb[name][:, other])


def test_own_skeleton_refuses_a_mixed_skinned_mesh(mixed, tmp_path, capsys):
    src, _, _, _ = mixed
    assert main([str(src), "-o", str(tmp_path / "o.usda"), "--own-skeleton", "-q"]) == 2
    err = capsys.readouterr().err
    assert "cannot keep their weights" in err and "/Char/" in err
    assert not (tmp_path / "o.usda").exists()


def test_the_preview_follows_the_shot_on_the_characters_skeleton(issue, tmp_path):
    src, _, _, _, _ = issue
    out = tmp_path / "rig.usda"
    assert main([str(src), "-o", str(out), "--preview", "-q"]) == 0
    preview = tmp_path / "shot.hairrig.preview.usda"
    stage = Usd.Stage.Open(str(preview))
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (1, 24)  # the shot's clock
    skel = UsdSkel.Skeleton(stage.GetPrimAtPath("/Char/Skel"))
    anim = UsdSkel.Animation(stage.GetPrimAtPath(
        UsdSkel.BindingAPI(skel.GetPrim()).GetAnimationSourceRel().GetTargets()[0]))  # fmt: skip
    assert list(anim.GetJointsAttr().Get()) == list(skel.GetJointsAttr().Get())
    shot, _ = skinned_over_time(Usd.Stage.Open(str(src)), FRAMES)
    pts, _ = skinned_over_time(stage, FRAMES)
    for name in ("body", "head", "hairband"):  # the body plays the shot
        assert np.abs(pts[f"/Char/{name}"] - shot[f"/Char/{name}"]).max() < 1e-5, name
    hair = pts["/Char/hair_back"]
    assert np.linalg.norm(hair[-1] - hair[0], axis=1).mean() > 0.02  # carried by the head


def test_unskinned_hair_under_the_characters_skelroot_is_bound_to_it(tmp_path):
    from dataclasses import replace

    parts, extra, _ = issue_scene()
    parts = [replace(p, rigid=None, joints=None, weights=None, bound=False)
             if p.name == "hair_front" else p for p in parts]  # fmt: skip
    src = write_shot(tmp_path / "loose.usda", parts, extra)
    result = hairrig_usd.rig(src, validate=True)
    assert not result.validation_errors
    assert result.report["skeleton"]["mode"] == "character"
    stage = Usd.Stage.Open(str(result.output))
    binding = UsdSkel.BindingAPI(stage.GetPrimAtPath("/Char/hair_front"))
    assert binding.GetSkeletonRel().GetTargets() == [Sdf.Path("/Char/Skel")]
    assert binding.GetGeomBindTransformAttr().HasAuthoredValue()  # it had none
    pb, jb = skinned_over_time(stage, FRAMES)
    err, disp = follow_error(pb["/Char/hair_front"], jb["/Char/Skel"][1][:, SHOT_HEAD])
    assert (err <= 0.01 * disp + 1e-6).all() and disp.max() > 0.02


def test_broken_hair_geometry_is_still_reported_as_such(tmp_path, capsys):
    parts, extra, _ = issue_scene()
    src = write_shot(tmp_path / "broken.usda", parts, extra)
    stage = Usd.Stage.Open(str(src))
    mesh = stage.GetPrimAtPath("/Char/hair_front")
    mesh.GetAttribute("faceVertexIndices").Set(Vt.IntArray([0, 1, 99999, 3] * 80))
    stage.GetRootLayer().Save()
    assert main([str(src), "-o", str(tmp_path / "o.usda"), "-q"]) == 4  # geometry, not "no hair"
    assert "/Char/hair_front" in capsys.readouterr().err


def test_an_mmd_style_obj_gets_chains_for_its_hair_material_only(tmp_path):
    """One object of a body and hair told apart by material alone (an MMD/PMX export): no
    skeleton, so a HairSkeleton of the rig's own; the body's vertices ride on its hair_root
    (they had no skin to keep) and never move with a chain."""
    from hairrig_usd.testing.synth import make_hair

    hair = make_hair(("ribbon",), n_strands=3, seed=9)
    box = np.array([[x, y, z] for x in (-0.1, 0.1) for y in (1.0, 1.4) for z in (-0.1, 0.1)])
    quads = [(1, 3, 2, 0), (5, 4, 6, 7), (1, 0, 4, 5), (3, 7, 6, 2), (2, 6, 4, 0), (3, 1, 5, 7)]
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in np.concatenate([box, hair.points])]
    lines += ["o model", "usemtl skin"]
    lines += ["f " + " ".join(str(i + 1) for i in q) for q in quads]
    lines.append("usemtl 髪")
    offsets = np.concatenate([[0], np.cumsum(hair.face_counts)])
    for f in range(hair.n_faces):
        corners = hair.face_indices[offsets[f] : offsets[f + 1]] + len(box)
        lines.append("f " + " ".join(str(int(i) + 1) for i in corners))
    src = tmp_path / "model.obj"
    src.write_text("\n".join(lines) + "\n", encoding="utf-8")
    result = hairrig_usd.rig(src, validate=True)
    assert not result.validation_errors
    (v,) = [x for x in result.report["selection"] if x["chosen"]]
    assert v["hair_faces"] == hair.n_faces and "hair material '髪'" in v["reasons"][0]
    assert result.report["skeleton"]["mode"] == "own"
    view = open_rig(Usd.Stage.Open(result.layer))
    rest = pose(view, {})
    (mesh,) = rest
    moved = np.linalg.norm(pose(view, {1: ((1.0, 0.0, 0.0), 40.0)})[mesh] - rest[mesh], axis=1)
    assert moved[len(box) :].max() > 0.02 and moved[: len(box)].max() < 1e-9


def test_rigging_a_shot_that_has_the_rig_in_it_is_refused(issue, tmp_path, capsys):
    _, out, _, _, _ = issue
    assert main([str(out), "-o", str(tmp_path / "twice.usda"), "-q"]) == 2
    assert "already carries hair chains" in capsys.readouterr().err
