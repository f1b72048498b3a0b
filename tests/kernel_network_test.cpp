// SPDX-License-Identifier: Apache-2.0
// Kernel-predicting networks: the multi-scale reconstruction's gradient, the
// description, the engine against the trainer, seams, and grey in one pass.
#include "core/util/error.h"
#include "core/networks/kernel_reconstruction.h"
#include "core/train/train_network.h"
#include "core/networks/unet_filter.h"
#include "test_util.h"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>

using namespace specden;

namespace {

/// One reconstruction of `kernel_size` at `scales`, and with chroma_scales > 0 a
/// second, wide one merged in Yxy.
core::UNetDesc tiny_kernel_unet(int kernel_size, int scales, int chroma_size = 0, int chroma_scales = 0)
{
    core::UNetDesc d;
    d.name = "tiny-kernel";
    d.enc_channels = {8, 12, 16};
    d.dec_channels = {12, 8, 8};
    d.activation = core::Activation::LeakyReLU;
    d.slope = 0.1f;
    d.kernel_size = kernel_size;
    d.kernel_scales = scales;
    d.kernel_chroma_size = chroma_size;
    d.kernel_chroma_scales = chroma_scales;
    d.out_channels = d.kernel_head_channels();
    return d;
}

/// The two heads the engine tests run: one multi-scale reconstruction, and a sharp
/// luminance one with a wide chromaticity one (the tiny U-Net's 3 levels allow 3 scales).
struct HeadShape {
    const char* name;
    int kernel_size, scales, chroma_size, chroma_scales;
};
const HeadShape head_shapes[] = {{"one reconstruction", 5, 3, 0, 0}, {"two reconstructions (Yxy)", 5, 1, 3, 3}};

/// An untrained kernel-predicting model whose head is not zero (the untrained head
/// is, which would make every kernel a box and hide what the head does).
core::Model random_kernel_model(const HeadShape& h, const core::Features& f, uint32_t seed)
{
    const core::UNetDesc net = tiny_kernel_unet(h.kernel_size, h.scales, h.chroma_size, h.chroma_scales);
    core::Weights w = core::Model::untrained(net, f, core::TransferKind::PU, seed).weights();
    core::WeightTensor& head = w.tensors.at("dec_conv0.weight");
    head.values = test::random_values(head.values.size(), seed + 1, -0.3f, 0.3f);
    core::WeightTensor& bias = w.tensors.at("dec_conv0.bias");
    bias.values = test::random_values(bias.values.size(), seed + 2, -1.f, 1.f);
    return core::Model::from_weights(std::move(w));
}

std::vector<float> run(const core::Model& model, test::RandomImages& im, core::FilterOptions o, core::FilterReport* report = nullptr)
{
    core::UNetFilter filter(model, o);
    std::vector<float> out(size_t(im.width) * im.height * 3, -7.f);
    const core::FilterReport r = filter.execute(im.views(), core::ImageView::packed(out.data(), im.width, im.height, 3));
    if (report) *report = r;
    return out;
}

core::FilterOptions fp32()
{
    core::FilterOptions o;
    o.precision = core::Precision::FP32;
    o.exposure = 1.f;
    o.debug_guards = true;
    return o;
}

/// The head gradient of an 11 x 9 reconstruction `d` against central differences of
/// a random linear loss, on every `stride`-th head value.
void check_head_gradient(const core::kernel::ReconstructionDesc& d, uint32_t seed, int stride)
{
    const size_t plane = size_t(d.height) * d.width;
    std::vector<float> head = test::random_values(size_t(d.head_channels()) * plane, seed, -1.5f, 1.5f);
    const std::vector<float> color = test::random_values(3 * plane, seed + 1, 0.f, 0.6f);
    const std::vector<float> g = test::random_values(3 * plane, seed + 2);
    std::vector<float> out(3 * plane);
    auto loss = [&] {
        core::kernel::reconstruct(d, head.data(), color.data(), out.data());
        double s = 0;
        for (size_t i = 0; i < out.size(); ++i) s += double(out[i]) * g[i];
        return s;
    };
    core::kernel::ReconstructionState state;
    core::kernel::reconstruct(d, head.data(), color.data(), out.data(), &state);
    std::vector<float> d_head(head.size());
    core::kernel::reconstruct_backward(d, state, g.data(), d_head.data());
    test::check_gradient(head, d_head, loss, stride);
}

}  // namespace

TEST_CASE("kernel network: the multi-scale reconstruction's head gradient matches finite differences")
{
    // Radiance given as it is, and PU-encoded as the network sees it (the kernels
    // then average decoded radiance and the result is encoded again). Every 7th value:
    // logits of every scale and the blend weights (the last planes).
    for (core::TransferKind transfer : {core::TransferKind::Linear, core::TransferKind::PU}) {
        CAPTURE(core::name_of(transfer));
        check_head_gradient({3, 3, 11, 9, 3, transfer}, 70, 7);
    }
}

TEST_CASE("kernel network: the two reconstructions' head gradient matches finite differences")
{
    // A sharp 3x3 at two scales for luminance, a wide 3x3 at three for chromaticity;
    // every 5th value: both reconstructions' logits and blend weights.
    for (core::TransferKind transfer : {core::TransferKind::Linear, core::TransferKind::PU}) {
        CAPTURE(core::name_of(transfer));
        const core::kernel::ReconstructionDesc d{3, 2, 11, 9, 3, transfer, 3, 3};
        REQUIRE(d.head_channels() == (2 * 9 + 1) + (3 * 9 + 2));
        check_head_gradient(d, 73, 5);
    }
}

TEST_CASE("kernel network: two reconstructions take luminance from the sharp one, chromaticity from the wide one")
{
    const int h = 16, w = 12;
    const size_t plane = size_t(h) * w;
    const core::kernel::ReconstructionDesc both{5, 1, h, w, 3, core::TransferKind::Linear, 3, 3};
    const core::kernel::ReconstructionDesc sharp_only{5, 1, h, w, 3, core::TransferKind::Linear};
    const core::kernel::ReconstructionDesc wide_only{3, 3, h, w, 3, core::TransferKind::Linear};
    const std::vector<float> head = test::random_values(size_t(both.head_channels()) * plane, 76, -2.f, 2.f);
    const std::vector<float> color = test::random_values(3 * plane, 77, 0.f, 2.f);
    std::vector<float> out(3 * plane), sharp(3 * plane), wide(3 * plane);
    core::kernel::reconstruct(both, head.data(), color.data(), out.data());
    core::kernel::reconstruct(sharp_only, head.data(), color.data(), sharp.data());
    core::kernel::reconstruct(wide_only, head.data() + size_t(sharp_only.head_channels()) * plane, color.data(),
                              wide.data());
    const auto luma = [&](const std::vector<float>& im, size_t p) {
        return 0.2126 * im[p] + 0.7152 * im[plane + p] + 0.0722 * im[2 * plane + p];
    };
    int wide_differs = 0;
    for (size_t p = 0; p < plane; ++p) {
        CHECK(luma(out, p) == doctest::Approx(luma(sharp, p)).epsilon(1e-4));
        for (int c : {0, 2})
            CHECK(out[c * plane + p] / out[plane + p] ==
                  doctest::Approx(wide[c * plane + p] / wide[plane + p]).epsilon(1e-4));
        wide_differs += std::fabs(luma(wide, p) - luma(sharp, p)) > 0.05 * luma(sharp, p);
    }
    // The two really are different reconstructions, so the checks above mean something.
    CHECK(wide_differs > int(plane) / 4);
    // A near-black wide pixel cannot multiply up: the gain is bounded.
    std::vector<float> dark = color;
    for (size_t p = 0; p < plane; ++p) dark[p] = dark[plane + p] = dark[2 * plane + p] = p == 0 ? 50.f : 0.f;
    core::kernel::reconstruct(both, head.data(), dark.data(), out.data());
    core::kernel::reconstruct(wide_only, head.data() + size_t(sharp_only.head_channels()) * plane, dark.data(),
                              wide.data());
    for (size_t i = 0; i < out.size(); ++i) CHECK(out[i] <= core::kernel::max_luma_gain * wide[i] + 1e-6f);
}

TEST_CASE("kernel network: kernels average radiance, not the encoded values")
{
    // One scale of box kernels (a zero head) over PU-encoded colour in which one pixel
    // of 9 is bright: the result is the encoding of the radiance's mean, far above the
    // mean of the encoded values, which would darken every sparse highlight.
    const core::kernel::ReconstructionDesc d{3, 1, 3, 3, 1, core::TransferKind::PU};
    const core::TransferFunction pu(core::TransferKind::PU);
    std::vector<float> color(9, pu.forward(0.01f));
    color[4] = pu.forward(9.1f);
    const std::vector<float> head(size_t(d.head_channels()) * 9, 0.f);
    std::vector<float> out(9);
    core::kernel::reconstruct(d, head.data(), color.data(), out.data());
    CHECK(pu.inverse(out[4]) == doctest::Approx((8 * 0.01f + 9.1f) / 9).epsilon(1e-4));
    double encoded_mean = 0;
    for (float v : color) encoded_mean += v / 9.0;
    CHECK(pu.inverse(float(encoded_mean)) < 0.5f * pu.inverse(out[4]));
}

TEST_CASE("kernel network: the description round-trips and a wrong head is refused")
{
    const core::UNetDesc d = core::UNetDesc::balanced_kernel();
    CHECK(d.kernel_predicting());
    CHECK(d.out_channels == 3 * 25 + 2);
    const core::UNetDesc back = core::UNetDesc::from_json(d.to_json(), "test");
    CHECK(back.kernel_size == 5);
    CHECK(back.kernel_scales == 3);
    CHECK(back.to_json() == d.to_json());
    // Direct-prediction descriptions are written exactly as before: no kernel keys.
    CHECK(core::UNetDesc::balanced().to_json().find("kernel") == std::string::npos);
    core::UNetDesc wrong = d;
    wrong.out_channels = 3;
    CHECK_THROWS_WITH_AS(wrong.validate(), doctest::Contains("needs 77 output channels, not 3"), Error);
    wrong = d;
    wrong.kernel_size = 4;
    CHECK_THROWS_WITH_AS(wrong.validate(), doctest::Contains("kernel size 4"), Error);
    // Two reconstructions: sharp 5x5 at 2 scales and wide 3x3 at 5, and their keys.
    const core::UNetDesc yxy = core::UNetDesc::by_name("balanced-kernel-yxy");
    CHECK(yxy.out_channels == (2 * 25 + 1) + (5 * 9 + 4));
    CHECK(yxy.reconstruction(1, 1, core::TransferKind::PU).support_px() == core::kernel::support_radius_px(3, 5));
    const core::UNetDesc yxy_back = core::UNetDesc::from_json(yxy.to_json(), "test");
    CHECK(yxy_back.kernel_chroma_size == 3);
    CHECK(yxy_back.kernel_chroma_scales == 5);
    CHECK(yxy_back.to_json() == yxy.to_json());
    CHECK(d.to_json().find("chroma") == std::string::npos);
    wrong = yxy;
    wrong.kernel_chroma_scales = 6;  // 1/32 is coarser than the U-Net's 16 px alignment
    CHECK_THROWS_WITH_AS(wrong.validate(), doctest::Contains("6 chroma kernel scales"), Error);
    CHECK_THROWS_WITH_AS(core::UNetDesc::by_name("kernel"), doctest::Contains("balanced-kernel-yxy"), Error);
    // A head trained for the first reconstruction (no version key) is refused by name.
    std::string old = d.to_json();
    const std::string key = ",\"kernel_reconstruction\":2";
    REQUIRE(old.find(key) != std::string::npos);
    old.erase(old.find(key), key.size());
    CHECK_THROWS_WITH_AS(core::UNetDesc::from_json(old, "old.json"),
                         doctest::Contains("old.json: a kernel-predicting network trained for reconstruction 1"),
                         Error);
}

TEST_CASE("kernel network: the engine computes what the trainer's forward and reconstruction do")
{
    for (const HeadShape& shape : head_shapes) {
        CAPTURE(shape.name);
        const core::Features f = core::Features::all();
        const core::Model model = random_kernel_model(shape, f, 80);
        test::RandomImages im(32, 32, 10.f);
        core::InputScale scale;
        scale.exposure = 1.f;
        scale.depth_scale = 1.f / *std::max_element(im.depth.begin(), im.depth.end());  // as the filter does
        core::Engine engine;
        core::train::TrainNetwork net(engine, model, 1, 32, 32);
        net.set_input(0, im.views(), scale);
        net.forward();
        const core::UNetDesc& d = model.net();
        const core::kernel::ReconstructionDesc rd = d.reconstruction(32, 32, model.transfer());
        std::vector<float> planar(3 * 32 * 32);
        core::kernel::reconstruct(rd, net.output().data(), net.input_values(3).data(), planar.data());
        // Network space (PU) to linear, as the output stage does.
        const core::TransferFunction tf(model.transfer());
        tf.inverse_n(planar.data(), int(planar.size()));

        core::FilterOptions o = fp32();
        o.exposure = 1.f;
        const std::vector<float> out = run(model, im, o);
        double diff = 0, magnitude = 0;
        for (int p = 0; p < 32 * 32; ++p)
            for (int c = 0; c < 3; ++c) {
                diff = std::max(diff, double(std::fabs(out[size_t(p) * 3 + c] - planar[size_t(c) * 1024 + p])));
                magnitude = std::max(magnitude, double(std::fabs(out[size_t(p) * 3 + c])));
            }
        CHECK(magnitude > 0.1);
        CHECK(diff < 1e-4 * magnitude);
    }
}

TEST_CASE("kernel network: tiled output equals untiled output, the coarsest kernels' reach included")
{
    for (const HeadShape& shape : head_shapes) {
        CAPTURE(shape.name);
        const core::Model model = random_kernel_model(shape, core::Features::all(), 90);
        test::RandomImages im(150, 113, 10.f);
        core::FilterReport whole_report, tiled_report;
        const std::vector<float> whole = run(model, im, fp32(), &whole_report);
        core::FilterOptions tiled = fp32();
        tiled.tile_px = 64;
        const std::vector<float> parts = run(model, im, tiled, &tiled_report);
        REQUIRE(whole_report.tile_count == 1);
        REQUIRE(tiled_report.tile_count > 4);
        // The overlap covers the U-Net's receptive radius plus the coarsest kernels'.
        CHECK(tiled_report.overlap_px >= model.net().reconstruction(1, 1, model.transfer()).support_px());
        CHECK(reference::max_abs_diff(parts, whole) <= 1e-5);
    }
}

TEST_CASE("kernel network: a grey input comes out exactly grey in one pass")
{
    for (const HeadShape& shape : head_shapes) {
        CAPTURE(shape.name);
        const core::Model model = random_kernel_model(shape, core::Features::all(), 100);
        test::RandomImages im(40, 36, 10.f);
        for (size_t p = 0; p < im.color.size(); p += 3) im.color[p + 1] = im.color[p + 2] = im.color[p];
        for (size_t p = 0; p < im.albedo.size(); p += 3) im.albedo[p + 1] = im.albedo[p + 2] = im.albedo[p];
        for (core::Precision precision : {core::Precision::FP32, core::Precision::Auto}) {
            core::FilterOptions o = fp32();
            o.precision = precision;
            o.rotate_channels = true;  // asked for, and not needed: one pass
            core::FilterReport report;
            const std::vector<float> out = run(model, im, o, &report);
            CHECK(report.passes == 1);
            int coloured = 0;
            for (size_t p = 0; p < out.size(); p += 3) coloured += out[p] != out[p + 1] || out[p] != out[p + 2];
            CHECK(coloured == 0);
        }
        // A colour input does get colour: the filter is not a grey-maker.
        test::RandomImages colour(40, 36, 10.f);
        const std::vector<float> out = run(model, colour, fp32());
        int coloured = 0;
        for (size_t p = 0; p < out.size(); p += 3) coloured += std::fabs(out[p] - out[p + 1]) > 1e-3f;
        CHECK(coloured > 100);
    }
}
