// SPDX-License-Identifier: Apache-2.0
// Light sources seen directly, taken from the input, smoothed within themselves.
//
// A lamp, an LED or a laser spot seen directly is hundreds to thousands of times
// mid-grey, often out of gamut, and a few pixels wide: nothing the networks learned to
// paint. They dim it to a blob, or, through the gamut compression's 1 / s, brighten
// it (a 436+620-nm lamp came out 1.7x its reference's luminance). The input is
// unbiased there, and an emitter is flat, so where a pixel and three of its neighbours
// are that bright (a firefly has dark neighbours, an emitter does not) the output
// becomes the input's own mean over the emitter's pixels around it (a small window
// with a range weight on log luminance, so it does not leave the emitter), blended
// in over a ramp of brightness.
#pragma once

#include "core/image/image_view.h"

#include <cstdint>
#include <vector>

namespace specden::core {

struct EmitterPassthrough {
    float start = 30.f;       ///< exposed luminance (mid-grey 0.18) of a pixel and three neighbours where the blend starts
    float full = 100.f;       ///< ... and where the output is the input's mean alone
    int radius_px = 3;        ///< the window is (2 radius + 1)^2
    float range_sigma = 0.5f; ///< on the natural log of that luminance
};

/// Per pixel (width * height), the exposed luminance that it and three of its eight
/// neighbours reach: the emitter test, shared with the evaluation's emitter score.
std::vector<float> emitter_brightness(const ImageView& color, float exposure);

/// Replaces, in `output` (RGB, the size of `input`), the emitters of `input` by its
/// smoothed colour; `exposure` scales linear values so that mid-grey is 0.18 (the
/// filter's automatic exposure). Returns how many pixels it changed.
int64_t pass_emitters_through(const ImageView& input, const ImageView& output, float exposure,
                              const EmitterPassthrough& e = {});

}  // namespace specden::core
