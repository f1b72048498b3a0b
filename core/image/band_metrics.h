// SPDX-License-Identifier: Apache-2.0
// Scores of a spectral image's bands against a spectral reference: per-band and relative
// MSE, the spectral angle, the RGB the bands integrate to, the agreement of an image's
// bands with its own RGB, and an emission line's height. With a second, independent
// reference each error is also estimated against the truth (the references' expectation):
// a squared error as the mean of (x - a)(x - b), which the references' noise leaves
// unbiased; an angle with x.(a + b)/2 over |x| sqrt(a.b).
#pragma once

#include "core/image/band_filter.h"

#include <vector>

namespace specden::core {

struct BandScores {
    long long pixels = 0;
    /// Per band, and their mean: against the reference, and against the truth (with b).
    std::vector<double> band_mse, band_mse_truth;
    double mse = 0, mse_truth = 0;
    /// Squared error over (reference^2 + 0.01): a light source's fireflies do not drown
    /// the rest of the picture.
    double rel_mse = 0, rel_mse_truth = 0;
    /// Mean spectral angle in degrees over the lit pixels (the reference's luminance above a
    /// thousandth of its mean).
    double angle_deg = 0, angle_truth_deg = 0;
    /// MSE of the RGB the bands integrate to, against the reference's bands' RGB.
    double rgb_mse = 0, rgb_mse_truth = 0;
    /// Mean over lit pixels of |Y(bands) - Y(rgb)| / Y(rgb): how far the image's bands are
    /// from its own RGB (negative when no RGB was given).
    double consistency = -1;
    /// The same over 8x8 blocks' sums: what the pixels' noise leaves of it (the buckets'
    /// discretisation, an RGB the bands cannot reach).
    double consistency_blocks = -1;
    /// And in colour over the same blocks: the distance between the rg chromaticities
    /// (R, G over R + G + B) of the bands' RGB and of the image's RGB.
    double chroma_consistency_blocks = -1;
    long long negative = 0;  ///< band values below 0
    /// The reference's strongest emission line (a band over 1.5x its neighbours' mean over the
    /// image), or -1; and its height over its neighbours, this image's over the reference's.
    int line_band = -1;
    double line_height_ratio = 0;
    bool truth = false;  ///< the _truth scores were estimated (a second reference was given)
};

/// `x`, `a` (and `b`, or null) hold the same bands; `weights` 3 x n take bands to RGB;
/// `x_rgb` (packed, or null) is x's own RGB; `luminance` the RGB's luminance weights.
/// Throws specden::Error naming the shapes when they differ.
BandScores score_bands(const Planes& x, const Planes& a, const Planes* b, const std::vector<double>& weights,
                       const float* x_rgb, const double luminance[3]);

}  // namespace specden::core
