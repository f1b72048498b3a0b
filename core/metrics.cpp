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

}  // namespace specden::core
