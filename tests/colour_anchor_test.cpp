// SPDX-License-Identifier: Apache-2.0
// The colour anchor (core/colour_anchor.h): a hue or a brightness that the input's own
// pixels do not support is taken back to theirs, detail and edges kept; noise alone
// moves little.
#include "core/image/colour_anchor.h"
#include "core/util/error.h"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

using namespace specden;

namespace {

constexpr int W = 96, H = 64;
const float beige[3] = {0.6f, 0.5f, 0.35f}, blue[3] = {0.1f, 0.2f, 0.5f};

float luminance(const float* c) { return 0.2126f * c[0] + 0.7152f * c[1] + 0.0722f * c[2]; }

/// Beige on the left half, blue on the right: a sharp edge at x = W / 2.
std::vector<float> truth_image()
{
    std::vector<float> t(size_t(W) * H * 3);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            std::copy_n(x < W / 2 ? beige : blue, 3, &t[(size_t(y) * W + x) * 3]);
    return t;
}

std::vector<float> noisy(const std::vector<float>& truth, float sigma, unsigned seed)
{
    std::mt19937 rng(seed);
    std::normal_distribution<float> n(0.f, sigma);
    std::vector<float> v = truth;
    for (float& x : v) x += n(rng);
    return v;
}

/// Mean of |chroma ratio - truth's| (R/G and B/G) over columns [x0, x1).
double hue_error(const std::vector<float>& img, int x0, int x1, const float* truth)
{
    double e = 0;
    int n = 0;
    for (int y = 0; y < H; ++y)
        for (int x = x0; x < x1; ++x, ++n) {
            const float* p = &img[(size_t(y) * W + x) * 3];
            e += std::fabs(p[0] / p[1] - truth[0] / truth[1]) + std::fabs(p[2] / p[1] - truth[2] / truth[1]);
        }
    return e / n;
}

core::ImageView view(std::vector<float>& v) { return core::ImageView::packed(v.data(), W, H, 3); }

}  // namespace

TEST_CASE("colour anchor: a hue shift is taken back to the colour of the input, luminance and the edge kept")
{
    const std::vector<float> truth = truth_image();
    std::vector<float> input = noisy(truth, 0.08f, 7);
    // The output has the right luminance everywhere but a warm cast on the beige half
    // (a network's painted hue); the blue half is right.
    std::vector<float> output = truth;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W / 2; ++x) {
            float* p = &output[(size_t(y) * W + x) * 3];
            const float y0 = luminance(p);
            p[0] *= 1.1f;
            p[2] *= 0.9f;
            const float k = y0 / luminance(p);
            for (int c = 0; c < 3; ++c) p[c] *= k;
        }
    const std::vector<float> before = output;
    const double error_before = hue_error(output, 0, W / 2 - 16, beige);

    const int64_t changed = core::anchor_colour(view(input), view(output), 1.f);
    CHECK(changed > 0);
    const double error_after = hue_error(output, 0, W / 2 - 16, beige);
    MESSAGE("beige hue error " << error_before << " -> " << error_after);
    CHECK(error_after < 0.3 * error_before);
    // The luminance was right, and the input's noise about it (40 % of the blue's
    // luminance per pixel) is mostly not taken for a difference: what gets through is
    // smooth and about the noise of the window's mean (4 % here).
    double worst_luma = 0, mean_luma = 0;
    for (size_t p = 0; p < output.size(); p += 3) {
        const double d = std::fabs(luminance(&output[p]) - luminance(&before[p])) / luminance(&before[p]);
        worst_luma = std::max(worst_luma, d);
        mean_luma += d / (W * H);
    }
    MESSAGE("relative luminance change: mean " << mean_luma << ", largest " << worst_luma);
    CHECK(mean_luma < 0.01);
    CHECK(worst_luma < 0.07);
    // The blue half was right: noise alone moves it little, and no more beside the edge
    // (where a window without the range weight would pull the beige in) than away from it.
    auto blue_change = [&](int x0, int x1) {
        double s = 0;
        for (int y = 0; y < H; ++y)
            for (int x = x0; x < x1; ++x)
                for (int c = 0; c < 3; ++c) s += std::fabs(output[(size_t(y) * W + x) * 3 + c] - blue[c]) / blue[c];
        return s / (3.0 * H * (x1 - x0));
    };
    // Towards beige means a higher R / B: the signed mean of that ratio beside the edge.
    double pull = 0;
    for (int y = 0; y < H; ++y)
        for (int x = W / 2; x < W / 2 + 4; ++x) {
            const float* p = &output[(size_t(y) * W + x) * 3];
            pull += (p[0] / p[2] - blue[0] / blue[2]) / (blue[0] / blue[2]);
        }
    pull /= 4.0 * H;
    const double at_edge = blue_change(W / 2, W / 2 + 4), away = blue_change(W / 2 + 20, W);
    MESSAGE("blue half: mean relative change " << at_edge << " at the edge, " << away
            << " away from it; R / B pulled by " << pull << " at the edge");
    CHECK(away < 0.02);
    CHECK(at_edge < 0.04);
    // Noise alone leaves about 0.02 here; a plain Gaussian on the gains carried the
    // beige's correction over the edge: 0.053.
    CHECK(std::fabs(pull) < 0.035);
}

TEST_CASE("colour anchor: a region left too dark is brightened to the input's level, its texture kept")
{
    // A fine texture (a 2-px checker of +-20 %) on the beige half; the output is that
    // texture, noise-free but 12 % too dark (a network's median of sparse bright
    // samples), and right on the blue half.
    std::vector<float> truth = truth_image();
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W / 2; ++x)
            for (int c = 0; c < 3; ++c) truth[(size_t(y) * W + x) * 3 + c] *= ((x / 2 + y / 2) % 2) ? 1.2f : 0.8f;
    std::vector<float> input = noisy(truth, 0.05f, 13), output = truth;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W / 2; ++x)
            for (int c = 0; c < 3; ++c) output[(size_t(y) * W + x) * 3 + c] *= 0.88f;

    core::anchor_colour(view(input), view(output), 1.f);
    // Away from the edge the mean luminance is back to within 2 % of the truth's, and
    // the checker is kept: each pixel's ratio to the truth is nearly the same.
    double ratio_sum = 0, ratio_sq = 0;
    int n = 0;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W / 2 - 16; ++x, ++n) {
            const double r = luminance(&output[(size_t(y) * W + x) * 3]) / luminance(&truth[(size_t(y) * W + x) * 3]);
            ratio_sum += r;
            ratio_sq += r * r;
        }
    const double mean = ratio_sum / n, spread = std::sqrt(std::max(ratio_sq / n - mean * mean, 0.0));
    MESSAGE("beige half: luminance / truth " << mean << " (spread " << spread << "), was 0.88");
    CHECK(std::fabs(mean - 1) < 0.02);
    CHECK(spread < 0.02);
    // The blue half was right and stays so, beside the edge too: the beige's gain does
    // not cross it (a window without the range weight brightens the blue by 8 %
    // there).
    double worst = 0, at_edge = 0;
    for (int y = 0; y < H; ++y)
        for (int x = W / 2; x < W; ++x) {
            const double d = double(luminance(&output[(size_t(y) * W + x) * 3])) / luminance(blue) - 1;
            worst = std::max(worst, std::fabs(d));
            if (x < W / 2 + 4) at_edge += d / (4.0 * H);
        }
    MESSAGE("blue half: mean luminance change " << at_edge << " beside the edge, largest " << worst);
    CHECK(std::fabs(at_edge) < 0.01);
    CHECK(worst < 0.05);

    // With the luminance gain bounded to 1, the luminance is kept pixel for pixel.
    std::vector<float> kept = truth;
    for (float& v : kept) v *= 0.88f;
    const std::vector<float> before = kept;
    core::ColourAnchor colour_only;
    colour_only.max_luminance_gain = 1.f;
    core::anchor_colour(view(input), view(kept), 1.f, colour_only);
    for (size_t p = 0; p < kept.size(); p += 3)
        REQUIRE(std::fabs(luminance(&kept[p]) - luminance(&before[p])) <= 1e-5f * luminance(&before[p]));
}

TEST_CASE("colour anchor: a grey frame stays exactly grey and an output equal to its input is kept")
{
    std::vector<float> grey(size_t(W) * H * 3);
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(0.05f, 0.9f);
    for (size_t p = 0; p < grey.size(); p += 3) grey[p] = grey[p + 1] = grey[p + 2] = u(rng);
    std::vector<float> out(size_t(W) * H * 3);
    for (size_t p = 0; p < out.size(); p += 3) out[p] = out[p + 1] = out[p + 2] = 0.4f;
    core::anchor_colour(view(grey), view(out), 1.f);
    for (size_t p = 0; p < out.size(); p += 3) {
        REQUIRE(out[p] == out[p + 1]);
        REQUIRE(out[p] == out[p + 2]);
    }

    std::vector<float> input = noisy(truth_image(), 0.05f, 11), same = input;
    CHECK(core::anchor_colour(view(input), view(same), 1.f) == 0);
}

TEST_CASE("colour anchor: non-finite input values are ignored and mismatched sizes are named")
{
    std::vector<float> input = noisy(truth_image(), 0.05f, 5), output = truth_image();
    input[(size_t(10) * W + 10) * 3 + 1] = std::nanf("");
    input[(size_t(20) * W + 70) * 3] = INFINITY;
    core::anchor_colour(view(input), view(output), 1.f);
    CHECK(std::all_of(output.begin(), output.end(), [](float v) { return std::isfinite(v); }));

    std::vector<float> small(size_t(8) * 8 * 3, 0.5f);
    try {
        core::anchor_colour(view(input), core::ImageView::packed(small.data(), 8, 8, 3), 1.f);
        FAIL("mismatched sizes were accepted");
    } catch (const Error& e) {
        CHECK(std::string(e.what()).find("96x64x3") != std::string::npos);
        CHECK(std::string(e.what()).find("8x8x3") != std::string::npos);
    }
}
