// SPDX-License-Identifier: Apache-2.0
// The paper's three steps: SRd restores colour, a secondary Monte Carlo denoiser
// restores luminance, and their chrominance and luminance are merged in YUV.
#pragma once

#include "core/networks/filter_set.h"
#include "ocio/merge.h"

#include <memory>
#include <optional>
#include <string>

namespace specden::ocio {

/// srd: SRd alone. mc: the secondary denoiser alone. merged: SRd's chrominance with
/// the secondary denoiser's luminance (the paper's pipeline). keep-luma: SRd's
/// chrominance with the noisy input's own luminance, for renders whose luminance has
/// converged. external-luma: SRd's chrominance with the luminance of an image made
/// elsewhere (another denoiser's output). single: one all-in-one network that
/// restores colour and luminance at once, with no second denoiser and no merge.
/// fast: the preview network alone (a quarter of srd's FLOPs), for interactive use.
enum class Mode { SRd, MC, Merged, KeepLuma, ExternalLuma, Single, Fast };

const char* name_of(Mode m);
/// Throws specden::Error naming the value and listing the modes.
Mode parse_mode(const std::string& text);
bool needs_srd(Mode m);
bool needs_mc(Mode m);
bool needs_single(Mode m);
bool needs_fast(Mode m);

/// Told the network's name ("srd", "mc", "single", "fast"), tiles done and tiles in all,
/// after each tile; returning false cancels the run (specden::Cancelled).
using Progress = std::function<bool(const char*, int, int)>;

struct PipelineOptions {
    core::FilterOptions filter;
    Progress progress;  ///< default for runs that give none
    std::string ocio_config;  ///< empty: $OCIO, else specden's shipped config
    std::string working_space = "lin_rec709";
    std::string yuv_space = "yxy_bt709";
    /// Channel symmetry for the networks whose colour reaches the output (SRd,
    /// single, fast, and mc in mode mc; not mc's luminance in a merge): see
    /// FilterOptions::rotate_channels.
    bool symmetric = false;
    bool symmetric_fast = false;  ///< the same for the preview network
    /// The colour anchor (core/colour_anchor.h) on every network's output, the
    /// preview's with wider gain bounds (preview_anchor()).
    bool anchor_colour = false;
};

struct PipelineReport {
    std::optional<core::FilterReport> srd, mc, single, fast;
    /// Which weights each network ran and why, where it has several (per feature set).
    std::vector<std::pair<std::string, std::string>> choices;
    /// The AOVs a richer model of a network that ran would have taken (empty: none).
    core::Features missing{false, false, false, false, false};
    /// Pixels the merge gave the luminance source's colour (see merge_luma).
    size_t merge_fallbacks = 0;
    double merge_seconds = 0;
    std::string summary() const;
};

/// The networks of a pipeline; each may be empty when no mode that needs it runs.
/// Each may hold weights for several sets of inputs (colour only, + albedo, ...,
/// + variance): every frame runs the one that takes the most of what it has.
struct PipelineModels {
    std::vector<core::Model> srd, mc, single, fast;
};

/// The preview's anchor: the default window, gains bounded at 1.5 rather than 1.15 / 1.25.
/// The preview network paints more colour than the others (1.6x / 2.2x the noisy input's
/// colour shift at 16 / 64 spp on the six held-out scenes with two references), so its
/// anchor must be let move it further; with 1.5 it ends at 0.62x / 0.87x the input's, with
/// the default bounds at 0.75x / 1.06x (README, Results).
core::ColourAnchor preview_anchor();

class Pipeline {
public:
    Pipeline(PipelineModels models, const PipelineOptions& options);

    /// Writes the result of `mode` into RGB of `dst`. Each network runs once.
    /// `progress` replaces the options' one for this run.
    PipelineReport run(Mode mode, const core::InputImages& in, const core::ImageView& dst,
                       const core::ImageView& external_luma = {}, int nthreads = 0,
                       const Progress& progress = {});
    /// Runs both networks once, for evaluation, which builds every merge from them.
    PipelineReport run_networks(const core::InputImages& in, const core::ImageView& srd_dst,
                                const core::ImageView& mc_dst, int nthreads = 0);

    const YuvTransform& yuv() const { return m_yuv; }
    const ColorConfig& config() const { return m_config; }
    /// Each network's richest model (null when not loaded): the one a full render runs.
    const core::UNetFilter* srd() const { return m_srd.richest(); }
    const core::UNetFilter* mc() const { return m_mc.richest(); }
    const core::UNetFilter* single() const { return m_single.richest(); }
    const core::UNetFilter* fast() const { return m_fast.richest(); }
    /// Each network's models, richest first.
    const core::FilterSet& single_models() const { return m_single; }
    /// Every loaded model, for reports.
    std::vector<const core::UNetFilter*> filters() const;
    /// What an input must carry for every loaded network to run (colour at least),
    /// and what some loaded model reads, worth finding where the render has it.
    core::Features required_features() const;
    core::Features wanted_features() const;

private:
    /// Runs one network, the model that fits the input, with `progress` told its name.
    core::FilterReport execute(core::FilterSet& set, const char* name, Mode mode, const core::InputImages& in,
                               const core::ImageView& dst, int nthreads, const Progress& progress,
                               PipelineReport& report);

    Progress m_progress;
    bool m_symmetric = false;
    ColorConfig m_config;
    YuvTransform m_yuv;
    core::FilterSet m_srd, m_mc, m_single, m_fast;
};

}  // namespace specden::ocio
