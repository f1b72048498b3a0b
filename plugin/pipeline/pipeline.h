// SPDX-License-Identifier: Apache-2.0
// The orchestration of networks: a mode is a recipe over roles (roles.h), run on the
// pipeline's models. The paper's three steps are one recipe: SRd restores colour, a
// secondary Monte Carlo denoiser restores luminance, and the two are merged in YUV.
#pragma once

#include "core/networks/filter_set.h"
#include "ocio/merge.h"
#include "plugin/pipeline/roles.h"

#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace specden::pipeline {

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
/// Whether mode `m` runs the network of role `r`.
bool needs(Mode m, Role r);
/// The role whose colour is mode `m`'s output.
Role colour_role(Mode m);

/// Told the network's role name ("srd", "mc", "single", "fast"), tiles done and tiles in
/// all, after each tile; returning false cancels the run (specden::Cancelled).
using Progress = std::function<bool(const char*, int, int)>;

struct PipelineOptions {
    core::FilterOptions filter;
    Progress progress;  ///< default for runs that give none
    std::string ocio_config;  ///< empty: $OCIO, else specden's shipped config
    std::string working_space = "lin_rec709";
    std::string yuv_space = "yxy_bt709";
    /// Each role's channel symmetry (see FilterOptions::rotate_channels; it applies where
    /// the role's colour reaches the output, not to mc's luminance in a merge) and the
    /// colour anchor's bounds on its output: its row's unless changed.
    PerRole<RoleOptions> roles = default_role_options();
    /// The colour anchor (core/image/colour_anchor.h) on every network's output.
    bool anchor_colour = false;
};

struct PipelineReport {
    /// Each network that ran, by role.
    PerRole<std::optional<core::FilterReport>> networks;
    /// Which weights each network ran and why, where it has several (per feature set).
    std::vector<std::pair<std::string, std::string>> choices;
    /// The AOVs a richer model of a network that ran would have taken (empty: none).
    core::Features missing{false, false, false, false, false};
    /// Pixels the merge gave the luminance source's colour (see merge_luma).
    size_t merge_fallbacks = 0;
    double merge_seconds = 0;
    const std::optional<core::FilterReport>& operator[](Role r) const { return networks[r]; }
    /// The report of the first network that ran, in role order (every network reads
    /// the same inputs, so their non-finite counts are the same).
    const core::FilterReport* first() const;
    std::string summary() const;
};

/// The networks of a pipeline, by role; each may be empty when no mode that needs it
/// runs. Each may hold weights for several sets of inputs (colour only, + albedo, ...,
/// + variance): every frame runs the one that takes the most of what it has.
struct PipelineModels {
    PerRole<std::vector<core::Model>> roles;
    std::vector<core::Model>& operator[](Role r) { return roles[r]; }
};

class Pipeline {
public:
    Pipeline(PipelineModels models, const PipelineOptions& options);

    /// Writes the result of `mode` into RGB of `dst`. Each network runs once.
    /// `progress` replaces the options' one for this run.
    PipelineReport run(Mode mode, const core::InputImages& in, const core::ImageView& dst,
                       const core::ImageView& external_luma = {}, int nthreads = 0,
                       const Progress& progress = {});
    /// Runs the colour and luminance networks once, for evaluation, which builds every
    /// merge from them.
    PipelineReport run_networks(const core::InputImages& in, const core::ImageView& srd_dst,
                                const core::ImageView& mc_dst, int nthreads = 0);

    const ocio::YuvTransform& yuv() const { return m_yuv; }
    const ocio::ColorConfig& config() const { return m_config; }
    /// A role's richest model (null when not loaded): the one a full render runs.
    const core::UNetFilter* richest(Role r) const { return m_sets[r].richest(); }
    /// A role's models, richest first.
    const core::FilterSet& models(Role r) const { return m_sets[r]; }
    /// Every loaded model, for reports.
    std::vector<const core::UNetFilter*> filters() const;
    /// What an input must carry for every loaded network to run (colour at least),
    /// and what some loaded model reads, worth finding where the render has it.
    core::Features required_features() const;
    core::Features wanted_features() const;

private:
    /// Runs one role's network, the model that fits the input, with `progress` told its name.
    void execute(Role role, Mode mode, const core::InputImages& in, const core::ImageView& dst, int nthreads,
                 const Progress& progress, PipelineReport& report);

    Progress m_progress;
    PerRole<RoleOptions> m_roles;
    ocio::ColorConfig m_config;
    ocio::YuvTransform m_yuv;
    PerRole<core::FilterSet> m_sets;
};

}  // namespace specden::pipeline
