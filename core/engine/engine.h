// SPDX-License-Identifier: Apache-2.0
// The oneDNN CPU engine and stream, and the choice of precision for this CPU.
#pragma once

#include "core/engine/tensor_desc.h"

#include <oneapi/dnnl/dnnl.hpp>

#include <string>

namespace specden::core {

/// Auto picks bf16 where the CPU has native bf16 dot products (avx512_bf16 or AMX)
/// and bf16 measured faster than fp32 here (see PrecisionProbe): some CPUs with bf16
/// run oneDNN 2.6's bf16 kernels slower than its fp32 ones. FP32 always works.
enum class Precision { Auto, FP32, BF16 };

/// What Auto measured, once per process: the same small convolution (64 -> 64
/// channels, 3x3, 48 x 48 px, the network's typical layer) timed in each precision,
/// best of alternating runs on one thread.
struct PrecisionProbe {
    bool measured = false;  ///< false where the CPU has no bf16: fp32 without a probe
    double fp32_ms = 0, bf16_ms = 0;
    DataType choice = DataType::F32;
    std::string summary() const;
};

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

    /// Resolves Auto (by the process's PrecisionProbe); asking for BF16 on a CPU
    /// without it throws specden::Error.
    DataType resolve(Precision p) const;
    /// Runs the probe at its first call in the process, then returns its result.
    const PrecisionProbe& precision_probe() const;

private:
    dnnl::engine m_engine;
    dnnl::stream m_stream;
    int m_block = 16;
    bool m_native_bf16 = false;
};

/// The oneDNN library's version, as the running library reports it ("2.6.3").
std::string onednn_version();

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
