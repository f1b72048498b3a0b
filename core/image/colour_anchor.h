// SPDX-License-Identifier: Apache-2.0
// The output's local mean colour, taken back to the noisy input's where they differ
// by more than the input's noise.
//
// A direct-prediction network paints each colour from what it learned, so on a new
// scene it can leave blotches and hue shifts 10-40 px wide that more samples do not
// remove. The input's own average over a region is an unbiased estimate of its
// colour. Around each pixel this takes the weighted means N (input) and O (output)
// of the pixels that look alike in the output (a Gaussian window, a range weight on
// the display-encoded output), shrinks N - O towards 0 by its noise (James-Stein:
// a difference that the input's noise explains is not corrected), and scales the
// output's R, G, B by the ratio of the corrected mean to O, bounded and smoothed
// (with the same range weight, so a region's correction stays in it).
// The local mean luminance is corrected the same way, by a gain of its own: a network
// trained on L1-type losses darkens sparse bright caustics (the median of their
// samples) and can overshoot bright refractions, and the input's mean has neither bias.
// Every gain is smooth and applied by multiplication, so the network's detail stays,
// and one luminance gain for R, G and B keeps a grey pixel grey.
#pragma once

#include "core/image/image_view.h"

#include <cstdint>
#include <vector>

namespace specden::core {

struct ColourAnchor {
    float sigma_px = 8.f;         ///< the window's Gaussian; it reaches 2 sigma
    int stride_px = 3;            ///< taps every stride px: the window is low-pass anyway
    float range_sigma = 0.08f;    ///< on the output's display encoding, 0..1
    float smooth_sigma_px = 2.f;  ///< Gaussian, times the range weight, on the per-pixel gains
    float max_gain = 1.15f;       ///< each channel's gain within [1 / max, max]
    float max_luminance_gain = 1.25f;  ///< the luminance gain's bound; 1 keeps each pixel's luminance
};

/// Working memory (13 frame-sized float planes) that a caller denoising frame after
/// frame keeps, so that only the first frame allocates it.
struct ColourAnchorScratch {
    std::vector<float> floats;
};

/// Corrects `output` (RGB, the same size as `input`) in place; `exposure` scales
/// linear values to the display encoding of the range weight (the filter's
/// exposure). Non-finite input values count as the output's. Returns how many
/// pixels changed by more than 0.1 %. Without `scratch` it allocates its own.
int64_t anchor_colour(const ImageView& input, const ImageView& output, float exposure,
                      const ColourAnchor& anchor = {}, ColourAnchorScratch* scratch = nullptr);

}  // namespace specden::core
