# SPDX-License-Identifier: Apache-2.0
"""Headless test of the specden add-on (run by addon_test.sh inside Blender):
enable it, render a small Cycles scene with the denoising passes, run the operator
and check its result against a 256-spp render of the same scene, render a two-frame
animation with "Denoise after render" on, and disable the add-on again."""
import math
import os
import sys

import addon_utils
import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import scene as test_scene  # noqa: E402

OUT = os.environ["SPECDEN_TEST_OUT"]
os.makedirs(OUT, exist_ok=True)
# The bound, from measurement: the operator gains +7.9 dB over the noisy 8-spp render
# here (fp32, shipped models); 3 dB must remain. Returning the input unchanged gains 0.
MIN_GAIN_DB = 3.0


def psnr(a, b, exposure):
    """PSNR of display-mapped images (exposure, clamp, sRGB), as specden eval maps them."""
    def display(x):
        x = np.clip(x[..., :3] * exposure, 0, 1)
        return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)
    mse = float(np.mean((display(a) - display(b)) ** 2))
    return 10 * math.log10(1 / mse) if mse > 0 else float("inf")


def pixels(image):
    w, h = image.size
    a = np.empty(w * h * 4, np.float32)
    image.pixels.foreach_get(a)
    return a.reshape(h, w, 4)[::-1]  # top row first, as EXR


def render_to(path, spp, seed):
    s = test_scene.build(96, 64, spp, seed)
    test_scene.enable_denoising_passes(s.view_layers[0])
    test_scene.render_multilayer(s, path)
    return s


def check(cond, message):
    if not cond:
        raise AssertionError(message)
    print(f"addon_test: ok: {message}")


# The reference first: 256 spp, another seed.
render_to(os.path.join(OUT, "ref.exr"), 256, 7)

s = test_scene.build(96, 64, 8, 1)
test_scene.enable_denoising_passes(s.view_layers[0])
sys.path.insert(0, os.environ["SPECDEN_PYTHON_MODULE"])
mod = addon_utils.enable("specden_blender", default_set=True, handle_error=None)
check(mod is not None and hasattr(bpy.ops.specden, "denoise"), "the add-on is enabled and registers its operator")
prefs = bpy.context.preferences.addons["specden_blender"].preferences
prefs.precision = "fp32"
check(mod._menu in bpy.types.IMAGE_MT_image._dyn_ui_initialize(), "the Image menu has the Spectral Denoise entry")

bpy.ops.render.render()
result = bpy.ops.specden.denoise()
check(result == {"FINISHED"}, f"the operator finished ({result})")
out = bpy.data.images.get("Render Result (specden)")
check(out is not None, "the result is a new image named after the source")
check(tuple(out.size) == (96, 64), f"the result has the render's size ({tuple(out.size)})")
denoised = pixels(out)
check(np.isfinite(denoised).all(), "the result is finite")

from specden_blender import passes  # noqa: E402  (the add-on's own reader)
noisy_path = os.path.join(OUT, "noisy.exr")
s.render.image_settings.file_format = "OPEN_EXR_MULTILAYER"
s.render.image_settings.color_depth = "32"
bpy.data.images["Render Result"].save_render(noisy_path, scene=s)
noisy = passes.read_layer(noisy_path, "ViewLayer")
ref = passes.read_layer(os.path.join(OUT, "ref.exr"), "ViewLayer")
exposure = 0.18 / max(1e-6, float(np.exp(np.mean(np.log(1e-4 + ref["color"] @ [0.2126, 0.7152, 0.0722])))))
p_noisy, p_out = psnr(noisy["color"], ref["color"], exposure), psnr(denoised, ref["color"], exposure)
print(f"addon_test: PSNR noisy {p_noisy:.2f} dB, denoised {p_out:.2f} dB, gain {p_out - p_noisy:+.2f} dB")
check(p_out - p_noisy >= MIN_GAIN_DB, f"the denoised render gains at least {MIN_GAIN_DB} dB")

# World-space normals against camera-space ones, measured (the networks learned camera space).
import specden  # noqa: E402
check(mod.version_label(bpy.context) == f"specden {specden.__version__}",
      f"the panel names the module's version ({mod.version_label(bpy.context)})")
check(".".join(map(str, mod.bl_info["version"])) == specden.__version__,
      f"the add-on's version is the module's ({mod.bl_info['version']}, {specden.__version__})")
d = specden.Denoiser(precision="fp32")
world = d.run(noisy["color"], noisy["albedo"], noisy["normal"], noisy["depth"])
camera = d.run(noisy["color"], noisy["albedo"], passes.camera_space_normals(noisy["normal"], s.camera.matrix_world),
               noisy["depth"])
p_world, p_camera = psnr(world, ref["color"], exposure), psnr(camera, ref["color"], exposure)
print(f"addon_test: normals in world space {p_world:.2f} dB, in camera space {p_camera:.2f} dB")
check(abs(p_camera - p_out) < 1e-6, "the operator uses camera-space normals")

# Without the passes the default still denoises (its colour-only model), and says
# which passes would improve it; a mode that needs them names them.
s.view_layers[0].cycles.denoising_store_passes = False
bpy.ops.render.render()
result = bpy.ops.specden.denoise()
check(result == {"FINISHED"}, f"without the passes the default denoises ({result})")
bare_path = os.path.join(OUT, "bare.exr")
bpy.data.images["Render Result"].save_render(bare_path, scene=s)
bare_rgb, _, lacking = mod._denoise_file(bpy.context, bare_path, "ViewLayer", s.camera)
check(lacking == ["albedo", "normal", "depth"], f"the passes that would improve it are named ({lacking})")
check("Denoising Albedo" in passes.improve_hint(lacking) and "Denoising Data" in passes.improve_hint(lacking),
      f"the notice says where to turn them on: {passes.improve_hint(lacking)}")
gain = psnr(bare_rgb, ref["color"], exposure) - psnr(passes.read_layer(bare_path, "ViewLayer")["color"],
                                                     ref["color"], exposure)
check(gain >= MIN_GAIN_DB, f"without the passes the result gains {gain:+.2f} dB")
prefs.mode = "srd"
try:
    bpy.ops.specden.denoise()
    check(False, "mode srd without the passes must fail")
except RuntimeError as e:
    check("Denoising Albedo" in str(e) and "Denoising Data" in str(e), f"missing passes are named: {e}")
prefs.mode = "single"
s.view_layers[0].cycles.denoising_store_passes = True

# An animation with "Denoise after render": each frame's file gets a denoised copy.
check(not s.view_layers[0].use_pass_vector, "the scene starts without the Vector pass")
s.specden.denoise_after_render = True
check(s.view_layers[0].use_pass_vector, "turning Denoise after render on turns the Vector pass on")
s.specden.animation_output = "BESIDE"
s.frame_start, s.frame_end = 1, 2
s.render.filepath = os.path.join(OUT, "anim_")
s.render.image_settings.file_format = "OPEN_EXR_MULTILAYER"
bpy.ops.render.render(animation=True)
for f in (1, 2):
    noisy_f, clean_f = os.path.join(OUT, f"anim_{f:04d}.exr"), os.path.join(OUT, f"anim_{f:04d}_denoised.exr")
    check(os.path.exists(noisy_f) and os.path.exists(clean_f), f"frame {f}: the output and its denoised copy exist")
    a, b = passes.read_layer(noisy_f, "ViewLayer"), passes.read_layer(clean_f, "ViewLayer")
    gain = psnr(b["color"], ref["color"], exposure) - psnr(a["color"], ref["color"], exposure)
    check(gain >= MIN_GAIN_DB, f"frame {f}: the denoised file gains {gain:+.2f} dB")
    check(b["albedo"] is not None and np.array_equal(a["albedo"], b["albedo"]), f"frame {f}: the passes are kept")
check(not any(n.startswith(".anim_") for n in os.listdir(OUT)), "no temporary files are left")
# Frame 2 was denoised as a sequence: with frame 1's denoised file along the Vector pass.
check(mod.temporal_frames == [2], f"the animation ran as a sequence: frames with the frame before {mod.temporal_frames}")
check(passes.read_layer(os.path.join(OUT, "anim_0002.exr"), "ViewLayer")["motion"] is not None,
      "the frames carry the Vector pass")

# A still with "Denoise after render" goes into a new image.
bpy.data.images.remove(bpy.data.images["Render Result (specden)"])
s.render.filepath = os.path.join(OUT, "still_")
bpy.ops.render.render()
check(bpy.data.images.get("Render Result (specden)") is not None, "a still is denoised after render")

addon_utils.disable("specden_blender", default_set=True)
check(not hasattr(bpy.types, "SPECDEN_OT_denoise") and not hasattr(bpy.types.Scene, "specden"),
      "disabling leaves no operator or scene property registered")
check(all(not getattr(h, "__module__", "").startswith("specden_blender")
          for name in ("render_init", "render_write", "render_complete") for h in getattr(bpy.app.handlers, name)),
      "disabling removes the render handlers")
print("addon_test: all checks passed")
