// SPDX-License-Identifier: Apache-2.0
// The interface every engine operation implements.
//
// Life cycle (as in Open Image Denoise's core): construct from a descriptor, which
// validates it and derives the destination; report scratch size; get bound to
// tensors planned in the arena; finalize (build the primitive, reorder weights once);
// then execute any number of times.
#pragma once

#include "core/engine/engine.h"
#include "core/engine/tensor.h"

#include <string>
#include <vector>

namespace specden::core {

class Op {
public:
    explicit Op(std::string name) : m_name(std::move(name)) {}
    virtual ~Op() = default;
    Op(const Op&) = delete;
    Op& operator=(const Op&) = delete;

    /// Stable layer name; equals the weights key prefix for layers with weights.
    const std::string& name() const { return m_name; }

    /// The tensor this op writes; an op that writes outside the arena returns {}.
    virtual TensorDesc dst_desc() const { return {}; }
    virtual bool has_dst() const { return true; }
    /// Bytes of oneDNN scratchpad this op needs; all ops share one block.
    virtual size_t scratch_byte_size() const { return 0; }
    /// Floating-point operations per execution, counting logical (unpadded) channels.
    virtual double flops() const { return 0; }
    /// Same, counting the padded channels the kernels actually compute.
    virtual double executed_flops() const { return flops(); }
    /// Which implementation runs: oneDNN's impl_info_str, or "specden" for own loops.
    virtual std::string impl_info() const { return "specden"; }

    void bind(std::vector<Tensor> srcs, Tensor dst, void* scratch)
    {
        m_srcs = std::move(srcs);
        m_dst = dst;
        m_scratch = scratch;
    }
    virtual void finalize(Engine&) {}
    virtual void execute(Engine& engine) = 0;

protected:
    /// Runs a oneDNN primitive on the bound src 0 and dst, plus the shared scratchpad.
    void execute_unary(Engine& engine, const dnnl::primitive& prim,
                       const dnnl::memory::desc& scratch_md);

    std::string m_name;
    std::vector<Tensor> m_srcs;
    Tensor m_dst;
    void* m_scratch = nullptr;
};

/// Attaches the layer name to a oneDNN failure, which otherwise names no layer.
[[noreturn]] void rethrow_dnnl(const std::string& layer, const dnnl::error& e);

}  // namespace specden::core
