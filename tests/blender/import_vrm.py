"""Run inside Blender's Python (``python import_vrm.py MODEL.vrm OUT.json``): import a VRM with
the VRM Add-on for Blender (package ``bpy-vrm-format``) and report its bones and spring bones."""

import json
import sys

import bpy


def main(path: str, out: str) -> None:
    import addon_utils  # Blender's own module: importable only once bpy is

    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon_utils.enable("io_scene_vrm", default_set=True)
    result = bpy.ops.import_scene.vrm(filepath=path)
    arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
    ext = arm.data.vrm_addon_extension
    sa = ext.vrm0.secondary_animation
    sb = ext.spring_bone1
    meshes = {o.name: sorted(g.name for g in o.vertex_groups) for o in bpy.data.objects
              if o.type == "MESH"}  # fmt: skip
    report = {
        "result": sorted(result),
        "spec": ext.spec_version,
        "bones": [b.name for b in arm.data.bones],
        "parents": {b.name: b.parent.name if b.parent else None for b in arm.data.bones},
        "vrm0_groups": [[b.bone_name for b in g.bones] for g in sa.bone_groups],
        "vrm0_colliders": len(sa.collider_groups),
        "vrm1_springs": [[j.node.bone_name for j in s.joints] for s in sb.springs],
        "vrm1_colliders": len(sb.colliders),
        "vertex_groups": meshes,
    }
    with open(out, "w", encoding="utf-8") as fh:
        json.dump(report, fh)


if __name__ == "__main__":
    main(*sys.argv[1:3])
