#!/usr/bin/env python3
"""specden's textured scene generator: pbrt-v4 rooms whose surfaces carry fine image textures.

The dataset's textured scenes use pbrt's procedural textures only. Real scenes are textured
with images, whose detail is sharp-edged: grid lines, tiles, printed text, stripes, noise. This
generator paints such textures itself (PNG files next to the scene) and maps them with pbrt's
`imagemap`, at scales that put a texture cell a few pixels wide on a 256-pixel image. The rooms
still hold what gives a spectral renderer colour noise: dispersive glass, measured and coated
metals, and spiky or blackbody illuminants. Some textures are isoluminant (two colours of equal
luminance), so that colour detail as well as luminance detail is tested.

With --caustics a room is lit by narrow-band light (one to three emission lines 6-20 nm wide,
like sodium, mercury or LED phosphor peaks) from a small bright source above several dispersive
glass objects, with the ceiling panel dimmed: caustics under spiky spectra, where a denoiser's
colour is hardest to get right.

With --frame K the scene is frame K of a camera path through the room: the eye moves
CAMERA_STEP metres sideways a frame (which way comes from the seed), looking at the same point,
so frame 0 is the still scene. With --moving as well, the room's second object (metal) slides
OBJECT_STEP metres a frame across it: motion that the camera alone does not explain, and the
disocclusion behind it. Every frame draws the same random numbers; only the offsets differ.

With --spectral the film is pbrt-v4's spectral film (16 buckets over 360-830 nm, the OpenEXR
spectral layout) in place of the gbuffer film; nothing else changes, so the same scene with
Film "gbuffer" gives the AOVs of the same view (render_lib.sh does that for gbuffer.exr).

Usage: gen_textured_scenes.py OUTDIR FIRST_SEED COUNT [--res 256] [--caustics] [--frame K [--moving]]
                              [--spectral]
Writes OUTDIR/scene_<seed>/scene.pbrt and OUTDIR/scene_<seed>/textures/*.png. The same seed
always gives the same scene and the same texture bytes. Seeds 9000-9999 are reserved by the
dataset and refused.
"""
import argparse
import math
import os
import random
import struct
import sys
import zlib

RESERVED_SEEDS = range(9000, 10000)
# Named spectra built into pbrt-v4.
GLASSES = ["glass-BK7", "glass-BAF10", "glass-FK51A", "glass-LASF9", "glass-F5", "glass-F10", "glass-F11"]
METALS = ["Ag", "Al", "Au", "Cu", "CuZn"]
SPIKY = ["stdillum-F%d" % i for i in range(1, 13)]
SMOOTH = ["stdillum-D65", "stdillum-D50", "stdillum-A"]


# ---------------------------------------------------------------- textures (tileable RGB tiles)

def write_png(path, width, height, pixel):
    """8-bit sRGB PNG of pixel(x, y) -> (r, g, b) in [0, 1], encoded with the sRGB curve, which
    is what pbrt's imagemap assumes for PNG files."""
    def encode(v):
        v = min(max(v, 0.0), 1.0)
        s = 12.92 * v if v <= 0.0031308 else 1.055 * v ** (1 / 2.4) - 0.055
        return int(round(255 * s))
    raw = bytearray()
    for y in range(height):
        raw.append(0)  # filter type None
        for x in range(width):
            raw.extend(encode(c) for c in pixel(x, y))
    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(bytes(raw), 9)) + chunk(b"IEND", b"")
    with open(path + ".part", "wb") as f:
        f.write(png)
    os.replace(path + ".part", path)


def luminance(c):
    return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]


def colour_pair(rng):
    """Two linear albedos: usually of different luminance, sometimes isoluminant."""
    a = [rng.uniform(0.05, 0.85) for _ in range(3)]
    if rng.random() < 0.25:
        # Isoluminant: another hue scaled to a's luminance, so only chroma carries the pattern.
        b = [rng.uniform(0.05, 0.85) for _ in range(3)]
        s = luminance(a) / max(luminance(b), 1e-3)
        b = [min(0.9, v * s) for v in b]
    else:
        k = rng.choice([0.15, 0.3, 2.5, 4.0])
        b = [min(0.9, max(0.02, v * k * rng.uniform(0.8, 1.2))) for v in a]
    return a, b


def grid(rng, a, b):
    n = 32
    line = rng.randint(2, 5)
    minor = rng.random() < 0.4  # a finer, fainter grid inside each cell
    half = [(x + y) / 2 for x, y in zip(a, b)]
    def px(x, y):
        if x % n < line or y % n < line:
            return b
        if minor and (x % (n // 2) == 0 or y % (n // 2) == 0):
            return half
        return a
    return n, n, px, 1, 1


def tiles(rng, a, b):
    """Bricks or offset tiles with mortar lines and a per-tile tint."""
    w, h = 64, 32
    mortar = rng.randint(2, 3)
    tints = [rng.uniform(0.8, 1.2) for _ in range(4)]
    def px(x, y):
        row = y // (h // 2)
        xs = (x + (w // 4 if row % 2 else 0)) % w
        if y % (h // 2) < mortar or xs % (w // 2) < mortar:
            return b
        t = tints[(row * 2 + xs // (w // 2)) % 4]
        return [min(0.9, v * t) for v in a]
    return w, h, px, 2, 2


def stripes(rng, a, b):
    n = 64
    edges = sorted(rng.sample(range(1, n), rng.randint(3, 7)))  # uneven widths
    diagonal = rng.random() < 0.3
    def px(x, y):
        u = (x + y) % n if diagonal else x
        return b if sum(e <= u for e in edges) % 2 else a
    return n, n, px, len(edges) // 2, len(edges) // 2


def glyphs(rng, a, b):
    """Text-like lines: a random 5x7 bitmap font, words and spaces, one line every 10 texels."""
    font = [[rng.random() < 0.45 for _ in range(35)] for _ in range(26)]
    w, h = 96, 40
    lines = []
    for _ in range(h // 10):
        text, x = [], 0
        while x < w // 6:
            word = rng.randint(2, 6)
            text += [rng.randrange(26) for _ in range(word)] + [None]
            x += word + 1
        lines.append(text[: w // 6])
    def px(x, y):
        ly, gy = divmod(y, 10)
        gx, cx = divmod(x, 6)
        if gy >= 7 or cx >= 5 or gx >= len(lines[ly]) or lines[ly][gx] is None:
            return a
        return b if font[lines[ly][gx]][gy * 5 + cx] else a
    return w, h, px, w // 6, h // 10


def value_noise(rng, a, b):
    """Periodic multi-octave value noise, thresholded softly so that it has sharp features."""
    n = 64
    octaves = []
    for cells in (4, 8, 16, 32):
        octaves.append((cells, [[rng.random() for _ in range(cells)] for _ in range(cells)]))
    sharp = rng.uniform(4, 12)
    def noise(x, y):
        total, weight = 0.0, 0.0
        for i, (cells, lattice) in enumerate(octaves):
            fx, fy = x * cells / n, y * cells / n
            ix, iy = int(fx), int(fy)
            tx, ty = fx - ix, fy - iy
            tx, ty = tx * tx * (3 - 2 * tx), ty * ty * (3 - 2 * ty)
            g = lambda i_, j_: lattice[j_ % cells][i_ % cells]
            top = g(ix, iy) * (1 - tx) + g(ix + 1, iy) * tx
            bottom = g(ix, iy + 1) * (1 - tx) + g(ix + 1, iy + 1) * tx
            amp = 0.5 ** i
            total += amp * (top * (1 - ty) + bottom * ty)
            weight += amp
        return total / weight
    def px(x, y):
        t = 1 / (1 + math.exp(-sharp * (noise(x, y) - 0.5)))
        return [u * (1 - t) + v * t for u, v in zip(a, b)]
    return n, n, px, 6, 6


def dots(rng, a, b):
    n = 32
    r2 = (n * rng.uniform(0.18, 0.32)) ** 2
    def px(x, y):
        dx, dy = x % n - n / 2 + 0.5, y % n - n / 2 + 0.5
        return b if dx * dx + dy * dy < r2 else a
    return n, n, px, 1, 1


PATTERNS = {"grid": grid, "tiles": tiles, "stripes": stripes, "glyphs": glyphs, "noise": value_noise, "dots": dots}


# Emission lines of real narrow-band sources (nm): low-pressure sodium, mercury, the peaks of
# LED phosphors and of laser pointers.
LINES = [589, 436, 546, 577, 450, 532, 635, 620, 470, 510]


def narrow_band(rng):
    """A piecewise-linear emission spectrum of one to three lines, each a triangle 6-20 nm wide
    at the base, in pbrt-v4's inline (wavelength, value) form."""
    peaks = sorted(rng.sample(LINES, rng.randint(1, 3)))
    points = [(360, 0.0)]
    for i, peak in enumerate(peaks):
        half = rng.uniform(3, 10)
        # Lines closer than their widths would overlap: keep the points increasing.
        lo = max(peak - half, points[-1][0] + 0.5)
        points += [(lo, 0.0), (peak, 1.0 if i == 0 else rng.uniform(0.3, 1.0)), (peak + half, 0.0)]
    points.append((830, 0.0))
    return '"spectrum L" [ %s ]' % " ".join("%.1f %.3f" % p for p in points)


# A camera path's step a frame: at 256 pixels about 3 pixels of parallax on the far wall, and
# an object that crosses a tenth of the picture in eight frames.
CAMERA_STEP, OBJECT_STEP = 0.03, 0.04


class Scene:
    def __init__(self, seed, res, folder, caustics=False, frame=0, moving=False, spectral=False):
        self.rng = random.Random(seed)
        self.seed, self.res, self.folder, self.caustics = seed, res, folder, caustics
        self.frame, self.moving = frame, moving
        self.spectral = spectral
        self.textures, self.body = [], []

    def image_texture(self, cells):
        """Paints one tile, declares an imagemap that repeats it so that the surface shows about
        cells = (across u, across v) texture cells, and returns the texture's name."""
        rng = self.rng
        kind = rng.choice(sorted(PATTERNS))
        a, b = colour_pair(rng)
        w, h, px, per_u, per_v = PATTERNS[kind](rng, a, b)
        name = "tex%d_%s" % (len(self.textures), kind)
        os.makedirs(os.path.join(self.folder, "textures"), exist_ok=True)
        write_png(os.path.join(self.folder, "textures", name + ".png"), w, h, px)
        self.textures.append(
            'Texture "%s" "spectrum" "imagemap" "string filename" [ "textures/%s.png" ] '
            '"float uscale" [ %.2f ] "float vscale" [ %.2f ]'
            % (name, name, max(1.0, cells[0] / per_u), max(1.0, cells[1] / per_v)))
        return name

    def procedural_texture(self, cells):
        rng = self.rng
        name = "tex%d_checks" % len(self.textures)
        a, b = colour_pair(rng)
        self.textures.append(
            'Texture "%s" "spectrum" "checkerboard" "float uscale" [ %.1f ] "float vscale" [ %.1f ] '
            '"rgb tex1" [ %.3f %.3f %.3f ] "rgb tex2" [ %.3f %.3f %.3f ]'
            % ((name, cells[0], cells[1]) + tuple(a) + tuple(b)))
        return name

    def surface_material(self, cells):
        rng = self.rng
        tex = self.procedural_texture(cells) if rng.random() < 0.15 else self.image_texture(cells)
        if rng.random() < 0.35:
            return 'Material "coateddiffuse" "texture reflectance" "%s" "float roughness" [ %.3f ]' % (
                tex, rng.uniform(0.0, 0.3))
        return 'Material "diffuse" "texture reflectance" "%s"' % tex

    def object_material(self, kind, size):
        rng = self.rng
        if kind == "glass":
            return 'Material "dielectric" "spectrum eta" "%s"' % rng.choice(GLASSES)
        if kind == "metal":
            m = rng.choice(METALS)
            return ('Material "conductor" "spectrum eta" "metal-%s-eta" "spectrum k" "metal-%s-k" '
                    '"float roughness" [ %.3f ]' % (m, m, rng.choice([0.0, 0.02, 0.1, 0.25])))
        if kind == "coated metal":
            m = rng.choice(METALS)
            return ('Material "coatedconductor" "spectrum conductor.eta" "metal-%s-eta" '
                    '"spectrum conductor.k" "metal-%s-k" "float conductor.roughness" [ %.3f ] '
                    '"float interface.roughness" [ %.3f ]' % (m, m, rng.uniform(0, 0.2), rng.uniform(0, 0.05)))
        # A textured object: its uv spans it once (u around, v up), so cells are per object.
        density = rng.uniform(12, 30)
        return self.surface_material((density * 2 * math.pi * size, density * math.pi * size))

    def emitter(self, narrow=False):
        rng = self.rng
        if narrow:
            return narrow_band(rng)
        r = rng.random()
        if r < 0.55:
            return '"spectrum L" "%s"' % rng.choice(SPIKY)
        if r < 0.8:
            return '"spectrum L" "%s"' % rng.choice(SMOOTH)
        return '"blackbody L" [ %d ]' % rng.randint(2500, 7500)

    def write(self):
        rng = self.rng
        width, depth, height = rng.uniform(2.0, 3.2), rng.uniform(3.0, 4.5), rng.uniform(2.2, 2.8)
        hx, hz = width / 2, depth / 2
        eye = (rng.uniform(-0.4, 0.4) * hx, rng.uniform(0.6, 1.5), hz * rng.uniform(0.75, 0.9))
        target = (rng.uniform(-0.2, 0.2) * hx, rng.uniform(0.2, 0.6), -hz * rng.uniform(0.1, 0.4))
        # The path's direction from the seed alone, so that the scene's own draws stay the same.
        side = 1 if self.seed % 2 == 0 else -1
        eye = (eye[0] + side * CAMERA_STEP * self.frame, eye[1], eye[2])
        options = (" --caustics" if self.caustics else "") + (
            " --frame %d" % self.frame if self.frame else "") + (" --moving" if self.moving else "") + (
            " --spectral" if self.spectral else "")
        head = ["# specden textured scene %d, generated by scripts/render/gen_textured_scenes.py%s"
                % (self.seed, options),
                "LookAt %.4f %.4f %.4f  %.4f %.4f %.4f  0 1 0" % (eye + target),
                'Camera "perspective" "float fov" [ %.1f ]' % rng.uniform(38, 55),
                'Sampler "zsobol" "integer pixelsamples" [ 16 ]',
                'Integrator "volpath" "integer maxdepth" [ 10 ]',
                ('Film "spectral" "integer xresolution" [ %d ] "integer yresolution" [ %d ] '
                 '"string filename" [ "scene_%d.exr" ]' if self.spectral else
                 'Film "gbuffer" "integer xresolution" [ %d ] "integer yresolution" [ %d ] '
                 '"string filename" [ "scene_%d.exr" ] "string coordinatesystem" [ "camera" ]')
                % (self.res, self.res, self.seed),
                'PixelFilter "gaussian"', "WorldBegin"]
        b = self.body

        def quad(material, p):
            b.append("AttributeBegin\n  %s\n  Shape \"trianglemesh\" \"integer indices\" [ 0 1 2 0 2 3 ] "
                     "\"point3 P\" [ %s ] \"point2 uv\" [ 0 0 1 0 1 1 0 1 ]\nAttributeEnd"
                     % (material, " ".join("%.4f" % v for q in p for v in q)))

        # Floor and walls: 6-14 texture cells a metre puts a cell 4-15 pixels wide on screen.
        density = rng.uniform(6, 14)
        cells = lambda extent: density * extent
        quad(self.surface_material((cells(width), cells(depth))),
             [(-hx, 0, hz), (hx, 0, hz), (hx, 0, -hz), (-hx, 0, -hz)])
        quad(self.surface_material((cells(width), cells(height))),
             [(-hx, 0, -hz), (hx, 0, -hz), (hx, height, -hz), (-hx, height, -hz)])
        for sx in (-1, 1):
            mat = (self.surface_material((cells(depth), cells(height))) if rng.random() < 0.7 else
                   'Material "diffuse" "rgb reflectance" [ %.3f %.3f %.3f ]' % tuple(colour_pair(rng)[0]))
            quad(mat, [(sx * hx, 0, hz), (sx * hx, 0, -hz), (sx * hx, height, -hz), (sx * hx, height, hz)])
        quad('Material "diffuse" "rgb reflectance" [ 0.6 0.6 0.6 ]',
             [(-hx, height, hz), (-hx, height, -hz), (hx, height, -hz), (hx, height, hz)])
        quad('Material "diffuse" "rgb reflectance" [ 0.5 0.5 0.5 ]',
             [(-hx, 0, hz), (-hx, height, hz), (hx, height, hz), (hx, 0, hz)])

        # A ceiling panel, and a small bright sphere whose light focuses through the glass
        # (for caustics: the panel dim, the sphere narrow-band and above the objects, so that
        # its coloured caustics stand out on broadband ambient light).
        caustics = self.caustics
        lw, ld = rng.uniform(0.4, 1.0), rng.uniform(0.4, 1.0)
        lx, lz = rng.uniform(-0.3, 0.3) * hx, rng.uniform(-0.5, 0.2) * hz
        y = height - 0.01
        b.append('AttributeBegin\n  AreaLightSource "diffuse" %s "float scale" [ %.2f ]\n'
                 '  Material "diffuse" "rgb reflectance" [ 0 0 0 ]\n'
                 '  Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point3 P" [ %s ]\nAttributeEnd'
                 % (self.emitter(), rng.uniform(1.5, 4) if caustics else rng.uniform(6, 14),
                    " ".join("%.4f" % v for q in [(lx - lw / 2, y, lz - ld / 2), (lx + lw / 2, y, lz - ld / 2),
                                                    (lx + lw / 2, y, lz + ld / 2), (lx - lw / 2, y, lz + ld / 2)]
                             for v in q)))
        b.append('AttributeBegin\n  AreaLightSource "diffuse" %s "float scale" [ %.1f ]\n'
                 '  Material "diffuse" "rgb reflectance" [ 0 0 0 ]\n  Translate %.3f %.3f %.3f\n'
                 '  Shape "sphere" "float radius" [ %.3f ]\nAttributeEnd'
                 % (self.emitter(narrow=caustics), rng.uniform(80, 250) if caustics else rng.uniform(40, 150),
                    rng.uniform(-0.3, 0.3) * hx if caustics else rng.uniform(-0.6, 0.6) * hx,
                    rng.uniform(0.9, 1.6) if caustics else rng.uniform(1.4, height - 0.3),
                    rng.uniform(-0.5, 0.0) * hz if caustics else rng.uniform(-0.6, 0.3) * hz,
                    rng.uniform(0.02, 0.05)))

        # Objects on the floor: at least one glass and one metal, the rest anything (for
        # caustics: two to four glass objects near the middle, under the light).
        if caustics:
            kinds = ["glass", "glass"] + [rng.choice(["glass", "glass", "metal", "textured"])
                                          for _ in range(rng.randint(0, 2))]
        else:
            kinds = ["glass", rng.choice(["metal", "coated metal"])]
            kinds += [rng.choice(["glass", "metal", "coated metal", "textured", "textured"])
                      for _ in range(rng.randint(1, 3))]
        for i, kind in enumerate(kinds):
            r = rng.uniform(0.15, 0.4)
            spread = 0.5 if caustics else 0.7
            x, z = rng.uniform(-spread, spread) * hx, rng.uniform(-0.8, 0.4) * hz
            if self.moving and i == 1:
                x -= side * OBJECT_STEP * self.frame  # against the camera: faster on screen
            mat = self.object_material(kind, r)
            if rng.random() < 0.6:
                b.append("AttributeBegin\n  %s\n  Translate %.4f %.4f %.4f\n  Rotate %.1f 0 1 0\n"
                         "  Rotate -90 1 0 0\n  Shape \"sphere\" \"float radius\" [ %.4f ]\nAttributeEnd"
                         % (mat, x, r, z, rng.uniform(0, 360), r))
            else:
                h = rng.uniform(0.4, 1.2) * r
                b.append("AttributeBegin\n  %s\n  Translate %.4f 0 %.4f\n  Rotate -90 1 0 0\n"
                         "  Shape \"cylinder\" \"float radius\" [ %.4f ] \"float zmin\" [ 0 ] \"float zmax\" [ %.4f ]\n"
                         "  Translate 0 0 %.4f\n  Shape \"disk\" \"float radius\" [ %.4f ]\nAttributeEnd"
                         % (mat, x, z, r, h, h, r))
        with open(os.path.join(self.folder, "scene.pbrt.part"), "w") as f:
            f.write("\n".join(head + self.textures + b) + "\n")
        os.replace(os.path.join(self.folder, "scene.pbrt.part"), os.path.join(self.folder, "scene.pbrt"))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("outdir")
    ap.add_argument("first_seed", type=int)
    ap.add_argument("count", type=int)
    ap.add_argument("--res", type=int, default=256)
    ap.add_argument("--caustics", action="store_true",
                    help="narrow-band light through several dispersive glass objects")
    ap.add_argument("--frame", type=int, default=0, help="frame K of the camera path (0: the still scene)")
    ap.add_argument("--moving", action="store_true", help="with --frame: the second object moves too")
    ap.add_argument("--spectral", action="store_true", help="pbrt-v4's spectral film in place of the gbuffer film")
    args = ap.parse_args()
    if args.frame < 0:
        sys.exit("gen_textured_scenes.py: --frame %d: frames count from 0" % args.frame)
    seeds = range(args.first_seed, args.first_seed + args.count)
    reserved = [s for s in seeds if s in RESERVED_SEEDS]
    if reserved:
        sys.exit("gen_textured_scenes.py: seeds %d-%d are reserved by the dataset; %d is among them"
                 % (RESERVED_SEEDS.start, RESERVED_SEEDS.stop - 1, reserved[0]))
    for seed in seeds:
        folder = os.path.join(args.outdir, "scene_%d" % seed)
        os.makedirs(folder, exist_ok=True)
        Scene(seed, args.res, folder, args.caustics, args.frame, args.moving, args.spectral).write()
        print(folder)


if __name__ == "__main__":
    main()
