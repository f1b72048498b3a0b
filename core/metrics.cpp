// SPDX-License-Identifier: Apache-2.0
#include "metrics.h"

#include "error.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace specden::core {

namespace {

float srgb_encode(float v)
{
    v = std::min(std::max(v, 0.f), 1.f);
    // Clamped again: 1.055 * 1^(1/2.4) - 0.055 rounds to just above 1 in float.
    return std::min(v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.f / 2.4f) - 0.055f, 1.f);
}

}  // namespace

std::vector<float> display_from_linear(const ImageView& rgb, float exposure)
{
    std::vector<float> out(size_t(rgb.width) * rgb.height * 3);
    for (int y = 0; y < rgb.height; ++y)
        for (int x = 0; x < rgb.width; ++x)
            for (int c = 0; c < 3; ++c) {
                const float v = rgb.at(x, y)[c] * exposure;
                out[(size_t(y) * rgb.width + x) * 3 + c] =
                    255.f * srgb_encode(std::isfinite(v) ? v : 0.f);
            }
    return out;
}

double mse(const std::vector<float>& a, const std::vector<float>& b)
{
    SPECDEN_CHECK(a.size() == b.size() && !a.empty());
    double sum = 0;
    for (size_t i = 0; i < a.size(); ++i)
        sum += double(a[i] - b[i]) * (a[i] - b[i]);
    return sum / double(a.size());
}

double channel_mse(const std::vector<float>& a, const std::vector<float>& b, int channels, int c)
{
    SPECDEN_CHECK(a.size() == b.size() && !a.empty());
    double sum = 0;
    size_t n = 0;
    for (size_t i = size_t(c); i < a.size(); i += size_t(channels), ++n)
        sum += double(a[i] - b[i]) * (a[i] - b[i]);
    return sum / double(n);
}

double psnr_from_mse(double m, double peak)
{
    return m > 0 ? 10.0 * std::log10(peak * peak / m) : std::numeric_limits<double>::infinity();
}

double ssim(const std::vector<float>& a, const std::vector<float>& b, int width, int height,
            int channels, double peak)
{
    constexpr int radius = 5;  // 11x11
    constexpr double sigma = 1.5;
    if (width < 2 * radius + 1 || height < 2 * radius + 1)
        SPECDEN_ERROR("SSIM needs images of at least 11x11 pixels, got ", width, "x", height);
    double g[2 * radius + 1], gsum = 0;
    for (int i = -radius; i <= radius; ++i)
        gsum += g[i + radius] = std::exp(-0.5 * i * i / (sigma * sigma));
    for (double& v : g)
        v /= gsum;
    const double c1 = (0.01 * peak) * (0.01 * peak), c2 = (0.03 * peak) * (0.03 * peak);
    double total = 0;
    long count = 0;
    for (int c = 0; c < channels; ++c)
        for (int y = radius; y < height - radius; ++y)
            for (int x = radius; x < width - radius; ++x) {
                double ma = 0, mb = 0, saa = 0, sbb = 0, sab = 0;
                for (int dy = -radius; dy <= radius; ++dy)
                    for (int dx = -radius; dx <= radius; ++dx) {
                        const double w = g[dy + radius] * g[dx + radius];
                        const size_t i = (size_t(y + dy) * width + (x + dx)) * channels + c;
                        const double va = a[i], vb = b[i];
                        ma += w * va;
                        mb += w * vb;
                        saa += w * va * va;
                        sbb += w * vb * vb;
                        sab += w * va * vb;
                    }
                const double va = saa - ma * ma, vb = sbb - mb * mb, cov = sab - ma * mb;
                total += ((2 * ma * mb + c1) * (2 * cov + c2)) /
                         ((ma * ma + mb * mb + c1) * (va + vb + c2));
                ++count;
            }
    return total / double(count);
}

double relative_mse(const ImageView& x, const ImageView& reference, float exposure)
{
    SPECDEN_CHECK(x.width == reference.width && x.height == reference.height);
    double sum = 0;
    for (int y = 0; y < x.height; ++y)
        for (int px = 0; px < x.width; ++px)
            for (int c = 0; c < 3; ++c) {
                const double a = double(x.at(px, y)[c]) * exposure;
                const double r = double(reference.at(px, y)[c]) * exposure;
                sum += (a - r) * (a - r) / (r * r + 0.01);
            }
    return sum / (double(x.width) * x.height * 3);
}

namespace {

/// Channel `c` of a packed image minus its separable Gaussian blur.
std::vector<double> high_pass(const std::vector<float>& img, int w, int h, int channels, int c, double sigma)
{
    const int radius = int(std::ceil(3 * sigma));
    std::vector<double> k(size_t(2 * radius + 1));
    double sum = 0;
    for (int i = -radius; i <= radius; ++i) sum += k[size_t(i + radius)] = std::exp(-0.5 * i * i / (sigma * sigma));
    for (double& v : k) v /= sum;
    const size_t n = size_t(w) * h;
    std::vector<double> y(n), tmp(n), blur(n);
    for (size_t p = 0; p < n; ++p) y[p] = img[p * size_t(channels) + size_t(c)];
    auto clamp = [](int v, int hi) { return v < 0 ? 0 : v >= hi ? hi - 1 : v; };
    for (int r = 0; r < h; ++r)
        for (int x = 0; x < w; ++x) {
            double s = 0;
            for (int i = -radius; i <= radius; ++i) s += k[size_t(i + radius)] * y[size_t(r) * w + clamp(x + i, w)];
            tmp[size_t(r) * w + x] = s;
        }
    for (int r = 0; r < h; ++r)
        for (int x = 0; x < w; ++x) {
            double s = 0;
            for (int i = -radius; i <= radius; ++i) s += k[size_t(i + radius)] * tmp[size_t(clamp(r + i, h)) * w + x];
            blur[size_t(r) * w + x] = s;
        }
    for (size_t p = 0; p < n; ++p) y[p] -= blur[p];
    return y;
}

}  // namespace

DetailScores detail_scores(const std::vector<float>& a, const std::vector<float>& b, int width, int height,
                           int channels, int c, double sigma)
{
    const std::vector<double> ha = high_pass(a, width, height, channels, c, sigma);
    const std::vector<double> hb = high_pass(b, width, height, channels, c, sigma);
    double ea = 0, eb = 0, ma = 0, mb = 0;
    for (size_t p = 0; p < ha.size(); ++p) {
        ea += ha[p] * ha[p];
        eb += hb[p] * hb[p];
        ma += ha[p];
        mb += hb[p];
    }
    ma /= double(ha.size());
    mb /= double(hb.size());
    double cov = 0, va = 0, vb = 0;
    for (size_t p = 0; p < ha.size(); ++p) {
        cov += (ha[p] - ma) * (hb[p] - mb);
        va += (ha[p] - ma) * (ha[p] - ma);
        vb += (hb[p] - mb) * (hb[p] - mb);
    }
    DetailScores s;
    s.energy_ratio = eb > 0 ? ea / eb : (ea > 0 ? INFINITY : 1.0);
    s.correlation = va > 0 && vb > 0 ? cov / std::sqrt(va * vb) : 0.0;
    return s;
}

}  // namespace specden::core
