// SPDX-License-Identifier: Apache-2.0
// `specden eval --bands`: a spectral image's bands scored against a spectral reference
// (and a second, independent one for the noise-corrected scores), as they are: outputs of
// --denoise, the noisy input, any other denoiser's.
#pragma once

#include "core/image/band_metrics.h"

#include <string>
#include <vector>

namespace specden {

struct BandEvalRow {
    std::string name;
    core::BandScores scores;
};

struct BandEval {
    std::vector<double> wavelengths_nm;
    std::vector<BandEvalRow> rows;
    /// The reference's own bands against its own RGB (what 16 buckets leave), and, with a
    /// second reference, the spectral angle between the two.
    double reference_consistency = 0, reference_consistency_blocks = 0, reference_chroma_consistency_blocks = 0;
    double reference_angle_deg = -1;
};

/// Scores every image of `images` against `ref` (and `ref_b`: empty for none). The images
/// and references must hold the same bands (wavelengths) at the same size: errors name the
/// file otherwise, as for an image without bands.
BandEval evaluate_bands(const std::vector<std::string>& images, const std::string& ref, const std::string& ref_b);

/// "md", "csv" or "json".
std::string format_band_eval(const BandEval& eval, const std::string& format);

}  // namespace specden
