// SPDX-License-Identifier: Apache-2.0
#include "core/image/band_metrics.h"

#include "core/util/error.h"

#include <algorithm>
#include <cmath>

namespace specden::core {

BandScores score_bands(const Planes& x, const Planes& a, const Planes* b, const std::vector<double>& weights,
                       const float* x_rgb, const double lum[3])
{
    auto same = [&](const Planes& p, const char* what) {
        if (p.count != x.count || p.width != x.width || p.height != x.height)
            SPECDEN_ERROR("band scores: ", what, " has ", p.count, " bands of ", p.width, "x", p.height, ", the image ",
                          x.count, " of ", x.width, "x", x.height);
    };
    same(a, "the reference");
    if (b) same(*b, "the second reference");
    const int n = x.count;
    if (weights.size() != size_t(3) * n) SPECDEN_ERROR("band scores: ", weights.size(), " weights for ", n, " bands");
    const size_t pixels = x.plane_size();
    BandScores s;
    s.pixels = (long long)pixels;
    s.truth = b != nullptr;
    if (n == 0 || pixels == 0) return s;
    auto rgb_of = [&](const Planes& p, size_t q, double out[3]) {
        for (int c = 0; c < 3; ++c) {
            double v = 0;
            for (int i = 0; i < n; ++i) v += weights[size_t(c) * n + i] * p.plane(i)[q];
            out[c] = v;
        }
    };
    auto y_of = [&](const double v[3]) { return lum[0] * v[0] + lum[1] * v[1] + lum[2] * v[2]; };
    // Lit pixels: the reference's luminance above a thousandth of its mean.
    std::vector<double> yref(pixels);
    double ymean = 0;
    for (size_t q = 0; q < pixels; ++q) {
        double v[3];
        rgb_of(a, q, v);
        yref[q] = y_of(v);
        ymean += yref[q];
    }
    ymean /= double(pixels);
    s.band_mse.assign(n, 0.0);
    if (b) s.band_mse_truth.assign(n, 0.0);
    double angle = 0, angle_truth = 0, rgb = 0, rgb_truth = 0, rel = 0, rel_truth = 0, cons = 0;
    long long lit = 0, lit_truth = 0, cons_pixels = 0;
    for (size_t q = 0; q < pixels; ++q) {
        double xx = 0, aa = 0, xa = 0, xm = 0, ab = 0;
        for (int i = 0; i < n; ++i) {
            const double xv = x.plane(i)[q], av = a.plane(i)[q];
            if (xv < 0) ++s.negative;
            const double ea = xv - av;
            s.band_mse[i] += ea * ea;
            rel += ea * ea / (av * av + 0.01);
            xx += xv * xv;
            aa += av * av;
            xa += xv * av;
            if (b) {
                const double bv = b->plane(i)[q], eb = xv - bv, m = 0.5 * (av + bv);
                s.band_mse_truth[i] += ea * eb;
                rel_truth += ea * eb / (m * m + 0.01);
                xm += xv * m;
                ab += av * bv;
            }
        }
        double vx[3], va[3];
        rgb_of(x, q, vx);
        rgb_of(a, q, va);
        double vb[3] = {0, 0, 0};
        if (b) rgb_of(*b, q, vb);
        for (int c = 0; c < 3; ++c) {
            rgb += (vx[c] - va[c]) * (vx[c] - va[c]);
            if (b) rgb_truth += (vx[c] - va[c]) * (vx[c] - vb[c]);
        }
        if (!(yref[q] > 1e-3 * ymean)) continue;
        if (xx > 0 && aa > 0) {
            angle += std::acos(std::clamp(xa / std::sqrt(xx * aa), -1.0, 1.0));
            ++lit;
        }
        if (b && xx > 0 && ab > 0) {
            angle_truth += std::acos(std::clamp(xm / std::sqrt(xx * ab), -1.0, 1.0));
            ++lit_truth;
        }
        if (x_rgb) {
            const double yr = lum[0] * x_rgb[3 * q] + lum[1] * x_rgb[3 * q + 1] + lum[2] * x_rgb[3 * q + 2];
            if (yr > 1e-3 * ymean) {
                cons += std::fabs(y_of(vx) - yr) / yr;
                ++cons_pixels;
            }
        }
    }
    const double np = double(pixels);
    for (int i = 0; i < n; ++i) {
        s.band_mse[i] /= np;
        s.mse += s.band_mse[i] / n;
        if (b) {
            s.band_mse_truth[i] /= np;
            s.mse_truth += s.band_mse_truth[i] / n;
        }
    }
    s.rel_mse = rel / (np * n);
    s.rel_mse_truth = b ? rel_truth / (np * n) : 0;
    constexpr double degrees = 180.0 / 3.14159265358979323846;
    s.angle_deg = lit ? degrees * angle / double(lit) : 0;
    s.angle_truth_deg = lit_truth ? degrees * angle_truth / double(lit_truth) : 0;
    s.rgb_mse = rgb / (np * 3);
    s.rgb_mse_truth = b ? rgb_truth / (np * 3) : 0;
    if (x_rgb) {
        s.consistency = cons_pixels ? cons / double(cons_pixels) : 0;
        // 8x8 blocks (the last ones smaller): luminance sums of the bands and of the RGB.
        const int w = x.width, h = x.height;
        double sum = 0, chroma = 0;
        long long blocks = 0, chroma_blocks = 0;
        for (int by = 0; by < h; by += 8)
            for (int bx = 0; bx < w; bx += 8) {
                double yb = 0, yr = 0, ya = 0, cb[3] = {0, 0, 0}, cr[3] = {0, 0, 0};
                for (int y = by; y < std::min(h, by + 8); ++y)
                    for (int xx = bx; xx < std::min(w, bx + 8); ++xx) {
                        const size_t q = size_t(y) * w + xx;
                        double v[3];
                        rgb_of(x, q, v);
                        yb += y_of(v);
                        yr += lum[0] * x_rgb[3 * q] + lum[1] * x_rgb[3 * q + 1] + lum[2] * x_rgb[3 * q + 2];
                        ya += yref[q];
                        for (int c = 0; c < 3; ++c) {
                            cb[c] += v[c];
                            cr[c] += x_rgb[3 * q + c];
                        }
                    }
                if (ya > 1e-3 * ymean * 64 && yr > 0) {
                    sum += std::fabs(yb - yr) / yr;
                    ++blocks;
                    const double sb = cb[0] + cb[1] + cb[2], sr = cr[0] + cr[1] + cr[2];
                    if (sb > 0 && sr > 0) {
                        chroma += std::hypot(cb[0] / sb - cr[0] / sr, cb[1] / sb - cr[1] / sr);
                        ++chroma_blocks;
                    }
                }
            }
        s.consistency_blocks = blocks ? sum / double(blocks) : 0;
        s.chroma_consistency_blocks = chroma_blocks ? chroma / double(chroma_blocks) : 0;
    }
    // The line: the band of the reference's mean spectrum highest over its neighbours' mean.
    if (n >= 3) {
        std::vector<double> ma(n, 0.0), mx(n, 0.0);
        for (int i = 0; i < n; ++i)
            for (size_t q = 0; q < pixels; ++q) {
                ma[i] += b ? 0.5 * (a.plane(i)[q] + b->plane(i)[q]) : a.plane(i)[q];
                mx[i] += x.plane(i)[q];
            }
        double best = 1.5;
        for (int i = 0; i < n; ++i) {
            const double side = i == 0 ? ma[1] : i == n - 1 ? ma[n - 2] : 0.5 * (ma[i - 1] + ma[i + 1]);
            if (side > 0 && ma[i] / side > best) {
                best = ma[i] / side;
                s.line_band = i;
            }
        }
        if (s.line_band >= 0) {
            const int i = s.line_band;
            auto height = [&](const std::vector<double>& m) {
                const double side = i == 0 ? m[1] : i == n - 1 ? m[n - 2] : 0.5 * (m[i - 1] + m[i + 1]);
                return side > 0 ? m[i] / side : 0.0;
            };
            s.line_height_ratio = height(mx) / height(ma);
        }
    }
    return s;
}

}  // namespace specden::core
