# SPDX-License-Identifier: Apache-2.0
"""blender_normals: does converting Cycles' world-space normals to the camera space
the networks learned help? Renders the add-on test's scene from four camera angles
(8 spp, and 256 spp as reference) and prints the PSNR of the merged output with
world-space, camera-space and zero normals.
Usage: blender -b --factory-startup -P bench/blender_normals.py"""
import math, os, sys, tempfile
import bpy, numpy as np
HERE = os.path.dirname(os.path.abspath(__file__))
for p in (os.path.join(HERE, "..", "tests", "blender"), os.path.join(HERE, "..", "plugin", "blender"),
          os.environ.get("SPECDEN_PYTHON_MODULE", os.path.join(HERE, "..", "build", "python"))):
    sys.path.insert(0, p)
import scene as T
from specden_blender import passes
import specden
TMP = tempfile.mkdtemp()
d = specden.Denoiser(precision="fp32")
def psnr(a, b, e):
    f = lambda x: np.clip(x[..., :3] * e, 0, 1) ** (1/2.2)
    return 10 * math.log10(1 / np.mean((f(a) - f(b)) ** 2))
for yaw, pitch in [(0, 0), (25, 0), (-30, 10), (15, -15)]:
    res = {}
    for spp, seed, name in [(256, 7, "ref"), (8, 1, "noisy")]:
        s = T.build(96, 64, spp, seed)
        s.camera.rotation_euler = (math.radians(90 + pitch), 0, math.radians(yaw))
        T.enable_denoising_passes(s.view_layers[0])
        T.render_multilayer(s, os.path.join(TMP, f"n_{name}.exr"))
        res[name] = passes.read_layer(os.path.join(TMP, f"n_{name}.exr"), "ViewLayer")
    n, r = res["noisy"], res["ref"]
    e = 0.18 / float(np.exp(np.mean(np.log(1e-4 + r["color"] @ [0.2126, 0.7152, 0.0722]))))
    w = d.run(n["color"], n["albedo"], n["normal"], n["depth"])
    c = d.run(n["color"], n["albedo"], passes.camera_space_normals(n["normal"], s.camera.matrix_world), n["depth"])
    z = d.run(n["color"], n["albedo"], np.zeros_like(n["normal"]), n["depth"])
    print(f"NORMALS yaw {yaw} pitch {pitch}: noisy {psnr(n['color'], r['color'], e):.2f}  world {psnr(w, r['color'], e):.2f}  camera {psnr(c, r['color'], e):.2f}  zero {psnr(z, r['color'], e):.2f}")
