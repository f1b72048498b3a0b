#!/usr/bin/env python3
"""docs/figures/spectral.png: two spectral validation scenes at 16 spp (scripts/eval/spectral.sh's
OUTDIR holds the outputs). A row per scene: the RGB of the bands (CIE 1931, through
specden.spectral_rgb_weights) of the noisy input, the shared and per-band designs and the
reference; then three marked pixels' spectra, each a 3x3 mean: noisy (grey), shared (orange),
per-band (blue), reference (black). The scenes: the one where the shared design's band error
falls most, and the one with the strongest emission line.

Usage: spectral_figure.py FIGURE OUTDIR RENDERS"""
import glob
import json
import os
import sys

import numpy as np
import OpenImageIO as oiio
import specden

SCALE = 2  # pixels per image pixel
PLOT_W, PLOT_H = 160, 128


def bands_of(path):
    buf = oiio.ImageBuf(path)
    ch = specden.spectral_channels(list(buf.spec().channelnames))
    return buf.get_pixels(oiio.FLOAT)[..., [c for c, _ in ch]], [w for _, w in ch]


def display(rgb, exposure):
    return np.clip(np.clip(rgb * exposure, 0, None) ** (1 / 2.2), 0, 1)


def line(img, xs, ys, colour):
    """A polyline, drawn by dense sampling (no plotting library in Debian's base python)."""
    for i in range(len(xs) - 1):
        for t in np.linspace(0, 1, 40):
            x = int(round(xs[i] + t * (xs[i + 1] - xs[i])))
            y = int(round(ys[i] + t * (ys[i + 1] - ys[i])))
            if 0 <= x < img.shape[1] and 0 <= y < img.shape[0]:
                img[max(0, y - 1):y + 1, x] = colour


def plot(spectra, colours):
    img = np.ones((PLOT_H, PLOT_W, 3), np.float32)
    top = max(max(s.max() for s in spectra[1:]), 1e-6) * 1.15  # the noisy one may leave the plot
    n = len(spectra[0])
    xs = [6 + i * (PLOT_W - 12) / (n - 1) for i in range(n)]
    for s, c in zip(spectra, colours):
        line(img, xs, [PLOT_H - 6 - v / top * (PLOT_H - 12) for v in s], c)
    img[PLOT_H - 6, 4:PLOT_W - 4] = 0.6  # the axis: radiance 0
    return img


def main():
    figure, out, renders = sys.argv[1:4]
    runs = {}
    for path in glob.glob(os.path.join(out, "*_0016.json")):
        runs[os.path.basename(path).split("_")[0]] = json.load(open(path))
    best = min(runs, key=lambda s: runs[s]["images"][3]["truth"]["rel_mse"] / runs[s]["images"][0]["truth"]["rel_mse"])
    lines = [s for s in runs if "line" in runs[s]["images"][0] and s != best]
    scenes = [best] + ([max(lines, key=lambda s: runs[s]["images"][0]["line"]["height_ratio"])] if lines else [])
    rows = []
    for scene in sorted(scenes):
        d = os.path.join(renders, "scene_" + scene)
        paths = [os.path.join(d, "spp0016.exr"), os.path.join(out, scene + "_0016_2.exr"),
                 os.path.join(out, scene + "_0016_3.exr"), os.path.join(d, "ref.exr")]
        bands = [bands_of(p)[0] for p in paths]
        w = specden.spectral_rgb_weights(bands_of(paths[0])[1])
        rgbs = [b @ w.T for b in bands]
        exposure = 0.8 / max(np.percentile(rgbs[-1], 99), 1e-6)
        h, wd = rgbs[0].shape[:2]
        marks = [(int(h * 0.7), int(wd * 0.3)), (int(h * 0.45), int(wd * 0.55)), (int(h * 0.25), int(wd * 0.8))]
        tiles = []
        for rgb in rgbs:
            t = display(rgb, exposure)
            for k, (y, x) in enumerate(marks):
                t[max(0, y - 2):y + 3, max(0, x - 2)] = t[max(0, y - 2):y + 3, min(wd - 1, x + 2)] = (1, 1, 0)
                t[max(0, y - 2), max(0, x - 2):x + 3] = t[min(h - 1, y + 2), max(0, x - 2):x + 3] = (1, 1, 0)
            tiles.append(np.repeat(np.repeat(t, SCALE, 0), SCALE, 1))
        row = np.concatenate(tiles, 1)
        colours = [(0.6, 0.6, 0.6), (0.95, 0.5, 0.05), (0.1, 0.35, 0.9), (0, 0, 0)]
        plots = [plot([b[y - 1:y + 2, x - 1:x + 2].mean((0, 1)) for b in bands], colours) for y, x in marks]
        strip = np.concatenate(plots, 1)
        pad = np.ones((strip.shape[0], row.shape[1] - strip.shape[1], 3), np.float32) if strip.shape[1] < row.shape[1] else None
        strip = np.concatenate([strip, pad], 1) if pad is not None else strip[:, :row.shape[1]]
        rows += [row, np.ones((4, row.shape[1], 3), np.float32), strip, np.ones((8, row.shape[1], 3), np.float32)]
    img = np.concatenate(rows, 0)
    buf = oiio.ImageBuf(oiio.ImageSpec(img.shape[1], img.shape[0], 3, "uint8"))
    buf.set_pixels(oiio.ROI(), (img * 255 + 0.5).astype(np.uint8))
    if not buf.write(figure):
        sys.exit("spectral_figure.py: " + buf.geterror())
    print("spectral_figure.py: wrote %s (scenes %s)" % (figure, ", ".join(sorted(scenes))))


if __name__ == "__main__":
    main()
