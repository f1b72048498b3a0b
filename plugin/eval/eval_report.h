// SPDX-License-Identifier: Apache-2.0
// `specden eval --report DIR`: a page to look at, not only tables. Per render, side
// by side crops of the noisy input, every output, the reference and the albedo,
// an error heat map under each, and a click-to-zoom view at 1:1 and 4:1.
#pragma once

#include "plugin/eval/eval.h"

#include <string>
#include <vector>

namespace specden {

class EvalReport {
public:
    /// Creates `dir` (and fails naming it when it cannot).
    explicit EvalReport(const std::string& dir);

    /// Writes one render's pictures as PNGs in the report's folder, cropped to the
    /// window where `crop_by` (an image of `pictures`; the first output when absent)
    /// errs most against the reference, and keeps its section of the page.
    void add(const std::string& title, const EvalPictures& pictures, const std::string& crop_by);

    /// Writes DIR/index.html (atomically): `table_md`, eval's Markdown tables, as
    /// HTML tables above the sections. The page loads nothing from the network.
    void finish(const std::string& table_md);

    /// Side of the square crop, and the error that the heat map shows as its top
    /// colour (mean absolute error of display RGB on the 0..255 scale).
    static constexpr int crop_px = 192;
    static constexpr float heat_full_scale = 32.f;

private:
    std::string m_dir;
    std::string m_sections;
    int m_cases = 0;
};

/// Eval's Markdown (headings, paragraphs, pipe tables) as HTML, escaped.
std::string html_from_markdown(const std::string& md);

}  // namespace specden
