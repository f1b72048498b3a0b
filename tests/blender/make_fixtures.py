# SPDX-License-Identifier: Apache-2.0
"""Renders the Blender 3.4 fixtures in tests/data (run by hand, the files are kept):
  blender -b --factory-startup --python-exit-code 1 -P tests/blender/make_fixtures.py -- tests/data
blender_one_layer.exr   one view layer with the denoising passes
blender_two_layers.exr  two view layers ("ViewLayer" and "Glass") with the denoising passes
blender_some_aovs.exr   one view layer with only the Normal pass (no albedo or depth)"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bpy  # noqa: E402
import scene as fixture_scene  # noqa: E402

out = os.path.abspath(sys.argv[sys.argv.index("--") + 1])

s = fixture_scene.build(96, 64, 8)
fixture_scene.enable_denoising_passes(s.view_layers[0])
fixture_scene.render_multilayer(s, os.path.join(out, "blender_one_layer.exr"))

s = fixture_scene.build(96, 64, 8)
fixture_scene.enable_denoising_passes(s.view_layers[0])
second = s.view_layers.new("Glass")
fixture_scene.enable_denoising_passes(second)
fixture_scene.render_multilayer(s, os.path.join(out, "blender_two_layers.exr"))

s = fixture_scene.build(96, 64, 8)
s.view_layers[0].use_pass_normal = True
fixture_scene.render_multilayer(s, os.path.join(out, "blender_some_aovs.exr"))
