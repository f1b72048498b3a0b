// SPDX-License-Identifier: Apache-2.0
// From spectral bands to the RGB of an image's colour space: the CIE 1931 2-degree
// standard observer, integrated over each band's bucket, then XYZ to RGB from the
// image's primaries. This is how a spectral renderer makes its RGB (pbrt-v4's default
// sensor is this observer), so bands denoised apart from the RGB can be held to it.
#pragma once

#include <array>
#include <vector>

namespace specden::ocio {

/// The integral of the observer's y-bar over 360-830 nm (pbrt-v4's CIE_Y_integral).
constexpr double cie1931_y_integral = 106.856895;

/// x-bar, y-bar, z-bar at `nm`: linear between the CIE's 5 nm table, 0 outside 360-830 nm.
std::array<double, 3> cie1931_at(double nm);

/// The integral of x-bar, y-bar, z-bar from `lo_nm` to `hi_nm` (exact for the table's
/// linear interpolation).
std::array<double, 3> cie1931_integral(double lo_nm, double hi_nm);

/// The bucket edges of bands at `centres_nm` (increasing): halfway between neighbours,
/// the outer edges half a neighbouring spacing out. pbrt-v4's equal buckets over
/// [min, max] (centres at their middles) come back exactly. Size: centres + 1.
std::vector<double> band_edges(const std::vector<double>& centres_nm);

/// CIE xy of the red, green and blue primaries and the white point, in the order of
/// OpenEXR's `chromaticities` attribute.
using Chromaticities = std::array<float, 8>;
/// ITU-R BT.709 / sRGB primaries with D65: OpenEXR's default, and pbrt-v4's.
Chromaticities rec709_chromaticities();

/// Row-major 3x3 matrix taking linear RGB of the primaries `c` to CIE XYZ (its middle
/// row: the RGB's luminance weights). Throws specden::Error when the primaries are degenerate.
std::array<double, 9> xyz_from_rgb(const Chromaticities& c);

/// Row-major 3x3 matrix taking CIE XYZ to linear RGB of the primaries `c` (white
/// Y = 1 to RGB = 1). Throws specden::Error when the primaries are degenerate.
std::array<double, 9> rgb_from_xyz(const Chromaticities& c);

/// Row-major 3 x N weights with rgb_c = sum_i w[c * N + i] * band_i, for bands that
/// hold the mean spectral radiance over their bucket: rgb_from_xyz times the observer's
/// integral over each bucket. Unnormalised: a renderer's photometric scale (pbrt-v4
/// writes bands times cie1931_y_integral and divides the RGB by it) is the caller's.
std::vector<double> band_rgb_weights(const std::vector<double>& centres_nm, const std::array<double, 9>& rgb_from_xyz);

}  // namespace specden::ocio
