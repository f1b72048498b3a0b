// SPDX-License-Identifier: Apache-2.0
#include "core/image/image_stats.h"

#include "core/image/luminance.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace specden::core {

NonFiniteCount count_non_finite(const ImageView& view)
{
    int64_t nan = 0, inf = 0;
#pragma omp parallel for reduction(+ : nan, inf) schedule(static)
    for (int y = 0; y < view.height; ++y)
        for (int x = 0; x < view.width; ++x) {
            const float* p = view.at(x, y);
            for (int c = 0; c < view.channels; ++c) {
                nan += std::isnan(p[c]);
                inf += std::isinf(p[c]);
            }
        }
    return {nan, inf};
}

float auto_exposure(const ImageView& color)
{
    constexpr int block = 16;
    constexpr float key = 0.18f;
    constexpr float eps = 1e-8f;
    const int bw = (color.width + block - 1) / block, bh = (color.height + block - 1) / block;
    double log_sum = 0;
    int64_t count = 0;
#pragma omp parallel for reduction(+ : log_sum, count) schedule(static)
    for (int by = 0; by < bh; ++by)
        for (int bx = 0; bx < bw; ++bx) {
            double sum = 0;
            int n = 0;
            for (int y = by * block; y < std::min((by + 1) * block, color.height); ++y)
                for (int x = bx * block; x < std::min((bx + 1) * block, color.width); ++x) {
                    const float* p = color.at(x, y);
                    float l = rec709_luminance(p);
                    if (std::isfinite(l)) {
                        sum += std::max(l, 0.f);
                        ++n;
                    }
                }
            if (n > 0 && sum / n > eps) {
                log_sum += std::log2(sum / n);
                ++count;
            }
        }
    return count > 0 ? key / float(std::exp2(log_sum / count)) : 1.f;
}

float max_depth(const ImageView& depth)
{
    float m = 0.f;
#pragma omp parallel for reduction(max : m) schedule(static)
    for (int y = 0; y < depth.height; ++y)
        for (int x = 0; x < depth.width; ++x) {
            float d = *depth.at(x, y);
            if (std::isfinite(d) && d > m)
                m = d;
        }
    return m;
}

}  // namespace specden::core
