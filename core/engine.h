// SPDX-License-Identifier: Apache-2.0
// The oneDNN CPU engine and stream, and the choice of precision for this CPU.
#pragma once

#include "tensor_desc.h"

#include <oneapi/dnnl/dnnl.hpp>

#include <string>

namespace specden::core {

/// Auto picks bf16 where the CPU has native bf16 dot products (avx512_bf16 or AMX),
/// so that oneDNN runs bf16 kernels with fp32 accumulation; FP32 always works.
enum class Precision { Auto, FP32, BF16 };

const char* name_of(Precision p);
/// Parses "auto", "fp32"/"f32", "bf16"; throws specden::Error naming the value.
Precision parse_precision(const std::string& text);

class Engine {
public:
    Engine();

    const dnnl::engine& dnnl_engine() const { return m_engine; }
    dnnl::stream& stream() { return m_stream; }

    /// Channel block of the activation layout oneDNN's kernels prefer on this ISA.
    int channel_block() const { return m_block; }
    bool has_native_bf16() const { return m_native_bf16; }
    /// oneDNN's name for the instruction set it dispatches to.
    std::string isa_name() const;

    /// Resolves Auto; asking for BF16 on a CPU without it throws specden::Error.
    DataType resolve(Precision p) const;

private:
    dnnl::engine m_engine;
    dnnl::stream m_stream;
    int m_block = 16;
    bool m_native_bf16 = false;
};

/// Applies a thread count to OpenMP, which Debian's oneDNN runs on, and restores
/// the caller's setting when it goes out of scope. 0 means all cores.
class ThreadCountGuard {
public:
    explicit ThreadCountGuard(int nthreads);
    ~ThreadCountGuard();
    ThreadCountGuard(const ThreadCountGuard&) = delete;
    ThreadCountGuard& operator=(const ThreadCountGuard&) = delete;

private:
    int m_previous;
};

}  // namespace specden::core
