// SPDX-License-Identifier: Apache-2.0
#include "core/image/emitter_passthrough.h"

#include "core/image/luminance.h"
#include "core/util/error.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <vector>

namespace specden::core {

std::vector<float> emitter_brightness(const ImageView& color, float exposure)
{
    const int w = color.width, h = color.height;
    auto luma = [&](int x, int y) {
        const float v = rec709_luminance(color.at(x, y)) * exposure;
        return std::isfinite(v) ? v : 0.f;
    };
    // An emitter's pixels, at its edges and corners too, are bright beside other bright
    // ones; a firefly or a lone speck of a caustic is not.
    std::vector<float> low(size_t(w) * h);
#pragma omp parallel for schedule(static)
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            float near[8];
            int k = 0;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx)
                    if (dx || dy) {
                        const int qx = x + dx, qy = y + dy;
                        near[k++] = qx >= 0 && qy >= 0 && qx < w && qy < h ? luma(qx, qy) : 0.f;
                    }
            std::nth_element(near, near + 2, near + 8, std::greater<float>());
            low[size_t(y) * w + x] = std::min(luma(x, y), near[2]);  // the third brightest neighbour
        }
    return low;
}

int64_t pass_emitters_through(const ImageView& input, const ImageView& output, float exposure,
                              const EmitterPassthrough& e)
{
    if (input.width != output.width || input.height != output.height || input.channels < 3 || output.channels < 3)
        SPECDEN_ERROR("emitter passthrough: input ", input.width, "x", input.height, "x", input.channels,
                      " and output ", output.width, "x", output.height, "x", output.channels, " do not match");
    if (!(e.start > 0) || !(e.full > e.start) || e.radius_px < 0 || !(e.range_sigma > 0) || !(exposure > 0))
        SPECDEN_ERROR("emitter passthrough: start ", e.start, " and full ", e.full, " (start < full), radius ",
                      e.radius_px, ", range sigma ", e.range_sigma, " and exposure ", exposure, " must be positive");
    const int w = input.width, h = input.height;
    // Most frames have no pixel that bright at all: then nothing is allocated.
    bool bright = false;
#pragma omp parallel for schedule(static) reduction(|| : bright)
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) bright = bright || rec709_luminance(input.at(x, y)) * exposure > e.start;
    if (!bright) return 0;
    const std::vector<float> low = emitter_brightness(input, exposure);
    const bool any = std::any_of(low.begin(), low.end(), [&](float b) { return b > e.start; });
    if (!any) return 0;

    const float inv_range = 1.f / (2 * e.range_sigma * e.range_sigma), r = float(e.radius_px);
    int64_t changed = 0;
    std::vector<float> result(size_t(w) * h * 3);
    std::vector<char> moved(size_t(w) * h, 0);
#pragma omp parallel for schedule(dynamic, 8) reduction(+ : changed)
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float b = low[size_t(y) * w + x];
            if (!(b > e.start)) continue;
            const float blend = std::min(1.f, (b - e.start) / (e.full - e.start));
            const float lb = std::log(b);
            double sum[3] = {0, 0, 0}, wsum = 0;
            for (int dy = -e.radius_px; dy <= e.radius_px; ++dy)
                for (int dx = -e.radius_px; dx <= e.radius_px; ++dx) {
                    const int qx = x + dx, qy = y + dy;
                    if (qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
                    const float bq = low[size_t(qy) * w + qx];
                    if (!(bq > 0)) continue;  // outside any emitter
                    const float d = std::log(bq) - lb;
                    const float spatial = std::exp(-0.5f * float(dx * dx + dy * dy) / (r * r / 4 + 1e-6f));
                    const float wt = spatial * std::exp(-d * d * inv_range);
                    const float* p = input.at(qx, qy);
                    if (!(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]))) continue;
                    for (int c = 0; c < 3; ++c) sum[c] += wt * p[c];
                    wsum += wt;
                }
            if (!(wsum > 0)) continue;  // the centre counts unless non-finite
            const float* o = output.at(x, y);
            float* res = &result[(size_t(y) * w + x) * 3];
            for (int c = 0; c < 3; ++c) res[c] = o[c] + blend * (float(sum[c] / wsum) - o[c]);
            moved[size_t(y) * w + x] = 1;
            ++changed;
        }
    // Written after every mean is taken, so that output may alias input.
#pragma omp parallel for schedule(static)
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            if (moved[size_t(y) * w + x]) std::copy_n(&result[(size_t(y) * w + x) * 3], 3, output.at(x, y));
    return changed;
}

}  // namespace specden::core
