# Blender re-import of files `stride synth` wrote: a glTF (.glb/.gltf) or a BVH. Plays the
# animation at the frames of EXPECTED.json and compares every bone head with engine's forward
# kinematics there. Exits 1 on a mismatch (run with --python-exit-code 1).
# usage: blender -b --factory-startup --python-exit-code 1 --python blender_check.py -- FILE EXPECTED [TOL]
import json
import sys

import numpy

numpy.bool = bool  # Debian's Blender 3.4 glTF importer still uses np.bool (removed in NumPy 1.24)

import bpy  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:]
path, expected_path = argv[0], argv[1]
tol = float(argv[2]) if len(argv) > 2 else 1e-4
with open(expected_path) as f:
    expected = json.load(f)
fps = expected["fps"]
if abs(fps - round(fps)) > 1e-9:
    raise SystemExit("the check needs an integer frame rate")
scene = bpy.context.scene
scene.render.fps = int(round(fps))
scene.render.fps_base = 1.0
for o in list(bpy.data.objects):
    bpy.data.objects.remove(o)
if path.endswith(".bvh"):
    # Debian's Blender 3.4 BVH importer opens files with mode 'rU', which Python 3.11 removed.
    import builtins
    import io_anim_bvh.import_bvh as import_bvh

    import_bvh.open = lambda f, mode="r", *a, **k: builtins.open(f, mode.replace("U", ""), *a, **k)
    bpy.ops.import_anim.bvh(filepath=path, global_scale=0.01, frame_start=0, use_fps_scale=False,
                            update_scene_fps=False, update_scene_duration=True,
                            rotate_mode="NATIVE", axis_forward="-Z", axis_up="Y")
else:
    bpy.ops.import_scene.gltf(filepath=path)
# Blender 3.4's BVH importer keys BVH frame i at scene frame frame_start + i + 1 (checked: with
# frame_start=0, frame 1 holds the first pose); glTF time t is at frame t * fps.
frame_offset = 1 if path.endswith(".bvh") else 0
arms = [o for o in scene.objects if o.type == "ARMATURE"]
if len(arms) != 1:
    raise SystemExit(f"expected one armature, found {len(arms)}")
arm = arms[0]
names = expected["joints"].keys()
missing = [n for n in names if n not in arm.pose.bones]
if missing:
    raise SystemExit(f"bones missing after import: {missing}")
worst, where = 0.0, ""
for k, frame in enumerate(expected["frames"]):
    scene.frame_set(frame + frame_offset)
    bpy.context.view_layer.update()
    for name in names:
        head = arm.matrix_world @ arm.pose.bones[name].head
        got = (head.x, head.z, -head.y)  # Blender Z-up back to glTF/BVH Y-up
        e = expected["joints"][name][k]
        d = sum((a - b) ** 2 for a, b in zip(got, e)) ** 0.5
        if d > worst:
            worst, where = d, f"{name} at frame {frame}"
print(f"{path}: Blender {bpy.app.version_string}: {len(arm.pose.bones)} bones, "
      f"{len(expected['frames'])} frames x {len(names)} joints: max error {worst:.2e} m ({where}), "
      f"bound {tol:g}")
sys.exit(0 if worst <= tol else 1)
