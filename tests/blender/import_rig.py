"""Run inside Blender's Python (``python import_rig.py LAYER BONE[,BONE...] OUT.json``): import a
rig layer with Blender's own USD importer, pose the bones, and report what Blender made of it."""

import json
import math
import sys

import bpy


def main(layer: str, bone_name: str, out: str) -> None:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.wm.usd_import(filepath=layer, import_skeletons=True)
    arms = [o for o in bpy.data.objects if o.type == "ARMATURE"]
    meshes = [o for o in bpy.data.objects if o.type == "MESH"]
    report = {"armatures": [a.name for a in arms], "meshes": {}}
    if arms:
        report["bones"] = [b.name for b in arms[0].data.bones]
    dg = bpy.context.evaluated_depsgraph_get()

    def world_points(ob):
        ev = ob.evaluated_get(dg)
        me = ev.to_mesh()
        pts = [list(ev.matrix_world @ v.co) for v in me.vertices]
        ev.to_mesh_clear()
        return pts

    for ob in meshes:
        groups = {g.index: g.name for g in ob.vertex_groups}
        weighted = sum(1 for v in ob.data.vertices if any(g.weight > 0 for g in v.groups))
        report["meshes"][ob.name] = {
            "vertices": len(ob.data.vertices),
            "weighted": weighted,
            "groups": sorted(groups.values()),
            "armature_modifiers": [m.name for m in ob.modifiers if m.type == "ARMATURE"],
            "rest": world_points(ob),
        }
    posed = [b for b in bone_name.split(",") if arms and b in arms[0].pose.bones]
    report["posed_bones"] = posed
    if posed:
        for name in posed:
            pb = arms[0].pose.bones[name]
            pb.rotation_mode = "XYZ"
            pb.rotation_euler = (math.radians(40.0), 0.0, 0.0)
        bpy.context.view_layer.update()
        dg = bpy.context.evaluated_depsgraph_get()
        for ob in meshes:
            report["meshes"][ob.name]["posed"] = world_points(ob)
    with open(out, "w", encoding="utf-8") as f:
        json.dump(report, f)


if __name__ == "__main__":
    main(*sys.argv[1:4])
