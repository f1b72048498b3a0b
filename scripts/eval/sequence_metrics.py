#!/usr/bin/env python3
"""Scores denoised frame sequences against two independent references a frame: per-frame
error, flicker, and the error where the picture changes, all noise-corrected.

Usage: sequence_metrics.py --ref REF_# --ref-b REFB_# --frames A-B LABEL=PATTERN...
       [--format md|json]
A pattern holds one `#` for the frame number (4 digits, as specden's). Images are exposed
from the first reference frame (key 0.18 on the geometric mean of 16-pixel block means, as
`specden eval`), clamped, sRGB-encoded and scaled to 0..255 (the paper's Table 1 display).

With references A and B whose noise is independent of each other and of the output o, a
product of differences estimates the error against the truth T: E[(o - A)(o - B)] =
E[(o - T)^2]. The same holds for frame-to-frame changes (d = x_t - x_{t-1}):
- mse: the per-frame display MSE against the truth, averaged over frames;
- flicker: mean of (d_o - d_A)(d_o - d_B) over frames 2..N: how much more (or less) the output
  changes from frame to frame than the truth does: the shimmer a viewer sees. The
  references' own flicker against the truth is mean (d_A - d_B)^2 / 2;
- changing: mse over the pixels whose display luminance changes by more than 8 between
  frames in both references (a moving object's edges, what it uncovers): ghosting shows there;
- shift: the colour shift, per frame: the MSE of the display chroma (BT.709 Cb, Cr of the
  display values) after a sigma-4 blur, so that blotches and hue shifts count, not speckle;
- detail: the high-pass energy of the display luminance (Y - its sigma-2 blur) over the
  truth's, whose energy is mean hp_A * hp_B: below 1 blurs texture away.
"""
import argparse
import json
import sys

import numpy as np
import OpenImageIO as oiio


def frames_of(spec):
    a, b = spec.split("-")
    return list(range(int(a), int(b) + 1))


def read_rgb(pattern, frame):
    path = pattern.replace("#", "%04d" % frame)
    buf = oiio.ImageBuf(path)
    if buf.has_error:
        sys.exit("sequence_metrics.py: %s: %s" % (path, buf.geterror()))
    spec = buf.spec()
    idx = [spec.channelindex(c) for c in ("R", "G", "B")]
    if min(idx) < 0:
        sys.exit("sequence_metrics.py: %s: no R, G, B" % path)
    px = buf.get_pixels(oiio.FLOAT)
    return np.nan_to_num(px[:, :, idx].astype(np.float64))


def luminance(rgb):
    return rgb @ np.array([0.2126, 0.7152, 0.0722])


def auto_exposure(rgb):
    h, w = rgb.shape[:2]
    lum = np.maximum(luminance(rgb), 0)
    logs = []
    for y in range(0, h, 16):
        for x in range(0, w, 16):
            m = lum[y:y + 16, x:x + 16].mean()
            if m > 1e-8:
                logs.append(np.log(m))
    return 0.18 / np.exp(np.mean(logs)) if logs else 1.0


def display(rgb, exposure):
    v = np.clip(rgb * exposure, 0, 1)
    return 255 * np.where(v <= 0.0031308, 12.92 * v, 1.055 * np.power(v, 1 / 2.4) - 0.055)


def blur(img, sigma):
    r = int(np.ceil(3 * sigma))
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma) ** 2)
    k /= k.sum()
    pad = np.pad(img, [(r, r), (r, r)] + [(0, 0)] * (img.ndim - 2), mode="edge")
    out = sum(k[i] * pad[i:i + img.shape[0], r:r + img.shape[1]] for i in range(2 * r + 1))
    pad = np.pad(out, [(0, 0), (r, r)] + [(0, 0)] * (img.ndim - 2), mode="edge")
    return sum(k[i] * pad[:, i:i + img.shape[1]] for i in range(2 * r + 1))


def chroma(x):
    y = luminance(x)
    return blur(np.stack([(x[..., 2] - y) / 1.8556, (x[..., 0] - y) / 1.5748], axis=-1), 4.0)


def score(out, ref_a, ref_b):
    n = len(out)
    mse = np.mean([np.mean((o - a) * (o - b)) for o, a, b in zip(out, ref_a, ref_b)])
    flicker, ref_flicker, changing = [], [], []
    for t in range(1, n):
        do, da, db = out[t] - out[t - 1], ref_a[t] - ref_a[t - 1], ref_b[t] - ref_b[t - 1]
        flicker.append(np.mean((do - da) * (do - db)))
        ref_flicker.append(np.mean((da - db) ** 2) / 2)
        moving = (np.abs(luminance(da)) > 8) & (np.abs(luminance(db)) > 8)
        if moving.any():
            changing.append(np.mean(((out[t] - ref_a[t]) * (out[t] - ref_b[t]))[moving]))
    shift = np.mean([np.mean((chroma(o) - chroma(a)) * (chroma(o) - chroma(b))) for o, a, b in zip(out, ref_a, ref_b)])
    hp = lambda x: luminance(x) - blur(luminance(x), 2.0)
    detail = np.mean([np.mean(hp(o) ** 2) / max(1e-9, np.mean(hp(a) * hp(b))) for o, a, b in zip(out, ref_a, ref_b)])
    return {"mse": float(mse), "flicker": float(np.mean(flicker)), "ref_flicker": float(np.mean(ref_flicker)),
            "changing": float(np.mean(changing)) if changing else float("nan"), "shift": float(shift),
            "detail": float(detail)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ref", required=True)
    ap.add_argument("--ref-b", required=True)
    ap.add_argument("--frames", required=True)
    ap.add_argument("--format", default="md", choices=["md", "json"])
    ap.add_argument("outputs", nargs="+", metavar="LABEL=PATTERN")
    a = ap.parse_args()
    frames = frames_of(a.frames)
    ref_a = [read_rgb(a.ref, f) for f in frames]
    ref_b = [read_rgb(a.ref_b, f) for f in frames]
    e = auto_exposure(ref_a[0])
    da, db = [display(x, e) for x in ref_a], [display(x, e) for x in ref_b]
    rows = []
    for item in a.outputs:
        label, pattern = item.split("=", 1)
        s = score([display(read_rgb(pattern, f), e) for f in frames], da, db)
        s["label"] = label
        rows.append(s)
    if a.format == "json":
        print(json.dumps(rows, indent=1))
        return
    print("| | MSE | colour shift | flicker | flicker / references' own | MSE where the picture changes | detail energy |")
    print("|---|---|---|---|---|---|---|")
    for s in rows:
        print("| %s | %.2f | %.2f | %.2f | %.2f | %.1f | %.2f |" % (
            s["label"], s["mse"], s["shift"], s["flicker"],
            s["flicker"] / s["ref_flicker"] if s["ref_flicker"] else float("nan"), s["changing"], s["detail"]))
    print("\nreferences' own flicker against the truth: %.2f" % rows[0]["ref_flicker"])


if __name__ == "__main__":
    main()
