// SPDX-License-Identifier: Apache-2.0
// The paper's Table 1 on our data: each output and each swap with ground-truth
// channels, against the reference. Metric definitions are in core/metrics.h.
#pragma once

#include "plugin/pipeline/pipeline.h"
#include "specden/options.h"

#include <OpenImageIO/imagebuf.h>

#include <cmath>
#include <string>
#include <vector>

namespace specden {

struct MetricRow {
    std::string section;  ///< "", "a", "b", "c" as in the paper's table
    std::string name;
    double mse = 0, psnr = 0, ssim = 0;
    double luma_mse = 0, chroma_mse = 0;  ///< of Y and of U, V (0..255 display scale)
    double rel_mse = 0;                   ///< HDR relative MSE
    /// Fine detail against the reference's (core::detail_scores on display Y).
    double detail_energy = 0, detail_corr = 0;
    /// Chroma MSE after a sigma = 4 px blur of both images (core::colour_shift).
    double colour_shift = 0;
    /// Mean linear luminance against the reference's: light kept (1) or lost. The
    /// display-scale columns clip what a line spectrum or a lamp puts outside 0..255.
    double light = 0;
    /// The same over the reference's emitters seen directly (core::emitter_brightness
    /// above `emitter_threshold`); NaN where the image has none.
    double emitter_light = std::nan("");

    /// Scores against the truth, estimated from two independent references a, b of
    /// equal spp: each squared error is taken against (a + b) / 2 and the variance of
    /// that mean, |a - b|^2 / 4, is subtracted, which leaves an unbiased estimate of
    /// the error against the references' expectation. PSNR comes from the corrected
    /// MSE (capped at 60 dB, where the estimate reaches 0); the detail columns use
    /// core::detail_scores_two_refs. SSIM and relMSE have no such correction, nor do
    /// the swaps with ground truth (section "b"), which carry the reference's noise.
    struct Truth {
        int images = 0;  ///< images with a second reference (0: none of these is set)
        double mse = 0, psnr = 0, luma_mse = 0, chroma_mse = 0, colour_shift = 0;
        double detail_energy = 0, detail_corr = 0;
        /// The raw scores of the same images, so that the reference-noise share
        /// (1 - corrected / raw) compares like with like when some images have none.
        double raw_mse = 0, raw_chroma_mse = 0, raw_colour_shift = 0;
    } truth;
};

/// Whether a scene folder's trailing id is among `scenes` (ids and ranges,
/// "1012-1015,1020"; empty selects every scene). Throws on a malformed list.
bool scene_selected(const std::string& folder, const std::string& scenes);

/// The file name of a scene's second, independent reference, beside ref.exr.
inline constexpr const char* second_reference_name = "ref_b.exr";

/// One noisy render of a scene against its reference (and a second one, if found).
struct EvalCase {
    std::string scene, noisy_path, ref_path;
    int spp = 0;
    std::string ref_b_path;  ///< empty: no second reference
};

/// The pictures of one evaluated render, for the report: display-encoded RGB on
/// the 0..255 scale, every one with the reference's exposure (albedo: exposure 1).
struct EvalPictures {
    int width = 0, height = 0;
    /// "noisy input", each output of the table's section a in its order, then
    /// "reference" and, where the render has one, "albedo".
    std::vector<std::pair<std::string, std::vector<float>>> images;
};

/// Runs both networks (and the all-in-one network, when the pipeline has one) once
/// on `noisy` and measures every row against `ref`; with `ref_b`, an independent
/// second reference of the same spp, each row's `truth` too. Only the colour of the
/// references is read. With `pictures`, the images measured are kept there.
std::vector<MetricRow> evaluate(pipeline::Pipeline& pipeline, const OIIO::ImageBuf& noisy,
                                const OIIO::ImageBuf& ref, const Aux& aux = {}, int nthreads = 0,
                                const OIIO::ImageBuf* ref_b = nullptr, EvalPictures* pictures = nullptr);

/// The metrics of one image's colour against a reference (same size), with the
/// L/C split of `config`'s yuv_bt709: the row `--eval` prints in a chain.
MetricRow measure_image(const std::string& name, const OIIO::ImageBuf& image, const OIIO::ImageBuf& ref,
                        const ocio::ColorConfig& config);

/// Scene folders below `dir` (any depth up to 3) holding ref.exr and sppNNNN.exr, in
/// the dataset's layout. `scenes`: empty for all, or ids and ranges ("1012-1015,1020")
/// matched against the number at the end of the folder name. A file named
/// `second_ref` beside ref.exr is taken as its second reference.
std::vector<EvalCase> find_eval_cases(const std::string& dir, const std::string& scenes,
                                      const std::string& second_ref = second_reference_name);

/// The same over several folders (the shared dataset and renders of one's own): a scene
/// name found in two of them is an error naming both, since ids select the splits.
std::vector<EvalCase> find_eval_cases(const std::vector<std::string>& dirs, const std::string& scenes,
                                      const std::string& second_ref = second_reference_name);

struct EvalGroup {
    std::string label;  ///< e.g. "16 spp"
    int images = 0;
    std::vector<MetricRow> mean;  ///< per-image averages
};

/// Averages per image; PSNR is averaged per image too (infinite stays infinite).
/// The truth scores are averaged over the images that have them.
std::vector<MetricRow> average_rows(const std::vector<std::vector<MetricRow>>& per_image);

/// "md" (Markdown), "csv" or "json"; infinite PSNR prints as "inf". Groups with a
/// second reference also get the noise-corrected figures (md: a second table with
/// the reference-noise share of MSE, C MSE and colour shift, and the colour shift
/// relative to the noisy input's, the group's first row).
std::string format_eval(const std::vector<EvalGroup>& groups, const std::string& format);

}  // namespace specden
