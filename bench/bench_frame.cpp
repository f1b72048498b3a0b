// SPDX-License-Identifier: Apache-2.0
// bench_frame: median milliseconds of specden::Denoiser::run on one image already in
// memory (the C++ side of bench/bench_python.py).
// Usage: bench_frame IMAGE [RUNS] [PRECISION] [SINGLEMODEL|-] [MODE|-] [SYMMETRIC] [ANCHOR] [GAMUT]; SINGLEMODEL
// replaces the default mode's network (e.g. a kernel-predicting one), so two can be timed on
// the same machine; MODE times another mode (e.g. fast) instead of the default; SYMMETRIC 0
// times one pass of the colour networks instead of the mode's own choice (-1); ANCHOR 0 times
// it without the colour anchor; GAMUT 0 without the gamut and emitter steps.
#include "specden/denoise.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <cstdlib>
#include <vector>

int main(int argc, char** argv)
{
    if (argc < 2) {
        std::fprintf(stderr, "usage: bench_frame IMAGE [RUNS] [PRECISION] [SINGLEMODEL|-] [MODE|-] [SYMMETRIC] [ANCHOR] [GAMUT]\n");
        return 2;
    }
    const int runs = argc > 2 ? std::atoi(argv[2]) : 5;
    specden::Options o;
    if (argc > 3) o.precision = argv[3];
    if (argc > 4 && std::string(argv[4]) != "-") o.single_model = argv[4];
    if (argc > 5 && std::string(argv[5]) != "-") o.mode = argv[5];
    if (argc > 6) o.symmetric = std::atoi(argv[6]);
    if (argc > 7) o.anchor = std::atoi(argv[7]);
    if (argc > 8) o.gamut = o.emitters = std::atoi(argv[8]) != 0;
    OIIO::ImageBuf src(argv[1]);
    if (!src.read(0, 0, true, OIIO::TypeDesc::FLOAT)) {
        std::fprintf(stderr, "bench_frame: %s\n", src.geterror().c_str());
        return 1;
    }
    specden::Denoiser d(o);
    OIIO::ImageBuf dst;
    if (!d.run(dst, src)) {  // warm-up: builds the networks for this size
        std::fprintf(stderr, "bench_frame: %s\n", dst.geterror().c_str());
        return 1;
    }
    std::vector<double> ms;
    for (int i = 0; i < runs; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        d.run(dst, src);
        ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    std::sort(ms.begin(), ms.end());
    std::printf("%.2f\n", ms[ms.size() / 2]);
    return 0;
}
