// SPDX-License-Identifier: Apache-2.0
// Out-of-gamut light (core/image/gamut_compression.h) and emitters seen directly
// (core/image/emitter_passthrough.h): what the networks cannot paint is taken inside
// their range and back, or from the input; everything else is left bit for bit.
#include "core/image/emitter_passthrough.h"
#include "core/image/gamut_compression.h"
#include "core/image/luminance.h"
#include "specden/denoise.h"

#include <OpenImageIO/imagebuf.h>
#include <doctest/doctest.h>

#include <cmath>
#include <random>
#include <vector>

using namespace specden;

namespace {

constexpr int W = 64, H = 48;
// Rec.709 of a 620-nm line (CIE 1931): red with negative green and blue.
const float line620[3] = {2.18f, -0.11f, -0.03f};
const float beige[3] = {0.6f, 0.5f, 0.35f};

core::ImageView view(std::vector<float>& v, int w = W, int h = H) { return core::ImageView::packed(v.data(), w, h, 3); }

/// Beige on the left, 620-nm light on the right, with noise of relative size `sigma`.
std::vector<float> half_line_lit(float sigma, unsigned seed)
{
    std::mt19937 rng(seed);
    std::normal_distribution<float> n(0.f, sigma);
    std::vector<float> img(size_t(W) * H * 3);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            for (int c = 0; c < 3; ++c) {
                const float* base = x < W / 2 ? beige : line620;
                img[(size_t(y) * W + x) * 3 + c] = base[c] * (1.f + n(rng)) * 0.2f;
            }
    return img;
}

}  // namespace

TEST_CASE("gamut: an image inside the gamut is left bit for bit")
{
    std::vector<float> img(size_t(W) * H * 3);
    for (size_t i = 0; i < img.size(); ++i) img[i] = beige[i % 3] * (1.f + 0.3f * std::sin(float(i)));
    const std::vector<float> before = img;
    const std::vector<float> s = core::gamut_scales(view(img));
    CHECK_FALSE(core::any_out_of_gamut(s));
    core::compress_gamut(view(img), s);
    CHECK(img == before);
    core::expand_gamut(view(img), s);
    CHECK(img == before);
}

TEST_CASE("gamut: line light is taken inside with its luminance, and back exactly, and beige is not touched")
{
    std::vector<float> img = half_line_lit(0.3f, 7);
    const std::vector<float> before = img;
    const std::vector<float> s = core::gamut_scales(view(img));
    REQUIRE(core::any_out_of_gamut(s));
    // Far from the edge: beige untouched, the line's region desaturated.
    CHECK(s[size_t(H / 2) * W + 4] == 1.f);
    const float line_scale = s[size_t(H / 2) * W + W - 5];
    CHECK(line_scale < 0.8f);
    CHECK(line_scale >= core::GamutCompression{}.min_scale);
    core::compress_gamut(view(img), s);
    for (size_t p = 0; p < size_t(W) * H; ++p) {
        // Every pixel keeps its luminance...
        CHECK(core::rec709_luminance(&img[p * 3]) ==
              doctest::Approx(core::rec709_luminance(&before[p * 3])).epsilon(1e-4).scale(1e-3));
        if (s[p] == 1.f)
            for (int c = 0; c < 3; ++c) CHECK(img[p * 3 + c] == before[p * 3 + c]);
    }
    // ... and the line's mean colour is inside the gamut, its lowest channel near the margin.
    double m[3] = {0, 0, 0};
    for (int y = 8; y < H - 8; ++y)
        for (int x = W / 2 + 8; x < W; ++x)
            for (int c = 0; c < 3; ++c) m[c] += img[(size_t(y) * W + x) * 3 + c];
    const double Y = 0.2126 * m[0] + 0.7152 * m[1] + 0.0722 * m[2];
    CHECK(std::min({m[0], m[1], m[2]}) > 0.05 * Y);
    core::expand_gamut(view(img), s);
    for (size_t i = 0; i < img.size(); ++i) CHECK(img[i] == doctest::Approx(before[i]).epsilon(1e-4).scale(1e-4));
}

TEST_CASE("gamut: the scales are smooth across the edge of a line-lit region")
{
    std::vector<float> img = half_line_lit(0.f, 1);
    const std::vector<float> s = core::gamut_scales(view(img));
    const int y = H / 2;
    for (int x = 1; x < W; ++x) CHECK(std::fabs(s[size_t(y) * W + x] - s[size_t(y) * W + x - 1]) < 0.2f);
    CHECK_THROWS(core::gamut_scales(view(img), core::GamutCompression{4.f, 1.5f, 0.1f}));
}

TEST_CASE("gamut: coloured speckle whose mean dips below 0 is noise, not narrow-band light")
{
    // Dispersion's speckle: blue from +3 to -3.2 from pixel to pixel on a yellow-grey, a mean
    // of -0.1 in B, far inside the noise of a 4-px window's mean.
    std::vector<float> img(size_t(W) * H * 3);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            float* p = &img[(size_t(y) * W + x) * 3];
            p[0] = p[1] = 0.5f;
            p[2] = (x + y) % 2 ? 3.f : -3.2f;  // a checkerboard: the mean is -0.1 everywhere
        }
    const std::vector<float> s = core::gamut_scales(view(img));
    CHECK(s[size_t(H / 2) * W + W / 2] == 1.f);
    // Without the noise guard the same image counts as outside.
    core::GamutCompression unguarded;
    unguarded.noise_sigmas = 0;
    CHECK(core::gamut_scales(view(img), unguarded)[size_t(H / 2) * W + W / 2] < 1.f);
}

TEST_CASE("emitters: a lamp the network dimmed is taken from the input, a firefly and the rest are not")
{
    std::mt19937 rng(3);
    std::normal_distribution<float> n(0.f, 0.3f);
    std::vector<float> input(size_t(W) * H * 3), output;
    for (size_t i = 0; i < input.size(); ++i) input[i] = 0.02f;
    // A 6x4 lamp of 620-nm light, 5000x the surroundings, noisy; a lone firefly elsewhere.
    for (int y = 10; y < 14; ++y)
        for (int x = 20; x < 26; ++x)
            for (int c = 0; c < 3; ++c) input[(size_t(y) * W + x) * 3 + c] = 100.f * line620[c] * (1.f + n(rng));
    for (int c = 0; c < 3; ++c) input[(size_t(30) * W + 50) * 3 + c] = 500.f;
    // What a network might make of it: the lamp and the firefly at a tenth.
    output = input;
    for (float& v : output) v = v > 0.02f || v < 0.f ? v * 0.1f : v;
    const std::vector<float> dimmed = output;
    const float exposure = 0.18f / 0.02f;
    const int64_t changed = core::pass_emitters_through(view(input), view(output), exposure);
    CHECK(changed == 24);  // the lamp's pixels, corners included
    double in_sum = 0, out_sum = 0;
    for (int y = 10; y < 14; ++y)
        for (int x = 20; x < 26; ++x) {
            in_sum += core::rec709_luminance(&input[(size_t(y) * W + x) * 3]);
            out_sum += core::rec709_luminance(&output[(size_t(y) * W + x) * 3]);
            const float* o = &output[(size_t(y) * W + x) * 3];
            CHECK(o[1] < 0.f);  // its hue: green stays negative
        }
    CHECK(out_sum == doctest::Approx(in_sum).epsilon(0.05));
    for (int c = 0; c < 3; ++c) CHECK(output[(size_t(30) * W + 50) * 3 + c] == dimmed[(size_t(30) * W + 50) * 3 + c]);
    CHECK(output[(size_t(40) * W + 5) * 3] == dimmed[(size_t(40) * W + 5) * 3]);
    // Nothing that bright: nothing changes.
    std::vector<float> dark(size_t(W) * H * 3, 0.02f), dark_out = dark;
    CHECK(core::pass_emitters_through(view(dark), view(dark_out), exposure) == 0);
}

TEST_CASE("denoise: a caustic room lit by a 635-nm line keeps its light with the gamut step, brightens without it")
{
    // A 64x64 crop of specden's caustic scene 7019 at 16 spp (a 635-nm line and a 3371 K
    // blackbody; G is negative in 99 % of its reference), held out of training.
    OIIO::ImageBuf src(std::string(SPECDEN_TEST_DATA) + "/caustic7019_crop64_spp0016.exr");
    auto light = [&](bool gamut) {
        Options o;  // the shipped default, with the crop's AOVs
        o.gamut = gamut;
        OIIO::ImageBuf dst;
        REQUIRE_MESSAGE(denoise(dst, src, {}, o), dst.geterror());
        double in = 0, out = 0;
        for (OIIO::ImageBuf::ConstIterator<float> a(src), b(dst); !a.done(); ++a, ++b) {
            const float p[3] = {a[0], a[1], a[2]}, q[3] = {b[0], b[1], b[2]};
            in += core::rec709_luminance(p);
            out += core::rec709_luminance(q);
        }
        return out / in;
    };
    const double with = light(true), without = light(false);
    MESSAGE("mean luminance / the input's: gamut on ", with, ", off ", without);
    CHECK(with == doctest::Approx(1.0).epsilon(0.05));
    CHECK(without > 1.2);
}
