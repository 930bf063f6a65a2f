"""Run inside Blender's Python (``python import_shot.py LAYER OUT.npz [BONE]``): import a shot
(or a rig layered over it) with Blender's USD importer, play it and save, per frame, every
mesh's evaluated world points (``points:<object>``, (frames, n, 3)) and the head bone's deform
matrix (``head``, (frames, 4, 4), world, column vectors); with BONE, also the points at the
first frame with that bone turned 40 degrees about its X (``posed:<object>``). ``info`` holds
JSON: the armatures, each bone's parent, the frame range."""

import json
import math
import sys

import bpy
import numpy as np


def main(layer: str, out: str, bone: str = "") -> None:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.wm.usd_import(filepath=layer, import_skeletons=True)
    scene = bpy.context.scene
    arms = [o for o in bpy.data.objects if o.type == "ARMATURE"]
    meshes = [o for o in bpy.data.objects if o.type == "MESH"]
    arm = arms[0]
    head = next(b for b in arm.data.bones if b.name.lower() in ("head", "head_armature"))
    info = {
        "armatures": [a.name for a in arms],
        "parents": {b.name: b.parent.name if b.parent else None for b in arm.data.bones},
        "head": head.name,
        "frames": [scene.frame_start, scene.frame_end],
        "modifiers": {
            o.name: [m.object.name for m in o.modifiers if m.type == "ARMATURE"] for o in meshes
        },
    }

    def points() -> dict:
        dg = bpy.context.evaluated_depsgraph_get()
        got = {}
        for ob in meshes:
            ev = ob.evaluated_get(dg)
            me = ev.to_mesh()
            co = np.empty(len(me.vertices) * 3, np.float64)
            me.vertices.foreach_get("co", co)
            m = np.array(ev.matrix_world)
            got[ob.name] = co.reshape(-1, 3) @ m[:3, :3].T + m[:3, 3]
            ev.to_mesh_clear()
        return got

    frames = range(scene.frame_start, scene.frame_end + 1)
    per: dict = {o.name: [] for o in meshes}
    heads = []
    for f in frames:
        scene.frame_set(f)
        for k, v in points().items():
            per[k].append(v)
        pb = arm.pose.bones[head.name]
        to_arm = arm.matrix_world
        deform = to_arm @ pb.matrix @ head.matrix_local.inverted() @ to_arm.inverted()
        heads.append(np.array(deform))
    arrays = {f"points:{k}": np.asarray(v, np.float32) for k, v in per.items()}
    arrays["head"] = np.asarray(heads)
    if bone:
        scene.frame_set(scene.frame_start)
        pb = arm.pose.bones[bone]
        pb.rotation_mode = "XYZ"
        pb.rotation_euler = (math.radians(40.0), 0.0, 0.0)
        bpy.context.view_layer.update()
        for k, v in points().items():
            arrays[f"posed:{k}"] = np.asarray(v, np.float32)
        info["posed"] = bone
    arrays["info"] = np.array(json.dumps(info))
    np.savez(out, **arrays)


if __name__ == "__main__":
    main(*sys.argv[1:4])
