// SPDX-License-Identifier: Apache-2.0
// bench_spectral: a 1280x720 spectral frame (the spectral fixture, resized, with its gbuffer
// AOVs), denoised in memory by the default, all in the same run:
//   - the RGB alone (Options::spectral off): the baseline;
//   - RGB and 16 bands (the default): target <= 2x the baseline;
//   - RGB and 64 bands (the 16 interpolated across wavelength): within the memory cap; and
//     under a 512 MiB cap, filtered in strips, the same bits as in one strip (seam-free);
// and the peak resident memory of the process. Median of RUNS runs each.
// Usage: bench_spectral [RUNS] [MAXMEM_MB]   (run from the repository root)
#include "specden/denoise.h"

#include <OpenImageIO/imagebufalgo.h>

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace {

const std::string data = "tests/data/pbrt_spectral48_";

OIIO::ImageBuf resized(const std::string& path)
{
    OIIO::ImageBuf src(path);
    OIIO::ImageSpec spec = src.spec();
    spec.width = spec.full_width = 1280;
    spec.height = spec.full_height = 720;
    spec.set_format(OIIO::TypeDesc::FLOAT);
    OIIO::ImageBuf out(spec);
    if (!OIIO::ImageBufAlgo::resize(out, src)) {
        std::fprintf(stderr, "bench_spectral: %s: %s\n", path.c_str(), out.geterror().c_str());
        std::exit(1);
    }
    return out;
}

/// The frame with `n` bands over 360-830 nm, interpolated from its 16.
OIIO::ImageBuf with_bands(const OIIO::ImageBuf& frame, int n)
{
    const auto bands = specden::spectral_channels(frame.spec());
    const int w = frame.spec().width, h = frame.spec().height, m = int(bands.size());
    std::vector<std::string> names{"R", "G", "B"};
    std::vector<double> nm;
    for (int i = 0; i < n; ++i) {
        nm.push_back(360 + 470.0 / n * (i + 0.5));
        std::string q = std::to_string(nm.back());
        std::replace(q.begin(), q.end(), '.', ',');
        names.push_back("S0." + q + "nm");
    }
    OIIO::ImageSpec spec(w, h, 3 + n, OIIO::TypeDesc::FLOAT);
    spec.channelnames = names;
    spec.attribute("spectralLayoutVersion", "1.0");
    OIIO::ImageBuf out(spec);
    std::vector<float> px(size_t(frame.spec().nchannels)), o(size_t(3 + n));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            frame.getpixel(x, y, px.data(), frame.spec().nchannels);
            o[0] = px[0], o[1] = px[1], o[2] = px[2];
            for (int i = 0; i < n; ++i) {
                int k = 0;
                while (k < m - 2 && bands[k + 1].wavelength_nm < nm[i]) ++k;
                const double t = std::clamp((nm[i] - bands[k].wavelength_nm) /
                                                (bands[k + 1].wavelength_nm - bands[k].wavelength_nm), 0.0, 1.0);
                o[3 + i] = float((1 - t) * px[bands[k].channel] + t * px[bands[k + 1].channel]);
            }
            out.setpixel(x, y, o.data(), 3 + n);
        }
    return out;
}

double median_ms(specden::Denoiser& d, const OIIO::ImageBuf& src, const specden::Aux& aux, int runs,
                 OIIO::ImageBuf& dst, specden::Report* report)
{
    if (!d.run(dst, src, aux, {}, 0, report)) {  // warm-up: builds the networks for this size
        std::fprintf(stderr, "bench_spectral: %s\n", dst.geterror().c_str());
        std::exit(1);
    }
    std::vector<double> ms;
    for (int i = 0; i < runs; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        d.run(dst, src, aux);
        ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    std::sort(ms.begin(), ms.end());
    return ms[ms.size() / 2];
}

double stage(const specden::Report& r, const char* name)
{
    for (const auto& [s, v] : r.stage_seconds)
        if (s == name) return v;
    return 0;
}

}  // namespace

int main(int argc, char** argv)
{
    const int runs = argc > 1 ? std::atoi(argv[1]) : 3;
    const int maxmem = argc > 2 ? std::atoi(argv[2]) : 1024;
    const OIIO::ImageBuf frame = resized(data + "spp0016.exr");
    specden::Aux aux;
    aux.albedo = aux.normal = aux.depth = resized(data + "gbuffer.exr");
    const OIIO::ImageBuf frame64 = with_bands(frame, 64);

    specden::Options off, on;
    off.spectral = "off";
    off.max_memory_mb = on.max_memory_mb = maxmem;
    specden::Denoiser rgb(off), spectral(on);
    OIIO::ImageBuf dst, dst64;
    specden::Report r16, r64;
    const double t_rgb = median_ms(rgb, frame, aux, runs, dst, nullptr);
    const double t_16 = median_ms(spectral, frame, aux, runs, dst, &r16);
    const double t_64 = median_ms(spectral, frame64, aux, runs, dst64, &r64);
    // Seam-free: the 64 bands in many strips (a cap of 512 MiB) and in one (a cap that holds
    // the whole frame) give the same bits.
    specden::Options narrow = on, whole = on;
    narrow.max_memory_mb = 512;
    whole.max_memory_mb = 1 << 16;
    narrow.tile = whole.tile = 384;  // the networks' tiles alike: the same RGB to guide the bands
    specden::Denoiser strips(narrow), one(whole);
    OIIO::ImageBuf dst_strips, dst_one;
    specden::Report r_strips, r_one;
    strips.run(dst_strips, frame64, aux, {}, 0, &r_strips);
    one.run(dst_one, frame64, aux, {}, 0, &r_one);
    const auto rgb_diff = OIIO::ImageBufAlgo::compare(OIIO::ImageBufAlgo::channels(dst_strips, 3, {0, 1, 2}),
                                                      OIIO::ImageBufAlgo::channels(dst_one, 3, {0, 1, 2}), 0, 0);
    const auto all_diff = OIIO::ImageBufAlgo::compare(dst_strips, dst_one, 0, 0);
    const bool same = all_diff.maxerror == 0;
    if (!same)
        std::printf("strips against one: RGB differs by up to %g, bands by up to %g (at %d,%d channel %d)\n",
                    rgb_diff.maxerror, all_diff.maxerror, all_diff.maxx, all_diff.maxy, all_diff.maxc);
    auto line_of = [](const specden::Report& r) {
        const size_t a = r.summary.find("bands denoised (");
        return a == std::string::npos ? std::string("?") : r.summary.substr(a, r.summary.find(')', a) - a + 1);
    };
    struct rusage ru {};
    getrusage(RUSAGE_SELF, &ru);
    std::printf("1280x720, median of %d, memory cap %d MiB\n", runs, maxmem);
    std::printf("RGB alone            %8.1f ms\n", t_rgb);
    std::printf("RGB + 16 bands       %8.1f ms  %.2fx the RGB's (target <= 2x); spectral stage %.0f ms; %s\n", t_16,
                t_16 / t_rgb, 1e3 * stage(r16, "spectral"), line_of(r16).c_str());
    std::printf("RGB + 64 bands       %8.1f ms  %.2fx the RGB's; spectral stage %.0f ms; %s\n", t_64, t_64 / t_rgb,
                1e3 * stage(r64, "spectral"), line_of(r64).c_str());
    std::printf("64 bands, cap 512 MiB (%s) and one strip (%s): %s\n", line_of(r_strips).c_str(), line_of(r_one).c_str(),
                same ? "the same bits" : "DIFFERENT");
    std::printf("peak resident memory %.0f MiB (the 64-band frame in and out: %.0f MiB each)\n", ru.ru_maxrss / 1024.0,
                1280.0 * 720 * 67 * 4 / (1024 * 1024));
    return same ? 0 : 1;
}
