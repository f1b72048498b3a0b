// SPDX-License-Identifier: Apache-2.0
// The one preparation step of every entry point: find channels, resolve the ROI,
// pack the inputs for the engine, and load the pipeline's models.
#pragma once

#include "core/networks/unet_filter.h"
#include "plugin/pipeline/pipeline.h"
#include "specden/options.h"

#include <OpenImageIO/imagebuf.h>

#include <memory>
#include <vector>

namespace specden {

/// The file name of a buffer, or `fallback`, for messages.
std::string image_name(const OIIO::ImageBuf& buf, const char* fallback);

/// The channels `idx` of `buf` over `roi`, packed as floats in that order.
std::vector<float> packed_channels(const OIIO::ImageBuf& buf, const std::vector<int>& idx, OIIO::ROI roi);

/// Reads `buf` into memory now, so that a truncated file fails here with `name`.
void force_read(const OIIO::ImageBuf& buf, const std::string& name);

/// Packed float inputs over the resolved ROI, and the colour channel indices.
struct Prepared {
    OIIO::ROI roi;
    std::vector<int> color_channels;
    /// The render layer the channels were looked for in ("ViewLayer"; empty: the top level).
    std::string layer;
    std::vector<float> color, albedo, normal, depth, luma;
    /// sqrt(per-sample variance / spp): the noise of the pixel mean (empty: none).
    std::vector<float> variance;
    int samples_per_pixel = 0;  ///< the spp that divided the variance
    /// One line per input: which channels of which image were taken for it.
    std::vector<std::string> chosen;

    core::InputImages images();
    core::ImageView luma_view();
    /// The ROI restricted to 3 channels, for writing an RGB result.
    OIIO::ROI roi_rgb() const
    {
        OIIO::ROI r = roi;
        r.chbegin = 0;
        r.chend = 3;
        return r;
    }
};

/// Checks and packs `color` and the AOVs `features` needs over `roi` (all of `color`
/// when undefined), and the external luminance image when `want_luma`. The AOVs of
/// `if_present` are packed too when they are found (a model that takes them is then
/// picked), and their absence is no error unless Aux names their image or channels.
Prepared prepare_denoise(const OIIO::ImageBuf& color, const Aux& aux, const core::Features& features,
                         OIIO::ROI roi, bool want_luma = false,
                         const core::Features& if_present = core::Features{true, false, false, false, false});

/// A float copy of `color` cropped to the ROI with `rgb` (packed, roi-sized) written
/// over its R, G, B, or appended as "<layer>.R/G/B" when `layer` is given.
OIIO::ImageBuf image_with_rgb(const OIIO::ImageBuf& color, const Prepared& p,
                              const std::vector<float>& rgb, const std::string& layer = {});

/// Writes `rgb` (packed, roi-sized) over the R, G, B that `p` took from `image`.
void set_rgb(OIIO::ImageBuf& image, const Prepared& p, const std::vector<float>& rgb);

/// True when the result may go straight into `image`, the colour image itself: a
/// float buffer in memory whose extent is the ROI, and no layer to add.
bool can_write_in_place(const OIIO::ImageBuf& image, const Prepared& p, const std::string& layer);

/// True where `dst`, another image than `color`, is laid out as image_with_rgb's result
/// would be (float, in memory, the ROI's window, the same channels and display window),
/// so that refill_with_rgb can write that result into its pixels.
bool can_refill(const OIIO::ImageBuf& dst, const OIIO::ImageBuf& color, const Prepared& p, const std::string& layer);

/// image_with_rgb's result, written into `dst` (see can_refill): pixels and metadata.
void refill_with_rgb(OIIO::ImageBuf& dst, const OIIO::ImageBuf& color, const Prepared& p,
                     const std::vector<float>& rgb);

/// Which networks a pipeline loads, by role (colour, luminance, all-in-one, preview).
using NetworksWanted = pipeline::PerRole<bool>;
NetworksWanted networks_for(const std::string& mode);

/// The pipeline's settings for `opt` (precision, memory, symmetry, anchor, gamut,
/// emitters), without its models; throws specden::Error naming a bad value.
pipeline::PipelineOptions pipeline_options(const Options& opt);

/// The pipeline for `opt`, with the networks `wanted`.
std::unique_ptr<pipeline::Pipeline> load_pipeline(const Options& opt, NetworksWanted wanted);

}  // namespace specden
