#!/usr/bin/env python3
"""bench_python: one 1280x720 frame through the Python module against the same frame
through the C++ library (bench_frame), in the same run: median ms of Denoiser.run on
arrays already in memory, against median ms of specden::Denoiser::run on an ImageBuf
already in memory. Target: Python at most 5% slower.
Usage: PYTHONPATH=build/python python3 bench/bench_python.py [BUILD] [RUNS] [PRECISION]"""
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import OpenImageIO as oiio

import specden

build = sys.argv[1] if len(sys.argv) > 1 else "build"
runs = int(sys.argv[2]) if len(sys.argv) > 2 else 5
precision = sys.argv[3] if len(sys.argv) > 3 else "auto"
here = os.path.dirname(os.path.abspath(__file__))
with tempfile.TemporaryDirectory() as tmp:
    frame = os.path.join(tmp, "frame.exr")
    subprocess.run(["oiiotool", os.path.join(here, "..", "examples", "data", "glass_spp0016.exr"),
                    "--resize", "1280x720", "-d", "float", "-o", frame], check=True)
    buf = oiio.ImageBuf(frame)
    spec = buf.spec()
    px = buf.get_pixels(oiio.FLOAT)
    pick = lambda names: np.ascontiguousarray(px[..., [spec.channelindex(n) for n in names]])
    color, albedo = pick(["R", "G", "B"]), pick(["Albedo.R", "Albedo.G", "Albedo.B"])
    normal, depth = pick(["Ns.X", "Ns.Y", "Ns.Z"]), pick(["P.Z"])
    cpp = float(subprocess.run([os.path.join(build, "bench", "bench_frame"), frame, str(runs), precision],
                               check=True, capture_output=True, text=True).stdout)
    d = specden.Denoiser(precision=precision)
    d.run(color, albedo, normal, depth)  # warm-up, as bench_frame does
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        d.run(color, albedo, normal, depth)
        times.append((time.perf_counter() - t0) * 1e3)
    py = statistics.median(times)
print(f'{{"case":"python_720p","precision":"{precision}","cpp_ms":{cpp:.1f},"python_ms":{py:.1f},"ratio":{py / cpp:.4f}}}')
print(f"| C++ specden::Denoiser::run | {cpp:.0f} ms |")
print(f"| Python specden.Denoiser.run | {py:.0f} ms |")
print(f"Python / C++: {py / cpp:.3f} (target <= 1.05)")
