# Renders frames of a walk .glb (Blender workbench, side view following the hips) side by side
# in one PNG, to look at a retargeted walk. Exits 1 when a frame shows no figure (under 1 % of its
# pixels differ from the background), so that a test can rely on the picture.
# usage: blender -b --factory-startup --python-exit-code 1 --python render_walk.py -- WALK.glb OUT.png [--front] FRAME...
import sys

import numpy

numpy.bool = bool

import bpy  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:]
front = "--front" in argv
argv = [a for a in argv if a != "--front"]
path, out, frames = argv[0], argv[1], [int(f) for f in argv[2:]]
for o in list(bpy.data.objects):
    bpy.data.objects.remove(o)
bpy.ops.import_scene.gltf(filepath=path)
scene = bpy.context.scene
scene.render.engine = "BLENDER_WORKBENCH"
scene.render.resolution_x, scene.render.resolution_y = 320, 480
scene.render.fps = 30
arm = [o for o in scene.objects if o.type == "ARMATURE"][0]
cam_data = bpy.data.cameras.new("cam")
cam_data.type = "ORTHO"
cam_data.ortho_scale = 2.4
cam = bpy.data.objects.new("cam", cam_data)
scene.collection.objects.link(cam)
scene.camera = cam
import os  # noqa: E402
tiles = []
for i, f in enumerate(frames):
    scene.frame_set(f)
    bpy.context.view_layer.update()
    hips = arm.matrix_world @ arm.pose.bones[0].head
    # glTF +X (Blender +X) is the walker's left on a line along +Z (Blender -Y): look from +X.
    if front:  # from ahead of a walker going along glTF +Z (Blender -Y)
        cam.location = (hips.x, hips.y - 6.0, 1.0)
        cam.rotation_euler = (1.5708, 0.0, 0.0)
    else:
        cam.location = (hips.x + 6.0, hips.y, 1.0)
        cam.rotation_euler = (1.5708, 0.0, 1.5708)
    scene.render.filepath = f"{out}.{i}.png"
    bpy.ops.render.render(write_still=True)
    tiles.append(scene.render.filepath)
imgs = [bpy.data.images.load(t) for t in tiles]
w, h = imgs[0].size
big = bpy.data.images.new("strip", w * len(imgs), h)
px = numpy.zeros((h, w * len(imgs), 4), dtype=numpy.float32)
for i, im in enumerate(imgs):
    px[:, i * w:(i + 1) * w, :] = numpy.array(im.pixels[:], dtype=numpy.float32).reshape(h, w, 4)
for i in range(len(imgs)):
    tile = px[:, i * w:(i + 1) * w, :3]
    background = numpy.median(tile.reshape(-1, 3), axis=0)
    figure = (numpy.abs(tile - background).sum(axis=2) > 0.05).mean()
    print(f"frame {frames[i]}: figure covers {100 * figure:.1f} % of the picture")
    if figure < 0.01:
        raise SystemExit(f"frame {frames[i]}: no figure in the picture")
big.pixels = px.ravel()
big.filepath_raw = out
big.file_format = "PNG"
big.save()
for t in tiles:
    os.remove(t)
