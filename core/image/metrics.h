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

#include "core/image/image_view.h"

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

/// Chrominance MSE of packed Y, U, V images: the mean of the U and V channels' MSE.
double chroma_mse(const std::vector<float>& yuv, const std::vector<float>& yuv_ref);

/// Separable Gaussian blur of every channel of a packed image, edges clamped
/// (radius ceil(3 sigma)).
std::vector<float> gaussian_blur(const std::vector<float>& img, int width, int height, int channels,
                                 double sigma);

/// Colour shift: the chroma error a person sees. Both images (packed display Y, U, V)
/// are blurred with a Gaussian of `sigma` px first, so that pixel speckle averages
/// out and blotches and hue shifts remain; then the mean MSE of U and V.
double colour_shift(const std::vector<float>& yuv, const std::vector<float>& yuv_ref, int width, int height,
                    double sigma = 4.0);

/// Fine detail kept: the high-pass of an image's display luminance (Y minus its
/// Gaussian blur with sigma 2 px, edges clamped) against the reference's.
/// energy_ratio = sum(hp^2) / sum(hp_ref^2): 1 keeps the reference's texture
/// energy, below 1 blurs it away, above 1 adds noise or sharpening. correlation is
/// Pearson's r of the two high-pass images: whether the detail is in the right place.
struct DetailScores {
    double energy_ratio = 0, correlation = 0;
};
/// `a`, `b`: packed images of `channels`; channel `c` is the luminance.
DetailScores detail_scores(const std::vector<float>& a, const std::vector<float>& b, int width, int height,
                           int channels, int c, double sigma = 2.0);

/// The same against the truth, from two independent references `ref_a`, `ref_b` of
/// equal noise: the high-pass of their mean carries half of one reference's noise
/// variance, which |hp(a) - hp(b)|^2 / 4 estimates, so that is taken off the
/// reference's energy and variance (the output's covariance with the mean is already
/// unbiased, its noise being independent of theirs).
DetailScores detail_scores_two_refs(const std::vector<float>& x, const std::vector<float>& ref_a,
                                    const std::vector<float>& ref_b, int width, int height, int channels,
                                    int c, double sigma = 2.0);

}  // namespace specden::core
