"""Run inside Blender's Python (``python make_shot.py MODEL OUT.usda HEAD FRAMES DEGREES``):
import a character (FBX, or glTF/VRM as glTF), key a head turn of DEGREES about the head bone's
own Y over frames 1..FRAMES at 24 fps, and export the shot as UsdSkel the way an artist would
(``export_animation=True, export_armatures=True``)."""

import math
import sys

import bpy


def main(model: str, out: str, head: str, frames: str, degrees: str) -> None:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    if model.lower().endswith(".fbx"):
        bpy.ops.import_scene.fbx(filepath=model)
    else:
        bpy.ops.import_scene.gltf(filepath=model)
    arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
    scene = bpy.context.scene
    scene.render.fps = 24
    scene.frame_start, scene.frame_end = 1, int(frames)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="POSE")
    bone = arm.pose.bones[head]
    bone.rotation_mode = "XYZ"
    for frame, deg in ((1, 0.0), (int(frames), float(degrees))):
        bone.rotation_euler = (0.0, math.radians(deg), 0.0)
        bone.keyframe_insert("rotation_euler", frame=frame)
    bpy.ops.object.mode_set(mode="OBJECT")
    bpy.ops.wm.usd_export(filepath=out, export_animation=True, export_armatures=True)


if __name__ == "__main__":
    main(*sys.argv[1:6])
