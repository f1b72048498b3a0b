// SPDX-License-Identifier: Apache-2.0
// 3x3 convolution with bias and a fused activation.
#pragma once

#include "core/engine/op.h"

#include <vector>

namespace specden::core {

enum class Activation { None, ReLU, LeakyReLU };

struct ConvDesc {
    std::string name;
    TensorDesc src;
    /// Logical channels of each block-padded segment of src, in order; more than one
    /// when src is a channel concatenation.
    std::vector<int> src_segments;
    int dst_channels = 0;  ///< logical output channels
    Activation activation = Activation::None;
    float slope = 0.f;  ///< negative slope of LeakyReLU
    /// Logical weights, OIHW [dst_channels][sum(src_segments)][3][3], and bias.
    const std::vector<float>* weights_oihw = nullptr;
    const std::vector<float>* bias = nullptr;
    /// forward_training, so that backward primitives can be built against it.
    bool training = false;
};

class Conv : public Op {
public:
    explicit Conv(const ConvDesc& desc, Engine& engine);

    TensorDesc dst_desc() const override { return m_dst_desc; }
    size_t scratch_byte_size() const override;
    double flops() const override;
    double executed_flops() const override;
    std::string impl_info() const override { return m_pd.impl_info_str(); }

    void finalize(Engine& engine) override;
    void execute(Engine& engine) override;

    /// Replaces the weights (logical OIHW and bias, as in ConvDesc): pads and
    /// reorders them once. finalize() uses it; training calls it after each step.
    void set_weights(const std::vector<float>& weights_oihw, const std::vector<float>& bias,
                     Engine& engine);

    const ConvDesc& desc() const { return m_desc; }
    const dnnl::convolution_forward::primitive_desc& pd() const { return m_pd; }
    const dnnl::memory& weights_memory() const { return m_weights; }
    /// Logical input channel of each padded input channel, -1 for padding.
    std::vector<int> logical_of_padded_input() const;

private:
    ConvDesc m_desc;
    TensorDesc m_dst_desc;
    dnnl::convolution_forward::primitive_desc m_pd;
    dnnl::convolution_forward m_prim;
    dnnl::memory m_weights, m_bias;
};

}  // namespace specden::core
