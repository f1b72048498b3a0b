// SPDX-License-Identifier: Apache-2.0
// The paper's Table 1 on our data: each output and each swap with ground-truth
// channels, against the reference. Metric definitions are in core/metrics.h.
#pragma once

#include "ocio/pipeline.h"
#include "specden/denoise.h"

#include <OpenImageIO/imagebuf.h>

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
};

/// Whether a scene folder's trailing id is among `scenes` (ids and ranges,
/// "1012-1015,1020"; empty selects every scene). Throws on a malformed list.
bool scene_selected(const std::string& folder, const std::string& scenes);

/// One noisy render of a scene against its reference.
struct EvalCase {
    std::string scene, noisy_path, ref_path;
    int spp = 0;
};

/// Runs both networks (and the all-in-one network, when the pipeline has one) once
/// on `noisy` and measures every row against `ref`.
std::vector<MetricRow> evaluate(ocio::Pipeline& pipeline, const OIIO::ImageBuf& noisy,
                                const OIIO::ImageBuf& ref, const Aux& aux = {}, int nthreads = 0);

/// The metrics of one image's colour against a reference (same size), with the
/// L/C split of `config`'s yuv_bt709: the row `--eval` prints in a chain.
MetricRow measure_image(const std::string& name, const OIIO::ImageBuf& image, const OIIO::ImageBuf& ref,
                        const ocio::ColorConfig& config);

/// Scene folders below `dir` (any depth up to 3) holding ref.exr and sppNNNN.exr, in
/// the dataset's layout. `scenes`: empty for all, or ids and ranges ("1012-1015,1020")
/// matched against the number at the end of the folder name.
std::vector<EvalCase> find_eval_cases(const std::string& dir, const std::string& scenes);

/// The same over several folders (the shared dataset and renders of one's own): a scene
/// name found in two of them is an error naming both, since ids select the splits.
std::vector<EvalCase> find_eval_cases(const std::vector<std::string>& dirs, const std::string& scenes);

struct EvalGroup {
    std::string label;  ///< e.g. "16 spp"
    int images = 0;
    std::vector<MetricRow> mean;  ///< per-image averages
};

/// Averages per image; PSNR is averaged per image too (infinite stays infinite).
std::vector<MetricRow> average_rows(const std::vector<std::vector<MetricRow>>& per_image);

/// "md" (Markdown), "csv" or "json"; infinite PSNR prints as "inf".
std::string format_eval(const std::vector<EvalGroup>& groups, const std::string& format);

}  // namespace specden
