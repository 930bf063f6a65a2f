"""Real hair with hand-authored bones (``../shared/data/real``): generated chains against authored.

For each authored chain (every root-to-leaf path of the artist's hair bones): the mean distance
from its joints to the nearest generated chain, as a fraction of the hair's bounding-box
diagonal, and whether that chain runs the same way. Reported: recall at 5% and 2.5% of the
diagonal (same direction required), chains generated against authored, and RigNet's CD-J2J /
CD-J2B / CD-B2B (mesh scaled so its bounding box's longest side is 1, bones sampled every 0.005,
figures x1e-2; RigNet reports CD-J2B about 2.9 for body rigs on ModelsResource).

Each OBJ is turned into a ``.usda`` once (through ``hairrig_adapters`` when installed, else a tiny
local reader), then rigged with ``usdrig <usda> --all`` and, as peers, by skeletor.

    python -m benchmarks.real [--smoke]

"authored joint->mesh" is a check on the data: the mean distance (/ diagonal) from the authored
joints to the nearest hair vertex (shared hub roots left out); large means the bones do not sit
in this mesh and that model's figures say little.

Skips (exit 0, says so) when the data folder is absent. Writes ``benchmarks/out/real.json``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from benchmarks import metrics, peers
from benchmarks.common import (
    OUT,
    REAL,
    data_absent,
    finish,
    fmt_table,
    rigger_available,
    run_rigger,
    write_json,
)

MODELS = {
    # name: (up axis, metres per unit)
    "godette": ("Y", 1.0),
    "seedsan": ("Z", 0.01),
}


def obj_to_usda(obj: Path, usda: Path, up: str, mpu: float) -> Path:
    """Convert once, through the project's own OBJ adapter."""
    import hairrig_adapters

    stage = hairrig_adapters.load(obj, hairrig_adapters.AdapterOptions(up, mpu))
    stage.GetRootLayer().Export(str(usda))
    return usda


def stage_meshes(path: Path) -> list[tuple[str, np.ndarray, np.ndarray, np.ndarray]]:
    """Every Mesh of a stage: (path, world points, face counts, face indices)."""
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(path))
    out = []
    cache = UsdGeom.XformCache()
    for prim in stage.Traverse():
        if prim.IsA(UsdGeom.Mesh):
            m = UsdGeom.Mesh(prim)
            p = np.asarray(m.GetPointsAttr().Get(), float)
            l2w = np.asarray(cache.GetLocalToWorldTransform(prim))
            p = (np.c_[p, np.ones(len(p))] @ l2w)[:, :3]
            out.append(
                (
                    str(prim.GetPath()),
                    p,
                    np.asarray(m.GetFaceVertexCountsAttr().Get()),
                    np.asarray(m.GetFaceVertexIndicesAttr().Get()),
                )
            )
    return out


def score(rig_path: Path, authored, mesh_pts: np.ndarray) -> dict:
    reading = metrics.read_rig(rig_path)
    gen = [reading.chain_points(c) for c in range(len(reading.chains))]
    diag = float(np.linalg.norm(np.ptp(mesh_pts, axis=0)))
    res = metrics.compare_chains(authored, gen, diag)
    res.update(metrics.rignet_distances(authored, gen, mesh_pts))
    res["joints"] = len(reading.joints)
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="generated chains against authored hair bones")
    ap.add_argument("--smoke", action="store_true", help="the small model only")
    ap.add_argument("--data", type=Path, default=REAL)
    args = ap.parse_args(argv)
    if (absent := data_absent("real", args.data)) is not None:
        return absent
    work = OUT / ("real_smoke" if args.smoke else "real")
    work.mkdir(parents=True, exist_ok=True)
    why_rigger = rigger_available()
    why_skel = peers.skeletor_available()
    names = ["godette"] if args.smoke else list(MODELS)
    rows, results = [], []
    for name in names:
        up, mpu = MODELS[name]
        obj = args.data / f"{name}.hair.obj"
        authored = metrics.authored_chains(
            json.loads((args.data / f"{name}.hair_bones.json").read_text())
        )
        usda = obj_to_usda(obj, work / f"{name}.usda", up, mpu)
        meshes = stage_meshes(usda)
        pts = np.concatenate([m[1] for m in meshes])
        # data sanity: authored joints (hub roots shared by several chains left out) to the mesh
        from scipy.spatial import cKDTree

        joints = np.concatenate(authored)
        _, cnt = np.unique(np.round(joints, 6), axis=0, return_counts=True)
        key = {tuple(k) for k, c in zip(np.unique(np.round(joints, 6), axis=0), cnt) if c > 1}
        own = np.array([tuple(j) not in key for j in np.round(joints, 6)])
        j2m = float(cKDTree(pts).query(joints[own])[0].mean()) / float(
            np.linalg.norm(np.ptp(pts, axis=0))
        )
        methods = ["hairrig", "skeletor-wavefront", "skeletor-teasar"]
        for method in methods:
            out = work / f"{name}.{method}.usda"
            entry = {
                "model": name,
                "method": method,
                "authored": len(authored),
                "authored_joint_to_mesh": j2m,
            }
            try:
                if method == "hairrig":
                    if why_rigger:
                        raise RuntimeError(why_rigger)
                    rep = run_rigger(usda, out, work / f"{name}.report.json", ["--all"])
                    entry["seconds"] = rep["seconds"]
                    entry["head"] = rep["head_center"]
                else:
                    if why_skel:
                        raise RuntimeError(why_skel)
                    # a head guess of its own, so the peer does not inherit our estimate
                    h = _guess_head(pts, up)
                    entry["head"] = h.tolist()
                    counts = np.concatenate([m[2] for m in meshes])
                    offs = np.cumsum([0] + [len(m[1]) for m in meshes])
                    idx = np.concatenate([m[3] + o for m, o in zip(meshes, offs)])
                    layout = {m[0]: (int(offs[k]), int(offs[k + 1])) for k, m in enumerate(meshes)}
                    root = _common_parent([m[0] for m in meshes])
                    res = peers.rig_with_skeletor(
                        usda, out, pts, counts, idx, layout, h, method.split("-", 1)[1], root
                    )
                    entry["seconds"] = res["seconds"]
                entry.update(score(out, authored, pts))
            except Exception as exc:
                entry["error"] = f"{type(exc).__name__}: {exc}"[:300]
            results.append(entry)
            if "error" in entry:
                rows.append([name, method, len(authored), j2m, f"FAILED: {entry['error'][:80]}"])
            else:
                rows.append(
                    [
                        name,
                        method,
                        len(authored),
                        j2m,
                        entry["generated"],
                        entry["recall_5"],
                        entry["recall_2_5"],
                        entry["recall_5_any_direction"],
                        entry["distance_mean"],
                        entry["cd_j2j"],
                        entry["cd_j2b"],
                        entry["cd_b2b"],
                        entry["seconds"],
                    ]
                )
    head_row = [
        "model",
        "method",
        "authored",
        "authored joint->mesh",
        "generated",
        "recall 5%",
        "recall 2.5%",
        "recall 5% any dir",
        "mean dist/diag",
        "CD-J2J",
        "CD-J2B",
        "CD-B2B",
        "seconds",
    ]
    text = fmt_table(head_row, rows)
    print(text)
    write_json(
        OUT / ("real_smoke.json" if args.smoke else "real.json"),
        {"results": results, "table": text},
    )
    return finish(
        "real", results, unavailable=("skeletor-wavefront", "skeletor-teasar") if why_skel else ()
    )


def _common_parent(paths: list[str]) -> str:
    from pxr import Sdf

    common = Sdf.Path(paths[0]).GetParentPath()
    for p in paths[1:]:
        common = common.GetCommonPrefix(Sdf.Path(p).GetParentPath())
    return str(common)


def _guess_head(pts: np.ndarray, up: str) -> np.ndarray:
    """Middle of the hair's box, 35% of its height below the top (for the peers)."""
    c = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    k = 2 if up == "Z" else 1
    c[k] = pts[:, k].max() - 0.35 * np.ptp(pts[:, k])
    return c


if __name__ == "__main__":
    raise SystemExit(main())
