"""Renders a 4-frame Cycles sequence for checking the temporal mode on Blender's Vector pass:
the add-on test's room (tests/blender/scene.py) at 192 x 128, the camera moving 6 cm a frame
to the right and the cube 8 cm a frame to the left, motion blur off, Denoising Data and Vector
passes on, animated seed. Writes OUT/noisy_000N.exr (16 spp) and OUT/ref_000N.exr (256 spp,
another seed) as multilayer EXRs.

Usage: blender -b --python scripts/eval/blender_sequence.py -- OUT
"""
import os
import sys

import bpy

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tests", "blender"))
import scene as test_scene  # noqa: E402

out = sys.argv[sys.argv.index("--") + 1] if "--" in sys.argv else "blender_sequence"
os.makedirs(out, exist_ok=True)
for seed, tag, spp in ((1, "noisy", 16), (7, "ref", 256)):
    s = test_scene.build(192, 128, spp, seed)
    s.cycles.use_animated_seed = True
    test_scene.enable_denoising_passes(s.view_layers[0])
    s.view_layers[0].use_pass_vector = True
    s.render.use_motion_blur = False
    cube = next(o for o in s.objects if o.type == "MESH" and o.name.startswith("Cube"))
    for f in range(1, 5):
        s.camera.location = (0.06 * (f - 1), -3.6, 1.0)
        s.camera.keyframe_insert("location", frame=f)
        cube.location = (0.6 - 0.08 * (f - 1), 0.6, 0.3)
        cube.keyframe_insert("location", frame=f)
    settings = s.render.image_settings
    settings.file_format, settings.color_depth, settings.exr_codec = "OPEN_EXR_MULTILAYER", "32", "ZIP"
    s.frame_start, s.frame_end = 1, 4
    s.render.filepath = os.path.join(out, tag + "_")
    bpy.ops.render.render(animation=True)
