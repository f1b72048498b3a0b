// SPDX-License-Identifier: Apache-2.0
// Image quality metrics in the paper's Table 1 convention.
//
// Images are exposed (with an exposure taken from the reference), clamped to [0, 1],
// sRGB-encoded and scaled to 0..255. MSE is then the mean squared difference over
// pixels and channels, PSNR uses a peak of 255, and SSIM (Wang et al. 2004) uses an
// 11x11 Gaussian window with sigma 1.5 at every position where it fits, averaged
// over positions and channels. The HDR relative MSE works on exposed linear values:
// mean of (x - y)^2 / (y^2 + 0.01).
#pragma once

#include "image_view.h"

#include <vector>

namespace specden::core {

/// Packed RGB on the 0..255 display scale.
std::vector<float> display_from_linear(const ImageView& rgb, float exposure);

double mse(const std::vector<float>& a, const std::vector<float>& b);
/// Infinite when mse is 0.
double psnr_from_mse(double mse, double peak = 255.0);
/// Packed images of `channels` channels; both must be at least 11x11.
double ssim(const std::vector<float>& a, const std::vector<float>& b, int width, int height,
            int channels, double peak = 255.0);
double relative_mse(const ImageView& x, const ImageView& reference, float exposure);

/// Mean squared difference of channel `c` only, of packed images of `channels`.
double channel_mse(const std::vector<float>& a, const std::vector<float>& b, int channels, int c);

}  // namespace specden::core
