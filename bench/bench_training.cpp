// SPDX-License-Identifier: Apache-2.0
// bench_training: training throughput of a network (default srd) at crop 128 and
// batch 8, as a ratio to one large 3x3 convolution's forward + backward (data and
// weights) timed in the same run. Usage: bench_training [srd|balanced] [steps]
#include "core/engine/conv.h"
#include "core/train/backward.h"
#include "core/train/trainer.h"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <string>

using namespace specden::core;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t0)
{
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// Random crops; the data path is not what this measures.
class RandomCrops : public train::CropSource {
public:
    void sample(int64_t step, int index, int size, train::TrainCrop& c) const override
    {
        std::mt19937 rng(uint32_t(step * 7919 + index));
        std::uniform_real_distribution<float> u(0.f, 1.f);
        const size_t n = size_t(size) * size;
        c.size = size;
        for (auto* v : {&c.color, &c.albedo, &c.normal, &c.target}) {
            v->resize(n * 3);
            for (float& x : *v) x = u(rng);
        }
        c.depth.resize(n);
        for (float& x : c.depth) x = u(rng);
        c.scale = {1.f, 1.f};
    }
};

/// Forward, backward data and backward weights of one 64 -> 64 conv on the batch.
double conv_peak_gflops(int batch, int size, DataType dt)
{
    Engine engine;
    const int c = 64, block = engine.channel_block();
    std::vector<float> w(size_t(c) * c * 9, 0.01f), b(c, 0.f), gw(w.size()), gb(c);
    ConvDesc d;
    d.name = "peak_conv";
    d.src = {c, size, size, dt, block, batch};
    d.src_segments = {c};
    d.dst_channels = c;
    d.activation = Activation::ReLU;
    d.weights_oihw = &w;
    d.bias = &b;
    d.training = true;
    Conv conv(d, engine);
    train::ConvBackward bwd(conv, engine, true);
    // Buffers sized for fp32 serve bf16 too; the values only need to be finite.
    const size_t n = d.src.image_size() * size_t(batch);
    std::vector<float> src(n, 0.f), dst(n), dsrc(n), ddst(n, 0.f);
    std::vector<float> scratch(std::max(conv.scratch_byte_size(), bwd.scratch_byte_size()) / 4 + 16);
    conv.bind({{d.src, src.data()}}, {conv.dst_desc(), dst.data()}, scratch.data());
    conv.finalize(engine);
    Tensor ts{d.src, src.data()}, td{conv.dst_desc(), dst.data()}, tdd{conv.dst_desc(), ddst.data()},
        tds{d.src, dsrc.data()};
    auto run = [&] {
        conv.execute(engine);
        bwd.execute(engine, ts, td, tdd, &tds, scratch.data(), gw, gb);
        engine.stream().wait();
    };
    run();
    std::vector<double> t;
    double total = 0;
    while (total < 1.0 || t.size() < 3) {
        auto t0 = Clock::now();
        run();
        t.push_back(seconds_since(t0));
        total += t.back();
    }
    std::sort(t.begin(), t.end());
    return 3 * conv.flops() / t[t.size() / 2] * 1e-9;
}

}  // namespace

int main(int argc, char** argv)
{
    const std::string net = argc > 1 ? argv[1] : "srd";
    const int steps = argc > 2 ? std::atoi(argv[2]) : 10;
    const int batch = 8, crop = 128;
    Engine engine;
    std::printf("# bench_training: %d threads, oneDNN ISA %s, %s, batch %d, crop %d\n", omp_get_max_threads(),
                engine.isa_name().c_str(), net.c_str(), batch, crop);
    std::vector<DataType> precisions{DataType::F32};
    if (engine.has_native_bf16())
        precisions.push_back(DataType::BF16);
    std::string table = "\n| network | precision | ms/step | samples/s | GFLOP/s | conv fwd+bwd peak | ratio | of which loss |\n"
                        "|---|---|---|---|---|---|---|---|\n";
    for (DataType dt : precisions) {
        const double peak = conv_peak_gflops(batch, crop, dt);
        Model model = Model::untrained(UNetDesc::by_name(net), Features::all(), TransferKind::PU, 1);
        RandomCrops source;
        train::TrainerOptions o;
        o.batch = batch;
        o.crop = crop;
        o.loss.kind = train::LossKind::Mix;
        o.precision = dt == DataType::BF16 ? Precision::BF16 : Precision::FP32;
        o.adam.total_steps = steps + 1;
        train::Trainer trainer(model, o, source);
        trainer.step();  // warm-up
        std::vector<double> t;
        for (int i = 0; i < steps; ++i)
            t.push_back(trainer.step().seconds);
        std::sort(t.begin(), t.end());
        const double step_s = t[t.size() / 2];
        // Forward + backward data + backward weights: three passes of the forward FLOPs.
        const double gflops = 3 * trainer.forward_flops_per_step() / step_s * 1e-9;
        // The loss alone on the same batch, to show where a step's time goes.
        std::vector<float> x(size_t(batch) * 3 * crop * crop, 0.4f), y(x.size(), 0.5f), g(x.size());
        for (size_t i = 0; i < x.size(); ++i) x[i] += 0.1f * float(i % 7) / 7.f;
        train::loss_and_gradient(o.loss, x.data(), y.data(), batch, crop, crop, g.data());
        auto t0 = Clock::now();
        train::loss_and_gradient(o.loss, x.data(), y.data(), batch, crop, crop, g.data());
        const double loss_s = seconds_since(t0);
        std::printf("{\"net\":\"%s\",\"batch\":%d,\"crop\":%d,\"precision\":\"%s\",\"step_ms\":%.1f,"
                    "\"samples_s\":%.2f,\"gflops\":%.1f,\"conv_peak_gflops\":%.1f,\"ratio\":%.3f,\"loss_ms\":%.1f}\n",
                    net.c_str(), batch, crop, name_of(dt), step_s * 1e3, batch / step_s, gflops, peak, gflops / peak,
                    loss_s * 1e3);
        char row[256];
        std::snprintf(row, sizeof row, "| %s | %s | %.0f | %.1f | %.1f | %.1f | %.0f%% | %.0f ms |\n", net.c_str(),
                      name_of(dt), step_s * 1e3, batch / step_s, gflops, peak, 100 * gflops / peak, loss_s * 1e3);
        table += row;
    }
    std::fputs(table.c_str(), stdout);
    return 0;
}
