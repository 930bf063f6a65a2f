"""Real hair with hand-authored bones (``../shared/data/real``): generated chains against authored.

Every model in the folder (each ``<name>.hair.obj`` with its ``<name>.hair_bones.json``) is
turned into a ``.usda`` once through the project's OBJ adapter and rigged by ``usdrig <usda>
--all`` in a fresh process, in five ways: the default; with ``--head-center`` at the authored
head bone (where the data gives it; a head bone sits low in the head, so this is the wrong
point taken literally); with ``--head-near`` there (the estimate searched round it); with
``--max-chains`` equal to the authored chain count; and skeletor's wavefront skeleton as a
peer.

What counts, as issue 12 defines it: each authored root-to-leaf path is one chain. Its leading
joints farther than 5% of the hair's diagonal from every hair surface (a VRM ``HairRoot`` inside
the skull, an MMD control bone above the head) are left out, and it is judged only when the cut
hair surrounds what remains (80% of the points along its bones within 5% of the diagonal of a
hair triangle); no mesh shows the others. A judged chain is *matched* at 5% (2.5%) when one
generated chain runs along it: the mean distance of points spread along the authored bones to
that chain is under 5% (2.5%) of the diagonal, and it runs root to tip the same way. *Roots
right*: the share of chains matched at 5% in either direction that run the right way. Pooled
figures add up the chains of every model (a model with many chains counts more).

    python -m benchmarks.real [--smoke] [--pictures] [--no-peers]

``--pictures`` draws each model (hair, authored chains, generated chains; front and side) into
``benchmarks/results/real/<model>.png``. Writes ``benchmarks/out/real.json``; exits 1 when a row
failed, and skips (exit 0, says so) when the data folder is absent.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from benchmarks import metrics, peers
from benchmarks.common import (
    OUT,
    REAL,
    ROOT,
    data_absent,
    finish,
    fmt_table,
    rigger_available,
    run_rigger,
    write_json,
)

# Up axis and metres per unit of each source (the data README); MMD units are about 8 cm.
UNITS = {"godette": ("Y", 1.0), "seedsan": ("Z", 0.01)}
MMD = ("Y", 0.08)
SMOKE = ("pmca_sample3",)
PICTURES = ROOT / "benchmarks" / "results" / "real"
VARIANTS = ("default", "head", "near", "budget", "skeletor")


@dataclass(frozen=True)
class Model:
    name: str
    obj: Path
    bones: dict
    up: str
    mpu: float

    @property
    def head(self) -> list[float] | None:
        """The authored head bone (where the chains attach), when the data gives it."""
        for ch in self.bones["hair_chains"]:
            if ch.get("attached_pos"):
                return [float(v) for v in ch["attached_pos"]]
        return None


def models(data: Path, only: tuple[str, ...] = ()) -> list[Model]:
    out = []
    for obj in sorted(data.glob("*.hair.obj")):
        name = obj.name[: -len(".hair.obj")]
        if only and name not in only:
            continue
        bones = json.loads((data / f"{name}.hair_bones.json").read_text(encoding="utf-8"))
        up, mpu = UNITS.get(name, MMD)
        out.append(Model(name, obj, bones, up, mpu))
    return out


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


@dataclass(frozen=True)
class Judged:
    """A model's hair as one triangle soup and its authored chains, judged on it."""

    pts: np.ndarray  # (n, 3) every mesh's world points
    tris: np.ndarray  # (t, 3) fan triangles into pts
    diag: float  # the hair's bounding-box diagonal
    authored: list  # metrics.authored_chains
    judged: list  # metrics.judge_authored
    n_joints: int  # the authored hair joints


def judge(model: Model, meshes) -> Judged:
    """``meshes``: (path, world points, face counts, face indices) each, as
    :func:`stage_meshes` gives them."""
    from hairrig_usd.geometry.topology import fan_triangles

    pts = np.concatenate([m[1] for m in meshes])
    offs = np.cumsum([0] + [len(m[1]) for m in meshes])
    tris = np.concatenate([fan_triangles(m[2], m[3])[0] + o for m, o in zip(meshes, offs)])
    diag = float(np.linalg.norm(np.ptp(pts, axis=0)))
    authored = metrics.authored_chains(model.bones)
    judged = metrics.judge_authored(authored, pts, tris, diag)
    n_joints = int(model.bones.get("n_hair_joints") or sum(len(a) for a in authored))
    return Judged(pts, tris, diag, authored, judged, n_joints)


def hair_meshes(model: Model):
    """The model's hair as ``usdrig --all`` reads it, through the OBJ adapter, in process:
    (list of ``HairMesh``, (3,) up vector)."""
    import hairrig_adapters
    from pxr import Usd

    from hairrig_usd.usd import read

    stage = hairrig_adapters.load(model.obj, hairrig_adapters.AdapterOptions(model.up, model.mpu))
    hair = read.read_hair(
        stage, read.Selection(all_meshes=True), Usd.TimeCode.Default(), model.name
    )
    return [h.mesh for h in hair], np.asarray(read.up_vector(stage), float)


def _score(rig_path: Path, judged, diag: float) -> dict:
    reading = metrics.read_rig(rig_path)
    gen = [reading.chain_points(c) for c in range(len(reading.chains))]
    rows = metrics.match_authored(judged, gen, diag)
    out = metrics.recall_summary(rows)
    out["rows"] = rows
    out["generated"] = len(gen)
    out["joints"] = int(sum(len(g) for g in gen))
    out["chains_xyz"] = [g.tolist() for g in gen]
    return out


def _run(model: Model, variant: str, usda: Path, work: Path, pts, meshes, judged, diag) -> dict:
    out = work / f"{model.name}.{variant}.usda"
    n_auth = len(metrics.authored_chains(model.bones))
    if variant == "skeletor":
        why = peers.skeletor_available()
        if why:
            raise RuntimeError(why)
        h = _guess_head(pts, model.up)
        counts = np.concatenate([m[2] for m in meshes])
        offs = np.cumsum([0] + [len(m[1]) for m in meshes])
        idx = np.concatenate([m[3] + o for m, o in zip(meshes, offs)])
        layout = {m[0]: (int(offs[k]), int(offs[k + 1])) for k, m in enumerate(meshes)}
        res = peers.rig_with_skeletor(
            usda,
            out,
            pts,
            counts,
            idx,
            layout,
            h,
            "wavefront",
            _common_parent([m[0] for m in meshes]),
        )
        seconds = res["seconds"]
    else:
        extra = ["--all"]
        if variant == "head":
            extra += ["--head-center=" + ",".join(f"{v:.6g}" for v in model.head)]
        if variant == "near":
            extra += ["--head-near=" + ",".join(f"{v:.6g}" for v in model.head)]
        if variant == "budget":
            extra += ["--max-chains", str(n_auth)]
        rep = run_rigger(usda, out, work / f"{model.name}.{variant}.report.json", extra)
        seconds = rep["seconds"]
    res = _score(out, judged, diag)
    res["seconds"] = seconds
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="generated chains against authored hair bones")
    ap.add_argument("--smoke", action="store_true", help="one small model only")
    ap.add_argument("--data", type=Path, default=REAL)
    ap.add_argument("--pictures", action="store_true", help="draw every model")
    ap.add_argument("--no-peers", action="store_true", help="skip skeletor")
    ap.add_argument("--only", nargs="*", default=(), help="these models only")
    args = ap.parse_args(argv)
    if (absent := data_absent("real", args.data)) is not None:
        return absent
    work = OUT / ("real_smoke" if args.smoke else "real")
    work.mkdir(parents=True, exist_ok=True)
    why_rigger = rigger_available()
    chosen = models(args.data, SMOKE if args.smoke else tuple(args.only))
    variants = [v for v in VARIANTS if not (v == "skeletor" and (args.no_peers or args.smoke))]
    results: list[dict] = []
    for model in chosen:
        usda = obj_to_usda(model.obj, work / f"{model.name}.usda", model.up, model.mpu)
        meshes = stage_meshes(usda)
        j = judge(model, meshes)
        pts, tris, diag, authored, judged, n_joints = (
            j.pts,
            j.tris,
            j.diag,
            j.authored,
            j.judged,
            j.n_joints,
        )
        for variant in variants:
            entry = {
                "model": model.name,
                "variant": variant,
                "method": "skeletor-wavefront" if variant == "skeletor" else "hairrig",
                "authored": len(authored),
                "authored_joints": n_joints,
                "judged_authored": int(sum(j.judged for j in judged)),
            }
            if variant in ("head", "near") and model.head is None:
                entry["skipped"] = "no head bone in the data"
            else:
                try:
                    if why_rigger and variant != "skeletor":
                        raise RuntimeError(why_rigger)
                    entry.update(_run(model, variant, usda, work, pts, meshes, judged, diag))
                except Exception as exc:
                    entry["error"] = f"{type(exc).__name__}: {exc}"[:300]
            results.append(entry)
        if args.pictures:
            default = next(
                (r for r in results if r["model"] == model.name and r["variant"] == "default"),
                None,
            )
            if default and "error" not in default:
                draw(model, pts, tris, judged, default, PICTURES / f"{model.name}.png")
    text = report(results, variants)
    print(text)
    write_json(
        OUT / ("real_smoke.json" if args.smoke else "real.json"),
        {"results": [{k: v for k, v in r.items() if k != "chains_xyz"} for r in results],
         "table": text},
    )  # fmt: skip
    why_skel = peers.skeletor_available()
    return finish("real", results, unavailable=("skeletor-wavefront",) if why_skel else ())


def _pool(rows: list[dict]) -> dict:
    ok = [r for r in rows if "recall_5" in r]
    judged = sum(r["judged"] for r in ok)
    near = sum(r["near_5_any"] for r in ok)
    return {
        "judged": judged,
        "recall_5": sum(r["matched_5"] for r in ok) / judged if judged else float("nan"),
        "recall_2_5": sum(r["matched_2_5"] for r in ok) / judged if judged else float("nan"),
        "roots_right_share": sum(r["roots_right"] for r in ok) / near if near else float("nan"),
        "generated": sum(r["generated"] for r in ok),
        "authored": sum(r["authored"] for r in ok),
        "joints": sum(r["joints"] for r in ok),
        "authored_joints": sum(r["authored_joints"] for r in ok),
        "seconds": sum(r["seconds"] for r in ok),
    }


def report(results: list[dict], variants: list[str]) -> str:
    head = [
        "model", "variant", "judged / authored", "recall 5%", "recall 2.5%", "roots right",
        "chains made / authored", "joints made / authored", "seconds",
    ]  # fmt: skip
    rows = []

    def row(name, variant, r):
        if "error" in r:
            return [name, variant, "", f"FAILED: {r['error'][:70]}"]
        if "skipped" in r:
            return [name, variant, "", r["skipped"]]
        return [
            name,
            variant,
            f"{r['judged']} / {r['authored']}",
            r["recall_5"],
            r["recall_2_5"],
            r["roots_right_share"],
            f"{r['generated']} / {r['authored']} ({r['generated'] / max(r['authored'], 1):.2f}x)",
            f"{r['joints']} / {r['authored_joints']} "
            f"({r['joints'] / max(r['authored_joints'], 1):.2f}x)",
            r["seconds"],
        ]

    for r in results:
        rows.append(row(r["model"], r["variant"], {**r, "judged": r.get("judged", 0)}))
    for v in variants:
        mine = [r for r in results if r["variant"] == v]
        if v in ("head", "near"):  # where the data has no head bone, the default run stands in
            have = {r["model"] for r in mine if "recall_5" in r}
            mine = mine + [
                r for r in results if r["variant"] == "default" and r["model"] not in have
            ]
        rows.append(row("**pooled**", v, _pool(mine)))
    return fmt_table(head, rows)


# ----------------------------------------------------------------------------- pictures


def draw(model: Model, pts, tris, judged, result: dict, path: Path) -> Path:
    """Hair (grey), authored chains judged (orange) and not (dotted), generated (blue)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection

    up = 2 if model.up == "Z" else 1
    depth = 1 if model.up == "Z" else 2
    views = [("front", 0, up, depth), ("side", depth, up, 0)]
    fig, axes = plt.subplots(1, 2, figsize=(10, 5.6))
    gen = [np.asarray(g) for g in result.get("chains_xyz", [])]
    for ax, (title, h, v, d) in zip(axes, views):
        order = np.argsort(pts[tris].mean(axis=1)[:, d])
        if title == "front" and model.up == "Y":  # MMD / VRM models face -Z or +Z: far first
            order = order[::-1] if model.name in ("godette",) else order
        polys = pts[tris[order]][:, :, [h, v]]
        ax.add_collection(
            PolyCollection(polys, facecolor="0.85", edgecolor="0.6", linewidths=0.2, alpha=0.6)
        )
        for g in gen:
            ax.plot(g[:, h], g[:, v], "-", color="tab:blue", lw=1.2, alpha=0.9)
            ax.plot(g[0, h], g[0, v], "o", color="tab:blue", ms=2.5)
        for j in judged:
            p = j.path
            if len(p) == 0:
                continue
            style = "-" if j.judged else ":"
            ax.plot(p[:, h], p[:, v], style, color="tab:orange", lw=2.0)
            ax.plot(p[0, h], p[0, v], "s", color="tab:orange", ms=3.5)
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.set_title(title)
        ax.axis("off")
    r = result
    fig.suptitle(
        f"{model.name}: authored (orange, root square) vs hairrig (blue, root dot) - "
        f"recall 5% {r['recall_5']:.2f}, 2.5% {r['recall_2_5']:.2f}, "
        f"{r['generated']} chains for {r['authored']}",
        fontsize=10,
    )
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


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
