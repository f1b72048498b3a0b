// SPDX-License-Identifier: Apache-2.0
#include "core/image/temporal_accumulation.h"

#include "core/util/error.h"

#include <algorithm>
#include <cmath>

namespace specden::core {

namespace {

void check_size(const ImageView& a, const ImageView& b, const char* what, int channels)
{
    if (a.width != b.width || a.height != b.height)
        SPECDEN_ERROR("temporal accumulation: ", what, " is ", b.width, "x", b.height, ", this frame ", a.width,
                      "x", a.height);
    if (b.channels != channels)
        SPECDEN_ERROR("temporal accumulation: ", what, " has ", b.channels, " channels, expected ", channels);
}

}  // namespace

TemporalStats accumulate_temporal(const ImageView& current, const ImageView& history, const ImageView& trust,
                                  const ImageView& out, const TemporalOptions& options)
{
    const int nc = current.channels;
    check_size(current, history, "the history", nc);
    check_size(current, trust, "the trust mask", 1);
    check_size(current, out, "the output", nc);
    if (nc > 4) SPECDEN_ERROR("temporal accumulation: ", nc, " channels, at most 4");
    const int w = current.width, h = current.height;
    long long followed = 0, clamped = 0;
#pragma omp parallel for schedule(static) reduction(+ : followed, clamped)
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float* c = current.at(x, y);
            const float* hist = history.at(x, y);
            float* o = out.at(x, y);
            bool use = *trust.at(x, y) > 0.5f;
            for (int k = 0; k < nc && use; ++k) use = std::isfinite(hist[k]);
            if (!use) {
                std::copy(c, c + nc, o);
                continue;
            }
            // The 3x3 neighbourhood's mean and spread (edges take the pixels there are).
            float sum[4] = {}, sum2[4] = {};
            int n = 0;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const int nx = x + dx, ny = y + dy;
                    if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
                    const float* v = current.at(nx, ny);
                    for (int k = 0; k < nc; ++k) {
                        sum[k] += v[k];
                        sum2[k] += v[k] * v[k];
                    }
                    ++n;
                }
            bool moved = false;
            float kept[4];
            for (int k = 0; k < nc; ++k) {
                const float mean = sum[k] / float(n);
                const float sd = std::sqrt(std::max(0.f, sum2[k] / float(n) - mean * mean));
                const float half = options.spread * sd + options.tolerance * std::fabs(mean);
                // The box always holds this frame's own value: its pixel may lie outside
                // its neighbourhood's mean +- spread (an edge, a highlight).
                const float lo = std::min(mean - half, c[k]), hi = std::max(mean + half, c[k]);
                kept[k] = std::min(std::max(hist[k], lo), hi);
                moved |= kept[k] != hist[k];
            }
            const float blend = moved ? options.clamped_blend : options.blend;
            for (int k = 0; k < nc; ++k) o[k] = blend * c[k] + (1 - blend) * kept[k];
            ++followed;
            clamped += moved;
        }
    return {(long long)w * h, followed, clamped};
}

}  // namespace specden::core
