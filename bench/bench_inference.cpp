// SPDX-License-Identifier: Apache-2.0
// bench_inference: whole-network throughput of srd, balanced and fast at 720p and 4K, in
// fp32 and bf16, as ratios to one large 3x3 oneDNN convolution timed in the same run.
//
// Each case runs in a child process (this program re-executed with --case), so the
// peak RSS it reports is that case's alone. Usage: bench_inference [NAME_FILTER]
#include "core/engine/conv.h"
#include "core/networks/unet_filter.h"

#include <omp.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <random>
#include <string>
#include <vector>

using namespace specden::core;
using Clock = std::chrono::steady_clock;

namespace {

struct Timing {
    double median_s, min_s;
    int runs;
};

/// Warm up once, then repeat for at least `min_total_s` (and 3 runs).
template <class F>
Timing time_it(F&& f, double min_total_s = 0.5)
{
    f();
    std::vector<double> t;
    double total = 0;
    while (total < min_total_s || t.size() < 3) {
        auto t0 = Clock::now();
        f();
        double s = std::chrono::duration<double>(Clock::now() - t0).count();
        t.push_back(s);
        total += s;
    }
    std::sort(t.begin(), t.end());
    return {t[t.size() / 2], t.front(), int(t.size())};
}

double peak_rss_mib()
{
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return double(u.ru_maxrss) / 1024.0;  // KiB on Linux
}

DataType dtype_of(const std::string& p) { return p == "bf16" ? DataType::BF16 : DataType::F32; }

/// One large 3x3 convolution, 64 -> 64 channels at 1280x720: the shape of the
/// full-resolution layers, so the best a network of such layers could reach.
int run_peak(const std::string& precision)
{
    Engine engine;
    const DataType dt = dtype_of(precision);
    const int c = 64, h = 720, w = 1280, block = engine.channel_block();
    std::vector<float> weights(size_t(c) * c * 9, 0.01f), bias(c, 0.f);
    ConvDesc d;
    d.name = "peak_conv";
    d.src = {c, h, w, dt, block};
    d.src_segments = {c};
    d.dst_channels = c;
    d.activation = Activation::ReLU;
    d.weights_oihw = &weights;
    d.bias = &bias;
    Conv conv(d, engine);
    std::vector<char> src(d.src.byte_size() + 64), dst(conv.dst_desc().byte_size() + 64),
        scratch(conv.scratch_byte_size() + 64);
    std::fill(src.begin(), src.end(), 0);
    conv.bind({{d.src, src.data()}}, {conv.dst_desc(), dst.data()}, scratch.data());
    conv.finalize(engine);
    Timing t = time_it([&] {
        conv.execute(engine);
        engine.stream().wait();
    });
    std::printf("{\"peak\":\"%s\",\"gflops\":%.2f,\"ms\":%.2f,\"impl\":\"%s\"}\n", precision.c_str(),
                conv.flops() / t.median_s * 1e-9, t.median_s * 1e3, conv.impl_info().c_str());
    return 0;
}

struct Case {
    std::string net, precision;
    int width, height;
    std::string name() const
    {
        return net + "_" + std::to_string(height) + "p_" + precision;
    }
};

int run_case(const Case& c)
{
    Engine engine;
    FilterOptions opt;
    opt.precision = c.precision == "bf16" ? Precision::BF16 : Precision::FP32;
    Model model = Model::untrained(UNetDesc::by_name(c.net), Features::all(), TransferKind::PU, 1);
    UNetFilter filter(model, opt);

    const size_t n = size_t(c.width) * c.height;
    std::mt19937 rng(1);
    auto fill = [&](size_t count, float lo, float hi) {
        std::vector<float> v(count);
        for (float& x : v) x = lo + (hi - lo) * float(rng()) / 4294967296.f;
        return v;
    };
    std::vector<float> color = fill(n * 3, 0.f, 4.f), albedo = fill(n * 3, 0.f, 1.f),
                       normal = fill(n * 3, -1.f, 1.f), depth = fill(n, 1.f, 10.f),
                       out(n * 3);
    InputImages in;
    in.color = ImageView::packed(color.data(), c.width, c.height, 3);
    in.albedo = ImageView::packed(albedo.data(), c.width, c.height, 3);
    in.normal = ImageView::packed(normal.data(), c.width, c.height, 3);
    in.depth = ImageView::packed(depth.data(), c.width, c.height, 1);
    const ImageView dst = ImageView::packed(out.data(), c.width, c.height, 3);

    FilterReport report;
    Timing t = time_it([&] { report = filter.execute(in, dst); });
    // Useful work: the logical FLOPs of the network on the whole (padded) image once,
    // without the overlap that tiles recompute.
    Network paper(engine, dtype_of(c.precision), model.weights());
    TensorId i = paper.add_input(round_up(c.height, 16), round_up(c.width, 16), Features::all(),
                                 TransferKind::PU);
    paper.add_output(build_unet(paper, model.net(), i), TransferKind::PU);
    const double useful = paper.flops();

    std::string conv_impl;
    for (const auto& k : report.kernels)
        if (k.rfind("conv:", 0) == 0) conv_impl = k;
    std::printf("{\"case\":\"%s\",\"net\":\"%s\",\"width\":%d,\"height\":%d,\"precision\":\"%s\","
                "\"threads\":%d,\"isa\":\"%s\",\"ms\":%.1f,\"min_ms\":%.1f,\"runs\":%d,"
                "\"mpix_s\":%.3f,\"gflop\":%.1f,\"gflops\":%.2f,\"exec_gflops\":%.2f,"
                "\"tiles\":%d,\"tile\":\"%dx%d\",\"arena_mib\":%.0f,\"peak_rss_mib\":%.0f,"
                "\"kernels\":\"%s\"}\n",
                c.name().c_str(), c.net.c_str(), c.width, c.height, c.precision.c_str(),
                omp_get_max_threads(), engine.isa_name().c_str(), t.median_s * 1e3, t.min_s * 1e3,
                t.runs, double(n) / t.median_s * 1e-6, useful * 1e-9, useful / t.median_s * 1e-9,
                report.executed_flops / t.median_s * 1e-9, report.tile_count, report.tile_width,
                report.tile_height, double(report.arena_bytes) / (1 << 20), peak_rss_mib(),
                conv_impl.c_str());
    return 0;
}

/// Runs this program with `args` and returns its standard output.
std::string run_child(const std::vector<std::string>& args)
{
    int pipefd[2];
    if (pipe(pipefd) != 0) return {};
    pid_t pid = fork();
    if (pid == 0) {
        dup2(pipefd[1], 1);
        close(pipefd[0]);
        std::vector<char*> argv;
        std::vector<std::string> owned = args;
        for (auto& a : owned) argv.push_back(a.data());
        argv.push_back(nullptr);
        execv("/proc/self/exe", argv.data());
        _exit(127);
    }
    close(pipefd[1]);
    std::string out;
    char buf[4096];
    ssize_t k;
    while ((k = read(pipefd[0], buf, sizeof buf)) > 0) out.append(buf, size_t(k));
    close(pipefd[0]);
    int status = 0;
    waitpid(pid, &status, 0);
    return out;
}

double json_number(const std::string& line, const std::string& key)
{
    auto p = line.find("\"" + key + "\":");
    return p == std::string::npos ? NAN : std::atof(line.c_str() + p + key.size() + 3);
}

std::string json_string(const std::string& line, const std::string& key)
{
    auto p = line.find("\"" + key + "\":\"");
    if (p == std::string::npos) return {};
    p += key.size() + 4;
    return line.substr(p, line.find('"', p) - p);
}

}  // namespace

int main(int argc, char** argv)
{
    if (argc >= 3 && std::string(argv[1]) == "--peak")
        return run_peak(argv[2]);
    if (argc >= 6 && std::string(argv[1]) == "--case")
        return run_case({argv[2], argv[3], std::atoi(argv[4]), std::atoi(argv[5])});

    const std::string filter = argc > 1 ? argv[1] : "";
    Engine engine;
    std::vector<std::string> precisions{"fp32"};
    if (engine.has_native_bf16())
        precisions.push_back("bf16");
    std::printf("# bench_inference: %d threads, oneDNN ISA %s\n", omp_get_max_threads(),
                engine.isa_name().c_str());

    std::map<std::string, double> peak;
    for (const auto& p : precisions) {
        std::string line = run_child({argv[0], "--peak", p});
        std::fputs(line.c_str(), stdout);
        peak[p] = json_number(line, "gflops");
    }
    struct Row { std::string line; double ratio; };
    std::vector<Row> rows;
    for (const char* net : {"srd", "balanced", "fast"})
        for (auto size : {std::pair{1280, 720}, std::pair{3840, 2160}})
            for (const auto& p : precisions) {
                Case c{net, p, size.first, size.second};
                if (!filter.empty() && c.name().find(filter) == std::string::npos)
                    continue;
                std::string line = run_child({argv[0], "--case", c.net, c.precision,
                                              std::to_string(c.width), std::to_string(c.height)});
                if (line.empty()) {
                    std::printf("{\"case\":\"%s\",\"error\":\"child failed\"}\n", c.name().c_str());
                    continue;
                }
                std::fputs(line.c_str(), stdout);
                std::fflush(stdout);
                rows.push_back({line, json_number(line, "gflops") / peak[p]});
            }

    std::printf("\n| case | ms/frame | MP/s | GFLOP | GFLOP/s | of conv peak | exec GFLOP/s | tiles | peak RSS MiB |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|\n");
    for (const Row& r : rows)
        std::printf("| %s | %.0f | %.2f | %.0f | %.1f | %.0f%% | %.1f | %.0f | %.0f |\n",
                    json_string(r.line, "case").c_str(), json_number(r.line, "ms"),
                    json_number(r.line, "mpix_s"), json_number(r.line, "gflop"),
                    json_number(r.line, "gflops"), 100 * r.ratio,
                    json_number(r.line, "exec_gflops"), json_number(r.line, "tiles"),
                    json_number(r.line, "peak_rss_mib"));
    for (const auto& [p, g] : peak)
        std::printf("\nsingle 3x3 conv peak (64->64 ch, 1280x720) %s: %.1f GFLOP/s", p.c_str(), g);
    // The preview network's point: its frame time against srd's, same run.
    for (const auto& p : precisions) {
        double srd_ms = 0, fast_ms = 0;
        for (const Row& r : rows) {
            const std::string name = json_string(r.line, "case");
            if (name == "srd_720p_" + p) srd_ms = json_number(r.line, "ms");
            if (name == "fast_720p_" + p) fast_ms = json_number(r.line, "ms");
        }
        if (srd_ms > 0 && fast_ms > 0)
            std::printf("\nfast / srd at 1280x720 %s: %.0f / %.0f ms = %.2f", p.c_str(), fast_ms, srd_ms, fast_ms / srd_ms);
    }
    std::printf("\n");
    return 0;
}
