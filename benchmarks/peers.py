"""Peers, scored by the same metric code as the rigger: skeletor's skeletons, Blender's bone heat.

* **skeletor** (``pip install skeletor``): wavefront and TEASAR skeletons of the (welded,
  triangulated) hair mesh, split into unbranched chains at every branch node, each chain rooted
  at its end nearer the head; every vertex bound rigidly to the joint of the skeleton node
  skeletor maps it to. Written with :mod:`benchmarks.rigio` and scored with
  :mod:`benchmarks.metrics` like any rig.
* **Blender bone heat** (``pip install bpy==5.0.1``, CPython 3.11): our own chains as an armature,
  the mesh parented with automatic weights, in a separate process; its vertex-group weights are
  written over the same skeleton and scored for leak, and its time is set beside our weights
  phase.

Run ``python -m benchmarks.peers`` for the Blender comparison table (skeletor's rows are in
``benchmarks.quality`` and ``benchmarks.real``); ``--smoke`` for a quick run.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks import metrics, rigio

OUT = Path(__file__).resolve().parent / "out"
SKELETOR_METHODS = ("wavefront", "teasar")


def skeletor_available() -> str | None:
    """``None`` when skeletor imports, else why not."""
    try:
        import skeletor  # noqa: F401
    except Exception as exc:  # any import failure means the peer cannot run
        return f"skeletor does not import: {type(exc).__name__}: {exc}"
    return None


def weld(points: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Welded points and the ``(n,)`` map original -> welded (vertices within ``tol`` merge)."""
    key = np.round(points / tol).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return points[first], inverse.ravel()


def triangles(face_counts: np.ndarray, face_indices: np.ndarray) -> np.ndarray:
    """Fan-triangulate USD faces: ``(t, 3) int``."""
    off = np.concatenate([[0], np.cumsum(face_counts)[:-1]])
    tris = []
    for k in range(3, int(face_counts.max(initial=3)) + 1):
        sel = face_counts == k
        if not sel.any():
            continue
        base = off[sel]
        for j in range(1, k - 1):
            tris.append(
                np.stack(
                    [face_indices[base], face_indices[base + j], face_indices[base + j + 1]], axis=1
                )
            )
    return np.concatenate(tris) if tris else np.zeros((0, 3), np.int64)


def split_chains(
    nodes: np.ndarray, edges: np.ndarray, head: np.ndarray
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Cut a skeleton graph into unbranched chains at nodes of degree != 2.

    Returns the chains' node indices (root = the end nearer ``head`` first) and positions.
    """
    n = len(nodes)
    adj: list[list[int]] = [[] for _ in range(n)]
    for a, b in edges:  # skeleton edges: a few thousand
        if a != b:
            adj[int(a)].append(int(b))
            adj[int(b)].append(int(a))
    deg = np.array([len(a) for a in adj])
    seen_edge: set[tuple[int, int]] = set()
    chains: list[list[int]] = []
    starts = [i for i in range(n) if deg[i] != 2 and deg[i] > 0]
    for s in starts:
        for nb in adj[s]:
            if (min(s, nb), max(s, nb)) in seen_edge:
                continue
            path, prev, cur = [s], s, nb
            seen_edge.add((min(s, nb), max(s, nb)))
            while True:
                path.append(cur)
                if deg[cur] != 2:
                    break
                nxt = adj[cur][0] if adj[cur][0] != prev else adj[cur][1]
                seen_edge.add((min(cur, nxt), max(cur, nxt)))
                prev, cur = cur, nxt
            chains.append(path)
    # closed loops (every node of degree 2) are cut at the node nearest the head
    for i in range(n):
        if deg[i] == 2 and all((min(i, j), max(i, j)) not in seen_edge for j in adj[i]):
            loop, prev, cur = [i], i, adj[i][0]
            seen_edge.add((min(i, cur), max(i, cur)))
            while cur != i:
                loop.append(cur)
                nxt = adj[cur][0] if adj[cur][0] != prev else adj[cur][1]
                seen_edge.add((min(cur, nxt), max(cur, nxt)))
                prev, cur = cur, nxt
            chains.append(loop)
    out_idx, out_pts = [], []
    for c in chains:
        c = np.asarray(c)
        if np.linalg.norm(nodes[c[-1]] - head) < np.linalg.norm(nodes[c[0]] - head):
            c = c[::-1]
        out_idx.append(c)
        out_pts.append(nodes[c])
    return out_idx, out_pts


def skeletor_rig(
    points: np.ndarray,
    face_counts: np.ndarray,
    face_indices: np.ndarray,
    head: np.ndarray,
    method: str = "wavefront",
) -> tuple[list[np.ndarray], np.ndarray, float]:
    """Chains, the skeleton joint of each original vertex ``(n,) int`` and skeletor's seconds."""
    import skeletor as sk
    import trimesh

    diag = float(np.linalg.norm(np.ptp(points, axis=0)))
    welded, vmap = weld(points, 1e-5 * diag)
    tris = vmap[triangles(face_counts, face_indices)]
    tris = tris[
        (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])
    ]
    mesh = trimesh.Trimesh(welded, tris, process=False)
    t0 = time.perf_counter()
    if method == "wavefront":
        skel = sk.skeletonize.by_wavefront(mesh, waves=1, step_size=1, progress=False)
    elif method == "teasar":
        skel = sk.skeletonize.by_teasar(mesh, inv_dist=0.02 * diag, progress=False)
    else:
        raise ValueError(method)
    seconds = time.perf_counter() - t0
    node_idx, chains = split_chains(np.asarray(skel.vertices), np.asarray(skel.edges), head)
    keep = [k for k, c in enumerate(chains) if len(c) >= 2]
    node_idx = [node_idx[k] for k in keep]
    chains = [chains[k] for k in keep]
    starts = rigio.chain_starts(chains)
    node_joint = np.zeros(len(skel.vertices), np.int64)  # hub when a node is on no chain
    for st, c in zip(starts[::-1], node_idx[::-1]):  # first chain wins at branch nodes
        node_joint[c] = st + np.arange(len(c))
    mesh_map = np.asarray(skel.mesh_map, np.int64)
    return chains, node_joint[mesh_map[vmap]], seconds


def rig_with_skeletor(
    source: Path,
    output: Path,
    hair_points,
    face_counts,
    face_indices,
    layout,
    head,
    method,
    skel_root: str = "/Hair",
) -> dict:
    """Rig with skeletor and write the layer; ``layout``: prim path -> vertex range."""
    t0 = time.perf_counter()
    chains, joint, sk_seconds = skeletor_rig(hair_points, face_counts, face_indices, head, method)
    weights = {p: rigio.rigid_weights(hi - lo, joint[lo:hi]) for p, (lo, hi) in layout.items()}
    rigio.write_rig(source, output, chains, weights, head, skel_root=skel_root)
    return {"seconds": time.perf_counter() - t0, "skeletonize_seconds": sk_seconds}


# ----------------------------------------------------------------------------- Blender


def blender_available() -> str | None:
    """``None`` when ``bpy`` imports in a subprocess, else why not."""
    try:
        r = subprocess.run(
            [sys.executable, "-c", "import bpy; print(bpy.app.version_string)"],
            capture_output=True,
            text=True,
            timeout=120,
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"bpy cannot start: {exc}"
    if r.returncode != 0:
        tail = (r.stderr.strip().splitlines() or ["?"])[-1]
        return f"bpy does not import ({tail}); needs `pip install bpy==5.0.1` on CPython 3.11"
    return None


_BLENDER_SCRIPT = r"""
import json, sys, time
import bpy
from mathutils import Matrix, Vector

job = json.load(open(sys.argv[-1]))
bpy.ops.wm.read_factory_settings(use_empty=True)
mesh = bpy.data.meshes.new("hair")
pts = job["points"]
faces = job["faces"]
mesh.from_pydata(pts, [], faces)
mesh.update()
obj = bpy.data.objects.new("hair", mesh)
bpy.context.scene.collection.objects.link(obj)
arm = bpy.data.armatures.new("rig")
ao = bpy.data.objects.new("rig", arm)
bpy.context.scene.collection.objects.link(ao)
bpy.context.view_layer.objects.active = ao
bpy.ops.object.mode_set(mode="EDIT")
names = []
for ci, chain in enumerate(job["chains"]):
    parent = None
    for i in range(len(chain) - 1):
        b = arm.edit_bones.new(f"c{ci}_{i}")
        b.head = Vector(chain[i]); b.tail = Vector(chain[i + 1])
        if parent is not None:
            b.parent = parent; b.use_connect = True
        parent = b
        names.append((b.name, ci, i))
bpy.ops.object.mode_set(mode="OBJECT")
bpy.ops.object.select_all(action="DESELECT")
obj.select_set(True); ao.select_set(True)
bpy.context.view_layer.objects.active = ao
t0 = time.perf_counter()
bpy.ops.object.parent_set(type="ARMATURE_AUTO")
seconds = time.perf_counter() - t0
groups = {g.index: g.name for g in obj.vertex_groups}
rows = []
for v in mesh.vertices:
    rows.append([[groups[g.group], g.weight] for g in v.groups if g.weight > 0])
json.dump({"seconds": seconds, "weights": rows}, open(job["out"], "w"))
"""


def blender_bone_heat(
    points: np.ndarray, face_counts: np.ndarray, face_indices: np.ndarray, chains
) -> tuple[list[list[tuple[int, int, float]]], float]:
    """Blender's automatic weights for ``chains`` (bone i of chain c = ``c{c}_{i}``).

    Returns, per original vertex, ``(chain, bone, weight)`` triples and Blender's seconds for
    ``parent_set(type="ARMATURE_AUTO")`` alone. The mesh is welded first (as Blender users
    would merge by distance) and the weights copied back to every original vertex.
    """
    diag = float(np.linalg.norm(np.ptp(points, axis=0)))
    welded, vmap = weld(points, 1e-5 * diag)
    faces = []
    off = np.concatenate([[0], np.cumsum(face_counts)])
    fi = vmap[face_indices]
    for k in range(len(face_counts)):  # peer input only; Blender itself loops far more
        f = fi[off[k] : off[k + 1]]
        if len(np.unique(f)) == len(f) >= 3:
            faces.append([int(x) for x in f])
    with tempfile.TemporaryDirectory() as tmp:
        job = Path(tmp) / "job.json"
        out = Path(tmp) / "out.json"
        script = Path(tmp) / "heat.py"
        script.write_text(_BLENDER_SCRIPT)
        job.write_text(
            json.dumps(
                {
                    "points": welded.tolist(),
                    "faces": faces,
                    "chains": [np.asarray(c, float).tolist() for c in chains],
                    "out": str(out),
                }
            )
        )
        r = subprocess.run(
            [sys.executable, str(script), str(job)], capture_output=True, text=True, timeout=1800
        )
        if r.returncode != 0 or not out.exists():
            raise RuntimeError(f"Blender failed: {r.stderr[-2000:]}")
        res = json.loads(out.read_text())
    per_welded = []
    for row in res["weights"]:
        trip = []
        for name, wt in row:
            c, i = name[1:].split("_")
            trip.append((int(c), int(i), float(wt)))
        per_welded.append(trip)
    return [per_welded[k] for k in vmap], float(res["seconds"])


def heat_weights_to_skeleton(triples, chains, k: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """``(n, k)`` skeleton indices/weights (heaviest first, normalised) from bone triples.

    Bone ``i`` of a chain is driven by its head joint, so it maps to joint ``start + i``;
    vertices Blender left without weights go to the hub joint 0 (rigid), as UsdSkel would.
    """
    starts = rigio.chain_starts(chains)
    n = len(triples)
    idx = np.zeros((n, k), np.int64)
    w = np.zeros((n, k))
    for v, trip in enumerate(triples):  # peer output, once per run
        trip = sorted(trip, key=lambda t: -t[2])[:k]
        if not trip:
            w[v, 0] = 1.0
            continue
        tot = sum(t[2] for t in trip)
        for j, (c, i, wt) in enumerate(trip):
            idx[v, j] = starts[c] + i
            w[v, j] = wt / tot
    return idx, w


def raw_influence_counts(triples) -> np.ndarray:
    return np.array([len(t) for t in triples])


# ----------------------------------------------------------------------------- main


def _rig_ours(src: Path, out: Path, report: Path) -> dict | None:
    from benchmarks.common import run_rigger

    return run_rigger(src, out, report)


def main(argv: list[str] | None = None) -> int:
    from benchmarks.common import exit_status, fmt_table, rigger_available, write_json
    from hairrig_usd.testing.synth import make_hair
    from hairrig_usd.testing.usdstage import write_stage

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--smoke", action="store_true", help="one small case")
    ap.add_argument("--strands", type=int, default=60)
    args = ap.parse_args(argv)
    OUT.mkdir(exist_ok=True)
    why_blender = blender_available()
    why_rigger = rigger_available()
    cases = [
        (
            "mixed",
            dict(
                kinds=("ribbon", "card", "tube", "tube_tip", "flat_bundle"),
                n_strands=8 if args.smoke else args.strands,
                seed=0,
            ),
        )
    ]
    rows, results = [], []
    # Blender is an optional peer (not run without bpy); the rigger not running is a failure:
    # the oracle's chains would stand in for ours.
    failures = [f"hairrig not run (oracle chains used): {why_rigger}"] if why_rigger else []
    for name, kw in cases:
        hair = make_hair(**kw)
        work = OUT / "peers"
        work.mkdir(exist_ok=True)
        src = write_stage(work / f"{name}.usda", hair)
        layout = metrics.synth_layout(hair)
        # our chains (the rigger's when it runs, else the oracle's) and our weights
        if why_rigger is None:
            rep = _rig_ours(src, work / f"{name}.hairrig.usda", work / f"{name}.report.json")
            ours = metrics.read_rig(work / f"{name}.hairrig.usda")
            chains = [ours.chain_points(c) for c in range(len(ours.chains))]
            our_weights_s = sum(p["seconds"].get("weights", 0.0) for p in rep["prims"])
            label = "hairrig"
        else:
            from benchmarks.oracle import oracle_rig

            chains, w = oracle_rig(hair)
            rigio.write_rig(src, work / f"{name}.oracle.usda", chains, w, hair.head_center)
            ours = metrics.read_rig(work / f"{name}.oracle.usda")
            our_weights_s = float("nan")
            label = "oracle"
        s_ours = metrics.score_synthetic(ours, hair, layout)["summary"]
        rows.append(
            [
                name,
                f"{label} weights",
                s_ours["leak_max"],
                s_ours["leak_mean"],
                s_ours["foreign_main_share"],
                s_ours["unweighted"],
                s_ours["influences_max"],
                our_weights_s,
                "",
            ]
        )
        if why_blender is None:
            try:
                triples, secs = blender_bone_heat(
                    hair.points, hair.face_counts, hair.face_indices, chains
                )
            except Exception as exc:
                rows.append([name, "blender bone heat", *[""] * 6, f"failed: {exc}"[:80]])
                failures.append(f"{name} blender bone heat: {exc}")
                continue
            idx, w = heat_weights_to_skeleton(triples, chains)
            raw = raw_influence_counts(triples)
            out = work / f"{name}.blender.usda"
            rigio.write_rig(src, out, chains, {p: (idx, w) for p in layout}, hair.head_center)
            s_bl = metrics.score_synthetic(metrics.read_rig(out), hair, layout)["summary"]
            rows.append(
                [
                    name,
                    "blender bone heat",
                    s_bl["leak_max"],
                    s_bl["leak_mean"],
                    s_bl["foreign_main_share"],
                    int((raw == 0).sum()),
                    int(raw.max()),
                    secs,
                    "on the same chains",
                ]
            )
            results.append({"case": name, "ours": s_ours, "blender": s_bl, "blender_s": secs})
        else:
            rows.append([name, "blender bone heat", *[""] * 6, why_blender])
    head = [
        "case",
        "weights",
        "leak max",
        "leak mean",
        "foreign",
        "unweighted",
        "infl max",
        "seconds",
        "note",
    ]
    print(fmt_table(head, rows))
    write_json(
        OUT / ("peers_smoke.json" if args.smoke else "peers.json"),
        {
            "rows": rows,
            "head": head,
            "results": results,
            "rigger": why_rigger or "ok",
            "blender": why_blender or "ok",
        },
    )
    return exit_status("peers", failures)


if __name__ == "__main__":
    raise SystemExit(main())
