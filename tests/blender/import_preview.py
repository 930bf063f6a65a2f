"""Run inside Blender's Python (``python import_preview.py LAYER OUT.json``): import a preview
layer with Blender's USD importer and report every bone's world head and tail per frame."""

import json
import sys

import bpy


def main(layer: str, out: str) -> None:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.wm.usd_import(filepath=layer, import_skeletons=True)
    scene = bpy.context.scene
    arms = [o for o in bpy.data.objects if o.type == "ARMATURE"]
    report = {
        "armatures": [a.name for a in arms],
        "frame_start": scene.frame_start,
        "frame_end": scene.frame_end,
        "frames": {},
    }
    if arms:
        arm = arms[0]
        report["action"] = bool(arm.animation_data and arm.animation_data.action)
        for f in (1, 12, 24):
            scene.frame_set(f)
            report["frames"][str(f)] = {
                pb.name: [list(arm.matrix_world @ pb.head), list(arm.matrix_world @ pb.tail)]
                for pb in arm.pose.bones
            }
    with open(out, "w", encoding="utf-8") as fh:
        json.dump(report, fh)


if __name__ == "__main__":
    main(*sys.argv[1:3])
