# SPDX-License-Identifier: Apache-2.0
"""Renders tests/data/blender_vector_40x30.exr (run by hand, the file is kept):
  blender -b --factory-startup --python-exit-code 1 -P tests/blender/make_vector_fixture.py -- tests/data
A plane 5 units below a camera that looks straight down it (-Z), 40x30 px, Blender's default
lens (36 mm sensor fitted to the width, 50 mm: 40 px cover 3.6 units at 5 units, 11.11 px a
unit). The camera moves linearly: frame 1 at (0, 0.3), frame 2 at (0.5, 0), frame 3 at
(2.0, 1.0); frame 2 is rendered with the Vector pass. A static point at the image centre in
frame 2 stood 5.56 px right and 3.33 px lower on screen in frame 1, and stands 16.67 px left
and 11.11 px lower in frame 3: the answers tests/reprojection_test.cpp checks."""
import os
import sys

import bpy

out = os.path.abspath(sys.argv[sys.argv.index("--") + 1])
scene = bpy.context.scene
for o in list(bpy.data.objects):
    bpy.data.objects.remove(o, do_unlink=True)
bpy.ops.mesh.primitive_plane_add(size=20, location=(0, 0, 0))
cam = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
scene.collection.objects.link(cam)
scene.camera = cam
cam.rotation_euler = (0, 0, 0)
for frame, x, y in [(1, 0.0, 0.3), (2, 0.5, 0.0), (3, 2.0, 1.0)]:
    cam.location = (x, y, 5)
    cam.keyframe_insert("location", frame=frame)
for curve in cam.animation_data.action.fcurves:
    for key in curve.keyframe_points:
        key.interpolation = 'LINEAR'
scene.render.engine = 'CYCLES'
scene.cycles.samples = 1
scene.cycles.device = 'CPU'
scene.cycles.use_denoising = False
scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 40, 30, 100
scene.render.use_motion_blur = False  # the Vector pass needs it off
layer = scene.view_layers[0]
layer.cycles.use_denoising = False
layer.use_pass_vector = True
layer.use_pass_z = True
scene.render.image_settings.file_format = 'OPEN_EXR_MULTILAYER'
scene.render.image_settings.color_depth = '32'
scene.frame_set(2)
scene.render.filepath = os.path.join(out, "blender_vector_40x30.exr")
bpy.ops.render.render(write_still=True)
