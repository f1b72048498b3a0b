// SPDX-License-Identifier: Apache-2.0
#include "core/networks/kernel_filter.h"

#include "core/util/error.h"

#include <algorithm>
#include <cmath>
#include <omp.h>
#include <vector>

namespace specden::core::kernel {

namespace {

inline int clamp_index(int v, int n) { return v < 0 ? 0 : v >= n ? n - 1 : v; }

void check_kernel(int k, const PlaneShape& s)
{
    SPECDEN_CHECK(k >= 1 && k % 2 == 1 && s.channels > 0 && s.height > 0 && s.width > 0);
}

}  // namespace

int support_radius_px(int k, int scales)
{
    // One scale reads r pixels to either side. With more, a pixel of scale s (f = 2^s)
    // is the mean of an aligned f x f block, and the bilinear upsampling of each finer
    // scale reads one coarse pixel beyond the block a fine pixel lies in: summed over
    // the scales that is under 2 coarsest pixels, plus the coarsest kernel's r and the
    // pixel's own block, so at most (r + 3) * f - 1 pixels away. The coarsest decides.
    SPECDEN_CHECK(k >= 1 && scales >= 1);
    if (scales == 1) return radius(k);
    const int f = 1 << (scales - 1);
    return (radius(k) + 3) * f - 1;
}

void apply(const float* logits, int k, const float* image, const PlaneShape& s, float* out, float* weights)
{
    check_kernel(k, s);
    const int r = radius(k), taps = k * k;
    const size_t plane = s.plane();
#pragma omp parallel
    {
        std::vector<float> w(static_cast<size_t>(taps));
#pragma omp for schedule(static)
        for (int y = 0; y < s.height; ++y)
            for (int x = 0; x < s.width; ++x) {
                const size_t p = size_t(y) * s.width + x;
                // Softmax with the maximum subtracted: logits may be large.
                float m = logits[p];
                for (int t = 1; t < taps; ++t) m = std::max(m, logits[size_t(t) * plane + p]);
                float sum = 0;
                for (int t = 0; t < taps; ++t) sum += w[size_t(t)] = std::exp(logits[size_t(t) * plane + p] - m);
                const float inv = 1.f / sum;
                for (int t = 0; t < taps; ++t) w[size_t(t)] *= inv;
                if (weights)
                    for (int t = 0; t < taps; ++t) weights[size_t(t) * plane + p] = w[size_t(t)];
                for (int c = 0; c < s.channels; ++c) {
                    const float* img = image + size_t(c) * plane;
                    float acc = 0;
                    for (int dy = -r; dy <= r; ++dy) {
                        const float* row = img + size_t(clamp_index(y + dy, s.height)) * s.width;
                        const float* wt = w.data() + size_t(dy + r) * k;
                        for (int dx = -r; dx <= r; ++dx) acc += wt[dx + r] * row[clamp_index(x + dx, s.width)];
                    }
                    out[size_t(c) * plane + p] = acc;
                }
            }
    }
}

void apply_backward(const float* weights, int k, const float* image, const PlaneShape& s, const float* d_out,
                    float* d_logits, float* d_image)
{
    check_kernel(k, s);
    const int r = radius(k), taps = k * k;
    const size_t plane = s.plane();
    // d weight_t = sum_c d_out_c * image_c(p + t); through the softmax,
    // d logit_t = w_t * (d weight_t - sum_u w_u * d weight_u).
#pragma omp parallel
    {
        std::vector<float> dw(static_cast<size_t>(taps));
#pragma omp for schedule(static)
        for (int y = 0; y < s.height; ++y)
            for (int x = 0; x < s.width; ++x) {
                const size_t p = size_t(y) * s.width + x;
                std::fill(dw.begin(), dw.end(), 0.f);
                for (int c = 0; c < s.channels; ++c) {
                    const float g = d_out[size_t(c) * plane + p];
                    const float* img = image + size_t(c) * plane;
                    for (int dy = -r; dy <= r; ++dy) {
                        const float* row = img + size_t(clamp_index(y + dy, s.height)) * s.width;
                        float* d = dw.data() + size_t(dy + r) * k;
                        for (int dx = -r; dx <= r; ++dx) d[dx + r] += g * row[clamp_index(x + dx, s.width)];
                    }
                }
                float mean = 0;
                for (int t = 0; t < taps; ++t) mean += weights[size_t(t) * plane + p] * dw[size_t(t)];
                for (int t = 0; t < taps; ++t)
                    d_logits[size_t(t) * plane + p] = weights[size_t(t) * plane + p] * (dw[size_t(t)] - mean);
            }
    }
    if (!d_image) return;
    // The image gradient scatters each output pixel onto its taps. Strips of output
    // rows at least 2r + 1 high touch disjoint input rows when every other strip runs
    // at once, so the two passes need no atomics (edge clamping stays inside a strip's
    // own rows).
    const int strip = std::max(2 * r + 1, (s.height + 2 * omp_get_max_threads() - 1) / (2 * omp_get_max_threads()));
    const int strips = (s.height + strip - 1) / strip;
    for (int parity = 0; parity < 2; ++parity) {
#pragma omp parallel for schedule(static)
        for (int i = parity; i < strips; i += 2)
            for (int y = i * strip; y < std::min(s.height, (i + 1) * strip); ++y)
                for (int x = 0; x < s.width; ++x) {
                    const size_t p = size_t(y) * s.width + x;
                    for (int c = 0; c < s.channels; ++c) {
                        const float g = d_out[size_t(c) * plane + p];
                        float* dimg = d_image + size_t(c) * plane;
                        for (int dy = -r; dy <= r; ++dy) {
                            float* row = dimg + size_t(clamp_index(y + dy, s.height)) * s.width;
                            for (int dx = -r; dx <= r; ++dx)
                                row[clamp_index(x + dx, s.width)] +=
                                    g * weights[size_t((dy + r) * k + dx + r) * plane + p];
                        }
                    }
                }
    }
}

void downsample(const float* src, const PlaneShape& s, float* dst)
{
    const int hh = half_size(s.height), hw = half_size(s.width);
#pragma omp parallel for collapse(2) schedule(static)
    for (int c = 0; c < s.channels; ++c)
        for (int y = 0; y < hh; ++y) {
            const float* plane = src + size_t(c) * s.plane();
            const float* r0 = plane + size_t(2 * y) * s.width;
            const float* r1 = plane + size_t(std::min(2 * y + 1, s.height - 1)) * s.width;
            float* out = dst + (size_t(c) * hh + y) * hw;
            for (int x = 0; x < hw; ++x) {
                const int x1 = std::min(2 * x + 1, s.width - 1);
                out[x] = 0.25f * (r0[2 * x] + r0[x1] + r1[2 * x] + r1[x1]);
            }
        }
}

void downsample_backward(const float* d_dst, const PlaneShape& s, float* d_src)
{
    const int hh = half_size(s.height), hw = half_size(s.width);
    // Each source pixel belongs to one output pixel (a clamped odd edge counts twice),
    // so this gathers without races.
#pragma omp parallel for collapse(2) schedule(static)
    for (int c = 0; c < s.channels; ++c)
        for (int y = 0; y < s.height; ++y) {
            const float* g = d_dst + (size_t(c) * hh + y / 2) * hw;
            float* out = d_src + size_t(c) * s.plane() + size_t(y) * s.width;
            const float rows = (y == s.height - 1 && s.height % 2) ? 2.f : 1.f;
            for (int x = 0; x < s.width; ++x) {
                const float cols = (x == s.width - 1 && s.width % 2) ? 2.f : 1.f;
                out[x] += 0.25f * rows * cols * g[x / 2];
            }
        }
}

namespace {

/// The two coarse rows (or columns) a fine one at `j` blends in bilinear 2x
/// upsampling, weights 3/4 and 1/4: coarse pixel i's centre lies between fine
/// pixels 2i and 2i + 1, so an even j leans on i - 1, an odd one on i + 1 (clamped).
struct BilinearTaps {
    int near, far;
};

inline BilinearTaps bilinear_taps(int j, int coarse_n)
{
    const int i = j / 2;
    return {i, clamp_index(j % 2 == 0 ? i - 1 : i + 1, coarse_n)};
}

constexpr float near_weight = 0.75f, far_weight = 0.25f;

}  // namespace

void upsample(const float* src, const PlaneShape& s, float* dst)
{
    const int hh = half_size(s.height), hw = half_size(s.width);
#pragma omp parallel for collapse(2) schedule(static)
    for (int c = 0; c < s.channels; ++c)
        for (int y = 0; y < s.height; ++y) {
            const BilinearTaps ty = bilinear_taps(y, hh);
            const float* near_row = src + (size_t(c) * hh + ty.near) * hw;
            const float* far_row = src + (size_t(c) * hh + ty.far) * hw;
            float* out = dst + size_t(c) * s.plane() + size_t(y) * s.width;
            for (int x = 0; x < s.width; ++x) {
                const BilinearTaps tx = bilinear_taps(x, hw);
                const float near_v = near_weight * near_row[tx.near] + far_weight * near_row[tx.far];
                const float far_v = near_weight * far_row[tx.near] + far_weight * far_row[tx.far];
                out[x] = near_weight * near_v + far_weight * far_v;
            }
        }
}

void upsample_backward(const float* d_dst, const PlaneShape& s, float* d_src)
{
    const int hh = half_size(s.height), hw = half_size(s.width);
    // Scatter each fine gradient to the four coarse pixels it read; channels are
    // independent, so threads split them and never write the same value.
#pragma omp parallel for schedule(static)
    for (int c = 0; c < s.channels; ++c) {
        float* d = d_src + size_t(c) * hh * hw;
        for (int y = 0; y < s.height; ++y) {
            const BilinearTaps ty = bilinear_taps(y, hh);
            const float* g = d_dst + size_t(c) * s.plane() + size_t(y) * s.width;
            float* near_row = d + size_t(ty.near) * hw;
            float* far_row = d + size_t(ty.far) * hw;
            for (int x = 0; x < s.width; ++x) {
                const BilinearTaps tx = bilinear_taps(x, hw);
                const float gn = near_weight * g[x], gf = far_weight * g[x];
                near_row[tx.near] += near_weight * gn;
                near_row[tx.far] += far_weight * gn;
                far_row[tx.near] += near_weight * gf;
                far_row[tx.far] += far_weight * gf;
            }
        }
    }
}

void combine_scales(const float* fine, const float* coarse, const float* alpha, const PlaneShape& s, float* out)
{
    const PlaneShape half{s.channels, half_size(s.height), half_size(s.width)};
    std::vector<float> low(half.size()), up_low(s.size()), up_coarse(s.size());
    downsample(fine, s, low.data());
    upsample(low.data(), s, up_low.data());
    upsample(coarse, s, up_coarse.data());
    const size_t plane = s.plane();
#pragma omp parallel for schedule(static)
    for (size_t i = 0; i < s.size(); ++i)
        out[i] = fine[i] + alpha[i % plane] * (up_coarse[i] - up_low[i]);
}

void combine_scales_backward(const float* fine, const float* coarse, const float* alpha, const PlaneShape& s,
                             const float* d_out, float* d_fine, float* d_coarse, float* d_alpha)
{
    const PlaneShape half{s.channels, half_size(s.height), half_size(s.width)};
    const size_t plane = s.plane();
    std::vector<float> scaled(s.size());  // alpha * d_out: the gradient of U(coarse) and -U(D(fine))
    for (size_t i = 0; i < s.size(); ++i) scaled[i] = alpha[i % plane] * d_out[i];
    if (d_alpha) {
        std::vector<float> low(half.size()), up_low(s.size()), up_coarse(s.size());
        downsample(fine, s, low.data());
        upsample(low.data(), s, up_low.data());
        upsample(coarse, s, up_coarse.data());
        for (size_t i = 0; i < s.size(); ++i) d_alpha[i % plane] += d_out[i] * (up_coarse[i] - up_low[i]);
    }
    if (d_coarse) upsample_backward(scaled.data(), s, d_coarse);
    if (d_fine) {
        std::vector<float> d_low(half.size(), 0.f), d_up(s.size(), 0.f);
        upsample_backward(scaled.data(), s, d_low.data());
        downsample_backward(d_low.data(), s, d_up.data());
        for (size_t i = 0; i < s.size(); ++i) d_fine[i] += d_out[i] - d_up[i];
    }
}

}  // namespace specden::core::kernel
