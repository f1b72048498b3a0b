// SPDX-License-Identifier: Apache-2.0
// Denoising spectral bands, the parts that need no network: the CIE 1931 observer and the
// band-to-RGB weights, the a-trous band filters (shared and per-band weights), the whitened
// summary, and holding bands to a target RGB. Hand-made bands, so each property is exact.
#include "core/image/band_filter.h"
#include "core/image/band_integration.h"
#include "ocio/spectral_observer.h"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

using namespace specden;

namespace {

constexpr int bands = 16;

std::vector<double> pbrt_centres()
{
    std::vector<double> c;
    for (int i = 0; i < bands; ++i) c.push_back(360 + 470.0 / bands * (i + 0.5));
    return c;
}

/// A fluorescent-like illuminant: smooth, with one band five times its neighbours.
std::vector<float> illuminant()
{
    std::vector<float> s(bands);
    for (int i = 0; i < bands; ++i) s[i] = 1.f + 0.5f * std::sin(0.4f * i);
    s[7] *= 5.f;
    return s;
}

/// Planes of w x h: left half grey (0.5), right half reddish, times the illuminant; each
/// band with its own multiplicative noise when `noisy` (the bands' own sampling).
std::vector<float> scene(int w, int h, bool noisy, unsigned seed = 1)
{
    std::mt19937 rng(seed);
    std::gamma_distribution<float> gamma(2.f, 0.5f);  // mean 1
    const std::vector<float> ill = illuminant();
    std::vector<float> p(size_t(bands) * w * h);
    for (int i = 0; i < bands; ++i)
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const float refl = x < w / 2 ? 0.5f : std::clamp((i - 4) / 12.f, 0.05f, 0.9f);
                p[(size_t(i) * h + y) * w + x] = refl * ill[i] * (noisy ? gamma(rng) : 1.f);
            }
    return p;
}

/// The clean scene's RGB as a guide (any 3 channels that tell the halves apart).
std::vector<float> guide_rgb(int w, int h)
{
    std::vector<float> g(size_t(w) * h * 3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 3; ++c) g[(size_t(y) * w + x) * 3 + c] = x < w / 2 ? 0.5f : 0.2f + 0.3f * c;
    return g;
}

double mse(const std::vector<float>& a, const std::vector<float>& b)
{
    double s = 0;
    for (size_t i = 0; i < a.size(); ++i) s += double(a[i] - b[i]) * (a[i] - b[i]);
    return s / double(a.size());
}

}  // namespace

TEST_CASE("spectral observer: the CIE 1931 table integrates to pbrt-v4's Y, and D65 is Rec.709's white")
{
    CHECK(ocio::cie1931_integral(360, 830)[1] == doctest::Approx(ocio::cie1931_y_integral).epsilon(2e-3));
    CHECK(ocio::cie1931_at(555)[1] == doctest::Approx(1.0).epsilon(1e-3));
    CHECK(ocio::cie1931_at(300)[1] == 0);
    // Split integrals add up: the trapezoids are exact for the table's interpolation.
    const auto a = ocio::cie1931_integral(400, 517.3), b = ocio::cie1931_integral(517.3, 700);
    CHECK(a[0] + b[0] == doctest::Approx(ocio::cie1931_integral(400, 700)[0]).epsilon(1e-12));
    const auto m = ocio::rgb_from_xyz(ocio::rec709_chromaticities());
    const double d65[3] = {0.95047, 1.0, 1.08883};
    for (int c = 0; c < 3; ++c)
        CHECK(m[3 * c] * d65[0] + m[3 * c + 1] * d65[1] + m[3 * c + 2] * d65[2] == doctest::Approx(1.0).epsilon(2e-3));
    CHECK(m[0] == doctest::Approx(3.2406).epsilon(2e-3));  // sRGB's published matrix
    const auto lum = ocio::xyz_from_rgb(ocio::rec709_chromaticities());
    CHECK(lum[3] == doctest::Approx(0.2126).epsilon(2e-3));
    CHECK(lum[4] == doctest::Approx(0.7152).epsilon(2e-3));
    CHECK_THROWS(ocio::rgb_from_xyz({0.3f, 0.3f, 0.3f, 0.3f, 0.3f, 0.3f, 0.3f, 0.3f}));
}

TEST_CASE("spectral observer: pbrt-v4's equal buckets come back from their centres")
{
    const std::vector<double> e = ocio::band_edges(pbrt_centres());
    REQUIRE(e.size() == bands + 1);
    CHECK(e.front() == doctest::Approx(360));
    CHECK(e.back() == doctest::Approx(830));
    CHECK(e[8] == doctest::Approx(595));
    // The weights of a flat spectrum are the observer's whole integral through the matrix.
    const auto m = ocio::rgb_from_xyz(ocio::rec709_chromaticities());
    const std::vector<double> w = ocio::band_rgb_weights(pbrt_centres(), m);
    const auto all = ocio::cie1931_integral(360, 830);
    for (int c = 0; c < 3; ++c) {
        double s = 0;
        for (int i = 0; i < bands; ++i) s += w[c * bands + i];
        CHECK(s == doctest::Approx(m[3 * c] * all[0] + m[3 * c + 1] * all[1] + m[3 * c + 2] * all[2]).epsilon(1e-9));
    }
}

TEST_CASE("band filter: shared weights keep every pixel's bands in its neighbours' proportions")
{
    const int w = 40, h = 24;
    // Each pixel: the illuminant times one noisy scalar, the same for all its bands.
    std::mt19937 rng(3);
    std::gamma_distribution<float> gamma(1.f, 1.f);
    const std::vector<float> ill = illuminant();
    std::vector<float> in(size_t(bands) * w * h), out(in.size());
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float s = gamma(rng);
            for (int i = 0; i < bands; ++i) in[(size_t(i) * h + y) * w + x] = s * ill[i];
        }
    std::vector<float> g = guide_rgb(w, h);
    core::BandGuide guide;
    guide.colour = core::ImageView::packed(g.data(), w, h, 3);
    core::filter_bands_shared({in.data(), bands, w, h}, {out.data(), bands, w, h}, guide, {});
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float s0 = out[size_t(y) * w + x];
            REQUIRE(s0 > 0);
            for (int i = 1; i < bands; ++i)
                CHECK(out[(size_t(i) * h + y) * w + x] / s0 == doctest::Approx(ill[i] / ill[0]).epsilon(1e-5));
        }
}

TEST_CASE("band filter: noise falls twentyfold, and nothing crosses the guide's edge")
{
    const int w = 64, h = 48;
    std::vector<float> noisy = scene(w, h, true), clean = scene(w, h, false), out(noisy.size());
    std::vector<float> g = guide_rgb(w, h);
    core::BandGuide guide;
    guide.colour = core::ImageView::packed(g.data(), w, h, 3);
    core::BandFilterOptions opt;
    opt.colour_sigma = 0.1f;  // a sharp edge in the guide
    core::filter_bands_shared({noisy.data(), bands, w, h}, {out.data(), bands, w, h}, guide, opt);
    CHECK(mse(out, clean) < mse(noisy, clean) / 20);
    // The grey half keeps its flat reflectance: no red from the other half.
    const int x = w / 2 - 1, y = h / 2;
    const float red = out[(size_t(15) * h + y) * w + x] / illuminant()[15];
    const float blue = out[(size_t(3) * h + y) * w + x] / illuminant()[3];
    CHECK(red / blue == doctest::Approx(1.0).epsilon(0.1));
}

TEST_CASE("band filter: non-negative, a dark band stays dark, and strips give the same bits")
{
    const int w = 50, h = 45;
    std::vector<float> in = scene(w, h, true, 7);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) in[(size_t(9) * h + y) * w + x] = 0.f;  // no light in band 9
    std::vector<float> g = guide_rgb(w, h), depth(size_t(w) * h), normal(size_t(w) * h * 3, 0.f);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            depth[size_t(y) * w + x] = 2.f + 0.01f * x;
            normal[(size_t(y) * w + x) * 3 + 2] = 1.f;
        }
    core::BandGuide guide;
    guide.colour = core::ImageView::packed(g.data(), w, h, 3);
    guide.depth = core::ImageView::packed(depth.data(), w, h, 1);
    guide.normal = core::ImageView::packed(normal.data(), w, h, 3);
    for (bool per_band : {false, true}) {
        CAPTURE(per_band);
        std::vector<float> whole(in.size()), strips(in.size());
        core::BandFilterOptions opt;
        auto run = [&](std::vector<float>& out) {
            if (per_band)
                core::filter_bands_per_band({in.data(), bands, w, h}, {out.data(), bands, w, h}, bands, guide, opt);
            else
                core::filter_bands_shared({in.data(), bands, w, h}, {out.data(), bands, w, h}, guide, opt);
        };
        run(whole);
        opt.strip_rows = 7;
        run(strips);
        CHECK(whole == strips);
        CHECK(*std::min_element(whole.begin(), whole.end()) >= 0.f);
        for (int p = 0; p < w * h; ++p) CHECK(whole[size_t(9) * w * h + p] == 0.f);
    }
    std::vector<float> out(in.size());
    CHECK_THROWS(core::filter_bands_shared({in.data(), bands, w, h}, {out.data(), bands, w, h - 1}, guide, {}));
    // In place: the same as into another buffer in one strip, refused in several.
    std::vector<float> again = in, once(in.size());
    core::filter_bands_shared({in.data(), bands, w, h}, {once.data(), bands, w, h}, guide, {});
    core::filter_bands_shared({again.data(), bands, w, h}, {again.data(), bands, w, h}, guide, {});
    CHECK(again == once);
    core::BandFilterOptions strips;
    strips.strip_rows = 7;
    CHECK_THROWS(core::filter_bands_shared({in.data(), bands, w, h}, {in.data(), bands, w, h}, guide, strips));
}

TEST_CASE("band filter: per-band weights keep a metamer apart that the guide cannot see")
{
    // Two regions of the same guide colour whose band 12 differs fourfold.
    const int w = 48, h = 32;
    std::vector<float> in(size_t(bands) * w * h, 1.f), shared(in.size()), own(in.size());
    for (int y = 0; y < h; ++y)
        for (int x = w / 2; x < w; ++x) in[(size_t(12) * h + y) * w + x] = 4.f;
    std::vector<float> g(size_t(w) * h * 3, 0.5f);
    core::BandGuide guide;
    guide.colour = core::ImageView::packed(g.data(), w, h, 3);
    core::filter_bands_shared({in.data(), bands, w, h}, {shared.data(), bands, w, h}, guide, {});
    core::BandFilterOptions opt;
    opt.band_sigma = 0.2f;
    core::filter_bands_per_band({in.data(), bands, w, h}, {own.data(), bands, w, h}, bands, guide, opt);
    const size_t at = (size_t(12) * h + h / 2) * w + w / 2 + 2;
    CHECK(shared[at] < 3.f);
    CHECK(own[at] > 3.5f);
}

TEST_CASE("band summary: whitened components, no more than the bands")
{
    const int w = 20, h = 10;
    std::vector<float> in = scene(w, h, true, 5);
    int k = 0;
    const std::vector<float> s = core::band_summary({in.data(), bands, w, h}, 3, k);
    CHECK(k == 3);
    REQUIRE(s.size() == size_t(w) * h * 3);
    // Unit variance before the box filter: after it, at most 1 and above 0 for the first.
    double mean = 0, var = 0;
    for (int p = 0; p < w * h; ++p) mean += s[3 * p];
    mean /= w * h;
    for (int p = 0; p < w * h; ++p) var += (s[3 * p] - mean) * (s[3 * p] - mean);
    var /= w * h;
    CHECK(var > 0.05);
    CHECK(var <= 1.0 + 1e-3);
    core::band_summary({in.data(), 2, w, h}, 3, k);
    CHECK(k == 2);
}

TEST_CASE("band match: a scaled target scales the bands, any reachable one is met, zeros stay zero")
{
    const std::vector<double> centres = pbrt_centres();
    const auto m = ocio::rgb_from_xyz(ocio::rec709_chromaticities());
    std::vector<double> w = ocio::band_rgb_weights(centres, m);
    std::vector<double> basis(3 * bands);
    for (int i = 0; i < bands; ++i) {
        const auto v = ocio::cie1931_at(centres[i]);
        basis[3 * i] = 1;
        basis[3 * i + 1] = v[0] / 1.06;
        basis[3 * i + 2] = v[2] / 1.78;
    }
    const double lum[3] = {0.2126, 0.7152, 0.0722};
    const std::vector<float> ill = illuminant();
    // Pixel 0: the illuminant, target 1.3x its RGB. Pixel 1: the same, target bluer.
    // Pixel 2: one line (band 7 alone). Pixel 3: black bands with a lit target.
    const int n = 4;
    std::vector<float> p(size_t(bands) * n, 0.f);
    for (int i = 0; i < bands; ++i) p[size_t(i) * n] = p[size_t(i) * n + 1] = ill[i];
    p[size_t(7) * n + 2] = 2.f;
    auto rgb = [&](int px) {
        std::vector<double> r(3, 0.0);
        for (int c = 0; c < 3; ++c)
            for (int i = 0; i < bands; ++i) r[c] += w[size_t(c) * bands + i] * p[size_t(i) * n + px];
        return r;
    };
    const std::vector<double> r0 = rgb(0), r2 = rgb(2);
    std::vector<float> target = {float(1.3 * r0[0]), float(1.3 * r0[1]), float(1.3 * r0[2]),
                                 float(0.9 * r0[0]), float(r0[1]),       float(1.2 * r0[2]),
                                 float(0.8 * r2[0]), float(0.8 * r2[1]), float(0.8 * r2[2]),
                                 1.f,                1.f,                1.f};
    const std::vector<float> before = p;
    const core::BandMatchStats st = core::match_bands_to_rgb({p.data(), bands, n, 1}, w, basis, target.data(), lum);
    CHECK(st.matched == 3);
    CHECK(st.unreachable == 1);
    CHECK(st.luminance_error_after < 1e-4);
    for (int i = 0; i < bands; ++i) {
        CHECK(p[size_t(i) * n] == doctest::Approx(1.3 * before[size_t(i) * n]).epsilon(1e-4));
        CHECK(p[size_t(i) * n + 1] >= 0.f);
        if (i != 7) CHECK(p[size_t(i) * n + 2] == 0.f);
        CHECK(p[size_t(i) * n + 3] == 0.f);
    }
    const std::vector<double> r1 = rgb(1);
    for (int c = 0; c < 3; ++c) CHECK(r1[c] == doctest::Approx(target[3 + c]).epsilon(1e-3));
    CHECK(p[size_t(7) * n + 2] == doctest::Approx(1.6).epsilon(1e-3));
    // A bounded shape: the bluer target is not met, its luminance is.
    std::vector<float> q(size_t(bands) * n, 0.f);
    for (int i = 0; i < bands; ++i) q[size_t(i) * n] = ill[i];
    std::vector<float> blue = {float(0.5 * r0[0]), float(r0[1]), float(3 * r0[2])};
    blue.resize(3 * n, 0.f);
    const core::BandMatchStats b = core::match_bands_to_rgb({q.data(), bands, n, 1}, w, basis, blue.data(), lum, 0, 0.1);
    CHECK(b.luminance_error_after < 1e-6);
    double y = 0, yt = lum[0] * blue[0] + lum[1] * blue[1] + lum[2] * blue[2];
    for (int i = 0; i < bands; ++i)
        for (int c = 0; c < 3; ++c) y += lum[c] * w[size_t(c) * bands + i] * q[size_t(i) * n];
    CHECK(y == doctest::Approx(yt).epsilon(1e-6));
    CHECK(q[size_t(15) * n] / q[0] == doctest::Approx(ill[15] / ill[0]).epsilon(0.5));  // the shape moved little
    CHECK_THROWS(core::match_bands_to_rgb({p.data(), bands, n, 1}, std::vector<double>(5), basis, target.data(), lum));
}
