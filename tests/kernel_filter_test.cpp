// SPDX-License-Identifier: Apache-2.0
// The kernel-predicting reconstruction's ops: what the filter keeps (normalisation,
// grey, identity), gradients against finite differences, adjoints, and seam-free
// crops at the support radius.
#include "core/networks/kernel_filter.h"

#include "test_util.h"

#include <doctest/doctest.h>

#include <cmath>

using namespace specden;
using namespace specden::core::kernel;

namespace {

double dot(const std::vector<float>& a, const std::vector<float>& b)
{
    double s = 0;
    for (size_t i = 0; i < a.size(); ++i) s += double(a[i]) * b[i];
    return s;
}

}  // namespace

TEST_CASE("kernel filter: weights sum to one, so a constant stays constant, a grey pixel grey")
{
    const PlaneShape s{3, 9, 11};
    const int k = 5;
    const std::vector<float> logits = test::random_values(size_t(k * k) * s.plane(), 1, -4.f, 4.f);
    std::vector<float> image(s.size()), out(s.size()), weights(logits.size());
    // A constant image, R, G, B different: every output pixel is the same constant.
    for (int c = 0; c < 3; ++c)
        for (size_t p = 0; p < s.plane(); ++p) image[size_t(c) * s.plane() + p] = 0.25f + 0.5f * c;
    apply(logits.data(), k, image.data(), s, out.data(), weights.data());
    for (int c = 0; c < 3; ++c)
        for (size_t p = 0; p < s.plane(); ++p)
            CHECK(out[size_t(c) * s.plane() + p] == doctest::Approx(0.25f + 0.5f * c).epsilon(1e-6));
    for (size_t p = 0; p < s.plane(); ++p) {
        double sum = 0;
        for (int t = 0; t < k * k; ++t) {
            CHECK(weights[size_t(t) * s.plane() + p] > 0.f);
            sum += weights[size_t(t) * s.plane() + p];
        }
        CHECK(sum == doctest::Approx(1.0).epsilon(1e-6));
    }
    // A grey image (R = G = B per pixel, varying over the image) comes out exactly grey.
    const std::vector<float> grey_plane = test::random_values(s.plane(), 2, 0.f, 3.f);
    for (int c = 0; c < 3; ++c) std::copy(grey_plane.begin(), grey_plane.end(), image.begin() + c * s.plane());
    apply(logits.data(), k, image.data(), s, out.data());
    for (size_t p = 0; p < s.plane(); ++p) {
        CHECK(out[p] == out[s.plane() + p]);
        CHECK(out[p] == out[2 * s.plane() + p]);
    }
    // A dominant centre tap is the identity; equal logits are a box mean (edges clamped).
    std::vector<float> centre(logits.size(), 0.f);
    const int middle = (k * k) / 2;
    for (size_t p = 0; p < s.plane(); ++p) centre[size_t(middle) * s.plane() + p] = 60.f;
    const std::vector<float> noisy = test::random_values(s.size(), 3, 0.f, 1.f);
    apply(centre.data(), k, noisy.data(), s, out.data());
    for (size_t i = 0; i < s.size(); ++i) CHECK(out[i] == doctest::Approx(noisy[i]).epsilon(1e-5));
    const std::vector<float> flat(logits.size(), 0.3f);
    apply(flat.data(), k, noisy.data(), s, out.data());
    double box = 0;
    for (int y = 2; y <= 6; ++y)
        for (int x = 3; x <= 7; ++x) box += noisy[size_t(s.plane()) + size_t(y) * s.width + x];
    CHECK(out[s.plane() + 4 * s.width + 5] == doctest::Approx(box / 25).epsilon(1e-5));
    CHECK(support_radius_px(5, 1) == 2);
    CHECK(support_radius_px(5, 3) == 19);  // 4 px blocks: 2 either side, 2 of bilinear reach, its own
}

TEST_CASE("kernel filter: gradients of logits and image match finite differences")
{
    for (int k : {3, 5}) {
        CAPTURE(k);
        const PlaneShape s{3, 7, 6};
        std::vector<float> logits = test::random_values(size_t(k * k) * s.plane(), 10 + k, -2.f, 2.f);
        std::vector<float> image = test::random_values(s.size(), 20 + k, 0.f, 2.f);
        const std::vector<float> g = test::random_values(s.size(), 30 + k);
        std::vector<float> out(s.size()), weights(logits.size());
        auto loss = [&] {
            apply(logits.data(), k, image.data(), s, out.data());
            return dot(out, g);
        };
        apply(logits.data(), k, image.data(), s, out.data(), weights.data());
        std::vector<float> d_logits(logits.size()), d_image(image.size(), 0.f);
        apply_backward(weights.data(), k, image.data(), s, g.data(), d_logits.data(), d_image.data());
        test::check_gradient(logits, d_logits, loss, 3);
        test::check_gradient(image, d_image, loss);
        // Without an image gradient, the logits' is the same.
        std::vector<float> d_logits_only(logits.size());
        apply_backward(weights.data(), k, image.data(), s, g.data(), d_logits_only.data(), nullptr);
        CHECK(d_logits_only == d_logits);
    }
}

TEST_CASE("kernel filter: box downsampling and bilinear upsampling have exact adjoints, odd sizes too")
{
    for (const std::pair<int, int> size : {std::pair{8, 6}, std::pair{7, 5}}) {
        const int h = size.first, w = size.second;  // no structured binding: clang cannot capture one
        CAPTURE(h);
        const PlaneShape s{2, h, w};
        const PlaneShape half{2, half_size(h), half_size(w)};
        const std::vector<float> x = test::random_values(s.size(), 40), y = test::random_values(half.size(), 41);
        std::vector<float> dx(half.size()), ty(s.size(), 0.f);
        downsample(x.data(), s, dx.data());
        downsample_backward(y.data(), s, ty.data());
        CHECK(dot(dx, y) == doctest::Approx(dot(x, ty)).epsilon(1e-6));
        std::vector<float> ux(s.size()), tx(half.size(), 0.f);
        upsample(y.data(), s, ux.data());
        upsample_backward(x.data(), s, tx.data());
        CHECK(dot(ux, x) == doctest::Approx(dot(y, tx)).epsilon(1e-6));
    }
    // A constant stays constant through both.
    const PlaneShape s{1, 5, 5};
    std::vector<float> c(s.size(), 2.f), d(9), u(s.size());
    downsample(c.data(), s, d.data());
    upsample(d.data(), s, u.data());
    for (float v : u) CHECK(v == 2.f);
    // Bilinear: a ramp of coarse pixels comes back a finer ramp inside, no 2x2 steps.
    const PlaneShape row{1, 1, 8};
    const std::vector<float> ramp{0.f, 4.f, 8.f, 12.f};
    std::vector<float> fine(8);
    upsample(ramp.data(), row, fine.data());
    const std::vector<float> expected{0.f, 1.f, 3.f, 5.f, 7.f, 9.f, 11.f, 12.f};  // edges clamped
    CHECK(fine == expected);
}

TEST_CASE("kernel filter: the scale compositor blends coarse low frequencies in, with exact gradients")
{
    const PlaneShape s{3, 8, 7};
    const PlaneShape half{3, half_size(8), half_size(7)};
    std::vector<float> fine = test::random_values(s.size(), 50, 0.f, 1.f);
    std::vector<float> coarse = test::random_values(half.size(), 51, 0.f, 1.f);
    std::vector<float> alpha = test::random_values(s.plane(), 52, 0.f, 1.f);
    std::vector<float> out(s.size());
    // alpha = 0 keeps the fine scale; alpha = 1 with the fine scale's own low
    // frequencies as the coarse one changes nothing either.
    std::vector<float> zero(s.plane(), 0.f), one(s.plane(), 1.f), low(half.size());
    combine_scales(fine.data(), coarse.data(), zero.data(), s, out.data());
    CHECK(out == fine);
    downsample(fine.data(), s, low.data());
    combine_scales(fine.data(), low.data(), one.data(), s, out.data());
    for (size_t i = 0; i < s.size(); ++i) CHECK(out[i] == doctest::Approx(fine[i]).epsilon(1e-6));

    const std::vector<float> g = test::random_values(s.size(), 53);
    auto loss = [&] {
        combine_scales(fine.data(), coarse.data(), alpha.data(), s, out.data());
        return dot(out, g);
    };
    std::vector<float> d_fine(s.size(), 0.f), d_coarse(half.size(), 0.f), d_alpha(s.plane(), 0.f);
    combine_scales_backward(fine.data(), coarse.data(), alpha.data(), s, g.data(), d_fine.data(),
                            d_coarse.data(), d_alpha.data());
    test::check_gradient(fine, d_fine, loss);
    test::check_gradient(coarse, d_coarse, loss);
    test::check_gradient(alpha, d_alpha, loss);
}

TEST_CASE("kernel filter: a two-scale reconstruction of an aligned crop with the support radius as margin is seam-free")
{
    const int k = 5, scales = 3;
    const PlaneShape s{3, 72, 76};
    const std::vector<float> image = test::random_values(s.size(), 60, 0.f, 1.f);
    // Logits and blend weights per scale, at each scale's resolution.
    std::vector<PlaneShape> shapes{s};
    for (int i = 1; i < scales; ++i)
        shapes.push_back({3, half_size(shapes.back().height), half_size(shapes.back().width)});
    auto reconstruct = [&](const std::vector<float>& img, const PlaneShape& full, int x0, int y0) {
        // The crop's per-pixel predictions are those of the full image at the same place.
        std::vector<PlaneShape> sh{full};
        for (int i = 1; i < scales; ++i) sh.push_back({3, half_size(sh.back().height), half_size(sh.back().width)});
        std::vector<std::vector<float>> inputs{img};
        for (int i = 1; i < scales; ++i) {
            inputs.emplace_back(sh[size_t(i)].size());
            downsample(inputs[size_t(i) - 1].data(), sh[size_t(i) - 1], inputs.back().data());
        }
        std::vector<float> result;
        for (int i = scales - 1; i >= 0; --i) {
            const PlaneShape& si = sh[size_t(i)];
            const int f = 1 << i;
            std::vector<float> logits(size_t(k * k) * si.plane()), alpha(si.plane()), out(si.size());
            for (int y = 0; y < si.height; ++y)
                for (int x = 0; x < si.width; ++x) {
                    // A smooth function of the absolute position: the same in any crop.
                    const float gx = float(x0 / f + x), gy = float(y0 / f + y);
                    for (int t = 0; t < k * k; ++t)
                        logits[size_t(t) * si.plane() + size_t(y) * si.width + x] =
                            std::sin(0.37f * gx + 0.11f * t) + std::cos(0.23f * gy - 0.07f * t);
                    alpha[size_t(y) * si.width + x] = 0.5f + 0.4f * std::sin(0.19f * gx + 0.31f * gy);
                }
            apply(logits.data(), k, inputs[size_t(i)].data(), si, out.data());
            if (!result.empty()) {
                std::vector<float> combined(si.size());
                combine_scales(out.data(), result.data(), alpha.data(), si, combined.data());
                out.swap(combined);
            }
            result.swap(out);
        }
        return result;
    };
    const std::vector<float> whole = reconstruct(image, s, 0, 0);
    // A crop starting at a multiple of 2^(scales - 1), reaching support_radius_px
    // beyond the pixels compared.
    const int margin = support_radius_px(k, scales);
    const int x0 = 8, y0 = 4, cw = 60, ch = 64;
    const PlaneShape cs{3, ch, cw};
    std::vector<float> crop(cs.size());
    for (int c = 0; c < 3; ++c)
        for (int y = 0; y < ch; ++y)
            for (int x = 0; x < cw; ++x)
                crop[(size_t(c) * ch + y) * cw + x] = image[(size_t(c) * s.height + y0 + y) * s.width + x0 + x];
    const std::vector<float> part = reconstruct(crop, cs, x0, y0);
    int compared = 0, different = 0;
    for (int c = 0; c < 3; ++c)
        for (int y = margin; y < ch - margin; ++y)
            for (int x = margin; x < cw - margin; ++x) {
                ++compared;
                different += part[(size_t(c) * ch + y) * cw + x] !=
                             whole[(size_t(c) * s.height + y0 + y) * s.width + x0 + x];
            }
    CHECK(compared > 0);
    CHECK(different == 0);
    // The coarsest kernel really reaches that far: a column nearer the crop's edge
    // than its r blocks of 2^(scales - 1) px differs (support_radius_px also covers
    // a pixel's offset within its block, which an aligned crop does not need).
    const int reach = (1 << (scales - 1)) * radius(k) - 1;
    int border_different = 0;
    for (int c = 0; c < 3; ++c)
        for (int y = margin; y < ch - margin; ++y)
            border_different += part[(size_t(c) * ch + y) * cw + reach] !=
                                whole[(size_t(c) * s.height + y0 + y) * s.width + x0 + reach];
    CHECK(border_different > 0);
}
