# Builds a rigged humanoid no one here wrote: Blender's own human metarig (Rigify add-on), a body
# mesh skinned to it with Blender's automatic weights, exported to .glb. Optionally in A-pose
# (arms lowered 40 degrees) and with a centimetre armature (object scale 0.01, bones x100).
# usage: blender -b --factory-startup --python-exit-code 1 --python make_rig.py -- OUT.glb [--a-pose] [--cm]
import math
import sys

import numpy

numpy.bool = bool  # Debian's Blender 3.4 glTF exporter still uses np.bool

import addon_utils  # noqa: E402
import bpy  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:]
out = argv[0]
a_pose = "--a-pose" in argv
cm = "--cm" in argv
bpy.ops.wm.read_factory_settings(use_empty=True)
if "--not-human" in argv:
    # An armature of two bones skinning a cube: a rig, but nothing like a humanoid.
    bpy.ops.object.armature_add()
    arm = bpy.context.active_object
    bpy.ops.object.mode_set(mode="EDIT")
    tail = arm.data.edit_bones.new("tail")
    tail.head, tail.tail = (0, 0, 1), (0, 0, 2)
    tail.parent = arm.data.edit_bones["Bone"]
    bpy.ops.object.mode_set(mode="OBJECT")
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=(0, 0, 1))
    cube = bpy.context.active_object
    cube.select_set(True)
    arm.select_set(True)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.parent_set(type="ARMATURE_AUTO")
    bpy.ops.export_scene.gltf(filepath=out, export_format="GLB", export_animations=False)
    sys.exit(0)
addon_utils.enable("rigify", default_set=True)
bpy.ops.object.armature_basic_human_metarig_add()
rig = bpy.context.active_object
rig.name = "metarig"
if a_pose:
    bpy.ops.object.mode_set(mode="EDIT")
    eb = rig.data.edit_bones
    for side, sign in (("L", 1.0), ("R", -1.0)):
        # Lower the whole arm about the shoulder joint (the head of upper_arm), in the XZ plane.
        pivot = eb["upper_arm." + side].head.copy()
        a = math.radians(-40.0) * sign

        def turned(v):
            p = v - pivot
            x = p.x * math.cos(a) - p.z * math.sin(a)
            z = p.x * math.sin(a) + p.z * math.cos(a)
            p.x, p.z = x, z
            return p + pivot
        # New places from the old ones first: connected bones share a head and a tail.
        names = [n + "." + side for n in ("upper_arm", "forearm", "hand")]
        moved = {n: (turned(eb[n].head.copy()), turned(eb[n].tail.copy())) for n in names}
        for n in names:
            eb[n].head, eb[n].tail = moved[n]
    bpy.ops.object.mode_set(mode="OBJECT")
# A body: one capsule per bone, joined into one mesh, skinned with automatic weights.
parts = []
for b in rig.data.bones:
    head = rig.matrix_world @ b.head_local
    tail = rig.matrix_world @ b.tail_local
    length = (tail - head).length
    if length < 1e-4:
        continue
    r = 0.06 if "thigh" in b.name or "spine" in b.name else 0.04
    bpy.ops.mesh.primitive_cylinder_add(vertices=10, radius=r, depth=length,
                                        location=(head + tail) / 2)
    c = bpy.context.active_object
    c.rotation_mode = "QUATERNION"
    c.rotation_quaternion = (tail - head).to_track_quat("Z", "Y")
    parts.append(c)
bpy.ops.object.select_all(action="DESELECT")
for p in parts:
    p.select_set(True)
bpy.context.view_layer.objects.active = parts[0]
bpy.ops.object.join()
body = bpy.context.active_object
body.name = "body"
mat = bpy.data.materials.new("skin")
mat.diffuse_color = (0.8, 0.6, 0.5, 1.0)
body.data.materials.append(mat)
if cm:
    # A centimetre armature: bones 100 times longer, the object scaled by 0.01.
    for o in (rig, body):
        o.scale = (100.0, 100.0, 100.0)
    bpy.ops.object.select_all(action="DESELECT")
    for o in (rig, body):
        o.select_set(True)
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.transform_apply(location=False, rotation=False, scale=True)
    for o in (rig, body):
        o.scale = (0.01, 0.01, 0.01)
bpy.ops.object.select_all(action="DESELECT")
body.select_set(True)
rig.select_set(True)
bpy.context.view_layer.objects.active = rig
bpy.ops.object.parent_set(type="ARMATURE_AUTO")
bpy.ops.export_scene.gltf(filepath=out, export_format="GLB", export_animations=False)
print("wrote", out, "bones:", len(rig.data.bones))
