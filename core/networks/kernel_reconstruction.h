// SPDX-License-Identifier: Apache-2.0
// The multi-scale kernel-predicting reconstruction of one image, built from the ops
// of kernel_filter.h: what a kernel-predicting network's head means.
//
// The head's planes, at full resolution: for each scale s (0 = full, s = 1/2^s) the
// k*k logits of its kernels, then for each s < scales - 1 the blend weight (a logit,
// through a sigmoid) of scale s + 1 into scale s. Scale s filters the colour box-
// downsampled s times with the logits box-downsampled s times (a coarse pixel's
// kernel is the mean of its block's), and the scales are combined coarse to fine by
// the scale compositor. Every step either averages the colour's own values with
// positive weights that sum to one or is linear in the colour, and none mixes
// channels: a grey colour comes out grey.
//
// The colour arrives, and the result leaves, in the network's transfer space, but
// the kernels average linear radiance: the mean of PU-compressed values is far below
// the compressed mean where a few bright samples carry the signal (glass at 16 spp),
// and biased per channel where that speckle is coloured. Averaging radiance keeps the
// input's expected colour, which is the point of predicting kernels.
#pragma once

#include "core/networks/kernel_filter.h"
#include "core/engine/transfer.h"

#include <vector>

namespace specden::core::kernel {

/// The meaning a kernel-predicting network's head was trained for, kept in its
/// description: 2 averages linear radiance with bilinear upsampling of the coarse
/// scales. Version 1 (transfer-space averaging, nearest upsampling) is not run.
constexpr int reconstruction_version = 2;

struct ReconstructionDesc {
    int kernel_size = 5;
    int scales = 1;
    int height = 0, width = 0;
    int channels = 3;  ///< of the colour filtered
    /// The encoding of the colour given and of the result (the kernels average its
    /// linear radiance); Linear for colour that is radiance already.
    TransferKind transfer = TransferKind::Linear;

    /// The wide (chromaticity) reconstruction: 0 scales for none, the result is then
    /// the one above; else its kernel size and scales, and the one above gives luminance.
    int chroma_kernel_size = 0;
    int chroma_scales = 0;

    bool two_reconstructions() const { return chroma_scales > 0; }
    static int part_channels(int k, int s) { return s * k * k + s - 1; }
    int head_channels() const
    {
        return part_channels(kernel_size, scales) +
               (two_reconstructions() ? part_channels(chroma_kernel_size, chroma_scales) : 0);
    }
    /// The tiling overlap the reconstruction needs: the wider of the two supports.
    int support_px() const;
};

/// Bound of Y_sharp / Y_wide in the two-reconstruction merge.
constexpr float max_luma_gain = 8.f;

/// What forward() keeps of one reconstruction for backward(): per scale its (linear)
/// colour, softmax weights, filtered and combined images, and blend weights (the
/// logits are not needed); combined[0] is its linear result.
struct ScaleStackState {
    std::vector<PlaneShape> shapes;  ///< colour shape per scale
    std::vector<std::vector<float>> color, weights, filtered, combined, alpha;
};

/// What forward() keeps for backward(): each reconstruction's state and the linear
/// result (the merge's, with two).
struct ReconstructionState {
    ScaleStackState luma, chroma;
    std::vector<float> result;
};

/// `head`: head_channels() planes of height x width; `color`: `channels` planes;
/// `out`: `channels` planes. `state` (may be null) keeps what backward() needs.
void reconstruct(const ReconstructionDesc& d, const float* head, const float* color, float* out,
                 ReconstructionState* state = nullptr);

/// Writes the gradient of the head (head_channels() planes) from that of the
/// output (in the transfer space, as the output is); the colour is a constant (the
/// noisy input).
void reconstruct_backward(const ReconstructionDesc& d, const ReconstructionState& state, const float* d_out,
                          float* d_head);

}  // namespace specden::core::kernel
