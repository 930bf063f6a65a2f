"""Spring settings: defaults from a chain's kind, length and thickness; a prim's HairRigAPI
settings over the command line's over the defaults; written on the Skeleton by chain."""

from __future__ import annotations

import numpy as np
from pxr import Gf, Sdf, Usd, UsdSkel

from hairrig_usd.cli import main
from hairrig_usd.stages.springs import KIND_DEFAULTS, chain_length, default_settings, vrm_values
from hairrig_usd.testing.synth import make_hair
from hairrig_usd.testing.usdstage import write_stage

DOWN = np.array([0.0, -1.0, 0.0])


def test_short_chains_are_stiffer_than_long_and_thick_than_thin():
    short = default_settings("belt", 0.06, 0.01, 1.0, DOWN)
    long = default_settings("belt", 0.40, 0.01, 1.0, DOWN)
    thick = default_settings("belt", 0.20, 0.06, 1.0, DOWN)
    thin = default_settings("belt", 0.20, 0.01, 1.0, DOWN)
    assert short.stiffness > 2 * long.stiffness
    assert thick.stiffness > thin.stiffness
    # scene units: the same chain in centimetres gets the same spring
    cm = default_settings("belt", 6.0, 1.0, 0.01, DOWN)
    assert np.isclose(cm.stiffness, short.stiffness) and np.isclose(cm.radius, 100 * short.radius)
    # tails are looser and bouncier than bangs of the same length; blobs the stiffest
    tube = default_settings("pillar", 0.2, 0.01, 1.0, DOWN)
    blob = default_settings("blob", 0.2, 0.01, 1.0, DOWN)
    assert tube.stiffness < thin.stiffness < blob.stiffness
    for s, kind in ((tube, "pillar"), (thin, "belt"), (blob, "blob")):
        zeta = s.damping / (2 * np.sqrt(s.stiffness))
        assert np.isclose(zeta, KIND_DEFAULTS[kind][1])


def test_vrm_values_stay_in_vrm_ranges():
    s = default_settings("belt", 0.08, 0.01, 1.0, DOWN)
    joints = np.array([[0, 1.6, 0], [0, 1.56, 0], [0, 1.52, 0.0]])
    v = vrm_values(s, joints)
    assert all(len(a) == 3 for a in v.values())
    assert (0 < v["stiffness"]).all() and (v["stiffness"] <= 4).all()
    assert (v["gravityPower"] <= 0.2 * v["stiffness"] + 1e-12).all()
    assert (0 < v["dragForce"]).all() and (v["dragForce"] < 1).all()
    assert v["stiffness"][0] > v["stiffness"][-1]  # looser toward the tip


def _skeleton(stage: Usd.Stage) -> Usd.Prim:
    return next(p for p in stage.Traverse() if p.IsA(UsdSkel.Skeleton))


def test_prim_settings_win_over_the_command_line(tmp_path):
    hair = make_hair(("ribbon", "tube"), n_strands=4, seed=3)
    src = write_stage(tmp_path / "char.usda", hair, split=True)
    stage = Usd.Stage.Open(str(src))
    prim = stage.GetPrimAtPath("/Hair/strand_000")
    prim.AddAppliedSchema("HairRigAPI")
    prim.CreateAttribute("hairRig:stiffness", Sdf.ValueTypeNames.Float).Set(7.0)
    prim.CreateAttribute("hairRig:gravityDir", Sdf.ValueTypeNames.Vector3f).Set(Gf.Vec3f(1, 0, 0))
    stage.GetRootLayer().Save()
    assert main([str(src), "--stiffness", "50", "--damping", "3", "-q"]) == 0
    rig = Usd.Stage.Open(str(tmp_path / "char.hairrig.usda"))
    skel = _skeleton(rig)
    firsts = list(skel.GetAttribute("hairRig:springs:chains").Get())
    stiff = np.asarray(skel.GetAttribute("hairRig:springs:stiffness").Get())
    damp = np.asarray(skel.GetAttribute("hairRig:springs:damping").Get())
    gdir = np.asarray(skel.GetAttribute("hairRig:springs:gravityDir").Get())
    joints = list(UsdSkel.Skeleton(skel).GetJointsAttr().Get())
    assert all(f in joints for f in firsts) and len(firsts) == 4
    mine = np.array(["strand_000" in f for f in firsts])
    assert mine.sum() == 1
    assert np.allclose(stiff[mine], 7.0) and np.allclose(stiff[~mine], 50.0)
    assert np.allclose(damp, 3.0)  # the prim left damping to the command line
    assert np.allclose(gdir[mine], [1, 0, 0]) and np.allclose(gdir[~mine], [0, -1, 0])
    assert skel.GetCustomDataByKey("hairrig:headJoint") == "hair_root"
    assert skel.GetCustomDataByKey("hairrig:hairJointsStart") == 1
    assert "HairRigSkeletonAPI" in skel.GetAppliedSchemas()
    # the collider sits inside the scalp: within the chain roots' distance from its centre
    r = skel.GetAttribute("hairRig:collider:radius").Get()
    c = np.asarray(skel.GetAttribute("hairRig:collider:center").Get())
    bind = np.asarray(UsdSkel.Skeleton(skel).GetBindTransformsAttr().Get())
    roots = bind[[joints.index(f) for f in firsts], 3, :3]
    assert 0 < r < np.linalg.norm(roots - c, axis=1).max()


def test_locks_take_the_springs_of_their_shape(tmp_path):
    """A lock found by its level sets (no clean belt or pillar) gets the spring of what its skin
    is like: a tail swept as an open tube, or a half-open shell, a pillar's (looser, bouncier);
    the bangs and side locks of a fused cap and tapered cards a belt's."""
    import hairrig_usd
    from hairrig_usd.testing import realistic as R
    from hairrig_usd.testing.usdstage import write_realistic_stage

    shapes = {}
    for style in ("open_tube", "shell", "cap_bangs", "tapered"):
        hair = R.make_head(style, 0, space="vrm", defects=R.EXPORT, n_locks=6)
        src = write_realistic_stage(tmp_path / f"{style}.usda", hair)
        out = tmp_path / f"{style}.out.usda"
        rig = hairrig_usd.rig(src, out, all_meshes=True, dry_run=True).rig
        assert all(c.kind == "lock" for c in rig.chains)
        assert rig.springs.kinds == tuple(c.shape for c in rig.chains)
        shapes[style] = {c.shape for c in rig.chains}
        for c, s in zip(rig.chains, rig.springs.chains):  # the settings of that shape
            want = default_settings(c.shape, chain_length(c.joints), c.width, 1.0, DOWN)
            assert np.isclose(s.stiffness, want.stiffness) and np.isclose(s.damping, want.damping)
    assert shapes == {"open_tube": {"pillar"}, "shell": {"pillar"}, "cap_bangs": {"belt"},
                      "tapered": {"belt"}}  # fmt: skip
