// SPDX-License-Identifier: Apache-2.0
#include "core/image/gamut_compression.h"

#include "core/image/luminance.h"
#include "core/util/error.h"

#include <algorithm>
#include <cmath>

namespace specden::core {

namespace {

/// One separable Gaussian pass over `in` (planes of w x h) into `out`, along x or y. Each
/// tap is added to a whole row at once, so the loops run contiguous and vectorise; the
/// image's edges are clamped (the border pixel stands for what lies beyond).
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
            std::fill_n(dst, w, 0.f);
            if (along_x) {
                const float* src = plane + size_t(y) * w;
                const int x0 = std::min(r, w), x1 = std::max(x0, w - r);  // [x0, x1): every tap inside
                for (int k = -r; k <= r; ++k) {
                    const float t = taps[size_t(k + r)];
#pragma omp simd
                    for (int x = x0; x < x1; ++x) dst[x] += t * src[x + k];
                }
                for (int x = 0; x < w; ++x) {
                    if (x == x0 && x1 > x0) x = x1;  // the interior is done
                    if (x >= w) break;
                    float sum = 0;
                    for (int k = -r; k <= r; ++k) sum += taps[size_t(k + r)] * src[std::clamp(x + k, 0, w - 1)];
                    dst[x] = sum;
                }
            } else {
                for (int k = -r; k <= r; ++k) {
                    const float t = taps[size_t(k + r)];
                    const float* src = plane + size_t(std::clamp(y + k, 0, h - 1)) * w;
#pragma omp simd
                    for (int x = 0; x < w; ++x) dst[x] += t * src[x];
                }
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

    // On a grid of cells `cell` px wide: the local mean is low-pass (sigma 4 px), and the
    // planes of a full 720p frame would cost more in fresh pages than all the arithmetic.
    const int cell = std::max(1, std::min(4, int(g.sigma_px / 2)));
    const int cw = (w + cell - 1) / cell, ch = (h + cell - 1) / cell;
    const float sigma = g.sigma_px / float(cell);
    const int r = int(std::ceil(2 * sigma));
    std::vector<float> taps(size_t(2 * r + 1));
    float total = 0, squares = 0;
    for (int k = -r; k <= r; ++k) total += taps[size_t(k + r)] = std::exp(-0.5f * k * k / (sigma * sigma));
    for (float& t : taps) squares += (t /= total) * t;
    // A weighted mean's variance is a pixel's times the sum of the squared weights: the
    // separable taps' squared, spread evenly over each cell's pixels.
    const float weight_squares = squares * squares / float(cell * cell);

    // The three channels' cell means and their squares' (the local mean and its noise).
    const size_t n = size_t(cw) * ch;
    std::vector<float> planes(6 * n), blurred(planes.size());
#pragma omp parallel for schedule(static)
    for (int cy = 0; cy < ch; ++cy)
        for (int cx = 0; cx < cw; ++cx) {
            double sum[6] = {0, 0, 0, 0, 0, 0};
            int count = 0;
            for (int y = cy * cell; y < std::min(h, (cy + 1) * cell); ++y)
                for (int x = cx * cell; x < std::min(w, (cx + 1) * cell); ++x, ++count) {
                    const float* p = color.at(x, y);
                    for (int c = 0; c < 3; ++c) {
                        const float v = std::isfinite(p[c]) ? p[c] : 0.f;
                        sum[c] += v;
                        sum[c + 3] += double(v) * v;
                    }
                }
            for (int c = 0; c < 6; ++c) planes[size_t(c) * n + size_t(cy) * cw + cx] = float(sum[c] / count);
        }
    gaussian_pass(planes, blurred, cw, ch, taps, true);
    gaussian_pass(blurred, planes, cw, ch, taps, false);

    std::vector<float> coarse(n, 1.f);
    for (size_t i = 0; i < n; ++i) {
        const float m[3] = {planes[i], planes[n + i], planes[2 * n + i]};
        const float Y = rec709_luminance(m);
        if (!(Y > 0)) continue;  // black or negative: nothing a desaturation could fix
        float s = 1.f;
        for (int c = 0; c < 3; ++c) {
            // Outside only beyond the tolerance and beyond the mean's own noise: the
            // coloured speckle of dispersion can take a mean below 0 where the light is not.
            const float variance = std::max(planes[(3 + size_t(c)) * n + i] - m[c] * m[c], 0.f);
            const float noise = g.noise_sigmas * std::sqrt(variance * weight_squares);
            const float v = m[c] + g.tolerance * Y + noise;  // the depth below the tolerated edge
            if (v < 0) {
                // Continuous in v: the margin grows from 0 at v = 0, where s is exactly 1.
                const float margin = std::min(g.margin, -v / Y);
                s = std::min(s, (1.f - margin) * Y / (Y - v));
            }
        }
        coarse[i] = std::max(s, g.min_scale);
    }
    if (std::all_of(coarse.begin(), coarse.end(), [](float s) { return s == 1.f; })) return scales;
    // Bilinear from the cells' centres; exactly 1 wherever the four cells around are.
#pragma omp parallel for schedule(static)
    for (int y = 0; y < h; ++y) {
        const float fy = std::clamp((y + 0.5f) / cell - 0.5f, 0.f, float(ch - 1));
        const int y0 = int(fy), y1 = std::min(y0 + 1, ch - 1);
        const float ty = fy - float(y0);
        for (int x = 0; x < w; ++x) {
            const float fx = std::clamp((x + 0.5f) / cell - 0.5f, 0.f, float(cw - 1));
            const int x0 = int(fx), x1 = std::min(x0 + 1, cw - 1);
            const float tx = fx - float(x0);
            const float a = coarse[size_t(y0) * cw + x0], b = coarse[size_t(y0) * cw + x1],
                        c = coarse[size_t(y1) * cw + x0], d = coarse[size_t(y1) * cw + x1];
            if (a == 1.f && b == 1.f && c == 1.f && d == 1.f) continue;
            scales[size_t(y) * w + x] = (a + (b - a) * tx) + ((c + (d - c) * tx) - (a + (b - a) * tx)) * ty;
        }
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
