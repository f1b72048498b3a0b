// SPDX-License-Identifier: Apache-2.0
#include "colour_anchor.h"

#include "error.h"
#include "metrics.h"  // display_from_linear

#include <algorithm>
#include <cmath>
#include <vector>

namespace specden::core {

namespace {

float luminance(const float* c) { return 0.2126f * c[0] + 0.7152f * c[1] + 0.0722f * c[2]; }

/// exp(-x / 2) for x = squared range distance / sigma^2 in [0, cutoff): a table,
/// since the exponential would cost more than the rest of a tap.
class RangeWeight {
public:
    static constexpr float cutoff = 16.f;  // exp(-8) = 3e-4: the rest weighs nothing
    RangeWeight()
    {
        for (int i = 0; i < size; ++i) m_table[i] = std::exp(-0.5f * (i + 0.5f) * cutoff / size);
    }
    float operator()(float x) const { return x < cutoff ? m_table[int(x * (size / cutoff))] : 0.f; }

private:
    static constexpr int size = 4096;
    float m_table[size];
};

}  // namespace

int64_t anchor_colour(const ImageView& input, const ImageView& output, float exposure, const ColourAnchor& a)
{
    if (input.width != output.width || input.height != output.height || input.channels < 3 || output.channels < 3)
        SPECDEN_ERROR("colour anchor: input ", input.width, "x", input.height, "x", input.channels, " and output ",
                      output.width, "x", output.height, "x", output.channels, " do not match");
    if (!(a.sigma_px > 0) || a.stride_px < 1 || !(a.range_sigma > 0) || !(a.max_gain >= 1))
        SPECDEN_ERROR("colour anchor: sigma ", a.sigma_px, ", stride ", a.stride_px, ", range sigma ", a.range_sigma,
                      " and max gain ", a.max_gain, " must be positive (the gain at least 1)");
    const int w = output.width, h = output.height;
    if (w == 0 || h == 0) return 0;

    // The range weight compares pixels as they are seen: display-encoded output.
    const std::vector<float> guide = display_from_linear(output, exposure);
    const float inv_range = 1.f / (255.f * a.range_sigma * 255.f * a.range_sigma);
    const int radius = int(std::ceil(2 * a.sigma_px));
    std::vector<int> offsets;
    for (int d = -(radius / a.stride_px) * a.stride_px; d <= radius; d += a.stride_px) offsets.push_back(d);
    const int taps = int(offsets.size());
    std::vector<float> spatial(size_t(taps) * taps);
    for (int i = 0; i < taps; ++i)
        for (int j = 0; j < taps; ++j)
            spatial[size_t(i) * taps + j] =
                std::exp(-0.5f * float(offsets[i] * offsets[i] + offsets[j] * offsets[j]) / (a.sigma_px * a.sigma_px));
    const RangeWeight range;

    std::vector<float> gains(size_t(w) * h * 3);
#pragma omp parallel for schedule(dynamic, 4)
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float* gp = &guide[(size_t(y) * w + x) * 3];
            double W = 0, N[3] = {0, 0, 0}, O[3] = {0, 0, 0}, V[3] = {0, 0, 0};
            for (int i = 0; i < taps; ++i) {
                const int qy = std::clamp(y + offsets[i], 0, h - 1);
                for (int j = 0; j < taps; ++j) {
                    const int qx = std::clamp(x + offsets[j], 0, w - 1);
                    const float* gq = &guide[(size_t(qy) * w + qx) * 3];
                    const float d0 = gq[0] - gp[0], d1 = gq[1] - gp[1], d2 = gq[2] - gp[2];
                    const float wt = spatial[size_t(i) * taps + j] * range((d0 * d0 + d1 * d1 + d2 * d2) * inv_range);
                    if (wt == 0.f) continue;
                    const float* n = input.at(qx, qy);
                    const float* o = output.at(qx, qy);
                    W += wt;
                    for (int c = 0; c < 3; ++c) {
                        const float nc = std::isfinite(n[c]) ? n[c] : o[c];
                        const double r = double(nc) - o[c];
                        N[c] += wt * double(nc);
                        O[c] += wt * double(o[c]);
                        V[c] += double(wt) * wt * r * r;
                    }
                }
            }
            float* g = &gains[(size_t(y) * w + x) * 3];
            double mean_o[3], corrected[3];
            for (int c = 0; c < 3; ++c) {
                mean_o[c] = O[c] / W;
                const double diff = N[c] / W - mean_o[c], var = V[c] / (W * W);
                // Positive-part James-Stein: keep the part of the difference that the
                // input's noise (the variance of its weighted mean) does not explain.
                const double keep = diff * diff > 0 ? std::clamp(1.0 - var / (diff * diff), 0.0, 1.0) : 0.0;
                corrected[c] = mean_o[c] + keep * diff;
            }
            const double eps = 1e-4 * std::max(0.2126 * mean_o[0] + 0.7152 * mean_o[1] + 0.0722 * mean_o[2], 1e-6);
            for (int c = 0; c < 3; ++c)
                g[c] = float(std::clamp((corrected[c] + eps) / (mean_o[c] + eps), 1.0 / a.max_gain, double(a.max_gain)));
        }
    // Smoothed gains: the range weight switches from pixel to pixel, a colour blotch
    // does not. With the same range weight, so that a region's correction stays in it.
    if (a.smooth_sigma_px > 0) {
        const int r = int(std::ceil(2 * a.smooth_sigma_px)), side = 2 * r + 1;
        std::vector<float> near(size_t(side) * side);
        for (int i = -r; i <= r; ++i)
            for (int j = -r; j <= r; ++j)
                near[size_t(i + r) * side + (j + r)] =
                    std::exp(-0.5f * float(i * i + j * j) / (a.smooth_sigma_px * a.smooth_sigma_px));
        std::vector<float> smooth(gains.size());
#pragma omp parallel for schedule(dynamic, 4)
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const float* gp = &guide[(size_t(y) * w + x) * 3];
                double W = 0, G[3] = {0, 0, 0};
                for (int qy = std::max(y - r, 0); qy <= std::min(y + r, h - 1); ++qy)
                    for (int qx = std::max(x - r, 0); qx <= std::min(x + r, w - 1); ++qx) {
                        const size_t q = size_t(qy) * w + qx;
                        const float* gq = &guide[q * 3];
                        const float d0 = gq[0] - gp[0], d1 = gq[1] - gp[1], d2 = gq[2] - gp[2];
                        const float wt = near[size_t(qy - y + r) * side + (qx - x + r)] *
                                         range((d0 * d0 + d1 * d1 + d2 * d2) * inv_range);
                        W += wt;
                        for (int c = 0; c < 3; ++c) G[c] += wt * gains[q * 3 + c];
                    }
                for (int c = 0; c < 3; ++c) smooth[(size_t(y) * w + x) * 3 + c] = float(G[c] / W);
            }
        gains = std::move(smooth);
    }

    int64_t changed = 0;
#pragma omp parallel for reduction(+ : changed) schedule(static)
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            float* o = output.at(x, y);
            const float* g = &gains[(size_t(y) * w + x) * 3];
            const float before[3] = {o[0], o[1], o[2]};
            float after[3] = {o[0] * g[0], o[1] * g[1], o[2] * g[2]};
            const float y_before = luminance(before), y_after = luminance(after);
            if (!(y_after > 1e-8f)) continue;  // nothing to keep the luminance of
            const float keep = y_before / y_after;
            bool moved = false;
            for (int c = 0; c < 3; ++c) {
                after[c] *= keep;
                moved |= std::fabs(after[c] - before[c]) > 1e-3f * std::max(std::fabs(before[c]), 1e-6f);
                o[c] = after[c];
            }
            changed += moved;
        }
    return changed;
}

}  // namespace specden::core
