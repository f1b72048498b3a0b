// SPDX-License-Identifier: Apache-2.0
// Colour transforms, the YUV merge and the pipeline's modes.
#include "core/util/error.h"
#include "plugin/pipeline/pipeline.h"
#include "test_util.h"

#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <fstream>

using namespace specden;
using core::ImageView;

namespace {

std::vector<float> random_rgb(int w, int h, uint32_t seed)
{
    // HDR and negative values, as spectral renders have.
    return test::random_values(size_t(w) * h * 3, seed, -0.5f, 20.f);
}

double max_diff(const std::vector<float>& a, const std::vector<float>& b)
{
    return reference::max_abs_diff(a, b);
}

std::vector<float> to_yuv(const ocio::YuvTransform& t, std::vector<float> rgb, int w, int h)
{
    t.yuv_from_working(ImageView::packed(rgb.data(), w, h, 3));
    return rgb;
}

}  // namespace

TEST_CASE("ocio: working -> YUV -> working is the identity, for every shipped space")
{
    ocio::ColorConfig config;
    for (const auto& spaces : {std::pair{"lin_rec709", "yuv_bt709"}, std::pair{"lin_rec709", "yuv_bt2020"},
                               std::pair{"acescg", "yuv_bt709"}, std::pair{"lin_rec709", "ycbcr_bt709_srgb"},
                               std::pair{"lin_rec709", "yxy_bt709"}}) {
        const char *working = spaces.first, *yuv = spaces.second;  // capturable, unlike bindings
        CAPTURE(working);
        CAPTURE(yuv);
        ocio::YuvTransform t(config, working, yuv);
        std::vector<float> rgb = random_rgb(17, 5, 3), back = rgb;
        ImageView v = ImageView::packed(back.data(), 17, 5, 3);
        t.yuv_from_working(v);
        CHECK(max_diff(back, rgb) > 1e-2);  // it did convert
        t.working_from_yuv(v);
        CHECK(max_diff(back, rgb) <= 1e-5 * 20);  // 1e-5 relative to the largest value
    }
}

TEST_CASE("ocio: YUV of pure primaries matches the BT.709 matrix")
{
    ocio::ColorConfig config;
    ocio::YuvTransform t(config);
    std::vector<float> rgb = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    std::vector<float> yuv = to_yuv(t, rgb, 3, 1);
    // Y = 0.2126 R + 0.7152 G + 0.0722 B; U = (B - Y) / 1.8556; V = (R - Y) / 1.5748.
    const float want[9] = {0.2126f, -0.2126f / 1.8556f, (1 - 0.2126f) / 1.5748f,
                           0.7152f, -0.7152f / 1.8556f, -0.7152f / 1.5748f,
                           0.0722f, (1 - 0.0722f) / 1.8556f, -0.0722f / 1.5748f};
    for (int i = 0; i < 9; ++i) {
        CAPTURE(i);
        CHECK(yuv[i] == doctest::Approx(want[i]).epsilon(1e-4));
    }
}

TEST_CASE("merge: own Y and UV give the image back - GT.L changes luminance only")
{
    ocio::ColorConfig config;
    ocio::YuvTransform t(config);
    const int w = 9, h = 7;
    std::vector<float> img = random_rgb(w, h, 5), gt = random_rgb(w, h, 6);

    std::vector<float> self = img;
    ocio::merge_luma(t, ImageView::packed(self.data(), w, h, 3), ImageView::packed(img.data(), w, h, 3));
    CHECK(max_diff(self, img) <= 2e-4);

    std::vector<float> merged = img;
    ocio::merge_luma(t, ImageView::packed(merged.data(), w, h, 3), ImageView::packed(gt.data(), w, h, 3));
    std::vector<float> m = to_yuv(t, merged, w, h), a = to_yuv(t, img, w, h), g = to_yuv(t, gt, w, h);
    double y_err = 0, uv_err = 0;
    for (int p = 0; p < w * h; ++p) {
        y_err = std::max(y_err, double(std::fabs(m[p * 3] - g[p * 3])));
        uv_err = std::max({uv_err, double(std::fabs(m[p * 3 + 1] - a[p * 3 + 1])),
                           double(std::fabs(m[p * 3 + 2] - a[p * 3 + 2]))});
    }
    CHECK(y_err <= 1e-4);
    CHECK(uv_err <= 1e-4);
}

TEST_CASE("merge: in yxy_bt709 it keeps the chromaticity and scales to the other luminance")
{
    ocio::ColorConfig config;
    ocio::YuvTransform t(config, "lin_rec709", "yxy_bt709");
    const int w = 11, h = 6;
    // Positive colours: the ratio is defined where the chrominance image's Y is not 0.
    std::vector<float> img = test::random_values(size_t(w) * h * 3, 7, 0.05f, 20.f),
                       other = test::random_values(size_t(w) * h * 3, 8, 0.05f, 20.f);
    std::vector<float> merged = img;
    ocio::merge_luma(t, ImageView::packed(merged.data(), w, h, 3), ImageView::packed(other.data(), w, h, 3));
    auto luminance = [](const float* p) { return 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]; };
    double worst = 0;
    for (int p = 0; p < w * h; ++p) {
        const double ratio = luminance(&other[p * 3]) / luminance(&img[p * 3]);
        for (int c = 0; c < 3; ++c)
            worst = std::max(worst, std::fabs(merged[p * 3 + c] - img[p * 3 + c] * ratio) /
                                        std::max(1.0, std::fabs(img[p * 3 + c] * ratio)));
    }
    CHECK(worst < 1e-4);
}

TEST_CASE("merge: where the chrominance image's luminance is near 0, the luminance source's colour is kept")
{
    ocio::ColorConfig config;
    ocio::YuvTransform t(config, "lin_rec709", "yxy_bt709");
    // Pixel 0: Y = 0.2126 + 0.7152 G + 0.0722 = 1e-6 (out of gamut, as spectral renders
    // are), so scaling it to Y = 1 would multiply it by 1e6. Pixel 1 is ordinary.
    const float g = (1e-6f - 0.2848f) / 0.7152f;
    std::vector<float> chroma = {1.f, g, 1.f, 0.5f, 0.4f, 0.3f}, luma = {1.f, 1.f, 1.f, 0.6f, 0.5f, 0.4f};
    const size_t replaced =
        ocio::merge_luma(t, ImageView::packed(chroma.data(), 2, 1, 3), ImageView::packed(luma.data(), 2, 1, 3));
    CHECK(replaced == 1);
    for (int c = 0; c < 3; ++c) CHECK(chroma[c] == luma[c]);
    CHECK(std::isfinite(chroma[3]));
    CHECK(chroma[3] != luma[3]);  // merged, not replaced
}

TEST_CASE("merge: works in place on an ROI of a larger image with extra channels")
{
    ocio::ColorConfig config;
    ocio::YuvTransform t(config);
    const int w = 12, h = 10, channels = 5;
    std::vector<float> big = test::random_values(size_t(w) * h * channels, 8, 0.f, 4.f);
    const std::vector<float> before = big;
    // The 4x3 region at (5, 4) of a 5-channel image.
    ImageView roi{big.data() + (4 * w + 5) * channels, 4, 3, channels, channels, w * channels};
    std::vector<float> luma = random_rgb(4, 3, 9);
    ocio::merge_luma(t, roi, ImageView::packed(luma.data(), 4, 3, 3));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < channels; ++c) {
                const size_t i = (size_t(y) * w + x) * channels + c;
                const bool inside = x >= 5 && x < 9 && y >= 4 && y < 7 && c < 3;
                if (!inside) CHECK(big[i] == before[i]);
            }
    std::vector<float> got(4 * 3 * 3);
    for (int y = 0; y < 3; ++y)
        for (int x = 0; x < 4; ++x)
            std::copy_n(roi.at(x, y), 3, &got[(y * 4 + x) * 3]);
    got = to_yuv(t, got, 4, 3);
    std::vector<float> want = to_yuv(t, luma, 4, 3);
    for (int p = 0; p < 12; ++p)
        CHECK(got[p * 3] == doctest::Approx(want[p * 3]).epsilon(1e-4));
}

TEST_CASE("ocio: a missing or invalid config, or an unknown colour space, is a clear error")
{
    CHECK_THROWS_WITH_AS(ocio::ColorConfig("no/such/config.ocio"),
                         doctest::Contains("no/such/config.ocio: cannot open OCIO config"), Error);
    const std::string bad = "invalid_test.ocio";
    std::ofstream(bad) << "ocio_profile_version: 2\nroles: [this is not valid\n";
    CHECK_THROWS_WITH_AS(ocio::ColorConfig{bad}, doctest::Contains("invalid_test.ocio: invalid OCIO config"),
                         Error);
    std::remove(bad.c_str());
    ocio::ColorConfig config;
    CHECK_THROWS_WITH_AS(ocio::YuvTransform(config, "lin_rec709", "yuv_rec601"),
                         doctest::Contains("unknown colour space \"yuv_rec601\" (config has lin_rec709"),
                         Error);
    CHECK_THROWS_WITH_AS(pipeline::parse_mode("blend"), doctest::Contains("unknown mode \"blend\""), Error);
}

TEST_CASE("pipeline: the colour anchor runs on SRd, on MC, whose luminance the merge takes, and on the preview")
{
    const core::Model srd = core::Model::untrained(core::UNetDesc::srd(), core::Features::all(),
                                                   core::TransferKind::Linear, 1);
    const core::Model mc = core::Model::untrained(core::UNetDesc::balanced(), core::Features{},
                                                  core::TransferKind::Linear, 2);
    const core::Model fast = core::Model::untrained(core::UNetDesc::fast(), core::Features::all(),
                                                    core::TransferKind::Linear, 3);
    const int w = 24, h = 20;
    const size_t n = size_t(w) * h;
    std::vector<float> color = test::random_values(n * 3, 4, 0.f, 2.f), albedo(n * 3, 0.5f),
                       normal(n * 3, 0.f), depth(n, 1.f), out(n * 3);
    core::InputImages in;
    in.color = ImageView::packed(color.data(), w, h, 3);
    in.albedo = ImageView::packed(albedo.data(), w, h, 3);
    in.normal = ImageView::packed(normal.data(), w, h, 3);
    in.depth = ImageView::packed(depth.data(), w, h, 1);
    for (bool anchor : {true, false}) {
        CAPTURE(anchor);
        pipeline::PipelineOptions po;
        po.filter.precision = core::Precision::FP32;
        po.anchor_colour = anchor;
        pipeline::PipelineModels models;
        models[pipeline::Role::Colour] = {srd};
        models[pipeline::Role::Luminance] = {mc};
        models[pipeline::Role::Preview] = {fast};
        pipeline::Pipeline pipeline(std::move(models), po);
        const pipeline::PipelineReport merged = pipeline.run(pipeline::Mode::Merged, in, ImageView::packed(out.data(), w, h, 3));
        REQUIRE(merged[pipeline::Role::Colour].has_value());
        REQUIRE(merged[pipeline::Role::Luminance].has_value());
        // -1: the anchor did not run; an untrained network's output is far from its
        // input, so where it runs it changes pixels.
        CHECK((merged[pipeline::Role::Colour]->anchored_pixels > 0) == anchor);
        CHECK((merged[pipeline::Role::Luminance]->anchored_pixels > 0) == anchor);
        const pipeline::PipelineReport preview = pipeline.run(pipeline::Mode::Fast, in, ImageView::packed(out.data(), w, h, 3));
        REQUIRE(preview[pipeline::Role::Preview].has_value());
        // The untrained preview's output is near black, which no gain can move: that the
        // anchor ran (0 or more pixels changed, not -1) is what is checked here.
        CHECK((preview[pipeline::Role::Preview]->anchored_pixels >= 0) == anchor);
    }
}

TEST_CASE("pipeline: keep-luma keeps the input's Y - merged takes Y from MC and UV from SRd")
{
    // Linear transfer keeps untrained outputs moderate; with PU they reach ~1e5, and
    // recovering a Y of 0.2 from RGB that large loses more than the tolerance to
    // float cancellation.
    const core::Model srd = core::Model::untrained(core::UNetDesc::srd(), core::Features::all(),
                                                   core::TransferKind::Linear, 1);
    const core::Model mc = core::Model::untrained(core::UNetDesc::balanced(), core::Features{},
                                                  core::TransferKind::Linear, 2);
    pipeline::PipelineOptions po;
    po.filter.precision = core::Precision::FP32;
    // A linear space: the checks below are of which image each channel comes from,
    // and untrained outputs near Y = 0 would make a ratio space's round trip inexact.
    po.yuv_space = "yuv_bt709";
    pipeline::PipelineModels models;
    models[pipeline::Role::Colour] = {srd};
    models[pipeline::Role::Luminance] = {mc};
    pipeline::Pipeline pipeline(std::move(models), po);
    const int w = 24, h = 20;
    const size_t n = size_t(w) * h;
    std::vector<float> color = test::random_values(n * 3, 1, 0.f, 2.f), albedo(n * 3, 0.5f),
                       normal(n * 3, 0.f), depth(n, 1.f);
    core::InputImages in;
    in.color = ImageView::packed(color.data(), w, h, 3);
    in.albedo = ImageView::packed(albedo.data(), w, h, 3);
    in.normal = ImageView::packed(normal.data(), w, h, 3);
    in.depth = ImageView::packed(depth.data(), w, h, 1);
    auto run = [&](pipeline::Mode mode, pipeline::PipelineReport* r = nullptr) {
        std::vector<float> out(n * 3);
        pipeline::PipelineReport rep = pipeline.run(mode, in, ImageView::packed(out.data(), w, h, 3));
        if (r) *r = rep;
        return out;
    };
    const ocio::YuvTransform& t = pipeline.yuv();
    std::vector<float> keep = to_yuv(t, run(pipeline::Mode::KeepLuma), w, h);
    std::vector<float> input = to_yuv(t, color, w, h);
    std::vector<float> srd_yuv = to_yuv(t, run(pipeline::Mode::SRd), w, h);
    std::vector<float> mc_yuv = to_yuv(t, run(pipeline::Mode::MC), w, h);
    pipeline::PipelineReport report;
    std::vector<float> merged = to_yuv(t, run(pipeline::Mode::Merged, &report), w, h);
    CHECK(report[pipeline::Role::Colour].has_value());  // each network ran, once
    CHECK(report[pipeline::Role::Luminance].has_value());
    // fp32 matrix round trips: error relative to the pixel's largest YUV magnitude.
    int bad = 0;
    for (size_t p = 0; p < n; ++p) {
        auto close = [&](float got, float want, const std::vector<float>& other) {
            const double mag = std::max({1.0, double(std::fabs(other[p * 3])),
                                         double(std::fabs(other[p * 3 + 1])),
                                         double(std::fabs(other[p * 3 + 2]))});
            return std::fabs(got - want) <= 1e-5 * mag;
        };
        bad += !close(keep[p * 3], input[p * 3], srd_yuv);
        bad += !close(keep[p * 3 + 1], srd_yuv[p * 3 + 1], srd_yuv);
        bad += !close(merged[p * 3], mc_yuv[p * 3], srd_yuv);
        bad += !close(merged[p * 3 + 2], srd_yuv[p * 3 + 2], srd_yuv);
    }
    CHECK(bad == 0);
    std::vector<float> out(n * 3);
    CHECK_THROWS_WITH_AS(pipeline.run(pipeline::Mode::ExternalLuma, in, ImageView::packed(out.data(), w, h, 3)),
                         doctest::Contains("needs a luminance image"), Error);
}
