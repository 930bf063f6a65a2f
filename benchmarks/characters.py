"""Rigs hung from real characters' own skeletons: which prims were chosen and why, chains,
joints, and how closely the hair follows the head through the shot.

Seed-san (``../shared/data/characters/seedsan.fbx``) goes through Blender 5 (a 24-frame head
turn of 35 degrees, exported with ``usd_export(export_animation=True, export_armatures=True)``);
Godette (``godette.vrm``) through our glTF adapter, the same head turn layered over it; the
hand-built shot of issue 13 (four hair meshes, two accessories) too. Each is rigged by default
and, for comparison, with ``--own-skeleton`` (the layout before: a separate ``HairSkeleton``).

Follow error: at every frame, for the hair's root rows (the vertices nearest each chain's root
joint), the largest distance from where the head's motion carries them, over the largest
distance it carries them (the head's own displacement there): through ``UsdSkel`` and, where
``bpy`` is installed, through Blender's importer. "Hair moves" is the hair's mean displacement
at the last frame over the same in the shot without the rig (1: as the artist's own skin).

    python -m benchmarks.characters [--no-blender]

Skips (exit 0, says so) without the data folder; fails under ``HAIRRIG_REQUIRE_DATA=1``.
"""

from __future__ import annotations

import argparse
import importlib.util
import tempfile
from pathlib import Path

import numpy as np

from benchmarks.common import CHARACTERS, OUT, data_absent, exit_status, fmt_table, write_json

FRAMES = range(1, 25)


def _usdskel(shot) -> dict:
    from hairrig_usd.testing.pose import follow_error, skinned_over_time
    from hairrig_usd.testing.shots import root_rows

    a, b = shot.stages()
    pa, _ = skinned_over_time(a, FRAMES)
    pb, jb = skinned_over_time(b, FRAMES)
    out = {"body_identical": True, "follow": 0.0, "moves": []}
    for mesh in pa:
        hp = shot.result.hair_prims.get(mesh)
        keep = np.arange(pa[mesh].shape[1])
        if hp is not None:
            if hp.vertices is None:
                continue
            keep = np.setdiff1d(keep, hp.vertices)
        out["body_identical"] &= bool(np.array_equal(pa[mesh][:, keep], pb[mesh][:, keep]))
    if shot.head < 0:  # a skeleton of its own: no head joint in it, the hair does not move
        for mesh in shot.result.prims:
            m0 = np.linalg.norm(pa[mesh][-1] - pa[mesh][0], axis=1).mean()
            out["moves"].append(np.linalg.norm(pb[mesh][-1] - pb[mesh][0], axis=1).mean() / m0)
        out["follow"] = float("nan")
        return out
    head = jb[shot.skeleton][1][:, shot.head]
    for mesh, rows in root_rows(shot, pb).items():
        err, disp = follow_error(pb[mesh][:, rows], head)
        ok = disp > 1e-9 * disp.max()
        out["follow"] = max(out["follow"], float((err[ok] / disp[ok]).max()))
        m0 = np.linalg.norm(pa[mesh][-1] - pa[mesh][0], axis=1).mean()
        out["moves"].append(np.linalg.norm(pb[mesh][-1] - pb[mesh][0], axis=1).mean() / m0)
    return out


def _blender(shot, tmp: Path) -> dict:
    from hairrig_usd.testing.pose import skinned_over_time
    from hairrig_usd.testing.shots import blender_import, body_vertices, root_rows

    info, arrays = blender_import(shot.rigged, tmp / f"{shot.name}_rigged.npz")
    _, plain = blender_import(shot.shot, tmp / f"{shot.name}_plain.npz")
    pb, _ = skinned_over_time(shot.stages()[1], [1])
    rows = root_rows(shot, pb)
    heads = arrays["head"]
    rel = np.einsum("fij,jk->fik", heads, np.linalg.inv(heads[0]))
    worst = 0.0
    for mesh, r in rows.items():
        pts = arrays[f"points:{mesh.rsplit('/', 1)[-1]}"].astype(np.float64)
        p0 = pts[0][r]
        carried = np.einsum("fij,nj->fni", rel[:, :3, :3], p0) + rel[:, None, :3, 3]
        err = np.linalg.norm(pts[:, r] - carried, axis=2).max(axis=1)
        disp = np.linalg.norm(carried - p0[None], axis=2).max(axis=1)
        ok = disp > 1e-9 * disp.max()
        worst = max(worst, float((err[ok] / disp[ok]).max()))
    body = 0.0  # every vertex that is not hair, whole meshes and the rest of mixed ones
    hair_of = {p.rsplit("/", 1)[-1]: shot.result.hair_prims[p] for p in shot.result.prims}
    for k, keep in body_vertices(plain, hair_of):
        body = max(body, float(np.abs(plain[k][:, keep] - arrays[k][:, keep]).max()))
    return {"armatures": len(info["armatures"]), "follow": worst, "body_diff": body}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--no-blender", action="store_true", help="skip Blender (and Seed-san)")
    args = ap.parse_args(argv)
    if (absent := data_absent("characters", CHARACTERS)) is not None:
        return absent
    from hairrig_usd.errors import HairRigError
    from hairrig_usd.testing.character import issue_scene, write_shot
    from hairrig_usd.testing.shots import CharacterShot, godette_shot, seedsan_shot

    has_bpy = importlib.util.find_spec("bpy") is not None and not args.no_blender
    failures: list[str] = []
    rows_sel, rows_rig = [], []
    results = []
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        builds = []
        if has_bpy:
            builds.append(("Seed-san", lambda t, **kw: seedsan_shot(CHARACTERS / "seedsan.fbx",
                                                                    t, **kw)))  # fmt: skip
        builds.append(("Godette", lambda t, **kw: godette_shot(CHARACTERS / "godette.vrm", t,
                                                               **kw)))  # fmt: skip

        def issue(t: Path, **kw):
            import hairrig_usd

            parts, extra, _ = issue_scene()
            src = write_shot(t / "shot.usda", parts, extra)
            result = hairrig_usd.rig(src, **kw)
            sk = result.report["skeleton"]
            head = 4 if sk["mode"] == "character" else -1
            return CharacterShot("issue", src, result.output, result, "/Char/Skel", head)

        builds.append(("issue 13 scene (hand-built)", issue))
        for label, build in builds:
            for own in (False, True):
                t = tmp / f"{label.split()[0]}_{own}"
                t.mkdir()
                try:
                    shot = build(t, own_skeleton=own)
                    u = _usdskel(shot)
                    b = _blender(shot, t) if has_bpy and not own else None
                except HairRigError as exc:
                    if not own:  # the default must rig every character
                        failures.append(f"{label}: {exc.one_line()}")
                        continue
                    # a skeleton of its own cannot keep the other faces' weights: refused
                    rows_rig.append([label, "--own-skeleton", f"refused (exit {exc.exit_code})",
                                     exc.one_line().split(": ", 2)[-1][:60] + "..."])  # fmt: skip
                    continue
                except Exception as exc:  # a failed row is reported, not hidden
                    failures.append(f"{label} own={own}: {type(exc).__name__}: {exc}")
                    continue
                rep = shot.result.report
                sk = rep["skeleton"]
                if not own:
                    for v in rep["selection"]:
                        rows_sel.append([label, v["prim"], "yes" if v["chosen"] else "no",
                                         f"{v['hair_faces']}/{v['faces']}",
                                         "; ".join(v["reasons"])])  # fmt: skip
                rows_rig.append([
                    label, "--own-skeleton" if own else "default", sk["mode"],
                    sk.get("head_joint", "").rsplit("/", 1)[-1] + (
                        f" ({sk['head_found_by']})" if "head_found_by" in sk else ""),
                    rep["chains"], rep["joints"],
                    f"{sk.get('joints_before', '-')} -> {sk['joints']}",
                    u["follow"], ", ".join(f"{m:.2f}" for m in u["moves"]),
                    u["body_identical"],
                    "-" if b is None else b["follow"],
                    "-" if b is None else f"{b['armatures']} / {b['body_diff']:.1e}",
                ])  # fmt: skip
                results.append({"character": label, "own_skeleton": own, "report": rep,
                                "usdskel": u, "blender": b})  # fmt: skip
    print("Prims chosen and why\n")
    print(fmt_table(["character", "prim", "chosen", "hair faces", "why"], rows_sel))
    print("\nChains, joints and how the hair follows the head (every frame of the shot)\n")
    print(fmt_table(["character", "run", "skeleton", "head joint", "chains", "hair joints",
                     "skeleton joints", "follow error (UsdSkel)", "hair moves",
                     "body identical", "follow error (Blender)",
                     "Blender armatures / body's largest difference"],
                    rows_rig))  # fmt: skip
    write_json(OUT / "characters.json", {"rows": results})
    return exit_status("characters", failures)


if __name__ == "__main__":
    raise SystemExit(main())
