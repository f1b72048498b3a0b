// SPDX-License-Identifier: Apache-2.0
#include "engine.h"

#include "error.h"

#include <omp.h>

#include <algorithm>
#include <cctype>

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

DataType Engine::resolve(Precision p) const
{
    switch (p) {
    case Precision::FP32: return DataType::F32;
    case Precision::BF16:
        if (!m_native_bf16)
            SPECDEN_ERROR("precision bf16 was requested but this CPU (oneDNN ISA ", isa_name(),
                          ") has no native bf16; use fp32 or auto");
        return DataType::BF16;
    case Precision::Auto: return m_native_bf16 ? DataType::BF16 : DataType::F32;
    }
    return DataType::F32;
}

ThreadCountGuard::ThreadCountGuard(int nthreads) : m_previous(omp_get_max_threads())
{
    omp_set_num_threads(nthreads > 0 ? nthreads : omp_get_num_procs());
}

ThreadCountGuard::~ThreadCountGuard() { omp_set_num_threads(m_previous); }

}  // namespace specden::core
