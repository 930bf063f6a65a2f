"""Where the rigger goes wrong on realistic hair: each phase's result attributed to the true locks.

Runs ``hairrig_usd.pipeline.run`` in-process (default parameters, as ``usdrig --all``) on heads of
``hairrig_usd.testing.realistic`` and reports, per lock kind:

* preprocess: share of the lock's triangles paired into quads, share set aside as duplicates;
* belts: belts per lock, the share of those belts of one or two faces, belts shared with
  another lock (a belt running from a bang into the cap, say);
* pillars: the share of the lock's faces inside a pillar;
* chains: chains owning the lock's quads per truth chain, the share of the lock's faces left
  rigid on the hub, the longest chain over the lock's length, chains whose root end is the
  truth tip end, and how far the head estimate is from the true head centre (head radii).

    python -m benchmarks.realistic_diagnose [--seeds 0,1] [--styles open_tube,...]

Prints a Markdown table and writes ``benchmarks/out/realistic_diagnose.json``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks.common import OUT, fmt_table, write_json
from benchmarks.metrics import project
from hairrig_usd.testing import realistic as R

SPACES = ("vrm", "zup_cm", "mmd")


def diagnose(hair) -> tuple[list[dict], dict]:
    """Per-lock phase figures of one head, and head-level facts."""
    from hairrig_usd.params import ChainParams, RigParams
    from hairrig_usd.pipeline import run

    meshes = hair.meshes()
    # the head's own up axis, as usdrig reads it from the stage: a Z-up or MMD head rigged
    # with the default +Y falls into fragments and the figures would describe those
    params = RigParams(chains=ChainParams(up=tuple(float(u) for u in hair.up)))
    t0 = time.perf_counter()
    rig = run(meshes, params)
    seconds = time.perf_counter() - t0
    fl_all = hair.face_lock()
    rows = {i: _empty(lk) for i, lk in enumerate(hair.locks)}
    for p, mr in zip(hair.prims, rig.meshes):
        f0, f1 = p.faces
        flock = fl_all[f0:f1]  # original face -> lock
        q = mr.quads
        fq = q.face_quad
        # quad -> lock: the lock of its first original face
        qlock = flock[q.quad_source[:, 0]]
        paired = q.quad_source[:, 1] >= 0
        belt_of = mr.belts.face_belt
        belt_size = np.bincount(belt_of[belt_of >= 0], minlength=len(mr.belts.belts))
        in_pillar = np.zeros(len(q.quads), bool)
        bp = mr.pillars.belt_pillar
        ok = belt_of >= 0
        in_pillar[ok] = bp[belt_of[ok]] >= 0
        qc = mr.chains.quad_chain
        for li in np.unique(flock):
            r = rows[int(li)]
            faces = flock == li
            r["faces"] += int(faces.sum())
            r["set_aside"] += int((fq[faces] < 0).sum())
            mine = qlock == li
            r["quads"] += int(mine.sum())
            r["paired_faces"] += int(2 * (paired & mine).sum())
            bl = np.unique(belt_of[mine & (belt_of >= 0)])
            r["belts"] += len(bl)
            r["belts_small"] += int((belt_size[bl] <= 2).sum())
            shared = [b for b in bl if len(np.unique(qlock[belt_of == b])) > 1]
            r["belts_shared"] += len(shared)
            r["pillar_quads"] += int((in_pillar & mine).sum())
            r["rigid_quads"] += int(((qc < 0) & mine).sum())
            chains = np.unique(qc[mine & (qc >= 0)])
            lk = hair.locks[int(li)]
            for c in chains:
                ch = mr.chains.chains[int(c)]
                own = int(((qc == c) & mine).sum())
                if own < 0.5 * int((qc == c).sum()):
                    continue  # a chain mostly on another lock counts there
                r["chains"] += 1
                r["kinds"][ch.kind] = r["kinds"].get(ch.kind, 0) + 1
                if lk.rigged and len(ch.joints) >= 2:
                    tc = min(lk.chains, key=lambda t, ch=ch: project(ch.joints, t)[0].mean())
                    _, s = project(ch.joints[[0, -1]], tc)
                    span = abs(float(s[1] - s[0])) / max(lk.length, 1e-12)
                    r["longest"] = max(r["longest"], span)
                    r["reversed"] += int(s[1] < s[0])
    head = {
        "head_error": float(np.linalg.norm(rig.head_center - hair.head_center) / hair.head_radius),
        "root_method": rig.root_method,
        "seconds": seconds,
        "chains": sum(len(m.chains.chains) for m in rig.meshes),
        "faces": hair.n_faces,
    }
    return list(rows.values()), head


def _empty(lk) -> dict:
    return dict(
        kind=lk.kind,
        rigged=lk.rigged,
        truth=len(lk.chains),
        length=lk.length,
        faces=0,
        set_aside=0,
        quads=0,
        paired_faces=0,
        belts=0,
        belts_small=0,
        belts_shared=0,
        pillar_quads=0,
        rigid_quads=0,
        chains=0,
        kinds={},
        longest=0.0,
        reversed=0,
    )


def table(rows: list[dict], heads: list[dict]) -> str:
    out = []
    for kind in [k for k in R.LOCK_KINDS if any(r["kind"] == k for r in rows)]:
        rs = [r for r in rows if r["kind"] == kind]
        tot = {
            k: sum(r[k] for r in rs)
            for k in (
                "faces",
                "set_aside",
                "quads",
                "paired_faces",
                "belts",
                "belts_small",
                "belts_shared",
                "pillar_quads",
                "rigid_quads",
                "chains",
                "truth",
                "reversed",
            )
        }
        kinds: dict[str, int] = {}
        for r in rs:
            for k, v in r["kinds"].items():
                kinds[k] = kinds.get(k, 0) + v
        out.append(
            [
                kind,
                len(rs),
                tot["faces"],
                tot["paired_faces"] / max(tot["faces"], 1),
                tot["set_aside"] / max(tot["faces"], 1),
                tot["belts"] / len(rs),
                tot["belts_small"] / max(tot["belts"], 1),
                tot["belts_shared"] / max(tot["belts"], 1),
                tot["pillar_quads"] / max(tot["quads"], 1),
                tot["rigid_quads"] / max(tot["quads"], 1),
                tot["chains"] / max(tot["truth"], 1) if tot["truth"] else tot["chains"] / len(rs),
                " ".join(f"{k}:{v}" for k, v in sorted(kinds.items())),
                float(np.mean([r["longest"] for r in rs])) if rs[0]["rigged"] else float("nan"),
                tot["reversed"] / max(tot["chains"], 1) if rs[0]["rigged"] else float("nan"),
            ]
        )
    head = [
        "kind",
        "locks",
        "faces",
        "tris paired",
        "set aside",
        "belts/lock",
        "belts <=2 faces",
        "belts shared",
        "in pillars",
        "left rigid",
        "chains/truth",
        "chain kinds",
        "longest chain/lock",
        "chains reversed",
    ]
    text = fmt_table(head, out)
    he = np.array([h["head_error"] for h in heads])
    text += (
        f"\n\nhead estimate off by {np.median(he):.2f} head radii (median; max {he.max():.2f}) "
        f"over {len(heads)} heads"
    )
    return text


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="phase-by-phase diagnosis on realistic hair")
    ap.add_argument("--seeds", default="0,1")
    ap.add_argument("--styles", default=",".join(R.STYLES))
    args = ap.parse_args(argv)
    rows, heads = [], []
    for style in args.styles.split(","):
        for seed in (int(s) for s in args.seeds.split(",")):
            hair = R.make_head(style, seed, space=SPACES[seed % len(SPACES)])
            r, h = diagnose(hair)
            for x in r:
                x["style"] = style
            h.update(style=style, seed=seed, inside=hair.head_inside)
            rows += r
            heads.append(h)
    text = table(rows, heads)
    by_style = {}
    for h in heads:
        by_style.setdefault(h["style"], []).append(h["head_error"])
    text += "\n\n" + fmt_table(
        ["style", "head estimate off (head radii)", "root method"],
        [
            [s, float(np.mean(v)), next(h["root_method"] for h in heads if h["style"] == s)]
            for s, v in by_style.items()
        ],
    )
    print(text)
    write_json(OUT / "realistic_diagnose.json", {"rows": rows, "heads": heads, "table": text})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
