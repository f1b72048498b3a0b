// SPDX-License-Identifier: Apache-2.0
// Denoising a spectral image's emissive bands (the OpenEXR spectral layout) after its
// RGB: the bands are filtered with a guide the band noise does not reach, then held, per
// pixel, to the denoised RGB through the CIE 1931 observer, so the two outputs agree.
#pragma once

#include "plugin/steps/prepare.h"
#include "core/image/band_filter.h"
#include "plugin/steps/spectral_layout.h"

#include <OpenImageIO/imagebuf.h>

#include <string>
#include <vector>

namespace specden {

struct BandOptions {
    /// "shared" (one set of weights for every band, from the denoised RGB and the AOVs),
    /// "per-band" (each band its own weights, from a whitened summary of all bands, the AOVs
    /// and its own values) or "off" (the bands pass through as they came).
    std::string method = "shared";
    /// Hold the filtered bands to the denoised RGB (band_integration.h).
    bool match_rgb = true;
    /// Bound on the match's change of a spectrum's shape (r1, r2 of band_integration.h;
    /// luminance is always matched). Where the denoised RGB is out of the bands' reach (an
    /// out-of-gamut RGB that the network did not keep), a free shape takes the RGB's error into
    /// every band; with none, the bands keep a colour the RGB does not show. Measured before
    /// the firefly confidence, at 16 spp: band relMSE 0.027 of the input's at 0.25 (0: 0.023,
    /// 0.5: 0.034), and on the scenes without narrow-band light the bands' rg chromaticity
    /// 0.006-0.031 from the RGB's, as the reference's own 0.005-0.025 (0: 0.012-0.033).
    double max_tilt = 0.25;
    int max_memory_mb = 1024;  ///< the filter's scratch; it sets the strip height
    int threads = 0;
};

struct DenoisedBands {
    /// One plane (roi width x height) per band of the layout, in the layout's order.
    std::vector<float> planes;
    /// "spectral: ..." for the run's report.
    std::string summary;
};

/// The bands of `color` over `p.roi`, denoised with `rgb` (packed, roi-sized, the run's
/// result) as guide and integration target. Throws specden::Error for a bad method.
DenoisedBands denoise_bands(const OIIO::ImageBuf& color, const SpectralLayout& layout, const Prepared& p,
                            const std::vector<float>& rgb, const BandOptions& opt);

/// specden::spectral_rgb_weights (denoise.h): the CIE 1931 observer's weights taking bands at
/// `wavelengths_nm` to the RGB of `spec`'s chromaticities (Rec.709 without them).
std::vector<double> observer_rgb_weights(const std::vector<double>& wavelengths_nm, const OIIO::ImageSpec* spec);

/// Writes the planes over the layout's band channels of `image` within `roi`.
void set_bands(OIIO::ImageBuf& image, const SpectralLayout& layout, OIIO::ROI roi, const std::vector<float>& planes);

/// The layout's band planes of `image` over `roi` (non-finite values as they are), with
/// room reserved for `capacity_planes` planes in all (more planes to follow, no reallocation).
std::vector<float> band_planes(const OIIO::ImageBuf& image, const SpectralLayout& layout, OIIO::ROI roi,
                               size_t capacity_planes = 0);

/// The 3 x n weights taking the layout's bands of `image` to its RGB, and the scale they
/// carry: the image's chromaticities (Rec.709 without the attribute) and the observer,
/// scaled so that the bands' luminance over the image is its RGB's (`calibrated` false
/// and pbrt-v4's scale where there is too little light to tell).
struct BandWeights {
    std::vector<double> weights;
    /// The scale against pbrt-v4's (bands are radiance times cie1931_y_integral): ~1 for
    /// its renders.
    double scale_vs_pbrt = 1;
    bool calibrated = false;
    double luminance[3] = {0.2126, 0.7152, 0.0722};
};
BandWeights band_weights(const OIIO::ImageBuf& image, const SpectralLayout& layout, OIIO::ROI roi,
                         const std::vector<float>& band_planes, const std::vector<float>& rgb_packed);

/// The same in parts, for an image read strip by strip: the weights at the observer's scale,
/// the luminance of bands and RGB summed over strips, then the scale from those sums.
BandWeights unscaled_band_weights(const OIIO::ImageSpec& spec, const SpectralLayout& layout);
struct LuminanceSums {
    double bands = 0, rgb = 0;
    /// Adds the pixels of `bands` and of `rgb` (packed, the same pixels); non-finite ones skipped.
    void add(const BandWeights& unscaled, const core::Planes& bands, const float* rgb);
};
void calibrate(BandWeights& weights, const LuminanceSums& sums);

}  // namespace specden
