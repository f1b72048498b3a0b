// SPDX-License-Identifier: Apache-2.0
#include "core/engine/engine.h"

#include "core/util/error.h"

#include <omp.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <mutex>

namespace specden::core {

const char* name_of(Precision p)
{
    switch (p) {
    case Precision::Auto: return "auto";
    case Precision::FP32: return "fp32";
    case Precision::BF16: return "bf16";
    }
    return "?";
}

Precision parse_precision(const std::string& text)
{
    std::string t = text;
    std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return std::tolower(c); });
    if (t == "auto") return Precision::Auto;
    if (t == "fp32" || t == "f32" || t == "float") return Precision::FP32;
    if (t == "bf16") return Precision::BF16;
    SPECDEN_ERROR("unknown precision \"", text, "\" (expected auto, fp32 or bf16)");
}

Engine::Engine() : m_engine(dnnl::engine::kind::cpu, 0), m_stream(m_engine)
{
    using isa = dnnl::cpu_isa;
    isa cpu = dnnl::get_effective_cpu_isa();
    // nChw16c matches a 512-bit register of fp32; AVX2 and older prefer 8.
    bool avx512 = cpu == isa::avx512_core || cpu == isa::avx512_core_vnni ||
                  cpu == isa::avx512_core_bf16 || cpu == isa::avx512_core_amx ||
                  cpu == isa::avx512_mic || cpu == isa::avx512_mic_4ops;
    m_block = avx512 ? 16 : 8;
    m_native_bf16 = cpu == isa::avx512_core_bf16 || cpu == isa::avx512_core_amx;
}

std::string Engine::isa_name() const
{
    using isa = dnnl::cpu_isa;
    switch (dnnl::get_effective_cpu_isa()) {
    case isa::sse41: return "sse41";
    case isa::avx: return "avx";
    case isa::avx2: return "avx2";
    case isa::avx2_vnni: return "avx2_vnni";
    case isa::avx512_core: return "avx512_core";
    case isa::avx512_core_vnni: return "avx512_core_vnni";
    case isa::avx512_core_bf16: return "avx512_core_bf16";
    case isa::avx512_core_amx: return "avx512_core_amx";
    default: return "other";
    }
}

std::string onednn_version()
{
    const dnnl_version_t* v = dnnl::version();
    return std::to_string(v->major) + "." + std::to_string(v->minor) + "." + std::to_string(v->patch);
}

DataType Engine::resolve(Precision p) const
{
    switch (p) {
    case Precision::FP32: return DataType::F32;
    case Precision::BF16:
        if (!m_native_bf16)
            SPECDEN_ERROR("precision bf16 was requested but this CPU (oneDNN ISA ", isa_name(),
                          ") has no native bf16; use fp32 or auto");
        return DataType::BF16;
    case Precision::Auto: return precision_probe().choice;
    }
    return DataType::F32;
}

namespace {

/// One convolution forward in one data type, built once and timed run by run.
class ConvTimer {
public:
    ConvTimer(const dnnl::engine& engine, dnnl::memory::data_type dt, int block)
    {
        using namespace dnnl;
        const memory::dim n = 1, c = 64, hw = 48;
        const auto tag = block == 16 ? memory::format_tag::nChw16c : memory::format_tag::nChw8c;
        const memory::desc src({n, c, hw, hw}, dt, tag), dst({n, c, hw, hw}, dt, tag);
        const memory::desc weights({c, c, 3, 3}, dt, memory::format_tag::any);
        const memory::desc bias({c}, memory::data_type::f32, memory::format_tag::x);
        const convolution_forward::desc d(prop_kind::forward_inference, algorithm::convolution_direct, src,
                                          weights, bias, dst, {1, 1}, {1, 1}, {1, 1});
        const convolution_forward::primitive_desc pd(d, engine);
        m_conv = convolution_forward(pd);
        m_src = memory(pd.src_desc(), engine);
        m_weights = memory(pd.weights_desc(), engine);
        m_bias = memory(pd.bias_desc(), engine);
        m_dst = memory(pd.dst_desc(), engine);
        // Zeros are as fast as any values for these kernels, and need no conversion.
        for (memory* m : {&m_src, &m_weights, &m_bias})
            std::memset(m->get_data_handle(), 0, m->get_desc().get_size());
    }

    double run_ms(dnnl::stream& stream)
    {
        const auto t0 = std::chrono::steady_clock::now();
        m_conv.execute(stream, {{DNNL_ARG_SRC, m_src}, {DNNL_ARG_WEIGHTS, m_weights}, {DNNL_ARG_BIAS, m_bias},
                                {DNNL_ARG_DST, m_dst}});
        stream.wait();
        return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    }

private:
    dnnl::convolution_forward m_conv;
    dnnl::memory m_src, m_weights, m_bias, m_dst;
};

}  // namespace

const PrecisionProbe& Engine::precision_probe() const
{
    static PrecisionProbe probe;
    static std::once_flag once;
    std::call_once(once, [this] {
        if (!m_native_bf16) return;
        // One thread and a small layer: each run fits in a scheduler slice, so the best of
        // several is the kernel's own speed even while other work holds the cores (a
        // training job, a compile), where a run on every core waits for the slowest one.
        ThreadCountGuard one_thread(1);
        dnnl::stream stream(m_engine);
        ConvTimer fp32(m_engine, dnnl::memory::data_type::f32, m_block);
        ConvTimer bf16(m_engine, dnnl::memory::data_type::bf16, m_block);
        fp32.run_ms(stream);  // the first runs warm caches and the JIT
        bf16.run_ms(stream);
        // Alternating runs, best of each: load that comes and goes slows both alike
        // instead of whichever ran second.
        probe.fp32_ms = probe.bf16_ms = 1e30;
        for (int round = 0; round < 12; ++round) {
            probe.fp32_ms = std::min(probe.fp32_ms, fp32.run_ms(stream));
            probe.bf16_ms = std::min(probe.bf16_ms, bf16.run_ms(stream));
        }
        probe.measured = true;
        // bf16 rounds activations: worth it only where it is clearly faster.
        probe.choice = probe.bf16_ms < 0.9 * probe.fp32_ms ? DataType::BF16 : DataType::F32;
    });
    return probe;
}

std::string PrecisionProbe::summary() const
{
    if (!measured) return "precision auto: fp32 (no native bf16 on this CPU)";
    char buf[160];
    std::snprintf(buf, sizeof buf, "precision auto: %s (a 64-channel 3x3 conv on 48x48, one thread, took %.2f ms fp32, %.2f ms bf16)",
                  name_of(choice), fp32_ms, bf16_ms);
    return buf;
}

ThreadCountGuard::ThreadCountGuard(int nthreads) : m_previous(omp_get_max_threads())
{
    omp_set_num_threads(nthreads > 0 ? nthreads : omp_get_num_procs());
}

ThreadCountGuard::~ThreadCountGuard() { omp_set_num_threads(m_previous); }

}  // namespace specden::core
