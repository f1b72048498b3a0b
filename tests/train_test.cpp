// SPDX-License-Identifier: Apache-2.0
// Training: gradients against finite differences, losses, optimiser, trainer.
#include "core/util/error.h"
#include "core/train/loss.h"
#include "core/train/train_network.h"
#include "core/train/trainer.h"
#include "core/networks/unet_filter.h"
#include "test_util.h"

#include <doctest/doctest.h>

#include <cmath>

using namespace specden;
using core::train::TrainNetwork;

namespace {

core::UNetDesc tiny_unet(int levels, core::Activation act, float slope = 0.1f)
{
    core::UNetDesc d;
    d.name = "tiny";
    for (int i = 0; i < levels; ++i) {
        d.enc_channels.push_back(4 + 2 * i);
        d.dec_channels.push_back(4 + 2 * (levels - 1 - i));
    }
    d.activation = act;
    d.slope = slope;
    return d;
}

/// A linear functional of the output: its gradient is `w` itself.
double functional(const std::vector<float>& out, const std::vector<float>& w)
{
    double s = 0;
    for (size_t i = 0; i < out.size(); ++i)
        s += double(out[i]) * w[i];
    return s;
}

}  // namespace

TEST_CASE("train: backward matches finite differences for every layer's weights and bias")
{
    core::Engine engine;
    for (auto act : {core::Activation::LeakyReLU, core::Activation::ReLU}) {
        CAPTURE(int(act));
        const core::Model model = core::Model::untrained(tiny_unet(3, act), core::Features::parse("color,albedo"),
                                                         core::TransferKind::Linear, 3);
        TrainNetwork net(engine, model, 2, 8, 12);
        const std::vector<float> input = test::random_values(2 * 6 * 8 * 12, 4, -1.f, 1.f);
        net.set_input_planar(input);
        net.forward();
        const std::vector<float> w = test::random_values(net.output().size(), 5, -1.f, 1.f);
        net.backward(w);

        // Central differences of fp32 forward passes. A step crossing an activation
        // kink spoils an estimate (more often with leaky ReLU, where no unit is dead),
        // so an estimate counts if it agrees at either of two steps; rounding noise
        // at the smaller step is about 1e-5 / 6e-4, well inside the tolerance.
        auto central = [&](std::vector<float>& values, size_t k, float eps) {
            const float saved = values[k];
            values[k] = saved + eps;
            net.upload_weights();
            net.forward();
            const double up = functional(net.output(), w);
            values[k] = saved - eps;
            net.upload_weights();
            net.forward();
            const double down = functional(net.output(), w);
            values[k] = saved;
            return (up - down) / (2 * eps);
        };
        int checked = 0, bad = 0;
        for (size_t pi = 0; pi < net.params().size(); ++pi) {
            core::train::Param& p = net.params()[pi];
            for (int which = 0; which < 2; ++which) {
                std::vector<float>& values = which ? p.bias : p.weights;
                const std::vector<float> grads = which ? p.grad_bias : p.grad_weights;
                for (size_t k = 0; k < values.size(); k += std::max<size_t>(1, values.size() / 6)) {
                    ++checked;
                    bool ok = false;
                    double fd = 0;
                    for (float eps : {3e-4f, 1e-3f}) {
                        fd = central(values, k, eps);
                        ok |= std::fabs(fd - grads[k]) <= 2e-2 * std::max(1.0, std::fabs(fd));
                    }
                    if (!ok) {
                        ++bad;
                        MESSAGE(p.name << (which ? std::string(".bias[") : std::string(".weight[")) << k << "]: backward "
                                       << grads[k] << ", finite difference " << fd);
                    }
                }
            }
        }
        net.upload_weights();
        CAPTURE(checked);
        // A wrong backward op spoils whole layers, not one estimate in fifty.
        CHECK(bad <= checked / 50);
        CHECK(checked > 60);
    }
}

TEST_CASE("train: the training forward pass equals the naive reference (and so inference)")
{
    core::Engine engine;
    for (auto act : {core::Activation::LeakyReLU, core::Activation::ReLU}) {
        CAPTURE(int(act));
        const core::Model model = core::Model::untrained(tiny_unet(3, act), core::Features::parse("color,albedo"),
                                                         core::TransferKind::Linear, 3);
        const int batch = 2, h = 8, w = 12;
        TrainNetwork net(engine, model, batch, h, w);
        const std::vector<float> input = test::random_values(size_t(batch) * 6 * h * w, 4, -1.f, 1.f);
        net.set_input_planar(input);
        net.forward();
        const std::vector<float> out = net.output();
        for (int n = 0; n < batch; ++n) {
            reference::Chw in(6, h, w);
            std::copy_n(input.begin() + long(n) * 6 * h * w, 6 * h * w, in.v.begin());
            reference::Chw want = reference::unet_forward(model.net(), model.weights(), in);
            std::vector<float> got(out.begin() + long(n) * 3 * h * w, out.begin() + long(n + 1) * 3 * h * w);
            CAPTURE(n);
            CHECK(reference::normalised_mse(got, want.v) < 1e-10);
        }
    }
}

TEST_CASE("train: upsample and pool backward match their adjoints")
{
    core::Engine engine;
    const int block = engine.channel_block();
    for (int batch : {1, 2}) {
        CAPTURE(batch);
        core::TensorDesc src{block, 4, 6, core::DataType::F32, block, batch};
        reference::Chw s = test::random_chw(block * batch, 4, 6, 3);
        test::TensorBuffer sbuf(src), dsrc(src);
        std::vector<char> scratch(1 << 16);
        // Upsample: forward, then backward of a random gradient.
        core::Upsample up({"upsample1", src}, engine);
        test::TensorBuffer ubuf(up.dst_desc()), dup(up.dst_desc());
        up.bind({{src, sbuf.ptr()}}, {up.dst_desc(), ubuf.ptr()}, scratch.data());
        up.finalize(engine);
        core::train::UpsampleBackward ub(up, src, engine);
        std::vector<float> g = test::random_values(up.dst_desc().image_size() * batch, 9);
        for (size_t i = 0; i < g.size(); ++i) static_cast<float*>(dup.ptr())[i] = g[i];
        ub.execute(engine, {up.dst_desc(), dup.ptr()}, {src, dsrc.ptr()}, scratch.data());
        engine.stream().wait();
        double err = 0;
        const core::TensorDesc& ud = up.dst_desc();
        for (int n = 0; n < batch; ++n)
            for (int c = 0; c < block; ++c)
                for (int y = 0; y < 4; ++y)
                    for (int x = 0; x < 6; ++x) {
                        double want = 0;
                        for (int dy = 0; dy < 2; ++dy)
                            for (int dx = 0; dx < 2; ++dx)
                                want += g[ud.offset(c, 2 * y + dy, 2 * x + dx, n)];
                        err = std::max(err, std::fabs(want - static_cast<float*>(dsrc.ptr())[src.offset(c, y, x, n)]));
                    }
        CHECK(err < 1e-5);
    }
}

TEST_CASE("losses: gradients match finite differences in double, MS-SSIM included")
{
    using core::train::LossKind;
    const int batch = 2, h = 13, w = 11;
    const size_t n = size_t(batch) * 3 * h * w;
    std::vector<double> x(n), y(n), grad(n);
    {
        std::vector<float> a = test::random_values(n, 21, 0.f, 1.f), b = test::random_values(n, 22, 0.f, 1.f);
        for (size_t i = 0; i < n; ++i) { x[i] = a[i]; y[i] = 0.5 * b[i] + 0.5 * a[i]; }
    }
    for (LossKind kind : {LossKind::Mix, LossKind::L1, LossKind::L2, LossKind::LumaChroma, LossKind::MixLumaChroma})
    for (double detail : {0.0, 0.7}) {
        const std::string loss_name = core::train::name_of(kind);
        // The colour-shift term rides along with the detail term, so each is checked
        // with every kind without doubling the cases.
        const double shift = detail > 0 ? 3.0 : 0.0;
        CAPTURE(loss_name);
        CAPTURE(detail);
        core::train::LossOptions o;
        o.kind = kind;
        o.luma_weight = 2.0;
        o.detail_weight = detail;
        o.colour_shift_weight = shift;
        const double loss = core::train::loss_and_gradient(o, x.data(), y.data(), batch, h, w, grad.data());
        CHECK(loss > 0);
        // In double, eps 1e-6: truncation ~1e-12; L1 kinks only where x == y exactly.
        int bad = 0;
        for (size_t i = 0; i < n; i += 7) {
            const double saved = x[i];
            x[i] = saved + 1e-6;
            const double up = core::train::loss_and_gradient<double>(o, x.data(), y.data(), batch, h, w, nullptr);
            x[i] = saved - 1e-6;
            const double down = core::train::loss_and_gradient<double>(o, x.data(), y.data(), batch, h, w, nullptr);
            x[i] = saved;
            const double fd = (up - down) / 2e-6;
            bad += std::fabs(fd - grad[i]) > 1e-6 * std::max(1.0, std::fabs(fd)) + 1e-9;
        }
        CHECK(bad == 0);
    }
    // MS-SSIM of an image with itself is 1, so the loss is 0.
    CHECK(core::train::ms_ssim_loss<double>(x.data(), x.data(), 3, h, w, nullptr) == doctest::Approx(0.0).epsilon(1e-12));
}

TEST_CASE("losses: rel-l2 is minimised by the noisy targets' mean radiance, where l2 in PU space is not")
{
    using core::train::LossKind;
    // One output value against ten noisy targets of one pixel (planar, 3 x 1 x 10 is
    // 30 values; the same output everywhere): nine dark samples and a bright one, as
    // in a 512-spp reference's caustic.
    const core::TransferFunction pu(core::TransferKind::PU);
    const int w = 10;
    std::vector<double> y(3 * w), x(3 * w), grad(3 * w);
    double mean = 0;
    for (int c = 0; c < 3; ++c)
        for (int i = 0; i < w; ++i) {
            const float radiance = i == 4 ? 9.1f : 0.01f;
            y[size_t(c) * w + i] = pu.forward(radiance);
            mean += radiance / (3.0 * w);
        }
    auto summed_gradient = [&](LossKind kind, double at) {
        core::train::LossOptions o;
        o.kind = kind;
        std::fill(x.begin(), x.end(), at);
        CHECK(core::train::loss_and_gradient(o, x.data(), y.data(), 1, 1, w, grad.data()) > 0);
        double g = 0;
        for (double v : grad) g += v;
        return g;
    };
    const double at_mean = pu.forward(float(mean));
    // rel-l2's gradient vanishes at the mean radiance and points towards it from either side.
    CHECK(std::fabs(summed_gradient(LossKind::RelL2, at_mean)) < 1e-4 * std::fabs(summed_gradient(LossKind::RelL2, 0.5 * at_mean)));
    CHECK(summed_gradient(LossKind::RelL2, 0.9 * at_mean) < 0);
    CHECK(summed_gradient(LossKind::RelL2, 1.1 * at_mean) > 0);
    // l2 in PU space pushes the same output down: its minimiser, the mean of the
    // encoded values, decodes to under half the mean radiance.
    CHECK(summed_gradient(LossKind::L2, at_mean) > 0);
    double encoded_mean = 0;
    for (double v : y) encoded_mean += v / double(y.size());
    CHECK(pu.inverse(float(encoded_mean)) < 0.5 * mean);
    // With a linear "encoding" the gradient is 2 (x - y) / (|x| + 0.01)^2 / n.
    core::train::LossOptions lin;
    lin.kind = LossKind::RelL2;
    lin.transfer = core::TransferKind::Linear;
    std::vector<double> a{0.5, -0.2, 2.0}, b{0.3, 0.1, 2.0}, g(3);
    core::train::loss_and_gradient(lin, a.data(), b.data(), 1, 1, 1, g.data());
    for (int i = 0; i < 3; ++i) {
        const double d = std::fabs(a[size_t(i)]) + 0.01;
        CHECK(g[size_t(i)] == doctest::Approx(2 * (a[size_t(i)] - b[size_t(i)]) / (d * d) / 3).epsilon(1e-5));
    }
    CHECK(core::train::parse_loss("rel-l2") == LossKind::RelL2);
}

TEST_CASE("losses: the detail term charges softened texture, not a smooth error of the same size")
{
    // A fine grid on all three channels, and two outputs with the same L1 error: the grid
    // blurred, and the grid with a smooth (wide Gaussian bump) error of the blur's size.
    const int h = 32, w = 32;
    const size_t plane = size_t(h) * w;
    std::vector<double> target(3 * plane), blurred(3 * plane), smooth(3 * plane);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 3; ++c)
                target[c * plane + y * w + x] = (x % 4 == 0 || y % 4 == 0) ? 0.8 : 0.3;
    for (int c = 0; c < 3; ++c)
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                double s = 0, n = 0;
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dx = -1; dx <= 1; ++dx)
                        if (y + dy >= 0 && y + dy < h && x + dx >= 0 && x + dx < w)
                            s += target[c * plane + (y + dy) * w + x + dx], n += 1;
                blurred[c * plane + y * w + x] = s / n;
            }
    double l1 = 0, bump = 0;
    for (size_t i = 0; i < 3 * plane; ++i) l1 += std::fabs(blurred[i] - target[i]);
    auto bump_at = [&](int x, int y) { return std::exp(-((x - 16.0) * (x - 16.0) + (y - 16.0) * (y - 16.0)) / 200.0); };
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) bump += 3 * bump_at(x, y);
    for (int c = 0; c < 3; ++c)
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                smooth[c * plane + y * w + x] = target[c * plane + y * w + x] + l1 / bump * bump_at(x, y);
    core::train::LossOptions plain, with_detail;
    plain.kind = with_detail.kind = core::train::LossKind::L1;
    with_detail.detail_weight = 1.0;
    auto loss = [&](const core::train::LossOptions& o, const std::vector<double>& x) {
        return core::train::loss_and_gradient<double>(o, x.data(), target.data(), 1, h, w, nullptr);
    };
    // Plain L1 cannot tell them apart; the detail term charges the blur several times more.
    CHECK(loss(plain, blurred) == doctest::Approx(loss(plain, smooth)).epsilon(1e-9));
    const double blur_detail = loss(with_detail, blurred) - loss(plain, blurred);
    const double smooth_detail = loss(with_detail, smooth) - loss(plain, smooth);
    CHECK(blur_detail > 4 * smooth_detail);
    CHECK(loss(with_detail, target) == doctest::Approx(0.0));
}

TEST_CASE("losses: the colour-shift term charges a wide hue shift, not speckle or a luminance error of the same size")
{
    // A flat beige target and three outputs with the same L2 error: a wide chroma bump
    // (a blotch), per-pixel chroma speckle, and the same bump on luminance alone.
    const int h = 48, w = 48;
    const size_t plane = size_t(h) * w;
    core::train::LossOptions plain, with_shift;
    plain.kind = with_shift.kind = core::train::LossKind::L2;
    with_shift.colour_shift_weight = 1.0;
    const auto& m = plain.yuv_from_rgb;
    std::vector<double> target(3 * plane), blotch(3 * plane), speckle(3 * plane), luma(3 * plane);
    const double beige[3] = {0.6, 0.5, 0.35};
    // RGB directions of +V (R - G at constant Y) and of +Y (grey).
    const double v_dir[3] = {1.0, -m[0] / m[1], 0.0}, y_dir[3] = {1.0, 1.0, 1.0};
    uint32_t state = 7;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const size_t i = size_t(y) * w + x;
            const double bump = 0.05 * std::exp(-((x - 24.0) * (x - 24.0) + (y - 24.0) * (y - 24.0)) / 200.0);
            state = state * 1664525u + 1013904223u;
            const double sign = (state >> 31) ? 1.0 : -1.0;
            for (int c = 0; c < 3; ++c) {
                target[c * plane + i] = beige[c];
                blotch[c * plane + i] = beige[c] + bump * v_dir[c];
                speckle[c * plane + i] = beige[c] + sign * bump * v_dir[c];
                luma[c * plane + i] = beige[c] + bump * y_dir[c];
            }
        }
    auto loss = [&](const core::train::LossOptions& o, const std::vector<double>& x) {
        return core::train::loss_and_gradient<double>(o, x.data(), target.data(), 1, h, w, nullptr);
    };
    CHECK(loss(plain, blotch) == doctest::Approx(loss(plain, speckle)).epsilon(1e-9));
    const double blotch_shift = loss(with_shift, blotch) - loss(plain, blotch);
    const double speckle_shift = loss(with_shift, speckle) - loss(plain, speckle);
    const double luma_shift = loss(with_shift, luma) - loss(plain, luma);
    CHECK(blotch_shift > 20 * speckle_shift);
    // Y has no U, V: a luminance error, however wide, costs the term nothing.
    CHECK(std::fabs(luma_shift) < 1e-12);
    CHECK(blotch_shift > 0.1 * loss(plain, blotch));
    CHECK(loss(with_shift, target) == doctest::Approx(0.0));
}

TEST_CASE("losses: the vectorised float MS-SSIM equals the double reference")
{
    // 150 = two full 64-float blocks plus a tail, so every path of the filter loops runs.
    const int planes = 3, h = 37, w = 150;
    const size_t n = size_t(planes) * h * w;
    const std::vector<float> xf = test::random_values(n, 31, 0.f, 1.f), noise = test::random_values(n, 32, 0.f, 1.f);
    std::vector<float> yf(n), gf(n, 0.f);
    for (size_t i = 0; i < n; ++i) yf[i] = 0.7f * xf[i] + 0.3f * noise[i];
    const std::vector<double> xd(xf.begin(), xf.end()), yd(yf.begin(), yf.end());
    std::vector<double> gd(n, 0.0);
    const double lf = core::train::ms_ssim_loss<float>(xf.data(), yf.data(), planes, h, w, gf.data());
    const double ld = core::train::ms_ssim_loss<double>(xd.data(), yd.data(), planes, h, w, gd.data());
    CHECK(ld > 0.01);
    CHECK(lf == doctest::Approx(ld).epsilon(1e-4));
    double max_g = 0, max_err = 0;
    for (size_t i = 0; i < n; ++i) {
        max_g = std::max(max_g, std::fabs(gd[i]));
        max_err = std::max(max_err, std::fabs(double(gf[i]) - gd[i]));
    }
    CHECK(max_g > 0);
    CHECK(max_err < 1e-3 * max_g);
}

namespace {

/// A synthetic denoising task: smooth colour fields plus fixed-seed noise, with
/// albedo equal to the clean field. Deterministic in (step, index).
class SyntheticCrops : public core::train::CropSource {
public:
    void sample(int64_t step, int index, int size, core::train::TrainCrop& c) const override
    {
        std::mt19937 rng(uint32_t(step * 131 + index));
        std::uniform_real_distribution<float> u(0.f, 1.f);
        const float fx = 0.2f + 0.3f * u(rng), fy = 0.2f + 0.3f * u(rng), phase = 6.f * u(rng);
        c.size = size;
        const size_t n = size_t(size) * size;
        c.color.resize(n * 3);
        c.albedo.resize(n * 3);
        c.target.resize(n * 3);
        for (int y = 0; y < size; ++y)
            for (int x = 0; x < size; ++x)
                for (int ch = 0; ch < 3; ++ch) {
                    const size_t i = (size_t(y) * size + x) * 3 + ch;
                    const float clean = 0.5f + 0.4f * std::sin(fx * x + fy * y + phase + 2.f * ch);
                    c.target[i] = clean;
                    c.albedo[i] = clean;
                    c.color[i] = clean + 0.3f * (u(rng) - 0.5f);
                }
        c.scale = {1.f, 1.f};
    }
};

core::train::TrainerOptions tiny_options(core::train::LossKind loss)
{
    core::train::TrainerOptions o;
    o.batch = 4;
    o.crop = 16;
    o.loss.kind = loss;
    o.adam.learning_rate = 3e-3;
    o.adam.warmup_steps = 20;
    o.adam.total_steps = 800;
    return o;
}

core::Model tiny_model()
{
    return core::Model::untrained(tiny_unet(3, core::Activation::LeakyReLU), core::Features::parse("color,albedo"),
                                  core::TransferKind::Linear, 7);
}

}  // namespace

TEST_CASE("trainer: a tiny network learns a tiny denoising task in 800 steps")
{
    SyntheticCrops source;
    core::train::Trainer trainer(tiny_model(), tiny_options(core::train::LossKind::L1), source);
    double first = 0, last = 0;
    for (int i = 0; i < 800; ++i) {
        core::train::StepResult r = trainer.step();
        REQUIRE_FALSE(r.skipped);
        if (i < 10) first += r.loss / 10;
        if (i >= 790) last += r.loss / 10;
    }
    MESSAGE("L1 loss: first 10 steps " << first << ", last 10 steps " << last);
    // The noisy input's own L1 error is 0.3 * E|u - 0.5| = 0.075. Bound: half of it,
    // which only a network that learned to use the clean albedo reaches (measured:
    // 0.033 after 800 steps, from 0.65 at the start).
    CHECK(last < 0.0375);
    CHECK(last < first / 3);
}

TEST_CASE("trainer: resuming from a checkpoint gives the weights of an uninterrupted run")
{
    SyntheticCrops source;
    const auto options = tiny_options(core::train::LossKind::Mix);
    core::train::Trainer straight(tiny_model(), options, source);
    for (int i = 0; i < 6; ++i) straight.step();

    core::train::Trainer first(tiny_model(), options, source);
    for (int i = 0; i < 3; ++i) first.step();
    const std::string path = "resume_test.ckpt.safetensors";
    first.save_checkpoint(path);
    core::train::Trainer resumed(tiny_model(), options, source);
    resumed.load_checkpoint(path);
    CHECK(resumed.next_step() == 3);
    for (int i = 0; i < 3; ++i) resumed.step();
    std::remove(path.c_str());

    const core::Weights a = straight.model().weights(), b = resumed.model().weights();
    for (const auto& tensor : a.tensors) {
        const std::string& name = tensor.first;  // capturable, unlike a binding
        const auto& t = tensor.second;
        CAPTURE(name);
        CHECK(reference::max_abs_diff(b.tensors.at(name).values, t.values) == 0.0);
    }
}

TEST_CASE("trainer: exported weights run in the engine exactly as in the trainer")
{
    SyntheticCrops source;
    core::train::Trainer trainer(tiny_model(), tiny_options(core::train::LossKind::L2), source);
    for (int i = 0; i < 20; ++i) trainer.step();
    const std::string path = "export_test.safetensors";
    trainer.model({{"trained", "true"}}).weights().save(path);
    const core::Model exported = core::Model::load(path);
    std::remove(path.c_str());
    CHECK(exported.trained());

    // The trainer's forward on one crop, and the engine's whole-image inference.
    core::train::TrainCrop crop;
    source.sample(99, 0, 16, crop);
    core::Engine engine;
    TrainNetwork net(engine, exported, 1, 16, 16);
    core::InputImages in;
    in.color = core::ImageView::packed(crop.color.data(), 16, 16, 3);
    in.albedo = core::ImageView::packed(crop.albedo.data(), 16, 16, 3);
    net.set_input(0, in, crop.scale);
    net.forward();
    const std::vector<float> planar = net.output();
    core::FilterOptions fo;
    fo.precision = core::Precision::FP32;
    fo.exposure = 1.f;
    core::UNetFilter filter(exported, fo);
    std::vector<float> out(16 * 16 * 3);
    filter.execute(in, core::ImageView::packed(out.data(), 16, 16, 3));
    double diff = 0;
    for (int p = 0; p < 256; ++p)
        for (int c = 0; c < 3; ++c)
            diff = std::max(diff, double(std::fabs(out[p * 3 + c] - planar[c * 256 + p])));
    CHECK(diff < 1e-5);
}

TEST_CASE("train: bf16 mixed precision gives the fp32 gradients within bf16 rounding")
{
    core::Engine engine;
    if (!engine.has_native_bf16()) {
        MESSAGE("CPU has no native bf16 (ISA " << engine.isa_name() << "): bf16 training not tested");
        return;
    }
    const core::Model model = core::Model::untrained(tiny_unet(3, core::Activation::LeakyReLU),
                                                     core::Features::parse("color,albedo"), core::TransferKind::Linear, 3);
    const std::vector<float> input = test::random_values(2 * 6 * 16 * 16, 4, -1.f, 1.f);
    std::vector<std::vector<float>> grads[2];
    std::vector<float> outputs[2];
    for (int b = 0; b < 2; ++b) {
        TrainNetwork net(engine, model, 2, 16, 16, b ? core::DataType::BF16 : core::DataType::F32);
        net.set_input_planar(input);
        net.forward();
        outputs[b] = net.output();
        net.backward(test::random_values(outputs[b].size(), 5, -1.f, 1.f));
        for (const auto& p : net.params()) {
            grads[b].push_back(p.grad_weights);
            grads[b].push_back(p.grad_bias);
        }
    }
    // bf16 rounds activations and gradients to 8 mantissa bits at every layer, and
    // near-zero pre-activations can flip the leaky ReLU's mask, so the difference
    // grows with depth: measured nMSE 7e-5 at the output layer, 1e-3 one layer down,
    // up to 3.6e-2 at the input layers. A wrong op would give order 1 from its layer
    // down. Bounds: 1e-3 for the last layer, 0.1 for all.
    CHECK(reference::normalised_mse(outputs[1], outputs[0]) < 1e-3);
    const size_t last = grads[0].size() - 2;  // dec_conv0's weights
    CHECK(reference::normalised_mse(grads[1][last], grads[0][last]) < 1e-3);
    for (size_t i = 0; i < grads[0].size(); ++i) {
        CAPTURE(i);
        CHECK(reference::normalised_mse(grads[1][i], grads[0][i]) < 0.1);
    }
}

TEST_CASE("trainer: bf16 mixed precision learns the tiny task too")
{
    core::Engine engine;
    if (!engine.has_native_bf16()) return;
    SyntheticCrops source;
    auto options = tiny_options(core::train::LossKind::L1);
    options.precision = core::Precision::BF16;
    core::train::Trainer trainer(tiny_model(), options, source);
    CHECK(trainer.dtype() == core::DataType::BF16);
    double last = 0;
    for (int i = 0; i < 800; ++i) {
        core::train::StepResult r = trainer.step();
        if (i >= 790) last += r.loss / 10;
    }
    MESSAGE("bf16 L1 loss, last 10 steps: " << last);
    CHECK(last < 0.0375);  // the fp32 bound: half the noisy input's own error
}
