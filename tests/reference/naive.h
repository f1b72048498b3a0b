// SPDX-License-Identifier: Apache-2.0
// Naive reference ops on planar CHW floats: plain loops, no oneDNN, no SIMD,
// written to be checked by reading.
#pragma once

#include "core/engine/conv.h"
#include "core/networks/unet.h"
#include "core/networks/weights.h"

#include <vector>

namespace specden::reference {

/// A CHW float tensor.
struct Chw {
    int c = 0, h = 0, w = 0;
    std::vector<float> v;

    Chw() = default;
    Chw(int c_, int h_, int w_) : c(c_), h(h_), w(w_), v(size_t(c_) * h_ * w_, 0.f) {}
    float& at(int ch, int y, int x) { return v[(size_t(ch) * h + y) * w + x]; }
    float at(int ch, int y, int x) const { return v[(size_t(ch) * h + y) * w + x]; }
};

/// 3x3 convolution, zero padding 1, weights OIHW, then the activation.
Chw conv3x3(const Chw& src, const std::vector<float>& weights_oihw,
            const std::vector<float>& bias, int out_channels, core::Activation act, float slope);
Chw maxpool2x2(const Chw& src);
Chw upsample2x(const Chw& src);
Chw concat(const Chw& a, const Chw& b);

/// The builder interface of core::build_unet on naive ops: the same architecture,
/// executed by the loops above, with weights from `weights`.
struct NaiveUNet {
    const core::Weights& weights;
    std::vector<Chw> tensors;

    int add_conv(const std::string& name, int src, int channels, core::Activation act, float slope);
    int add_pool(const std::string& name, int src);
    int add_upsample(const std::string& name, int src);
    int add_concat(int a, int b);
};

/// Runs the U-Net on a network-space input whose size is a multiple of its alignment.
Chw unet_forward(const core::UNetDesc& desc, const core::Weights& weights, const Chw& input);

/// Normalised MSE: squared error over squared signal, scale-free for HDR values.
double normalised_mse(const std::vector<float>& got, const std::vector<float>& want);
double max_abs_diff(const std::vector<float>& got, const std::vector<float>& want);

}  // namespace specden::reference
