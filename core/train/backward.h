// SPDX-License-Identifier: Apache-2.0
// Backward passes of the engine's ops, each a oneDNN primitive built against the
// forward primitive it differentiates.
#pragma once

#include "core/engine/conv.h"
#include "core/engine/pool.h"
#include "core/engine/upsample.h"

#include <vector>

namespace specden::core::train {

/// Gradient of a Conv with its fused activation: eltwise backward (from the conv's
/// output, which for (leaky) ReLU with a non-negative slope has the sign of its
/// input), then backward data and backward weights/bias.
class ConvBackward {
public:
    ConvBackward(const Conv& fwd, Engine& engine, bool need_diff_src);

    size_t scratch_byte_size() const;

    /// `diff_dst` (gradient of the conv's output) is overwritten with the gradient of
    /// its pre-activation. Writes `diff_src` when given (bound by the caller), and
    /// the logical OIHW weight and bias gradients.
    void execute(Engine& engine, const Tensor& src, const Tensor& dst, const Tensor& diff_dst,
                 const Tensor* diff_src, void* scratch, std::vector<float>& grad_weights,
                 std::vector<float>& grad_bias);

private:
    const Conv& m_fwd;
    bool m_has_activation;
    dnnl::eltwise_backward::primitive_desc m_act_pd;
    dnnl::convolution_backward_data::primitive_desc m_data_pd;
    dnnl::convolution_backward_weights::primitive_desc m_weights_pd;
    dnnl::memory m_data_weights, m_diff_weights, m_diff_bias;
    bool m_need_diff_src;
};

class PoolBackward {
public:
    PoolBackward(const Pool& fwd, const TensorDesc& src, Engine& engine);
    size_t scratch_byte_size() const { return m_pd.scratchpad_desc().get_size(); }
    void execute(Engine& engine, const Tensor& diff_dst, const Tensor& diff_src, void* scratch);

private:
    const Pool& m_fwd;
    dnnl::pooling_backward::primitive_desc m_pd;
};

/// Nearest upsample backward: each source pixel receives the sum of its 4 copies.
class UpsampleBackward {
public:
    UpsampleBackward(const Upsample& fwd, const TensorDesc& src, Engine& engine);
    size_t scratch_byte_size() const { return m_pd.scratchpad_desc().get_size(); }
    void execute(Engine& engine, const Tensor& diff_dst, const Tensor& diff_src, void* scratch);

private:
    dnnl::resampling_backward::primitive_desc m_pd;
};

}  // namespace specden::core::train
