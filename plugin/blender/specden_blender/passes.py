# SPDX-License-Identifier: Apache-2.0
"""Cycles' passes in multilayer EXRs, read and written with OpenImageIO's Python
module (Debian's python3-openimageio), and the conversions the networks need."""
import os

import numpy as np
import OpenImageIO as oiio

PASSES_HINT = "View Layer Properties > Passes > Data > Denoising Data"


class MissingPasses(RuntimeError):
    def __init__(self, missing, layer):
        self.missing = missing
        names = ", ".join(f"Denoising {m.capitalize()}" for m in missing)
        super().__init__(f"view layer \"{layer}\" has no {names} pass; turn on {PASSES_HINT} and render "
                         f"again, or choose the mode \"All-in-one\" or \"Colour only\" in the add-on's preferences")


def improve_hint(lacking):
    """The one-line notice for a layer denoised without some of the passes the
    default network reads."""
    names = ", ".join(f"Denoising {m.capitalize()}" for m in lacking)
    return f"denoised without {names}; turn on {PASSES_HINT} for a result that keeps more detail"


def _find_layer(spec):
    layers = sorted({n[: -len(".Combined.R")] for n in spec.channelnames if n.endswith(".Combined.R")})
    if len(layers) == 1:
        return layers[0]
    if not layers and spec.channelindex("R") >= 0:
        return ""
    raise RuntimeError(f"cannot tell which layer to denoise among {layers or spec.channelnames}")


def read_layer(path, layer=None):
    """Colour (H x W x 3), alpha, albedo, normal (world space, as Cycles writes it),
    depth and motion (the Vector pass, H x W x 4) of one view layer, as float32 arrays with the top row first. Absent
    passes are None."""
    buf = oiio.ImageBuf(path)
    if buf.has_error:
        raise RuntimeError(f"{path}: {buf.geterror()}")
    spec = buf.spec()
    if layer is None:
        layer = _find_layer(spec)
    prefix = f"{layer}." if layer else ""
    pixels = buf.get_pixels(oiio.FLOAT)
    if pixels is None:
        raise RuntimeError(f"{path}: {buf.geterror()}")

    def pick(names):
        idx = [spec.channelindex(prefix + n) for n in names]
        return np.ascontiguousarray(pixels[..., idx]) if min(idx) >= 0 else None

    color_names = ["Combined.R", "Combined.G", "Combined.B"] if layer else ["R", "G", "B"]
    color = pick(color_names)
    if color is None:
        raise RuntimeError(f"{path}: no colour in layer \"{layer}\" (channels: {', '.join(spec.channelnames)})")
    alpha = pick(["Combined.A"] if layer else ["A"])
    depth = pick(["Denoising Depth.Z"])
    return {"path": path, "layer": layer, "color": color, "alpha": None if alpha is None else alpha[..., 0],
            "albedo": pick(["Denoising Albedo.R", "Denoising Albedo.G", "Denoising Albedo.B"]),
            "normal": pick(["Denoising Normal.X", "Denoising Normal.Y", "Denoising Normal.Z"]),
            "depth": depth, "channel_names": color_names,
            # Blender's Vector pass (written with motion blur off): X, Y towards the
            # previous frame, Z, W towards the next, in pixels, y up; specden reads it as is.
            "motion": pick(["Vector.X", "Vector.Y", "Vector.Z", "Vector.W"])}


def camera_space_normals(normal, camera_matrix_world):
    """Cycles writes world-space normals; the networks learned pbrt's camera space
    (+x right, +y up, +z the view direction). Blender's camera looks down its -Z,
    so rotate into the camera's frame and flip z."""
    rotation = np.array(camera_matrix_world.to_3x3().normalized(), dtype=np.float32)
    cam = normal.reshape(-1, 3) @ rotation  # rows: n^T R = (R^T n)^T
    cam[:, 2] = -cam[:, 2]
    return np.ascontiguousarray(cam.reshape(normal.shape))


def to_blender_pixels(rgb, alpha=None):
    """Flat RGBA for Image.pixels: Blender's rows start at the bottom."""
    h, w = rgb.shape[:2]
    rgba = np.empty((h, w, 4), np.float32)
    rgba[..., :3] = rgb[..., :3]
    rgba[..., 3] = 1.0 if alpha is None else alpha
    return rgba[::-1].ravel()


def beside(path):
    root, ext = os.path.splitext(path)
    return f"{root}_denoised{ext}"


def write_result(source, target, frame, rgb):
    """A copy of `source` with the layer's colour replaced by `rgb`, written to a
    temporary file and renamed, so a failure never leaves a half-written frame."""
    buf = oiio.ImageBuf(source)
    spec = buf.spec()
    pixels = buf.get_pixels(oiio.FLOAT)
    prefix = f"{frame['layer']}." if frame["layer"] else ""
    for c, name in enumerate(frame["channel_names"]):
        pixels[..., spec.channelindex(prefix + name)] = rgb[..., c]
    out_spec = oiio.ImageSpec(spec)
    out_spec.set_format(oiio.FLOAT)
    out = oiio.ImageBuf(out_spec)
    out.set_pixels(oiio.ROI(), pixels)
    tmp = os.path.join(os.path.dirname(target) or ".", f".{os.path.basename(target)}.tmp{os.getpid()}.exr")
    if not out.write(tmp):
        raise RuntimeError(f"{target}: cannot write: {out.geterror()}")
    os.replace(tmp, target)
