// SPDX-License-Identifier: Apache-2.0
#include "core/image/metrics.h"

#include "core/util/error.h"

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

double chroma_mse(const std::vector<float>& yuv, const std::vector<float>& yuv_ref)
{
    return 0.5 * (channel_mse(yuv, yuv_ref, 3, 1) + channel_mse(yuv, yuv_ref, 3, 2));
}

std::vector<float> gaussian_blur(const std::vector<float>& img, int w, int h, int channels, double sigma)
{
    SPECDEN_CHECK(img.size() == size_t(w) * h * channels && sigma > 0);
    const int radius = int(std::ceil(3 * sigma));
    std::vector<double> k(size_t(2 * radius + 1));
    double sum = 0;
    for (int i = -radius; i <= radius; ++i) sum += k[size_t(i + radius)] = std::exp(-0.5 * i * i / (sigma * sigma));
    for (double& v : k) v /= sum;
    auto clamp = [](int v, int hi) { return v < 0 ? 0 : v >= hi ? hi - 1 : v; };
    const size_t C = size_t(channels);
    std::vector<float> tmp(img.size()), out(img.size());
    for (int r = 0; r < h; ++r)
        for (int x = 0; x < w; ++x)
            for (size_t c = 0; c < C; ++c) {
                double s = 0;
                for (int i = -radius; i <= radius; ++i)
                    s += k[size_t(i + radius)] * img[(size_t(r) * w + clamp(x + i, w)) * C + c];
                tmp[(size_t(r) * w + x) * C + c] = float(s);
            }
    for (int r = 0; r < h; ++r)
        for (int x = 0; x < w; ++x)
            for (size_t c = 0; c < C; ++c) {
                double s = 0;
                for (int i = -radius; i <= radius; ++i)
                    s += k[size_t(i + radius)] * tmp[(size_t(clamp(r + i, h)) * w + x) * C + c];
                out[(size_t(r) * w + x) * C + c] = float(s);
            }
    return out;
}

double colour_shift(const std::vector<float>& yuv, const std::vector<float>& yuv_ref, int w, int h, double sigma)
{
    return chroma_mse(gaussian_blur(yuv, w, h, 3, sigma), gaussian_blur(yuv_ref, w, h, 3, sigma));
}

namespace {

/// Channel `c` of a packed image minus its Gaussian blur.
std::vector<double> high_pass(const std::vector<float>& img, int w, int h, int channels, int c, double sigma)
{
    const size_t n = size_t(w) * h;
    std::vector<float> y(n);
    for (size_t p = 0; p < n; ++p) y[p] = img[p * size_t(channels) + size_t(c)];
    const std::vector<float> blur = gaussian_blur(y, w, h, 1, sigma);
    std::vector<double> hp(n);
    for (size_t p = 0; p < n; ++p) hp[p] = double(y[p]) - blur[p];
    return hp;
}

/// Energy, mean and centred second moments of a pair of high-pass images.
struct PairMoments {
    double energy_a = 0, energy_b = 0, cov = 0, var_a = 0, var_b = 0;
};

PairMoments pair_moments(const std::vector<double>& ha, const std::vector<double>& hb)
{
    PairMoments m;
    double ma = 0, mb = 0;
    for (size_t p = 0; p < ha.size(); ++p) {
        m.energy_a += ha[p] * ha[p];
        m.energy_b += hb[p] * hb[p];
        ma += ha[p];
        mb += hb[p];
    }
    ma /= double(ha.size());
    mb /= double(hb.size());
    for (size_t p = 0; p < ha.size(); ++p) {
        m.cov += (ha[p] - ma) * (hb[p] - mb);
        m.var_a += (ha[p] - ma) * (ha[p] - ma);
        m.var_b += (hb[p] - mb) * (hb[p] - mb);
    }
    return m;
}

DetailScores scores(double energy_x, double energy_ref, double cov, double var_x, double var_ref)
{
    DetailScores s;
    s.energy_ratio = energy_ref > 0 ? energy_x / energy_ref : (energy_x > 0 ? INFINITY : 1.0);
    s.correlation = var_x > 0 && var_ref > 0 ? cov / std::sqrt(var_x * var_ref) : 0.0;
    return s;
}

}  // namespace

DetailScores detail_scores(const std::vector<float>& a, const std::vector<float>& b, int width, int height,
                           int channels, int c, double sigma)
{
    const PairMoments m = pair_moments(high_pass(a, width, height, channels, c, sigma),
                                       high_pass(b, width, height, channels, c, sigma));
    return scores(m.energy_a, m.energy_b, m.cov, m.var_a, m.var_b);
}

DetailScores detail_scores_two_refs(const std::vector<float>& x, const std::vector<float>& ref_a,
                                    const std::vector<float>& ref_b, int width, int height, int channels,
                                    int c, double sigma)
{
    SPECDEN_CHECK(ref_a.size() == ref_b.size());
    std::vector<float> mean(ref_a.size()), diff(ref_a.size());
    for (size_t i = 0; i < ref_a.size(); ++i) {
        mean[i] = 0.5f * (ref_a[i] + ref_b[i]);
        diff[i] = ref_a[i] - ref_b[i];
    }
    const std::vector<double> hx = high_pass(x, width, height, channels, c, sigma);
    const PairMoments m = pair_moments(hx, high_pass(mean, width, height, channels, c, sigma));
    const PairMoments noise = pair_moments(high_pass(diff, width, height, channels, c, sigma), hx);
    // Corrected figures may go to or below 0 where the references are all noise: then
    // the ratio has no meaning and is reported as infinite (energy) or 0 (correlation).
    return scores(m.energy_a, m.energy_b - noise.energy_a / 4, m.cov, m.var_a, m.var_b - noise.var_a / 4);
}

}  // namespace specden::core
