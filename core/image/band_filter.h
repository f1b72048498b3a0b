// SPDX-License-Identifier: Apache-2.0
// Edge-aware filtering of a spectral image's bands: an a-trous wavelet (a 5x5 B3-spline
// kernel at steps 1, 2, 4, ... pixels; Dammertz et al. 2010) whose taps are weighted by how
// alike two pixels' guides are. A band gets a fraction of a pixel's wavelength samples, so
// it is far noisier than the RGB; a guide that the noise does not reach (the denoised RGB,
// the AOVs) says which neighbours show the same surface. Each band is filtered on its own
// plane: nothing is averaged across wavelengths, so a narrow emission line stays narrow,
// and the weights are positive, so radiance stays non-negative.
#pragma once

#include "core/image/image_view.h"

#include <cstddef>
#include <vector>

namespace specden::core {

/// (1 + d/8)^-8: e^-d's shape (the same value and slope at 0, within 0.035 of it everywhere)
/// with a slightly heavier tail, in a division and three multiplications that vectorise,
/// where std::exp would be a call per tap. The filter's weight of a squared difference d.
inline float falloff(float d)
{
    float r = 1.f / (1.f + 0.125f * d);
    r *= r;
    r *= r;
    return r * r;
}

/// `count` planes of width x height floats, row-major, each `stride` floats after the one
/// before (0: width x height, one after the other; more: rows of larger planes).
struct Planes {
    float* data = nullptr;
    int count = 0, width = 0, height = 0;
    size_t stride = 0;
    size_t plane_size() const { return size_t(width) * size_t(height); }
    float* plane(int i) const { return data + size_t(i) * (stride ? stride : plane_size()); }
};

struct BandFilterOptions {
    /// Levels of the wavelet: support radius 2 * (2^levels - 1) pixels (5: 62).
    int levels = 5;
    /// The defaults are wide on purpose. Held to the denoised RGB afterwards, the bands take
    /// their detail (three dimensions of it) from the RGB; what the filter must get right is
    /// the rest of a spectrum's shape, which changes slowly across a picture, and wide
    /// averaging gets it from many more samples. On the six spectral validation scenes these
    /// gave the lowest band error of the settings tried (docs/evaluation.md, "Spectral images").
    ///
    /// Width of the guide's colour term, in natural-log units of each channel: 1 lets a
    /// neighbour e times brighter in a channel count e^-1 as much.
    float colour_sigma = 1.f;
    float albedo_sigma = 1.f;
    /// On the chord between unit normals: 1 is about 60 degrees.
    float normal_sigma = 1.f;
    /// Relative depth change per pixel of distance (a slanted plane's changes with it).
    float depth_sigma = 0.1f;
    /// Per-band filtering only: the width of a band's own term, on the relative difference
    /// |a - b| / (a + b) of the band's current values at two pixels.
    float band_sigma = 1.f;
    /// Rows per strip (0: the whole image at once): the strips overlap by the support
    /// radius, so the result does not depend on this, and memory holds one strip.
    int strip_rows = 0;
    int threads = 0;  ///< 0: OpenMP's default
};

/// Per-pixel guide of the whole image (any view may be empty), each view width x height.
struct BandGuide {
    /// Compared in log space per channel: the denoised RGB, or a summary of the bands.
    ImageView colour;
    /// Compared as they are, over colour_sigma units (a whitened summary already is).
    bool colour_is_log = true;
    /// The log's floor (black and negative pixels are compared as this): below 0, a
    /// thousandth of the view's mean. A caller filtering a frame in strips gives the frame's,
    /// so that every strip compares alike.
    float colour_floor = -1;
    ImageView albedo, normal, depth;
};

/// A thousandth of the mean of `colour`'s non-negative values: BandGuide::colour_floor's
/// default.
float log_floor(const ImageView& colour);

/// The support radius in pixels of `levels` levels: what strips (or tiles) must overlap.
int band_filter_radius(int levels);

/// Filters every plane of `in` into `out` (same shape; `out` may be `in` when the filter runs
/// in one strip, strip_rows 0 or at least the height) with weights shared
/// by all planes: a pixel's bands keep the proportions of the pixels they are averaged
/// from, so a surface under one illuminant keeps the illuminant's shape.
void filter_bands_shared(const Planes& in, const Planes& out, const BandGuide& guide, const BandFilterOptions& opt);

/// Each of the first `own_planes` planes with its own weights: the guide's times a term
/// on the plane's current values (a band that differs where the guide does not, a
/// metamer, is kept apart). The planes after them get the guide's weights alone.
void filter_bands_per_band(const Planes& in, const Planes& out, int own_planes, const BandGuide& guide,
                           const BandFilterOptions& opt);

/// A whitened principal-component summary of the planes (Rousselle-style feature
/// reduction, as in the HPG 2024 spectral denoiser's guide): the `components` strongest
/// components' coefficients over unit variance, each 5x5 box-filtered, packed
/// `components` floats per pixel. Fewer components when the planes have fewer.
std::vector<float> band_summary(const Planes& bands, int components, int& components_out);

}  // namespace specden::core
