// SPDX-License-Identifier: Apache-2.0
// Holding denoised bands to a denoised RGB: per pixel, the smallest smooth gain across
// wavelengths that makes the bands integrate (through the observer and the image's
// primaries) to a target RGB. The gain is a0 (1 + r1 x(l) + r2 z(l)), with x and z the
// observer's x-bar and z-bar over each band over their peaks: linear in its three
// coefficients, so one 3x3 solve a pixel finds it; kept positive, so radiance stays
// non-negative and a band at zero stays at zero (an emission line stays narrow); a constant
// when the target is the bands' own RGB scaled, so a grey surface keeps its illuminant's shape.
#pragma once

#include "core/image/band_filter.h"

#include <vector>

namespace specden::core {

struct BandMatchStats {
    long long pixels = 0;
    /// Pixels whose bands were scaled: those with some radiance and a target to reach.
    long long matched = 0;
    /// Pixels with a target but no radiance in any band, left black.
    long long unreachable = 0;
    /// Mean over matched pixels of |Y(bands) - Y(target)| / Y(target), before and after.
    double luminance_error_before = 0, luminance_error_after = 0;
};

/// `bands`: n planes; `weights`: 3 x n row-major (rgb_c = sum_i w[c n + i] band_i);
/// `basis`: n x 3 row-major, the log-gain's functions of wavelength; `target`: packed RGB,
/// 3 floats per pixel; `luminance`: the RGB's luminance weights; `max_tilt`: the bound on r1
/// and r2, the gain's change of shape (and the shape stays above a tenth of a0). a0 is the
/// RGB's least-squares constant, then moved (within a factor 2) to meet luminance. Bands
/// scaled in place.
/// Throws specden::Error naming the sizes when they do not fit.
BandMatchStats match_bands_to_rgb(const Planes& bands, const std::vector<double>& weights,
                                  const std::vector<double>& basis, const float* target,
                                  const double luminance[3], int threads = 0, double max_tilt = 8);

}  // namespace specden::core
