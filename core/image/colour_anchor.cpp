// SPDX-License-Identifier: Apache-2.0
#include "core/image/colour_anchor.h"

#include "core/util/error.h"
#include "core/image/luminance.h"
#include "core/image/metrics.h"  // display_from_linear
#include "core/util/vector_clones.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace specden::core {

namespace {

/// exp(-t / 2) to within 3 % where it matters (t < 8), as (1 - t/128)^64: a few
/// multiplies that vectorise, where the exponential would cost more than the rest of
/// a tap. 0 from t = 128 on.
SPECDEN_INLINE float range_weight(float t)
{
    float v = 1.f - t * (1.f / 128.f);
    v = 0.5f * (v + std::fabs(v));  // max(v, 0) in a form GCC 12 vectorises
    v *= v;  // ^2
    v *= v;  // ^4
    v *= v;  // ^8
    v *= v;  // ^16
    v *= v;  // ^32
    return v * v;  // ^64
}

/// One float plane per channel, each row padded by `pad` columns of its edge value
/// on both sides, so that a tap at x + dx needs no clamp.
struct PaddedPlanes {
    int width = 0, height = 0, pad = 0, stride = 0;
    float* data = nullptr;  // channels x height x stride, in the caller's scratch

    PaddedPlanes(float* base, int w, int h, int p) : width(w), height(h), pad(p), stride(w + 2 * p), data(base) {}
    static size_t floats(int w, int h, int p, int channels) { return size_t(channels) * h * (w + 2 * p); }
    float* row(int c, int y) { return data + (size_t(c) * height + y) * stride + pad; }
    const float* row(int c, int y) const { return data + (size_t(c) * height + y) * stride + pad; }
    void pad_edges(int c, int y)
    {
        float* r = row(c, y);
        for (int i = 1; i <= pad; ++i) {
            r[-i] = r[0];
            r[width - 1 + i] = r[width - 1];
        }
    }
};

float luminance(const float* c) { return rec709_luminance(c); }

/// The weight of tap q for pixel p: spatial weight times how alike the two look.
SPECDEN_INLINE float tap_weight(float spatial, float q0, float q1, float q2, float p0, float p1, float p2, float inv_range)
{
    const float d0 = q0 - p0, d1 = q1 - p1, d2 = q2 - p2;
    return spatial * range_weight((d0 * d0 + d1 * d1 + d2 * d2) * inv_range);
}

/// Rows of a block: one tap's contribution to the first pass's sums (weight W, the
/// input's and the output's weighted sums N and O, and the squared residuals' V), for
/// `n` pixels whose guide values start at p[c], the tap's at q[c].
constexpr int block = 256;
SPECDEN_VECTOR_CLONES void add_mean_tap(float (*sums)[block], int n, float s, const float* const q[3],
                                        const float* const in[3], const float* const out[3],
                                        const float* const p[3], float inv_range)
{
    float *Ws = sums[0], *N0 = sums[1], *N1 = sums[2], *N2 = sums[3], *O0 = sums[4], *O1 = sums[5], *O2 = sums[6],
          *V0 = sums[7], *V1 = sums[8], *V2 = sums[9];
    const float *q0 = q[0], *q1 = q[1], *q2 = q[2], *p0 = p[0], *p1 = p[1], *p2 = p[2];
    const float *n0 = in[0], *n1 = in[1], *n2 = in[2], *o0 = out[0], *o1 = out[1], *o2 = out[2];
#pragma omp simd
    for (int x = 0; x < n; ++x) {
        const float wt = tap_weight(s, q0[x], q1[x], q2[x], p0[x], p1[x], p2[x], inv_range);
        const float wt2 = wt * wt;
        Ws[x] += wt;
        N0[x] += wt * n0[x];
        N1[x] += wt * n1[x];
        N2[x] += wt * n2[x];
        O0[x] += wt * o0[x];
        O1[x] += wt * o1[x];
        O2[x] += wt * o2[x];
        V0[x] += wt2 * (n0[x] - o0[x]) * (n0[x] - o0[x]);
        V1[x] += wt2 * (n1[x] - o1[x]) * (n1[x] - o1[x]);
        V2[x] += wt2 * (n2[x] - o2[x]) * (n2[x] - o2[x]);
    }
}

/// One tap of the smoothing pass: the weight and the four gains' weighted sums.
SPECDEN_VECTOR_CLONES void add_gain_tap(float (*sums)[block], int n, float s, const float* const q[3],
                                        const float* const g[4], const float* const p[3], float inv_range)
{
    float *Ws = sums[0], *G0 = sums[1], *G1 = sums[2], *G2 = sums[3], *G3 = sums[4];
    const float *q0 = q[0], *q1 = q[1], *q2 = q[2], *p0 = p[0], *p1 = p[1], *p2 = p[2];
    const float *g0 = g[0], *g1 = g[1], *g2 = g[2], *g3 = g[3];
#pragma omp simd
    for (int x = 0; x < n; ++x) {
        const float wt = tap_weight(s, q0[x], q1[x], q2[x], p0[x], p1[x], p2[x], inv_range);
        Ws[x] += wt;
        G0[x] += wt * g0[x];
        G1[x] += wt * g1[x];
        G2[x] += wt * g2[x];
        G3[x] += wt * g3[x];
    }
}

/// The gain that takes a local mean `mean` of the output towards the input's, mean +
/// diff, bounded to [1 / bound, bound]: positive-part James-Stein, keeping the part of
/// the difference that the input's noise (`var`, the variance of its weighted mean)
/// does not explain. `eps` keeps a black region's gain finite.
inline float anchored_gain(double mean, double diff, double var, double eps, float bound)
{
    const double keep = diff * diff > 0 ? std::clamp(1.0 - var / (diff * diff), 0.0, 1.0) : 0.0;
    return float(std::clamp((mean + keep * diff + eps) / (mean + eps), 1.0 / bound, double(bound)));
}

/// Scales `o` by the channel gains `g[0..2]`, then to its own luminance times the
/// luminance gain `g[3]`; true where it moved.
bool apply_gains(float* o, const float* g)
{
    const float before[3] = {o[0], o[1], o[2]};
    float after[3] = {o[0] * g[0], o[1] * g[1], o[2] * g[2]};
    const float y_before = luminance(before), y_after = luminance(after);
    if (!(y_after > 1e-8f)) return false;  // nothing to keep the luminance of
    const float keep = y_before * g[3] / y_after;
    bool moved = false;
    for (int c = 0; c < 3; ++c) {
        after[c] *= keep;
        moved |= std::fabs(after[c] - before[c]) > 1e-3f * std::max(std::fabs(before[c]), 1e-6f);
        o[c] = after[c];
    }
    return moved;
}

}  // namespace

int64_t anchor_colour(const ImageView& input, const ImageView& output, float exposure, const ColourAnchor& a,
                      ColourAnchorScratch* scratch)
{
    if (input.width != output.width || input.height != output.height || input.channels < 3 || output.channels < 3)
        SPECDEN_ERROR("colour anchor: input ", input.width, "x", input.height, "x", input.channels, " and output ",
                      output.width, "x", output.height, "x", output.channels, " do not match");
    if (!(a.sigma_px > 0) || a.stride_px < 1 || !(a.range_sigma > 0) || !(a.max_gain >= 1) ||
        !(a.max_luminance_gain >= 1))
        SPECDEN_ERROR("colour anchor: sigma ", a.sigma_px, ", stride ", a.stride_px, ", range sigma ", a.range_sigma,
                      ", max gain ", a.max_gain, " and max luminance gain ", a.max_luminance_gain,
                      " must be positive (the gains at least 1)");
    const int w = output.width, h = output.height;
    if (w == 0 || h == 0) return 0;

    const int radius = int(std::ceil(2 * a.sigma_px));
    const int smooth_radius = a.smooth_sigma_px > 0 ? int(std::ceil(2 * a.smooth_sigma_px)) : 0;
    const int pad = std::max(radius, smooth_radius);
    std::vector<int> offsets;
    for (int d = -(radius / a.stride_px) * a.stride_px; d <= radius; d += a.stride_px) offsets.push_back(d);
    const int taps = int(offsets.size());
    std::vector<float> spatial(size_t(taps) * taps);
    for (int i = 0; i < taps; ++i)
        for (int j = 0; j < taps; ++j)
            spatial[size_t(i) * taps + j] =
                std::exp(-0.5f * float(offsets[i] * offsets[i] + offsets[j] * offsets[j]) / (a.sigma_px * a.sigma_px));

    // Planes: the guide (display-encoded output, 0..1: the range weight compares pixels
    // as they are seen), the input (non-finite values replaced by the output's, so
    // they add neither colour nor noise), the output and the gains.
    // In one scratch buffer that a caller running frame after frame keeps: every value
    // is written before it is read, and fresh pages cost more than the taps.
    ColourAnchorScratch local;
    ColourAnchorScratch& mem = scratch ? *scratch : local;
    const size_t plane_set = PaddedPlanes::floats(w, h, pad, 3);
    const size_t gain_set = PaddedPlanes::floats(w, h, pad, 4);  // R, G, B and luminance
    if (mem.floats.size() < 3 * plane_set + gain_set) mem.floats.resize(3 * plane_set + gain_set);
    float* base = mem.floats.data();
    PaddedPlanes guide(base, w, h, pad), noisy(base + plane_set, w, h, pad), net(base + 2 * plane_set, w, h, pad),
        gains(base + 3 * plane_set, w, h, pad);
#pragma omp parallel for schedule(static)
    for (int y = 0; y < h; ++y) {
        const ImageView row{output.at(0, y), w, 1, output.channels, output.pixel_stride, output.row_stride};
        const std::vector<float> display = display_from_linear(row, exposure);
        for (int x = 0; x < w; ++x) {
            const float* n = input.at(x, y);
            const float* o = output.at(x, y);
            for (int c = 0; c < 3; ++c) {
                const float nc = std::isfinite(n[c]) ? n[c] : o[c];
                guide.row(c, y)[x] = display[size_t(x) * 3 + c] * (1.f / 255.f);
                noisy.row(c, y)[x] = nc;
                net.row(c, y)[x] = o[c];
            }
        }
        for (int c = 0; c < 3; ++c) {
            guide.pad_edges(c, y);
            noisy.pad_edges(c, y);
            net.pad_edges(c, y);
        }
    }
    const float inv_range = 1.f / (a.range_sigma * a.range_sigma);

    // Row sums one tap at a time over a block of the row: contiguous and vectorised,
    // and a block's sums stay in the L1 cache across the taps.
    const int blocks = (w + block - 1) / block;
#pragma omp parallel
    {
        float sums[10][block];
        // Gains on every other row only: they are smoothed over 9 rows anyway, and the
        // smoothing below reads them with the range weight, so an edge stays an edge.
#pragma omp for collapse(2) schedule(dynamic, 4)
        for (int half_y = 0; half_y < (h + 1) / 2; ++half_y)
            for (int b = 0; b < blocks; ++b) {
                const int y = 2 * half_y;
                const int x0 = b * block, n = std::min(block, w - x0);
                for (auto& row : sums) std::fill_n(row, n, 0.f);
                const float* p[3] = {guide.row(0, y) + x0, guide.row(1, y) + x0, guide.row(2, y) + x0};
                for (int i = 0; i < taps; ++i) {
                    const int qy = std::clamp(y + offsets[size_t(i)], 0, h - 1);
                    for (int j = 0; j < taps; ++j) {
                        const int dx = x0 + offsets[size_t(j)];
                        const float* q[3] = {guide.row(0, qy) + dx, guide.row(1, qy) + dx, guide.row(2, qy) + dx};
                        const float* in[3] = {noisy.row(0, qy) + dx, noisy.row(1, qy) + dx, noisy.row(2, qy) + dx};
                        const float* out[3] = {net.row(0, qy) + dx, net.row(1, qy) + dx, net.row(2, qy) + dx};
                        add_mean_tap(sums, n, spatial[size_t(i) * taps + j], q, in, out, p, inv_range);
                    }
                }
                for (int x = 0; x < n; ++x) {
                    // The centre tap always weighs 1: W > 0.
                    constexpr double luma[3] = {0.2126, 0.7152, 0.0722};
                    const double W = sums[0][x], W2 = W * W;
                    double mean_o[3], diff[3], luma_o = 0, luma_diff = 0, luma_var = 0;
                    for (int c = 0; c < 3; ++c) {
                        mean_o[c] = double(sums[4 + c][x]) / W;
                        diff[c] = double(sums[1 + c][x]) / W - mean_o[c];
                        luma_o += luma[c] * mean_o[c];
                        luma_diff += luma[c] * diff[c];
                        // The luminance mean's variance from the channels' (their noise taken as independent).
                        luma_var += luma[c] * luma[c] * sums[7 + c][x];
                    }
                    const double eps = 1e-4 * std::max(luma_o, 1e-6);
                    for (int c = 0; c < 3; ++c)
                        gains.row(c, y)[x0 + x] =
                            anchored_gain(mean_o[c], diff[c], sums[7 + c][x] / W2, eps, a.max_gain);
                    gains.row(3, y)[x0 + x] = anchored_gain(luma_o, luma_diff, luma_var / W2, eps, a.max_luminance_gain);
                }
            }
#pragma omp for schedule(static)
        for (int y = 0; y < h; y += 2)
            for (int c = 0; c < 4; ++c) gains.pad_edges(c, y);
    }

    // Smoothed gains, applied as they are made: the range weight switches from pixel to
    // pixel, a colour blotch does not. With the same range weight, so that a region's
    // correction stays in it. `net` keeps the output as it was, so writing it is safe.
    int64_t changed = 0;
    if (smooth_radius > 0) {
        const int side = 2 * smooth_radius + 1;
        std::vector<float> near(size_t(side) * side);
        for (int i = -smooth_radius; i <= smooth_radius; ++i)
            for (int j = -smooth_radius; j <= smooth_radius; ++j)
                near[size_t(i + smooth_radius) * side + (j + smooth_radius)] =
                    std::exp(-0.5f * float(i * i + j * j) / (a.smooth_sigma_px * a.smooth_sigma_px));
#pragma omp parallel
        {
            float sums[5][block];
#pragma omp for collapse(2) schedule(dynamic, 4) reduction(+ : changed)
            for (int y = 0; y < h; ++y)
                for (int b = 0; b < blocks; ++b) {
                    const int x0 = b * block, n = std::min(block, w - x0);
                    for (auto& row : sums) std::fill_n(row, n, 0.f);
                    const float* p[3] = {guide.row(0, y) + x0, guide.row(1, y) + x0, guide.row(2, y) + x0};
                    for (int dy = -smooth_radius; dy <= smooth_radius; ++dy) {
                        const int qy = y + dy;
                        if (qy < 0 || qy >= h || qy % 2 != 0) continue;  // the rows with gains
                        for (int dx = -smooth_radius; dx <= smooth_radius; ++dx) {
                            const float* q[3] = {guide.row(0, qy) + x0 + dx, guide.row(1, qy) + x0 + dx,
                                                 guide.row(2, qy) + x0 + dx};
                            const float* g[4] = {gains.row(0, qy) + x0 + dx, gains.row(1, qy) + x0 + dx,
                                                 gains.row(2, qy) + x0 + dx, gains.row(3, qy) + x0 + dx};
                            add_gain_tap(sums, n, near[size_t(dy + smooth_radius) * side + (dx + smooth_radius)], q,
                                         g, p, inv_range);
                        }
                    }
                    const float* Ws = sums[0];
                    for (int x = 0; x < n; ++x) {
                        const float g[4] = {sums[1][x] / Ws[x], sums[2][x] / Ws[x], sums[3][x] / Ws[x],
                                            sums[4][x] / Ws[x]};
                        changed += apply_gains(output.at(x0 + x, y), g);
                    }
                }
        }
    } else {
#pragma omp parallel for reduction(+ : changed) schedule(static)
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const int gy = y - y % 2;
                const float g[4] = {gains.row(0, gy)[x], gains.row(1, gy)[x], gains.row(2, gy)[x], gains.row(3, gy)[x]};
                changed += apply_gains(output.at(x, y), g);
            }
    }
    return changed;
}

}  // namespace specden::core
