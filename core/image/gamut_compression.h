// SPDX-License-Identifier: Apache-2.0
// Colours outside the working space's gamut, taken inside it for the network and back.
//
// Light of a narrow line (sodium, a laser, an LED, dispersion's single wavelengths) has
// a negative Rec.709 channel: 620 nm is about (2.2, -0.11, -0.03). The networks learned
// from renders whose local colour is inside the gamut; given a region whose mean is
// outside, they paint its negative channel up towards 0 and the region brightens
// (G carries 72 % of luminance: 1.3-2x the mean on our line-lit scenes), and the
// anchor's bounded gains cannot turn a sign. So before the network each pixel is
// desaturated towards its own Rec.709 luminance, c' = Y + s (c - Y), by a scale s in
// (0, 1] that brings the input's local mean colour (a Gaussian window) inside the gamut
// with a margin, and after it the output is resaturated by 1 / s about its own
// luminance. Y is untouched both ways, s is smooth and the same both ways, so a pixel
// inside the gamut (s = 1) is not touched at all, and an out-of-gamut region gets back
// the saturation the input shows, with the network's denoising in between.
#pragma once

#include "core/image/image_view.h"

#include <cstdint>
#include <vector>

namespace specden::core {

struct GamutCompression {
    float sigma_px = 4.f;     ///< the local mean's Gaussian; it reaches 2 sigma
    /// How far inside a local mean with a negative channel is taken: that channel ends at
    /// min(margin, its depth below 0) * its luminance, so a mean just outside moves just
    /// inside, and one inside (a saturated red wall) is not touched at all.
    float margin = 0.1f;
    /// A local mean less than this * its luminance below 0 counts as inside: a saturated
    /// colour at the gamut's edge (a yellow's blue) dips that far in the noise of 16 spp.
    float tolerance = 0.02f;
    /// ... and less than this many standard deviations of the local mean's noise (from
    /// the window's own spread): dispersion's coloured speckle is no narrow-band light.
    float noise_sigmas = 1.f;
    float min_scale = 0.1f;   ///< s is never below this (a 450-nm line needs about 0.16)
};

/// The scale s of each pixel (width * height floats, 1 inside the gamut), from the
/// input's colour (R, G, B first; non-finite values count as 0).
std::vector<float> gamut_scales(const ImageView& color, const GamutCompression& g = {});

/// True where some pixel has s < 1: without one, compressing is the identity.
bool any_out_of_gamut(const std::vector<float>& scales);

/// c <- Y + s (c - Y) in place, on the pixels whose s < 1 (the others are left exactly
/// as they are).
void compress_gamut(const ImageView& color, const std::vector<float>& scales);

/// The inverse: c <- Y + (c - Y) / s, on the same pixels.
void expand_gamut(const ImageView& color, const std::vector<float>& scales);

}  // namespace specden::core
