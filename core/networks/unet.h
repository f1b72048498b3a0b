// SPDX-License-Identifier: Apache-2.0
// U-Net descriptions and the one function that lays out their layers.
#pragma once

#include "core/engine/conv.h"
#include "core/networks/history_blend.h"
#include "core/networks/kernel_reconstruction.h"

#include <string>
#include <vector>

namespace specden::core {

/// A U-Net with `levels()` resolutions (levels - 1 poolings), in the layer naming of
/// Open Image Denoise, which doubles as the weights keys:
///   enc_conv0, enc_conv1, pool1, enc_conv2, pool2, ... enc_conv<L-1>, pool<L-1>,
///   enc_conv<L>a, enc_conv<L>b, then per level k = L-1 .. 1: upsample, concat with
///   pool<k-1> (the input at k = 1), dec_conv<k>a, dec_conv<k>b; finally dec_conv0.
struct UNetDesc {
    std::string name = "custom";
    /// Output channels of enc_conv1 (= enc_conv0), enc_conv2, ..., enc_conv<L>a/b.
    std::vector<int> enc_channels;
    /// Output channels of dec_conv<L-1>a/b, ..., dec_conv2a/b, dec_conv1a, dec_conv1b.
    std::vector<int> dec_channels;
    Activation activation = Activation::ReLU;
    float slope = 0.f;          ///< for LeakyReLU
    bool linear_output = true;  ///< dec_conv0 without activation
    int out_channels = 3;
    /// Kernel prediction (core/kernel_reconstruction.h): 0 for a direct-prediction
    /// network, whose output is the colour; else the odd size k of the per-pixel
    /// kernels, and dec_conv0 predicts kernel_scales * k^2 logits plus
    /// kernel_scales - 1 blend weights (out_channels must be that count).
    int kernel_size = 0;
    int kernel_scales = 1;
    /// A second, wide reconstruction for chromaticity (0 scales: none), merged with
    /// the one above, which then gives luminance; its planes follow the first's.
    int kernel_chroma_size = 0;
    int kernel_chroma_scales = 0;
    bool kernel_predicting() const { return kernel_size > 0; }
    /// The temporal head (history_blend.h): 0 for none; else the odd size k of the
    /// history's kernel, and dec_conv0 predicts the estimate (3), k^2 logits and a blend
    /// weight's logit and its offset where the clamp moved the history (out_channels must be
    /// that count). Only with a history input.
    int history_kernel_size = 0;
    bool history_blend() const { return history_kernel_size > 0; }
    history::BlendDesc blend(int height, int width) const
    {
        history::BlendDesc b;
        b.kernel_size = history_kernel_size;
        b.height = height, b.width = width;
        return b;
    }
    /// What the head means, for an image of height x width in `transfer`'s encoding.
    kernel::ReconstructionDesc reconstruction(int height, int width, TransferKind transfer) const
    {
        return {kernel_size, kernel_scales, height, width, 3, transfer, kernel_chroma_size, kernel_chroma_scales};
    }
    /// The output channels a kernel-predicting head needs.
    int kernel_head_channels() const { return reconstruction(1, 1, TransferKind::Linear).head_channels(); }

    /// Chaitanya et al. 2017's direct-prediction autoencoder without recurrence:
    /// channels grow by 4/3 per level, leaky ReLU 0.1, decoder mirrors the encoder.
    static UNetDesc srd();
    /// A general Monte Carlo denoiser shaped like Open Image Denoise's default U-Net.
    static UNetDesc balanced();
    /// A preview network with a quarter of srd's FLOPs per pixel (mode "fast").
    static UNetDesc fast();
    /// balanced()'s backbone predicting 5 x 5 kernels at three scales (full, 1/2, 1/4).
    static UNetDesc balanced_kernel();
    /// balanced()'s backbone predicting two reconstructions merged in Yxy: luminance
    /// from 5 x 5 kernels at full and 1/2 resolution, chromaticity from 3 x 3 kernels
    /// at five scales (full to 1/16: 63 px of support).
    static UNetDesc balanced_kernel_yxy();
    /// The built-in networks' names, as by_name() takes them.
    static const std::vector<std::string>& names();
    /// One of names(); throws specden::Error for other names.
    static UNetDesc by_name(const std::string& name);

    int levels() const { return int(enc_channels.size()); }
    /// Pixels an input dimension must be a multiple of: 2^(levels - 1).
    int alignment_px() const { return 1 << (levels() - 1); }
    /// Throws specden::Error naming the field that is wrong.
    void validate() const;

    std::string to_json() const;
    static UNetDesc from_json(const std::string& text, const std::string& what);

    struct ConvLayer {
        std::string name;
        int in_channels, out_channels;
    };
    /// Every conv with its logical channel counts, for initialisation and checks.
    std::vector<ConvLayer> conv_layers(int in_channels) const;
};

/// Lays out the U-Net on any builder with add_conv / add_pool / add_upsample /
/// add_concat (the engine's Network, a shape recorder, the tests' naive reference),
/// so that the architecture is written exactly once.
template <class Builder, class Id>
Id build_unet(Builder& b, const UNetDesc& d, Id input)
{
    const int L = d.levels();
    const auto conv = [&](const std::string& name, Id src, int channels) {
        return b.add_conv(name, src, channels, d.activation, d.slope);
    };
    std::vector<Id> skips{input};  // skips[k]: the input of level k
    Id x = conv("enc_conv0", input, d.enc_channels[0]);
    for (int k = 1; k < L; ++k) {
        x = conv("enc_conv" + std::to_string(k), x, d.enc_channels[k == 1 ? 0 : k - 1]);
        x = b.add_pool("pool" + std::to_string(k), x);
        skips.push_back(x);
    }
    const std::string bottom = "enc_conv" + std::to_string(L);
    x = conv(bottom + "a", x, d.enc_channels[L - 1]);
    x = conv(bottom + "b", x, d.enc_channels[L - 1]);
    for (int k = L - 1; k >= 1; --k) {
        const std::string level = std::to_string(k);
        x = b.add_upsample("upsample" + level, x);
        x = b.add_concat(x, skips[k - 1]);
        x = conv("dec_conv" + level + "a", x, d.dec_channels[L - 1 - k]);
        x = conv("dec_conv" + level + "b", x, d.dec_channels[k == 1 ? L - 1 : L - 1 - k]);
    }
    return b.add_conv("dec_conv0", x, d.out_channels,
                      d.linear_output ? Activation::None : d.activation, d.slope);
}

}  // namespace specden::core
