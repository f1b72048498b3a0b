// SPDX-License-Identifier: Apache-2.0
// The temporal network's head: this frame's own estimate blended with the history
// (the previous output warped here) through a kernel and a weight the network
// predicts per pixel (after Vogels et al. 2018's temporal kernel predictor).
//
// The head's planes: the estimate d (3), the k*k logits of the history's kernel, the
// blend weight's logit b, and its offset b_moved where the clamp moved the history. Per
// pixel:
//   hf  = softmax(logits)-weighted mean of the history's k x k neighbourhood
//   hc  = hf clamped to the box of d's 3x3 neighbourhood (mean +- spread sd +
//         tolerance |mean|, widened to hold d itself), as the training-free blend does
//   a   = sigmoid(b + (hc != hf ? b_moved : 0)) * trust
//   out = d + a (hc - d)
// The offset is the blend's second rule, learnt: a history the box had to move is a sign
// the warp missed something (an object that moves by itself, which the camera's motion
// does not follow), and how far to trust it then is the network's to say, per pixel.
// So where the warp is not trusted the result is the estimate itself, whatever the
// network learnt: a disocclusion cannot take the history's colour by construction,
// which a history read only as an input could (it darkened every disocclusion). And
// using the history is the start, not something to learn from weights at zero: the
// blend weight starts at the training-free blend's, the kernel on the history's own
// pixel. Everything happens in the network's space (exposure, transfer), where the
// loss is; one kernel and one weight for R, G, B, so a grey estimate and a grey history
// stay grey.
#pragma once

#include "core/networks/kernel_filter.h"

#include <algorithm>
#include <vector>

namespace specden::core::history {

struct BlendDesc {
    int kernel_size = 3;
    int height = 0, width = 0;
    /// The clamp box's half-width: spread x the 3x3 standard deviation of the estimate
    /// plus tolerance x |its mean| (network space).
    float spread = 0.5f;
    float tolerance = 0.1f;

    int head_channels() const { return 3 + kernel_size * kernel_size + 2; }
    /// How far a pixel's result reads around it: the kernel's radius, or the box's.
    int support_px() const { return std::max(kernel::radius(kernel_size), 1); }
};

/// What blend() keeps for blend_backward().
struct BlendState {
    std::vector<float> weights;  ///< the kernel's softmax weights, k*k planes
    std::vector<float> filtered; ///< hf, 3 planes
    std::vector<float> kept;     ///< hc, 3 planes
    std::vector<float> sig;      ///< the blend weight before the trust, 1 plane
    std::vector<unsigned char> moved;   ///< per pixel: the clamp moved the history
    std::vector<unsigned char> inside;  ///< per value of hf: not moved by the clamp
};

/// `head`: head_channels() planes; `history`: 3 planes; `trust`: 1 plane (0 to 1);
/// `out`: 3 planes. All height x width. `state` (may be null) keeps what the backward
/// pass needs.
void blend(const BlendDesc& d, const float* head, const float* history, const float* trust, float* out,
           BlendState* state = nullptr);

/// Writes the head's gradient (head_channels() planes) from the output's. The history
/// and trust are constants (inputs); the clamp box is taken as a constant too (its
/// bounds move with the estimate's neighbours, a second-order effect on the estimate's
/// gradient, which the (1 - a) path carries).
void blend_backward(const BlendDesc& d, const float* head, const float* history, const float* trust,
                    const BlendState& state, const float* d_out, float* d_head);

}  // namespace specden::core::history
