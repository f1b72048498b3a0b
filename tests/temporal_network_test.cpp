// SPDX-License-Identifier: Apache-2.0
// The temporal network: a network whose inputs end with the history (the previous output
// warped here, and the warp's trust). Its input stage, its training (a tiny network learns
// to use a good history; the temporal term's gradient), the sequence loop of the library
// (a still network widened with history weighed 0 gives the still's frames, the blend stays
// a choice) and the sequence dataset on the pbrt-v4 fixture frames.
#include "core/image/input_process.h"
#include "core/networks/unet_filter.h"
#include "core/networks/model.h"
#include "core/train/loss.h"
#include "core/train/trainer.h"
#include "core/util/error.h"
#include "plugin/cli/chain.h"
#include "plugin/train/sequence_dataset.h"
#include "specden/denoise.h"
#include "test_util.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <vector>

namespace fs = std::filesystem;
using namespace specden;

namespace {

const std::string data = SPECDEN_TEST_DATA;
const std::string model = SPECDEN_TEST_MODEL;

std::string frame_fixture(int k) { return data + "/pbrt_moving64_f" + std::to_string(k) + ".exr"; }

fs::path scratch(const std::string& name)
{
    const fs::path dir = fs::temp_directory_path() / ("specden_temporal_net_" + name);
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

std::vector<float> rgb_of(const OIIO::ImageBuf& buf)
{
    std::vector<float> out(size_t(buf.spec().width) * buf.spec().height * 3);
    OIIO::ROI roi = buf.roi();
    roi.chbegin = 0, roi.chend = 3;
    REQUIRE(buf.get_pixels(roi, OIIO::TypeDesc::FLOAT, out.data()));
    return out;
}

core::Features with_history(core::Features f)
{
    f.history = true;
    return f;
}

core::UNetDesc tiny_unet()
{
    core::UNetDesc d;
    d.name = "tiny";
    for (int i = 0; i < 3; ++i) {
        d.enc_channels.push_back(6 + 2 * i);
        d.dec_channels.push_back(6 + 2 * (2 - i));
    }
    d.activation = core::Activation::LeakyReLU;
    return d;
}

/// A white-noise texture (no neighbour tells a pixel's value); colour = clean + strong
/// noise, history = clean + weak noise, trusted everywhere: only a network that reads
/// the history gets far below the colour's own noise.
class HistoryCrops : public core::train::CropSource {
public:
    explicit HistoryCrops(bool with_history) : m_with(with_history) {}
    void sample(int64_t step, int index, int size, core::train::TrainCrop& c) const override
    {
        std::mt19937 rng(uint32_t(step * 131 + index));
        std::uniform_real_distribution<float> u(0.f, 1.f);
        c.size = size;
        const size_t n = size_t(size) * size;
        c.color.resize(n * 3);
        c.target.resize(n * 3);
        c.history.resize(m_with ? n * 3 : 0);
        c.history_trust.assign(m_with ? n : 0, 1.f);
        for (int y = 0; y < size; ++y)
            for (int x = 0; x < size; ++x)
                for (int ch = 0; ch < 3; ++ch) {
                    const size_t i = (size_t(y) * size + x) * 3 + ch;
                    const float clean = 0.1f + 0.8f * u(rng);
                    c.target[i] = clean;
                    c.color[i] = clean + 0.6f * (u(rng) - 0.5f);
                    if (m_with) c.history[i] = clean + 0.05f * (u(rng) - 0.5f);
                }
        c.scale = {1.f, 1.f};
    }

private:
    bool m_with;
};

double train_tiny(bool give_history)
{
    HistoryCrops source(give_history);
    core::train::TrainerOptions o;
    o.batch = 4;
    o.crop = 16;
    o.loss.kind = core::train::LossKind::L1;
    o.adam.learning_rate = 3e-3;
    o.adam.warmup_steps = 20;
    o.adam.total_steps = 1500;
    const core::Model m = core::Model::untrained(tiny_unet(), core::Features::parse("color,history"),
                                                 core::TransferKind::Linear, 7);
    core::train::Trainer trainer(m, o, source);
    double last = 0;
    for (int i = 0; i < 1500; ++i) {
        const core::train::StepResult r = trainer.step();
        REQUIRE_FALSE(r.skipped);
        if (i >= 1480) last += r.loss / 20;
    }
    return last;
}

}  // namespace

TEST_CASE("temporal network: the history is the last input - parsed, counted and widened with weight 0")
{
    const core::Features f = core::Features::parse("color,albedo,normal,depth,history");
    CHECK(f.history);
    CHECK(f.channels() == 14);
    CHECK(f.to_string() == "color,albedo,normal,depth,history");
    CHECK_THROWS_WITH_AS(core::Features::parse("color,histroy"), doctest::Contains("history"), Error);

    // The input stage writes the history as it writes colour (exposure, transfer), then the trust.
    const int w = 8, h = 4;
    std::vector<float> colour(size_t(w) * h * 3), trust(size_t(w) * h);
    for (size_t i = 0; i < colour.size(); ++i) colour[i] = 0.05f * float(i % 17);
    for (size_t i = 0; i < trust.size(); ++i) trust[i] = i % 2 ? 1.5f : 0.25f;  // clamped to [0, 1]
    core::Engine engine;
    const int block = engine.channel_block();
    core::InputProcessDesc desc;
    desc.features = core::Features::parse("color,history");
    desc.transfer = core::TransferKind::PU;
    desc.dst = {core::round_up(7, block), h, w, core::DataType::F32, block};
    core::InputProcess input(desc);
    test::TensorBuffer tensor(desc.dst);
    input.bind({}, {desc.dst, tensor.ptr()}, nullptr);
    core::InputImages in;
    in.color = core::ImageView::packed(colour.data(), w, h, 3);
    in.history = core::ImageView::packed(colour.data(), w, h, 3);
    core::InputScale scale;
    scale.exposure = 2.f;
    CHECK_THROWS_WITH_AS(input.set_images(in, scale), doctest::Contains("history trust"), Error);
    in.history_trust = core::ImageView::packed(trust.data(), w, h, 1);
    input.set_images(in, scale);
    input.set_tile(0, 0);
    input.execute(engine);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            for (int c = 0; c < 3; ++c) CHECK(tensor.get(3 + c, y, x) == tensor.get(c, y, x));
            CHECK(tensor.get(6, y, x) == std::min(trust[size_t(y) * w + x], 1.f));
        }
}

namespace {

/// A fixture frame's colour and AOVs, packed as the engine reads them.
struct FrameInputs {
    int w = 0, h = 0;
    std::vector<float> colour, albedo, normal, depth;

    explicit FrameInputs(int k)
    {
        OIIO::ImageBuf f(frame_fixture(k));
        w = f.spec().width, h = f.spec().height;
        std::vector<float> px(size_t(w) * h * f.nchannels());
        REQUIRE(f.get_pixels(f.roi(), OIIO::TypeDesc::FLOAT, px.data()));
        auto packed = [&](std::initializer_list<const char*> names) {
            std::vector<float> out;
            for (size_t i = 0; i < size_t(w) * h; ++i)
                for (const char* n : names) out.push_back(px[i * f.nchannels() + size_t(f.spec().channelindex(n))]);
            return out;
        };
        colour = packed({"R", "G", "B"}), albedo = packed({"Albedo.R", "Albedo.G", "Albedo.B"});
        normal = packed({"Ns.X", "Ns.Y", "Ns.Z"}), depth = packed({"P.Z"});
    }
    core::InputImages images()
    {
        core::InputImages in;
        in.color = core::ImageView::packed(colour.data(), w, h, 3);
        in.albedo = core::ImageView::packed(albedo.data(), w, h, 3);
        in.normal = core::ImageView::packed(normal.data(), w, h, 3);
        in.depth = core::ImageView::packed(depth.data(), w, h, 1);
        return in;
    }
};

/// Mean |a - b| over mean |a|.
double relative_difference(const std::vector<float>& a, const std::vector<float>& b)
{
    double err = 0, sum = 0;
    for (size_t i = 0; i < a.size(); ++i) err += std::abs(a[i] - b[i]), sum += std::abs(a[i]);
    return err / sum;
}

}  // namespace

TEST_CASE("temporal network: a start blended towards the history computes the still network where the history is the frame")
{
    const core::Model still = core::Model::load(model);
    const core::Model blended = still.with_features(with_history(still.features())).with_history_blend(0.5f);
    CHECK(blended.weights().meta("provenance").find("x history for colour") != std::string::npos);
    CHECK_THROWS_WITH_AS(still.with_history_blend(0.5f), doctest::Contains("takes no history"), Error);
    FrameInputs frame(1);
    std::vector<float> trust(size_t(frame.w) * frame.h, 1.f);
    core::InputImages in = frame.images();
    core::FilterOptions fo;
    fo.precision = core::Precision::FP32;
    std::vector<float> a(frame.colour.size()), b(frame.colour.size());
    core::UNetFilter(still, fo).execute(in, core::ImageView::packed(a.data(), frame.w, frame.h, 3));
    in.history = in.color;  // the history is the frame itself
    in.history_trust = core::ImageView::packed(trust.data(), frame.w, frame.h, 1);
    core::UNetFilter(blended, fo).execute(in, core::ImageView::packed(b.data(), frame.w, frame.h, 3));
    CHECK(relative_difference(a, b) < 1e-3);
}

TEST_CASE("temporal network: a tiny network learns to use a good history")
{
    // Colour noise has an L1 of 0.6 * E|u - 0.5| = 0.15; the history's 0.0125.
    const double with = train_tiny(true), without = train_tiny(false);
    MESSAGE("L1 after 1500 steps: with the history " << with << ", without " << without);
    CHECK(without > 0.08);
    CHECK(with < 0.4 * without);
}

TEST_CASE("temporal network: the temporal term's gradient matches finite differences")
{
    const int n = 2, h = 3, w = 4;
    const size_t plane = size_t(h) * w;
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(-1.f, 1.f);
    std::vector<float> x(n * 3 * plane), hist(x.size()), change(x.size()), trust(n * plane);
    for (auto* v : {&x, &hist, &change}) for (float& a : *v) a = u(rng);
    for (float& t : trust) t = 0.5f + 0.5f * u(rng);
    const std::vector<bool> active{true, false};
    std::vector<float> grad(x.size(), 0.f);
    const double loss = core::train::temporal_loss_and_gradient(x.data(), hist.data(), trust.data(), change.data(),
                                                                active, h, w, 0.7, grad.data());
    CHECK(loss > 0);
    for (size_t i = 0; i < x.size(); i += 5) {
        std::vector<float> xp = x, xm = x;
        xp[i] += 1e-2f, xm[i] -= 1e-2f;
        const double lp = core::train::temporal_loss_and_gradient(xp.data(), hist.data(), trust.data(), change.data(),
                                                                  active, h, w, 0.7, nullptr);
        const double lm = core::train::temporal_loss_and_gradient(xm.data(), hist.data(), trust.data(), change.data(),
                                                                  active, h, w, 0.7, nullptr);
        CAPTURE(i);
        CHECK(grad[i] == doctest::Approx((lp - lm) / 2e-2).epsilon(1e-3).scale(1e-4));
        if (i >= 3 * plane) CHECK(grad[i] == 0.f);  // the crop without history
    }
}

TEST_CASE("temporal network: a still network widened with history weighed 0 gives the still's frames")
{
    const fs::path dir = scratch("widened");
    const core::Model still = core::Model::load(model);
    const std::string widened = (dir / "temporal.safetensors").string();
    still.with_features(with_history(still.features())).weights().save(widened);

    Options opt;
    opt.single_model = model;
    opt.temporal_model = widened;
    Denoiser d(opt);
    REQUIRE(d.ok());
    OIIO::ImageBuf f0(frame_fixture(0)), f1(frame_fixture(1)), first, second, alone, blended;
    Report r0;
    REQUIRE(d.run(first, f0, Aux{}, {}, 0, &r0));
    CAPTURE(r0.summary);
    // A first frame runs the still network, which lacks nothing a still needs.
    CHECK(r0.summary.find("for a frame without a history") != std::string::npos);
    CHECK(r0.missing_inputs.empty());
    Aux aux;
    aux.previous = first;
    Report r;
    REQUIRE(d.run(second, f1, aux, {}, 0, &r));
    CAPTURE(r.summary);
    CHECK(r.summary.find("temporal: network: history from") != std::string::npos);
    REQUIRE(d.run(alone, f1));
    CHECK(rgb_of(second) == rgb_of(alone));

    // temporal_method = "blend": the training-free blend, as a Denoiser without a
    // temporal network gives it.
    Options blend = opt;
    blend.temporal_method = "blend";
    Denoiser d_blend(blend);
    REQUIRE(d_blend.run(blended, f1, aux, {}, 0, &r));
    CHECK(r.summary.find("temporal: history from") != std::string::npos);
    Options plain;
    plain.single_model = model;
    Denoiser d_plain(plain);
    OIIO::ImageBuf plain_out;
    REQUIRE(d_plain.run(plain_out, f1, aux));
    CHECK(rgb_of(blended) == rgb_of(plain_out));
    CHECK(rgb_of(blended) != rgb_of(alone));

    // A temporal model that takes no history, or an unknown method, is an error on dst.
    Options wrong = opt;
    wrong.temporal_model = model;
    Denoiser d_wrong(wrong);
    CHECK_FALSE(d_wrong.ok());
    CHECK(d_wrong.error().find("does not take the history") != std::string::npos);
    Options bad = opt;
    bad.temporal_method = "sometimes";
    Denoiser d_bad(bad);
    OIIO::ImageBuf none;
    CHECK_FALSE(d_bad.run(none, f1, aux));
    CHECK(none.geterror().find("temporal 'sometimes'") != std::string::npos);
}

TEST_CASE("temporal network: the sequence dataset follows its frames and draws crops with their history")
{
    const fs::path dir = scratch("sequences");
    for (int k = 0; k < 3; ++k) {
        const fs::path scene = dir / ("scene_" + std::to_string(5120 + k));
        fs::create_directories(scene);
        fs::copy_file(frame_fixture(k), scene / "spp0016.exr");
        fs::copy_file(frame_fixture(2 - k), scene / "target.exr");  // any independent-looking target
    }
    fs::create_directories(dir / "scene_5200");  // a folder without frames: no sequence, no error
    SequenceDatasetOptions so;
    so.dirs = {dir.string()};
    so.features = core::Features::parse("color,albedo,normal,depth,history");
    so.demodulate = true;
    SequenceDataset ds(so);
    CHECK(ds.sequence_count() == 1);
    CHECK(ds.frame_count() == 3);

    const core::Model still = core::Model::load(model);
    const core::Model temporal = still.with_features(with_history(still.features()));
    CHECK_THROWS_WITH_AS(ds.refresh(still, still, Options{}), doctest::Contains("no history"), Error);
    CHECK(ds.refresh(still, temporal, Options{}) >= 0);
    core::train::TrainCrop a, b;
    ds.sample(3, 1, 32, a);
    ds.sample(3, 1, 32, b);
    CHECK(a.color == b.color);
    CHECK(a.history == b.history);
    REQUIRE(a.history.size() == 32 * 32 * 3);
    REQUIRE(a.history_trust.size() == 32 * 32);
    CHECK(a.previous_target.size() == a.history.size());
    double trusted = 0;
    for (float t : a.history_trust) trusted += t;
    CHECK(trusted > 0.25 * 32 * 32);  // the camera moves a little: most pixels follow
    for (float v : a.history) CHECK(std::isfinite(v));

    // Held out, the frames are not trained on: nothing is left.
    so.val_scenes = "5120-5122";
    CHECK_THROWS_WITH_AS(SequenceDataset{so}, doctest::Contains("no sequences"), Error);
}


namespace {

/// `still` widened with the history, its new input weights small and non-zero: a network
/// whose output depends on the history, without training.
core::Model listening(const core::Model& still)
{
    core::Model wide = still.with_features(with_history(still.features()));
    core::Weights w = wide.weights();
    for (auto& [name, t] : w.tensors) {
        const auto old = still.weights().tensors.find(name);
        if (old == still.weights().tensors.end() || old->second.shape == t.shape) continue;
        // A layer that reads the input, which comes last in its concatenation: the history
        // is its last 4 input channels.
        const int64_t out = t.shape[0], in = t.shape[1];
        for (int64_t o = 0; o < out; ++o)
            for (int64_t i = in - 4; i < in; ++i)
                for (int k = 0; k < 9; ++k)
                    t.values[size_t((o * in + i) * 9 + k)] = 0.02f * std::sin(float(o * 31 + i * 7 + k));
    }
    return core::Model::from_weights(std::move(w));
}

}  // namespace

TEST_CASE("temporal network: the command runs it on a sequence - a restarted job equals an uninterrupted one")
{
    const fs::path dir = scratch("restart");
    for (int k = 0; k < 3; ++k)
        fs::copy_file(frame_fixture(k), dir / ("render." + std::to_string(k + 1) + ".exr"));
    const std::string temporal = (dir / "temporal.safetensors").string();
    listening(core::Model::load(model)).weights().save(temporal);
    const std::string in = (dir / "render.@.exr").string();
    auto run = [&](const std::string& frames, const std::string& out, const std::string& mods = "") {
        return cli::run_chain({"--frames", frames, in, "--denoise:model=" + model + ":temporalmodel=" + temporal + mods,
                               "-o", (dir / out).string()});
    };
    REQUIRE(run("1-3", "full.@.exr") == 0);
    REQUIRE(run("1-3", "still.@.exr", ":temporal=0") == 0);
    REQUIRE(run("1-3", "blend.@.exr", ":temporal=blend") == 0);
    REQUIRE(run("1-2", "restart.@.exr") == 0);
    REQUIRE(run("3", "restart.@.exr") == 0);
    auto pixels = [&](const std::string& name) { return rgb_of(OIIO::ImageBuf((dir / name).string())); };
    CHECK(pixels("full.1.exr") == pixels("still.1.exr"));  // the first frame: the still network
    CHECK(pixels("full.2.exr") != pixels("still.2.exr"));  // then the history counts
    CHECK(pixels("full.2.exr") != pixels("blend.2.exr"));
    CHECK(pixels("restart.2.exr") == pixels("full.2.exr"));
    CHECK(pixels("restart.3.exr") == pixels("full.3.exr"));
    CHECK(run("1", "bad.@.exr", ":temporal=sometimes") == 1);
    CHECK_FALSE(fs::exists(dir / "bad.1.exr"));
}

TEST_CASE("temporal network: without its history it is the network a first frame or a still crop runs")
{
    const core::Model still = core::Model::load(model);
    CHECK_THROWS_WITH_AS(still.without_history(), doctest::Contains("takes no history"), Error);
    const core::Model temporal = listening(still).with_history_blend(0.3f);
    const core::Model folded = temporal.without_history();
    CHECK_FALSE(folded.features().history);
    CHECK(folded.weights().meta("provenance").find("folded into colour") != std::string::npos);
    FrameInputs frame(1);
    std::vector<float> no_trust(size_t(frame.w) * frame.h, 0.f);
    core::InputImages in = frame.images();
    core::FilterOptions fo;
    fo.precision = core::Precision::FP32;
    std::vector<float> a(frame.colour.size()), b(frame.colour.size()), c(frame.colour.size());
    core::UNetFilter(folded, fo).execute(in, core::ImageView::packed(a.data(), frame.w, frame.h, 3));
    in.history = in.color;
    in.history_trust = core::ImageView::packed(no_trust.data(), frame.w, frame.h, 1);
    core::UNetFilter(temporal, fo).execute(in, core::ImageView::packed(b.data(), frame.w, frame.h, 3));
    CHECK(relative_difference(a, b) < 1e-4);
    // Dropping the history's weights instead (what validation did) computes something else.
    core::Features f = temporal.features();
    f.history = false;
    in.history = {};
    in.history_trust = {};
    core::UNetFilter(temporal.with_features(f), fo).execute(in, core::ImageView::packed(c.data(), frame.w, frame.h, 3));
    CHECK(relative_difference(a, c) > 1e-2);
}
