// SPDX-License-Identifier: Apache-2.0
#include "core/image/gamut_compression.h"

#include "core/image/luminance.h"
#include "core/util/error.h"

#include <algorithm>
#include <cmath>

namespace specden::core {

namespace {

/// One separable Gaussian pass over `in` (planes of w x h), along x or y, into `out`.
void gaussian_pass(const std::vector<float>& in, std::vector<float>& out, int w, int h, const std::vector<float>& taps,
                   bool along_x)
{
    const int r = int(taps.size()) / 2;
    const int planes = int(in.size() / (size_t(w) * h));
#pragma omp parallel for collapse(2) schedule(static)
    for (int c = 0; c < planes; ++c)
        for (int y = 0; y < h; ++y) {
            const float* plane = &in[size_t(c) * w * h];
            float* dst = &out[(size_t(c) * h + y) * w];
            for (int x = 0; x < w; ++x) {
                float sum = 0;
                for (int k = -r; k <= r; ++k) {
                    // Clamped at the edges: the border pixel stands for what lies beyond.
                    const int sx = along_x ? std::clamp(x + k, 0, w - 1) : x;
                    const int sy = along_x ? y : std::clamp(y + k, 0, h - 1);
                    sum += taps[size_t(k + r)] * plane[size_t(sy) * w + sx];
                }
                dst[x] = sum;
            }
        }
}

template <class F>
void for_scaled_pixels(const ImageView& color, const std::vector<float>& scales, F&& f)
{
    if (scales.size() != size_t(color.width) * color.height || color.channels < 3)
        SPECDEN_ERROR("gamut compression: ", scales.size(), " scales for a ", color.width, "x", color.height, "x",
                      color.channels, " image");
#pragma omp parallel for schedule(static)
    for (int y = 0; y < color.height; ++y)
        for (int x = 0; x < color.width; ++x) {
            const float s = scales[size_t(y) * color.width + x];
            if (s < 1.f) f(color.at(x, y), s);
        }
}

}  // namespace

std::vector<float> gamut_scales(const ImageView& color, const GamutCompression& g)
{
    if (!(g.sigma_px > 0) || !(g.margin >= 0 && g.margin < 1) || !(g.min_scale > 0 && g.min_scale <= 1) ||
        !(g.tolerance >= 0 && g.tolerance < 1))
        SPECDEN_ERROR("gamut compression: sigma ", g.sigma_px, " must be positive, margin ", g.margin,
                      " and tolerance ", g.tolerance, " in [0, 1) and min scale ", g.min_scale, " in (0, 1]");
    const int w = color.width, h = color.height;
    std::vector<float> scales(size_t(w) * h, 1.f);
    if (w == 0 || h == 0) return scales;
    const int r = int(std::ceil(2 * g.sigma_px));
    std::vector<float> taps(size_t(2 * r + 1));
    float total = 0, squares = 0;
    for (int k = -r; k <= r; ++k) total += taps[size_t(k + r)] = std::exp(-0.5f * k * k / (g.sigma_px * g.sigma_px));
    for (float& t : taps) squares += (t /= total) * t;
    // The sum of the squared 2D weights: a weighted mean's variance is this times a pixel's.
    const float weight_squares = squares * squares;

    // The three channels and their squares: the local mean and the noise of that mean.
    std::vector<float> planes(size_t(6) * w * h), blurred(planes.size());
#pragma omp parallel for schedule(static)
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float* p = color.at(x, y);
            for (int c = 0; c < 3; ++c) {
                const float v = std::isfinite(p[c]) ? p[c] : 0.f;
                planes[(size_t(c) * h + y) * w + x] = v;
                planes[(size_t(c + 3) * h + y) * w + x] = v * v;
            }
        }
    gaussian_pass(planes, blurred, w, h, taps, true);
    gaussian_pass(blurred, planes, w, h, taps, false);

    const size_t n = size_t(w) * h;
#pragma omp parallel for schedule(static)
    for (int64_t i = 0; i < int64_t(n); ++i) {
        const float m[3] = {planes[size_t(i)], planes[n + size_t(i)], planes[2 * n + size_t(i)]};
        const float Y = rec709_luminance(m);
        if (!(Y > 0)) continue;  // black or negative: nothing a desaturation could fix
        float s = 1.f;
        for (int c = 0; c < 3; ++c) {
            // Outside only beyond the tolerance and beyond the mean's own noise: the
            // coloured speckle of dispersion can take a mean below 0 where the light is not.
            const float variance = std::max(planes[(3 + size_t(c)) * n + size_t(i)] - m[c] * m[c], 0.f);
            const float noise = g.noise_sigmas * std::sqrt(variance * weight_squares);
            const float v = m[c] + g.tolerance * Y + noise;  // the depth below the tolerated edge
            if (v < 0) {
                // Continuous in v: the margin grows from 0 at v = 0, where s is exactly 1.
                const float margin = std::min(g.margin, -v / Y);
                s = std::min(s, (1.f - margin) * Y / (Y - v));
            }
        }
        scales[size_t(i)] = std::max(s, g.min_scale);
    }
    return scales;
}

bool any_out_of_gamut(const std::vector<float>& scales)
{
    return std::any_of(scales.begin(), scales.end(), [](float s) { return s < 1.f; });
}

void compress_gamut(const ImageView& color, const std::vector<float>& scales)
{
    for_scaled_pixels(color, scales, [](float* p, float s) {
        const float Y = rec709_luminance(p);
        for (int c = 0; c < 3; ++c) p[c] = Y + s * (p[c] - Y);
    });
}

void expand_gamut(const ImageView& color, const std::vector<float>& scales)
{
    for_scaled_pixels(color, scales, [](float* p, float s) {
        const float Y = rec709_luminance(p), inv = 1.f / s;
        for (int c = 0; c < 3; ++c) p[c] = Y + (p[c] - Y) * inv;
    });
}

}  // namespace specden::core
