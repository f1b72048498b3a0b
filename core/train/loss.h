// SPDX-License-Identifier: Apache-2.0
// Training losses on planar [batch][3][height][width] images in the network's
// (transfer-function) space, each with its gradient written by hand.
#pragma once

#include "core/engine/transfer.h"

#include <array>
#include <string>
#include <vector>

namespace specden::core::train {

/// mix: Zhao et al. 2017, alpha * (1 - MS-SSIM) + (1 - alpha) * L1, alpha = 0.84.
/// l1, l2: mean absolute / squared error. luma-chroma: L1 on Y and on U, V after a
/// 3x3 matrix (the caller passes the YUV matrix it took from OCIO), weighted apart.
/// mix-luma-chroma: Zhao's mix on the Y, U and V planes (U, V offset by 0.5 into
/// MS-SSIM's unit range), weighted apart like luma-chroma: for a single network
/// that must get luminance detail and chrominance right at once.
/// rel-l2: Lehtinen et al. 2018's (Noise2Noise) relative squared error on linear
/// radiance, (x - y)^2 / (|x| + 0.01)^2 per value with x, y decoded from the network
/// space and the denominator held constant. Its minimiser under independent target
/// noise is the target's mean radiance. A squared error in the network space
/// converges to the mean of the encoded values instead, which for the speckle of a
/// 512-spp reference's caustic (mostly dark, a few bright samples) is darker.
enum class LossKind { Mix, L1, L2, LumaChroma, MixLumaChroma, RelL2 };

const char* name_of(LossKind k);
/// Throws specden::Error naming the value.
LossKind parse_loss(const std::string& text);

struct LossOptions {
    LossKind kind = LossKind::Mix;
    double alpha = 0.84;
    double luma_weight = 1.0, chroma_weight = 1.0;
    /// Weight of a detail term added to any kind: L1 on the high-pass of luminance
    /// (Y minus its Gaussian blur, sigma = 2 px, as eval's detail columns measure it).
    /// L1 and MS-SSIM let a network trade fine texture for less noise; this term
    /// charges for every edge that is softened or invented. 0: off.
    double detail_weight = 0.0;
    /// Weight of a colour-shift term added to any kind: the squared error of U and V
    /// after a Gaussian blur (sigma = 4 px), eval's colour-shift column. A per-pixel
    /// loss spends its capacity on speckle; blotches and hue shifts 10-40 px wide are a
    /// small share of it, yet they are what a person sees. Squared, so that a noisy
    /// target's mean stays its minimiser. 0: off.
    double colour_shift_weight = 0.0;
    /// Row-major YUV-from-RGB matrix for LumaChroma; BT.709 until the caller sets it.
    std::array<double, 9> yuv_from_rgb = {0.2126,   0.7152,    0.0722,    -0.114572, -0.385428,
                                          0.5,      0.5,       -0.454153, -0.045847};
    /// The network space's transfer function, which rel-l2 decodes (the trainer sets
    /// the model's).
    TransferKind transfer = TransferKind::PU;
};

/// MS-SSIM as Zhao et al. compute it for training: per pixel, the luminance term of
/// the widest scale times the contrast-structure terms of 5 Gaussian windows
/// (sigma 0.5, 1, 2, 4, 8) at full resolution instead of downsampling, with
/// C1 = 0.01^2, C2 = 0.03^2 (unit dynamic range), zero padding; averaged over pixels
/// and channels. Returns 1 - MS-SSIM; adds d(loss)/dx * `scale` to `grad` if given.
template <class T>
double ms_ssim_loss(const T* x, const T* y, int planes, int height, int width, T* grad, double scale = 1.0);

/// The temporal term on planar [batch][3][height][width] images in the network's space:
/// weight * mean(trust * ((x - history) - target_change)^2), with `trust` planar
/// [batch][height][width] and `target_change` = target - previous target. Adds its
/// gradient times 1 to `grad` (not overwritten). Crops with `active[n]` false are skipped
/// (and count in the mean as 0).
double temporal_loss_and_gradient(const float* x, const float* history, const float* trust,
                                  const float* target_change, const std::vector<bool>& active, int height,
                                  int width, double weight, float* grad);

/// The loss of `options` and, if `grad` is given, its gradient (overwritten).
template <class T>
double loss_and_gradient(const LossOptions& options, const T* x, const T* y, int batch, int height,
                         int width, T* grad);

}  // namespace specden::core::train
