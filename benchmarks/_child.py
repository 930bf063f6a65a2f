"""Run one rig (or the floor) in a fresh process and report its time and peak memory.

``python _child.py RESULT.json rig  -- <usdrig arguments>``
``python _child.py RESULT.json floor INPUT OUTPUT``
``python _child.py RESULT.json floor-weights INPUT RIG OUTPUT``

Imports happen before the clock starts, so the time is the work, not the interpreter start.
"""

from __future__ import annotations

import json
import resource
import sys
import time


def main() -> int:
    result, mode, *rest = sys.argv[1:]
    if mode == "rig":
        # import costs outside the timing: api, and the phases it loads once a file is read
        import hairrig_usd.api
        import hairrig_usd.pipeline  # noqa: F401
        from hairrig_usd.cli import main as usdrig

        try:  # the pillar engine, which the pillars phase imports on first use
            import triangle  # noqa: F401
        except ImportError:  # the ear-clipping engine stands in
            pass

        args = rest[1:] if rest and rest[0] == "--" else rest
        t0 = time.perf_counter()
        rc = usdrig(args)
        wall = time.perf_counter() - t0
    elif mode == "floor":
        from pxr import Sdf, Usd, UsdGeom

        src, out = rest
        t0 = time.perf_counter()
        stage = Usd.Stage.Open(src)
        layer = Sdf.Layer.CreateAnonymous(".usda")
        layer.subLayerPaths.append(src)
        over = Usd.Stage.Open(layer)
        UsdGeom.SetStageUpAxis(over, UsdGeom.GetStageUpAxis(stage))
        UsdGeom.SetStageMetersPerUnit(over, UsdGeom.GetStageMetersPerUnit(stage))
        rc = 0 if layer.Export(out) else 1
        wall = time.perf_counter() - t0
    elif mode == "floor-weights":
        rc, wall = _floor_weights(*rest)
    else:
        raise SystemExit(f"unknown mode {mode}")
    peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    with open(result, "w", encoding="utf-8") as f:
        json.dump({"rc": rc, "wall": wall, "maxrss_kb": peak_kb}, f)
    return rc


def _floor_weights(src: str, rig: str, out: str) -> tuple[int, float]:
    """What a rig costs at the least: open the stage, read the hair meshes' points and faces,
    and write a layer with the same skeleton and the same weights as ``rig`` (read, untimed,
    before the clock starts)."""
    from pxr import Sdf, Usd, UsdGeom, UsdSkel

    done = Usd.Stage.Open(rig)
    skel = next(UsdSkel.Skeleton(p) for p in done.Traverse() if p.IsA(UsdSkel.Skeleton))
    arrays = {
        "joints": skel.GetJointsAttr().Get(),
        "bind": skel.GetBindTransformsAttr().Get(),
        "rest": skel.GetRestTransformsAttr().Get(),
    }
    meshes = []
    for prim in done.Traverse():
        b = UsdSkel.BindingAPI(prim)
        if prim.IsA(UsdGeom.Mesh) and b.GetJointIndicesPrimvar().HasAuthoredValue():
            ji, jw = b.GetJointIndicesPrimvar(), b.GetJointWeightsPrimvar()
            meshes.append((prim.GetPath(), ji.Get(), jw.Get(), ji.GetElementSize()))
    skel_path = skel.GetPrim().GetPath()
    del done
    t0 = time.perf_counter()
    stage = Usd.Stage.Open(src)
    for path, *_ in meshes:  # what the rigger reads
        m = UsdGeom.Mesh(stage.GetPrimAtPath(path))
        m.GetPointsAttr().Get(), m.GetFaceVertexCountsAttr().Get()
        m.GetFaceVertexIndicesAttr().Get()
        UsdGeom.Xformable(m.GetPrim()).ComputeLocalToWorldTransform(Usd.TimeCode.Default())
    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.subLayerPaths.append(src)
    over = Usd.Stage.Open(layer)
    over.SetEditTarget(Usd.EditTarget(layer))
    UsdGeom.SetStageUpAxis(over, UsdGeom.GetStageUpAxis(stage))
    UsdGeom.SetStageMetersPerUnit(over, UsdGeom.GetStageMetersPerUnit(stage))
    sk = UsdSkel.Skeleton.Define(over, skel_path)
    sk.CreateJointsAttr(arrays["joints"])
    sk.CreateBindTransformsAttr(arrays["bind"])
    sk.CreateRestTransformsAttr(arrays["rest"])
    for path, idx, wts, k in meshes:
        binding = UsdSkel.BindingAPI.Apply(over.OverridePrim(path))
        binding.CreateSkeletonRel().SetTargets([skel_path])
        binding.CreateJointIndicesPrimvar(False, k).Set(idx)
        binding.CreateJointWeightsPrimvar(False, k).Set(wts)
    rc = 0 if layer.Export(out) else 1
    return rc, time.perf_counter() - t0


if __name__ == "__main__":
    raise SystemExit(main())
