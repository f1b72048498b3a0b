// SPDX-License-Identifier: Apache-2.0
// The temporal network's head (core/networks/history_blend.h): the estimate where the
// warp is not trusted, the clamp, its gradient, and a model given the head, which starts
// as the training-free blend of the still network's estimate and runs tiled as whole.
#include "core/networks/history_blend.h"
#include "core/networks/model.h"
#include "core/networks/unet_filter.h"
#include "core/util/error.h"

#include <OpenImageIO/imagebuf.h>
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <vector>

using namespace specden;
namespace history = specden::core::history;

namespace {

const std::string data = SPECDEN_TEST_DATA;
const std::string model = SPECDEN_TEST_MODEL;

/// A head and history for a w x h image: estimate about 0.5, the history near it,
/// logits and blend logits spread out, trust from 0 to 1.
struct Case {
    history::BlendDesc d;
    std::vector<float> head, hist, trust;
    Case(int w, int h, uint32_t seed, float history_offset = 0.02f)
    {
        d.kernel_size = 3, d.width = w, d.height = h;
        std::mt19937 rng(seed);
        std::uniform_real_distribution<float> u(-1.f, 1.f);
        const size_t plane = size_t(w) * h;
        head.resize(size_t(d.head_channels()) * plane);
        for (size_t i = 0; i < 3 * plane; ++i) head[i] = 0.5f + 0.05f * u(rng);
        for (size_t i = 3 * plane; i < head.size(); ++i) head[i] = 2.f * u(rng);
        hist.resize(3 * plane);
        for (size_t i = 0; i < hist.size(); ++i) hist[i] = head[i] + history_offset * u(rng);
        trust.resize(plane);
        for (float& t : trust) t = 0.5f + 0.5f * u(rng);
    }
    std::vector<float> run(const std::vector<float>& h) const
    {
        std::vector<float> out(hist.size());
        history::blend(d, h.data(), hist.data(), trust.data(), out.data());
        return out;
    }
};

std::vector<float> pixels_of(const std::string& path, std::initializer_list<const char*> names, int& w, int& h)
{
    OIIO::ImageBuf b(path);
    w = b.spec().width, h = b.spec().height;
    std::vector<float> px(size_t(w) * h * b.nchannels());
    REQUIRE(b.get_pixels(b.roi(), OIIO::TypeDesc::FLOAT, px.data()));
    std::vector<float> out;
    for (size_t i = 0; i < size_t(w) * h; ++i)
        for (const char* n : names) out.push_back(px[i * b.nchannels() + size_t(b.spec().channelindex(n))]);
    return out;
}

}  // namespace

TEST_CASE("history blend: where the warp is not trusted the result is the estimate, bit for bit")
{
    Case c(9, 7, 1, 0.5f);  // a history far from the estimate
    std::fill(c.trust.begin(), c.trust.end(), 0.f);
    const std::vector<float> out = c.run(c.head);
    for (size_t i = 0; i < out.size(); ++i) CHECK(out[i] == c.head[i]);
    // A history of NaN or Inf (a broken previous output) is never taken, trusted or not.
    std::fill(c.trust.begin(), c.trust.end(), 1.f);
    std::fill(c.hist.begin(), c.hist.end(), std::numeric_limits<float>::infinity());
    const std::vector<float> inf = c.run(c.head);
    for (size_t i = 0; i < inf.size(); ++i) CHECK(inf[i] == c.head[i]);
}

TEST_CASE("history blend: a history outside the estimate's neighbourhood is held to it")
{
    Case c(6, 6, 2, 0.f);
    const size_t plane = 36, taps = 9;
    for (size_t i = 0; i < 3 * plane; ++i) c.head[i] = 0.5f;  // a flat estimate: box 0.45-0.55
    for (size_t i = 0; i < 3 * plane; ++i) c.hist[i] = 2.f;   // the history of something else
    std::fill(c.trust.begin(), c.trust.end(), 1.f);
    for (size_t p = 0; p < plane; ++p) c.head[(3 + taps) * plane + p] = 1.f;  // 0.73, then
    for (size_t p = 0; p < plane; ++p) c.head[(4 + taps) * plane + p] = -1.f;  // moved: 1/2
    const std::vector<float> out = c.run(c.head);
    for (float v : out) CHECK(v == doctest::Approx(0.5f + 0.5f * 0.05f).epsilon(1e-5));
}

TEST_CASE("history blend: the head's gradient matches finite differences")
{
    Case c(7, 6, 3);
    c.d.tolerance = 100.f;  // the box never binds: the blend is smooth everywhere
    const size_t plane = 42;
    std::vector<float> weights(3 * plane);
    std::mt19937 rng(4);
    std::uniform_real_distribution<float> u(-1.f, 1.f);
    for (float& v : weights) v = u(rng);
    auto loss = [&](const std::vector<float>& h) {
        const std::vector<float> out = c.run(h);
        double s = 0;
        for (size_t i = 0; i < out.size(); ++i) s += double(weights[i]) * out[i];
        return s;
    };
    history::BlendState st;
    std::vector<float> out(3 * plane), grad(c.head.size());
    history::blend(c.d, c.head.data(), c.hist.data(), c.trust.data(), out.data(), &st);
    history::blend_backward(c.d, c.head.data(), c.hist.data(), c.trust.data(), st, weights.data(), grad.data());
    int checked = 0;
    for (size_t i = 0; i < c.head.size(); i += 5) {
        std::vector<float> a = c.head, b = c.head;
        const float eps = 1e-2f;  // float rounding of the sum, not curvature, limits the difference
        a[i] += eps, b[i] -= eps;
        const double fd = (loss(a) - loss(b)) / (2 * eps);
        CHECK(grad[i] == doctest::Approx(fd).epsilon(2e-2).scale(2e-2));
        ++checked;
    }
    CHECK(checked > 50);

    // With the box binding, the blend logits' gradients (the offset's only where it moved).
    c.d.tolerance = 0.f;
    c.d.spread = 0.2f;
    history::blend(c.d, c.head.data(), c.hist.data(), c.trust.data(), out.data(), &st);
    history::blend_backward(c.d, c.head.data(), c.hist.data(), c.trust.data(), st, weights.data(), grad.data());
    int moved = 0;
    for (unsigned char m : st.moved) moved += m;
    CHECK(moved > 5);
    CHECK(moved < int(plane) - 5);
    for (size_t i = (3 + 9) * plane; i < c.head.size(); ++i) {
        std::vector<float> a = c.head, b = c.head;
        const float eps = 1e-2f;
        a[i] += eps, b[i] -= eps;
        CHECK(grad[i] == doctest::Approx((loss(a) - loss(b)) / (2 * eps)).epsilon(2e-2).scale(2e-2));
    }
}

TEST_CASE("history blend: a model given the head starts as the blend of the still network's estimate")
{
    const core::Model still = core::Model::load(model);
    core::Features f = still.features();
    f.history = true;
    CHECK_THROWS_WITH_AS(still.with_history_head(3, 0.6f, 0.5f), doctest::Contains("takes no history"), Error);
    const core::Model wide = still.with_features(f);
    const core::Model temporal = wide.with_history_head(3, 0.6f, 0.5f);
    CHECK(temporal.net().history_blend());
    CHECK(temporal.net().out_channels == 3 + 9 + 2);
    CHECK_THROWS_WITH_AS(temporal.with_history_head(3, 0.6f, 0.5f), doctest::Contains("replaces a direct one"), Error);
    CHECK_THROWS_WITH_AS(wide.with_history_head(4, 0.6f, 0.5f), doctest::Contains("history kernel size 4"), Error);
    CHECK_THROWS_WITH_AS(wide.with_history_head(3, 0.6f, 1.f), doctest::Contains("history weight"), Error);
    // It saves and loads as what it is.
    const std::filesystem::path file = std::filesystem::temp_directory_path() / "specden_history_head.safetensors";
    temporal.weights().save(file.string());
    const core::Model loaded = core::Model::load(file.string());
    CHECK(loaded.net().history_kernel_size == 3);
    std::filesystem::remove(file);
    // A head without a history to blend is refused when loaded.
    core::Weights bad = temporal.weights();
    bad.metadata["features"] = still.features().to_string();
    CHECK_THROWS_WITH_AS(core::Model::from_weights(bad), doctest::Contains("blends the history"), Error);
    // Without its history it is the still network again, weight for weight.
    const core::Model back = temporal.without_history();
    CHECK_FALSE(back.net().history_blend());
    for (const auto& [name, t] : still.weights().tensors) CHECK(back.weights().tensors.at(name).values == t.values);

    // On a frame: trust 0 gives the still network's output; trust 1 with the frame's
    // own still output as the history gives that output again (the estimate is it),
    // tiled or not.
    int w = 0, h = 0;
    const std::string frame = data + "/pbrt_moving64_f1.exr";
    std::vector<float> colour = pixels_of(frame, {"R", "G", "B"}, w, h),
                       albedo = pixels_of(frame, {"Albedo.R", "Albedo.G", "Albedo.B"}, w, h),
                       normal = pixels_of(frame, {"Ns.X", "Ns.Y", "Ns.Z"}, w, h), depth = pixels_of(frame, {"P.Z"}, w, h);
    core::InputImages in;
    in.color = core::ImageView::packed(colour.data(), w, h, 3);
    in.albedo = core::ImageView::packed(albedo.data(), w, h, 3);
    in.normal = core::ImageView::packed(normal.data(), w, h, 3);
    in.depth = core::ImageView::packed(depth.data(), w, h, 1);
    core::FilterOptions fo;
    fo.precision = core::Precision::FP32;
    fo.exposure = 1.f;
    std::vector<float> a(colour.size()), b(colour.size()), c(colour.size()), t(colour.size());
    core::UNetFilter(still, fo).execute(in, core::ImageView::packed(a.data(), w, h, 3));
    std::vector<float> trust(size_t(w) * h, 0.f);
    in.history = in.color;
    in.history_trust = core::ImageView::packed(trust.data(), w, h, 1);
    core::UNetFilter(temporal, fo).execute(in, core::ImageView::packed(b.data(), w, h, 3));
    double diff = 0, sum = 0;
    for (size_t i = 0; i < a.size(); ++i) diff += std::abs(a[i] - b[i]), sum += std::abs(a[i]);
    CHECK(diff < 1e-5 * sum);
    std::fill(trust.begin(), trust.end(), 1.f);
    in.history = core::ImageView::packed(a.data(), w, h, 3);
    core::UNetFilter(temporal, fo).execute(in, core::ImageView::packed(c.data(), w, h, 3));
    core::FilterOptions tiled = fo;
    tiled.tile_px = 32;
    core::UNetFilter(temporal, tiled).execute(in, core::ImageView::packed(t.data(), w, h, 3));
    double moved = 0, seams = 0;
    for (size_t i = 0; i < a.size(); ++i) moved += std::abs(a[i] - c[i]), seams += std::abs(c[i] - t[i]);
    // The kernel's neighbours (13 % of its weight) and the history's weight keep it near.
    CHECK(moved < 0.05 * sum);
    CHECK(moved > 0);
    CHECK(seams < 1e-5 * sum);
}
