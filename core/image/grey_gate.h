// SPDX-License-Identifier: Apache-2.0
// Where the input has no colour at all, the output gets none.
//
// A direct-prediction network is not equivariant to the order of R, G, B, so one
// pass of it paints some colour into an input whose channels are equal. Averaging
// it over the channel rotations fixes that at three times the cost; this gate
// fixes it in one pass. In a window around each pixel it counts the input pixels
// with colour (C) and those exactly grey (G; black pixels say nothing and count as
// neither), and scales the output's chroma (its difference from the mean of R, G,
// B) by min(1, C / (share (C + G))): 0 where the window has no colour at all
// (black only included: a window without colour gives none), 1
// where at least `share` of it is coloured, a ramp across the edge of a grey
// region. A spectral render has colour noise in every pixel that is not black, so
// there the gate is 1 and changes nothing; it acts on grey images, on exactly grey
// regions (an RGB render's grey room, a composited grey plate) and their edges.
#pragma once

#include "core/image/image_view.h"

#include <cstdint>

namespace specden::core {

struct GreyGate {
    int radius_px = 8;           ///< the window is (2 radius + 1)^2 input pixels
    float full_colour_share = 0.5f;  ///< coloured share of the window's non-black pixels for the gate to be 1
};

enum class PixelColour { Black, Grey, Chromatic };

/// Chromatic where the pixel's channels differ by more than float rounding of its
/// magnitude (a grey value converted through a colour transform stays grey).
PixelColour classify_pixel(const float* rgb);

/// Scales the chroma of `output` (RGB, same size as `input`) by the gate computed
/// from `input`'s RGB. `output` may alias `input` only if the caller accepts that
/// the gate is then computed from the output. Returns how many pixels it changed.
int64_t apply_grey_gate(const ImageView& input, const ImageView& output, const GreyGate& gate = {});

}  // namespace specden::core
