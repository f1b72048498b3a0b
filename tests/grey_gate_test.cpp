// SPDX-License-Identifier: Apache-2.0
// The grey gate (core/grey_gate.h): an exactly grey input window gives an exactly
// grey output in one pass, and a coloured input is left as the network made it.
#include "core/image/grey_gate.h"
#include "core/networks/unet_filter.h"
#include "test_util.h"

#include <doctest/doctest.h>

#include <cmath>

using namespace specden;

namespace {

double max_spread(const std::vector<float>& rgb, int w, int x0 = 0, int x1 = -1, int h = -1)
{
    const int height = h < 0 ? int(rgb.size() / 3 / size_t(w)) : h;
    if (x1 < 0) x1 = w;
    double s = 0;
    for (int y = 0; y < height; ++y)
        for (int x = x0; x < x1; ++x) {
            const float* p = rgb.data() + (size_t(y) * w + x) * 3;
            s = std::max(s, double(std::max({p[0], p[1], p[2]}) - std::min({p[0], p[1], p[2]})));
        }
    return s;
}

std::vector<float> grey_of(const std::vector<float>& v)
{
    std::vector<float> g(v.size());
    for (size_t p = 0; p < v.size(); p += 3) g[p] = g[p + 1] = g[p + 2] = v[p];
    return g;
}

}  // namespace

TEST_CASE("grey gate: which pixels count as coloured")
{
    const float grey[3] = {0.3f, 0.3f, 0.3f}, rounded[3] = {0.3f, 0.3f, std::nextafter(0.3f, 1.f)},
                faint[3] = {0.3f, 0.3f, 0.3003f}, black[3] = {0, 0, 0}, red[3] = {1e-6f, 0, 0};
    using core::PixelColour;
    CHECK(core::classify_pixel(grey) == PixelColour::Grey);
    CHECK(core::classify_pixel(rounded) == PixelColour::Grey);   // float rounding of a colour transform
    CHECK(core::classify_pixel(faint) == PixelColour::Chromatic);  // 0.1 %: colour noise of any render
    CHECK(core::classify_pixel(black) == PixelColour::Black);
    CHECK(core::classify_pixel(red) == PixelColour::Chromatic);
}

TEST_CASE("grey gate: a grey input's output becomes grey with its mean kept, a coloured one is untouched")
{
    const int w = 48, h = 40;
    const auto colored = test::random_values(size_t(w) * h * 3, 11, 0.f, 2.f);
    const auto grey = grey_of(colored);
    const auto painted = test::random_values(size_t(w) * h * 3, 12, 0.f, 2.f);  // "the network's output"

    std::vector<float> out = painted;
    core::apply_grey_gate(core::ImageView::packed(const_cast<float*>(grey.data()), w, h, 3),
                          core::ImageView::packed(out.data(), w, h, 3));
    CHECK(max_spread(out, w) < 1e-6);
    for (size_t p = 0; p < out.size(); p += 3)
        REQUIRE(out[p] + out[p + 1] + out[p + 2] ==
                doctest::Approx(painted[p] + painted[p + 1] + painted[p + 2]).epsilon(1e-5));

    out = painted;
    core::apply_grey_gate(core::ImageView::packed(const_cast<float*>(colored.data()), w, h, 3),
                          core::ImageView::packed(out.data(), w, h, 3));
    CHECK(out == painted);
}

TEST_CASE("grey gate: a grey region beside a coloured one is grey away from the edge, the coloured side keeps its colour")
{
    const int w = 64, h = 32;
    auto input = test::random_values(size_t(w) * h * 3, 21, 0.f, 1.f);
    for (int y = 0; y < h; ++y)  // the left half exactly grey
        for (int x = 0; x < w / 2; ++x) {
            float* p = input.data() + (size_t(y) * w + x) * 3;
            p[1] = p[2] = p[0];
        }
    const auto painted = test::random_values(size_t(w) * h * 3, 22, 0.f, 1.f);
    std::vector<float> out = painted;
    const core::GreyGate gate;
    core::apply_grey_gate(core::ImageView::packed(input.data(), w, h, 3), core::ImageView::packed(out.data(), w, h, 3),
                          gate);
    // Farther than the window's radius from any coloured pixel: exactly grey.
    CHECK(max_spread(out, w, 0, w / 2 - gate.radius_px) < 1e-6);
    // Pixels whose window holds enough coloured pixels keep the network's colour.
    bool kept = true;
    for (int y = 0; y < h; ++y)
        for (int x = w / 2; x < w; ++x)
            for (int c = 0; c < 3; ++c)
                kept &= out[(size_t(y) * w + x) * 3 + c] == painted[(size_t(y) * w + x) * 3 + c];
    CHECK(kept);
    // In between, the colour fades in with the coloured share of the window rather
    // than switching on at a seam: on a row in the middle, the gate at x is the ratio
    // of the output's spread to the network's, and it rises step by step to 1.
    const int y = h / 2;
    auto spread_at = [&](const std::vector<float>& v, int x) {
        const float* p = v.data() + (size_t(y) * w + x) * 3;
        return double(std::max({p[0], p[1], p[2]}) - std::min({p[0], p[1], p[2]}));
    };
    double last = 0;
    int steps = 0;
    for (int x = w / 2 - gate.radius_px; x < w / 2; ++x) {
        const double g = spread_at(out, x) / spread_at(painted, x);
        CHECK(g > last);
        CHECK(g <= 1.0 + 1e-6);
        steps += g < 1.0 - 1e-6;
        last = g;
    }
    CHECK(steps >= gate.radius_px / 2);  // a ramp, not a step
    // A window of black pixels only has no colour to give either.
    std::vector<float> black(size_t(w) * h * 3, 0.f);
    out = painted;
    core::apply_grey_gate(core::ImageView::packed(black.data(), w, h, 3), core::ImageView::packed(out.data(), w, h, 3));
    CHECK(max_spread(out, w) < 1e-6);
}

TEST_CASE("grey gate: one pass of a network gives a grey input a grey output with the gate, and colour without it")
{
    const core::Model m = core::Model::untrained(core::UNetDesc::fast(), core::Features::all(), core::TransferKind::PU, 2);
    const int w = 40, h = 36;
    const auto color = grey_of(test::random_values(size_t(w) * h * 3, 31, 0.f, 3.f));
    const auto albedo = grey_of(test::random_values(size_t(w) * h * 3, 32, 0.f, 1.f));
    auto normal = test::random_values(size_t(w) * h * 3, 33);
    auto depth = test::random_values(size_t(w) * h, 34, 0.f, 3.f);
    int64_t gated = -1;
    auto run = [&](bool keep_grey) {
        core::InputImages in;
        in.color = core::ImageView::packed(const_cast<float*>(color.data()), w, h, 3);
        in.albedo = core::ImageView::packed(const_cast<float*>(albedo.data()), w, h, 3);
        in.normal = core::ImageView::packed(normal.data(), w, h, 3);
        in.depth = core::ImageView::packed(depth.data(), w, h, 1);
        core::FilterOptions fo;
        fo.precision = core::Precision::FP32;
        fo.keep_grey = keep_grey;
        std::vector<float> out(color.size());
        core::UNetFilter f(m, fo);
        const core::FilterReport r = f.execute(in, core::ImageView::packed(out.data(), w, h, 3));
        CHECK(r.passes == 1);
        if (keep_grey) gated = r.grey_gated_pixels;
        return out;
    };
    const std::vector<float> grey_out = run(true), raw = run(false);
    CHECK(max_spread(raw, w) > 1e-3);  // an untrained network paints colour
    CHECK(max_spread(grey_out, w) < 1e-6);
    CHECK(gated == int64_t(w) * h);  // the report says where it acted (--info prints it)
}
