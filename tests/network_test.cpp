// SPDX-License-Identifier: Apache-2.0
// Whole networks through UNetFilter against the naive reference forward pass.
#include "core/util/error.h"
#include "core/networks/unet_filter.h"
#include "test_util.h"

#include <doctest/doctest.h>

#include <cmath>

using namespace specden;
using core::DataType;

namespace {

core::UNetDesc small_unet(int levels)
{
    core::UNetDesc d;
    d.name = "small" + std::to_string(levels);
    for (int i = 0; i < levels; ++i) {
        d.enc_channels.push_back(8 + 4 * i);
        d.dec_channels.push_back(8 + 4 * (levels - 1 - i));
    }
    d.activation = core::Activation::LeakyReLU;
    d.slope = 0.1f;
    return d;
}

/// Random inputs for every feature, with the engine views into them.
struct Scene {
    int width, height;
    std::vector<float> color, albedo, normal, depth;
    core::InputImages images() 
    {
        core::InputImages in;
        in.color = core::ImageView::packed(color.data(), width, height, 3);
        in.albedo = core::ImageView::packed(albedo.data(), width, height, 3);
        in.normal = core::ImageView::packed(normal.data(), width, height, 3);
        in.depth = core::ImageView::packed(depth.data(), width, height, 1);
        return in;
    }
};

Scene random_scene(int width, int height, uint32_t seed)
{
    size_t n = size_t(width) * height;
    return {width, height, test::random_values(n * 3, seed, -0.5f, 2.f),
            test::random_values(n * 3, seed + 1, -0.2f, 1.2f),
            test::random_values(n * 3, seed + 2, -1.f, 1.f),
            test::random_values(n, seed + 3, 0.f, 10.f)};
}

/// The network-space input the engine should build, padded with zeros.
reference::Chw reference_input(const Scene& s, int align)
{
    const int ph = core::round_up(s.height, align), pw = core::round_up(s.width, align);
    reference::Chw in(10, ph, pw);
    float dmax = 0;
    for (float d : s.depth) dmax = std::max(dmax, d);
    auto clamp01 = [](float v) { return std::min(std::max(v, 0.f), 1.f); };
    for (int y = 0; y < s.height; ++y)
        for (int x = 0; x < s.width; ++x) {
            size_t p = size_t(y) * s.width + x;
            for (int c = 0; c < 3; ++c) {
                in.at(c, y, x) = s.color[p * 3 + c];  // linear transfer, exposure 1
                in.at(3 + c, y, x) = clamp01(s.albedo[p * 3 + c]);
                in.at(6 + c, y, x) = clamp01(s.normal[p * 3 + c] * 0.5f + 0.5f);
            }
            in.at(9, y, x) = s.depth[p] / dmax;
        }
    return in;
}

std::vector<float> run_filter(const core::Model& model, Scene& s, core::FilterOptions opt,
                              core::FilterReport* report = nullptr)
{
    core::UNetFilter filter(model, opt);
    std::vector<float> out(size_t(s.width) * s.height * 3, -7.f);
    core::FilterReport r =
        filter.execute(s.images(), core::ImageView::packed(out.data(), s.width, s.height, 3));
    if (report) *report = r;
    return out;
}

std::vector<float> crop_rgb(const reference::Chw& t, int width, int height)
{
    std::vector<float> out(size_t(width) * height * 3);
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x)
            for (int c = 0; c < 3; ++c)
                out[(size_t(y) * width + x) * 3 + c] = t.at(c, y, x);
    return out;
}

core::FilterOptions fp32_options()
{
    core::FilterOptions o;
    o.precision = core::Precision::FP32;
    o.exposure = 1.f;
    o.debug_guards = true;  // NaN-filled arena and guard bytes: unwritten reads show
    return o;
}

}  // namespace

TEST_CASE("network: small U-Net matches the naive forward pass on an odd size")
{
    for (int levels : {3, 5}) {
        CAPTURE(levels);
        const core::UNetDesc desc = small_unet(levels);
        const core::Model model = core::Model::untrained(desc, core::Features::all(),
                                                         core::TransferKind::Linear, 7);
        Scene s = random_scene(37, 29, 11);
        std::vector<float> got = run_filter(model, s, fp32_options());
        reference::Chw want =
            reference::unet_forward(desc, model.weights(), reference_input(s, desc.alignment_px()));
        std::vector<float> want_rgb = crop_rgb(want, s.width, s.height);
        // Summation order is the only difference in fp32.
        CHECK(reference::normalised_mse(got, want_rgb) < 1e-10);
        CHECK(reference::max_abs_diff(got, want_rgb) < 1e-4);
    }
}

TEST_CASE("network: the srd architecture matches the naive forward pass")
{
    const core::Model model = core::Model::untrained(core::UNetDesc::srd(), core::Features::all(),
                                                     core::TransferKind::Linear, 3);
    Scene s = random_scene(40, 21, 5);
    std::vector<float> got = run_filter(model, s, fp32_options());
    reference::Chw want = reference::unet_forward(model.net(), model.weights(),
                                                  reference_input(s, model.net().alignment_px()));
    CHECK(reference::normalised_mse(got, crop_rgb(want, s.width, s.height)) < 1e-10);
}

TEST_CASE("network: receptive radius follows conv, pool, upsample and concat exactly")
{
    // By hand, per level k of a U-Net with L levels, the encoder reaches 2^k (conv) and
    // pools add 2^(k-1) on the right; the decoder adds 2 * 2^k (two convs) and the
    // upsample 2^k on the left. For L = 5 both sides come to 94 px, for L = 3 to 22 px.
    for (const auto& level_radius : {std::pair{3, 22}, std::pair{5, 94}}) {
        // Named copies: a structured binding cannot be captured in C++17 (clang).
        const int levels = level_radius.first, radius = level_radius.second;
        CAPTURE(levels);
        const core::UNetDesc desc = small_unet(levels);
        const core::Model model = core::Model::untrained(desc, core::Features::all(),
                                                         core::TransferKind::PU, 1);
        core::Engine engine;
        core::Network net(engine, DataType::F32, model.weights());
        core::TensorId in = net.add_input(16, 16, model.features(), model.transfer());
        CHECK(net.receptive_radius_px(core::build_unet(net, desc, in)) == radius);
    }
}

TEST_CASE("tiling: tiled output equals untiled output, seams included")
{
    const core::UNetDesc desc = small_unet(3);
    const core::Model model = core::Model::untrained(desc, core::Features::all(),
                                                     core::TransferKind::PU, 9);
    Scene s = random_scene(150, 113, 21);
    core::FilterOptions whole = fp32_options();
    whole.exposure = 0.f;  // automatic: must be computed once per image, not per tile
    core::FilterReport untiled_report, tiled_report;
    std::vector<float> untiled = run_filter(model, s, whole, &untiled_report);
    core::FilterOptions tiled_opt = whole;
    tiled_opt.tile_px = 64;
    std::vector<std::pair<int, int>> progress;
    tiled_opt.progress = [&](int done, int total) {
        progress.emplace_back(done, total);
        return true;
    };
    std::vector<float> tiled = run_filter(model, s, tiled_opt, &tiled_report);
    REQUIRE(untiled_report.tile_count == 1);
    REQUIRE(tiled_report.tile_count > 4);
    // Progress is reported once per tile, in order.
    REQUIRE(progress.size() == size_t(tiled_report.tile_count));
    CHECK(progress.front() == std::pair<int, int>{1, tiled_report.tile_count});
    CHECK(progress.back() == std::pair<int, int>{tiled_report.tile_count, tiled_report.tile_count});
    CAPTURE(tiled_report.summary());
    CHECK(reference::max_abs_diff(tiled, untiled) <= 1e-5);

    // Examine the pixels on both sides of every tile border explicitly.
    core::UNetFilter filter(model, tiled_opt);
    const core::TilePlan plan = filter.plan(s.width, s.height);
    double seam = 0;
    for (const core::Tile& t : plan.tiles)
        for (int y = t.core.y0; y < t.core.y1; ++y)
            for (int x : {t.core.x0, t.core.x1 - 1})
                for (int c = 0; c < 3; ++c) {
                    size_t i = (size_t(y) * s.width + x) * 3 + c;
                    seam = std::max(seam, double(std::fabs(tiled[i] - untiled[i])));
                }
    CHECK(seam <= 1e-5);
}

TEST_CASE("tiling: a memory cap shrinks tiles of the srd network without changing the result")
{
    const core::Model model = core::Model::untrained(core::UNetDesc::srd(), core::Features::all(),
                                                     core::TransferKind::PU, 4);
    // Wide enough that a tile narrower than the image still fits srd's 128 px overlap.
    Scene s = random_scene(600, 150, 31);
    core::FilterOptions opt = fp32_options();
    opt.debug_guards = false;
    core::FilterReport big, small;
    std::vector<float> untiled = run_filter(model, s, opt, &big);
    opt.max_memory_bytes = big.arena_bytes * 6 / 10;
    std::vector<float> tiled = run_filter(model, s, opt, &small);
    CAPTURE(small.summary());
    CHECK(small.tile_count > 1);
    CHECK(small.arena_bytes <= opt.max_memory_bytes);
    CHECK(reference::max_abs_diff(tiled, untiled) <= 1e-5);
}

TEST_CASE("tiling: a memory cap below the smallest tile is a clear error")
{
    const core::Model model = core::Model::untrained(core::UNetDesc::srd(), core::Features::all(),
                                                     core::TransferKind::PU, 4);
    core::FilterOptions opt;
    opt.max_memory_bytes = 1 << 20;
    core::UNetFilter filter(model, opt);
    CHECK_THROWS_WITH_AS(filter.plan(2000, 2000), doctest::Contains("memory limit of 1 MiB is too small"),
                         Error);
}

TEST_CASE("precision: bf16 agrees with fp32 within its rounding")
{
    core::Engine engine;
    if (!engine.has_native_bf16()) {
        MESSAGE("CPU has no native bf16 (ISA " << engine.isa_name() << "): bf16 path not tested");
        return;
    }
    // Linear transfer: the error measured is the engine's, not the PU inverse's, whose
    // exponential shoulder multiplies relative errors by up to ~16.
    const core::Model model = core::Model::untrained(core::UNetDesc::srd(), core::Features::all(),
                                                     core::TransferKind::Linear, 12);
    Scene s = random_scene(64, 48, 41);
    core::FilterOptions opt = fp32_options();
    std::vector<float> f32 = run_filter(model, s, opt);
    opt.precision = core::Precision::BF16;
    core::FilterReport r;
    std::vector<float> b16 = run_filter(model, s, opt, &r);
    CHECK(r.dtype == DataType::BF16);
    // bf16 keeps 8 mantissa bits: each of the 16 layers rounds its input, weights and
    // output to a relative 2^-9 (~0.3% rms together), and the errors add up over the
    // layers roughly as a random walk: sqrt(16) * 0.3% = 1.2% rms, nMSE ~1.4e-4
    // (measured: 7e-5). 1e-3 leaves margin while a wrong layer gives nMSE ~1.
    const double nmse = reference::normalised_mse(b16, f32);
    MESSAGE("bf16 vs fp32 normalised MSE: " << nmse);
    CHECK(nmse < 1e-3);
}

TEST_CASE("precision: auto takes what a measured convolution says is faster, once per process")
{
    core::Engine engine;
    const core::PrecisionProbe& probe = engine.precision_probe();
    if (!engine.has_native_bf16()) {
        CHECK_FALSE(probe.measured);
        CHECK(engine.resolve(core::Precision::Auto) == DataType::F32);
        CHECK(probe.summary().find("no native bf16") != std::string::npos);
        return;
    }
    REQUIRE(probe.measured);
    CHECK(probe.fp32_ms > 0);
    CHECK(probe.bf16_ms > 0);
    // bf16 only where it is clearly (10%) faster.
    CHECK((probe.choice == DataType::BF16) == (probe.bf16_ms < 0.9 * probe.fp32_ms));
    CHECK(engine.resolve(core::Precision::Auto) == probe.choice);
    // Measured once: a second engine gets the same figures.
    core::Engine other;
    CHECK(&other.precision_probe() == &probe);
    CHECK(other.precision_probe().fp32_ms == probe.fp32_ms);
    // --info shows the figures and the choice.
    const core::Model model = core::Model::untrained(small_unet(2), core::Features::parse("color"),
                                                     core::TransferKind::PU, 3);
    core::FilterOptions o;
    o.exposure = 1.f;
    Scene s = random_scene(16, 16, 5);
    core::FilterReport report;
    run_filter(model, s, o, &report);
    CHECK(report.dtype == probe.choice);
    CHECK(report.summary().find("precision auto: " + std::string(core::name_of(probe.choice))) != std::string::npos);
    CHECK(report.summary().find("ms fp32") != std::string::npos);
}
