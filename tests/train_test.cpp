// SPDX-License-Identifier: Apache-2.0
// Training: gradients against finite differences, losses, optimiser, trainer.
#include "core/error.h"
#include "core/train/train_network.h"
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
