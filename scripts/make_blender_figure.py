# SPDX-License-Identifier: Apache-2.0
"""The README's Blender figure: the add-on test's Cycles scene at 8 spp, the same
render through Image > Spectral Denoise, and 256 spp, side by side.
  blender -b --factory-startup -P scripts/make_blender_figure.py -- BUILD_PYTHON_DIR OUT.png"""
import os
import subprocess
import sys
import tempfile

import addon_utils
import bpy

here = os.path.dirname(os.path.abspath(__file__))
module_dir, out_png = sys.argv[sys.argv.index("--") + 1:][:2]
sys.path[:0] = [os.path.join(here, "..", "tests", "blender"), os.path.join(here, "..", "plugin", "blender"),
                os.path.abspath(module_dir)]
import scene as test_scene  # noqa: E402

tmp = tempfile.mkdtemp()
s = test_scene.build(192, 128, 256, 7)
test_scene.enable_denoising_passes(s.view_layers[0])
test_scene.render_multilayer(s, os.path.join(tmp, "ref.exr"))
s = test_scene.build(192, 128, 8, 1)
test_scene.enable_denoising_passes(s.view_layers[0])
test_scene.render_multilayer(s, os.path.join(tmp, "noisy.exr"))
addon_utils.enable("specden_blender", default_set=True)
bpy.context.preferences.addons["specden_blender"].preferences.precision = "fp32"
assert bpy.ops.specden.denoise() == {"FINISHED"}
# The image's own pixels, written as they are (Image.save would apply the view transform).
import numpy as np  # noqa: E402
import OpenImageIO as oiio  # noqa: E402
clean = bpy.data.images["Render Result (specden)"]
w, h = clean.size
px = np.empty(w * h * 4, np.float32)
clean.pixels.foreach_get(px)
buf = oiio.ImageBuf(oiio.ImageSpec(w, h, 3, oiio.FLOAT))
buf.set_pixels(oiio.ROI(), np.ascontiguousarray(px.reshape(h, w, 4)[::-1, :, :3]))
buf.write(os.path.join(tmp, "clean.exr"))
panels = []
for name, channels in (("noisy", "ViewLayer.Combined.R,ViewLayer.Combined.G,ViewLayer.Combined.B"),
                       ("clean", "R,G,B"),
                       ("ref", "ViewLayer.Combined.R,ViewLayer.Combined.G,ViewLayer.Combined.B")):
    png = os.path.join(tmp, name + ".png")
    subprocess.run(["oiiotool", os.path.join(tmp, name + ".exr"), "--ch", channels, "--mulc", "0.7,0.7,0.7",
                    "--clamp:min=0:max=1", "--colorconvert", "linear", "sRGB", "-d", "uint8", "-o", png], check=True)
    panels.append(png)
subprocess.run(["oiiotool", *panels, "--mosaic:pad=4", "3x1", "-o", out_png], check=True)
print(f"make_blender_figure: wrote {out_png}")
