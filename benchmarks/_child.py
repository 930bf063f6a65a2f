"""Run one rig (or the floor) in a fresh process and report its time and peak memory.

``python _child.py RESULT.json rig  -- <usdrig arguments>``
``python _child.py RESULT.json floor INPUT OUTPUT``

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
        import hairrig_usd.api  # noqa: F401  (import cost outside the timing)
        from hairrig_usd.cli import main as usdrig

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
    else:
        raise SystemExit(f"unknown mode {mode}")
    peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    with open(result, "w", encoding="utf-8") as f:
        json.dump({"rc": rc, "wall": wall, "maxrss_kb": peak_kb}, f)
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
