// SPDX-License-Identifier: Apache-2.0
#include "plugin/pipeline/pipeline.h"

#include "core/util/error.h"

#include <chrono>
#include <vector>

namespace specden::pipeline {

namespace {

/// Where a mode's luminance comes from: the colour network's own, or a merge with
/// a second network's, the noisy input's, or an image made elsewhere.
enum class Luma { Own, SecondNetwork, Input, External };

/// A mode is a recipe: the role whose colour is the output, and where its luminance
/// comes from. A new mode is a row here, not a branch in run().
struct Recipe {
    Mode mode;
    const char* name;
    Role colour;
    Luma luma;
    Role luma_network = Role::Luminance;  ///< with Luma::SecondNetwork
};

constexpr Recipe recipes[] = {
    {Mode::Single, "single", Role::AllInOne, Luma::Own},
    {Mode::Merged, "merged", Role::Colour, Luma::SecondNetwork, Role::Luminance},
    {Mode::Fast, "fast", Role::Preview, Luma::Own},
    {Mode::SRd, "srd", Role::Colour, Luma::Own},
    {Mode::MC, "mc", Role::Luminance, Luma::Own},
    {Mode::KeepLuma, "keep-luma", Role::Colour, Luma::Input},
    {Mode::ExternalLuma, "external-luma", Role::Colour, Luma::External},
};

const Recipe& recipe(Mode m)
{
    for (const Recipe& r : recipes)
        if (r.mode == m) return r;
    SPECDEN_ERROR("mode ", int(m), " has no recipe");
}

}  // namespace

const char* name_of(Mode m) { return recipe(m).name; }

Mode parse_mode(const std::string& text)
{
    std::string names;
    for (const Recipe& r : recipes) {
        if (text == r.name) return r.mode;
        names += std::string(names.empty() ? "" : ", ") + r.name;
    }
    SPECDEN_ERROR("unknown mode \"", text, "\" (expected one of ", names, ")");
}

bool needs(Mode m, Role role)
{
    const Recipe& r = recipe(m);
    return r.colour == role || (r.luma == Luma::SecondNetwork && r.luma_network == role);
}

Role colour_role(Mode m) { return recipe(m).colour; }

const core::FilterReport* PipelineReport::first() const
{
    for (const RoleInfo& role : roles())
        if (networks[role.role]) return &*networks[role.role];
    return nullptr;
}

std::string PipelineReport::summary() const
{
    std::vector<std::string> lines;
    for (const auto& [name, why] : choices) lines.push_back(name + " weights: " + why);
    for (const RoleInfo& role : roles())
        if (const auto& r = networks[role.role]) lines.push_back(std::string(role.name) + ": " + r->summary());
    if (merge_fallbacks > 0)
        lines.push_back("merge: " + std::to_string(merge_fallbacks) +
                        " pixels took the luminance source's colour (their chrominance image's luminance is near 0)");
    std::string s;
    for (const std::string& l : lines) s += (s.empty() ? "" : "\n") + l;
    return s;
}

Pipeline::Pipeline(PipelineModels models, const PipelineOptions& options)
    : m_progress(options.progress), m_roles(options.roles), m_config(options.ocio_config),
      m_yuv(m_config, options.working_space, options.yuv_space)
{
    // The anchor on every network, each with its role's bounds; on mc too, whose luminance
    // the merge takes: its luminance gain corrects that where it strays from the input's
    // local mean (merge 0.90x / 0.83x the error). Symmetry is set per run (execute).
    for (const RoleInfo& role : roles()) {
        core::FilterOptions o = options.filter;
        o.anchor_colour = options.anchor_colour;
        o.anchor = m_roles[role.role].anchor;
        m_sets[role.role] = core::FilterSet(std::move(models[role.role]), o);
    }
}

std::vector<const core::UNetFilter*> Pipeline::filters() const
{
    std::vector<const core::UNetFilter*> all;
    for (const core::FilterSet& set : m_sets.values)
        for (const auto& f : set.filters()) all.push_back(f.get());
    return all;
}

core::Features Pipeline::required_features() const
{
    core::Features f{true, false, false, false, false};
    for (const core::FilterSet& set : m_sets.values) f = core::either(f, set.required());
    return f;
}

core::Features Pipeline::wanted_features() const
{
    core::Features f{true, false, false, false, false};
    for (const core::FilterSet& set : m_sets.values) f = core::either(f, set.wanted());
    return f;
}

void Pipeline::execute(Role role, Mode mode, const core::InputImages& in, const core::ImageView& dst,
                       int nthreads, const Progress& progress, PipelineReport& report)
{
    core::FilterSet& set = m_sets[role];
    const char* name = info(role).name;
    if (set.empty()) SPECDEN_ERROR("mode ", name_of(mode), " needs the ", name, " model, which was not loaded");
    // A role's symmetry applies where its colour is the output; a merge takes only the
    // second network's luminance, which needs none.
    set.set_rotate_channels(m_roles[role].symmetric && colour_role(mode) == role);
    const core::FilterSet::Choice choice = set.choose(core::features_present(in));
    if (set.filters().size() > 1) report.choices.emplace_back(name, choice.why);
    report.missing = core::either(report.missing, choice.missing);
    const Progress& tell = progress ? progress : m_progress;
    core::TileProgress tiles;
    if (tell) tiles = [&tell, name](int done, int total) { return tell(name, done, total); };
    report.networks[role] = choice.filter->execute(in, dst, nthreads, tiles);
}

PipelineReport Pipeline::run(Mode mode, const core::InputImages& in, const core::ImageView& dst,
                             const core::ImageView& external_luma, int nthreads, const Progress& progress)
{
    const Recipe& rc = recipe(mode);
    PipelineReport r;
    if (rc.luma == Luma::External && external_luma.empty())
        SPECDEN_ERROR("mode ", rc.name, " needs a luminance image");
    execute(rc.colour, mode, in, dst, nthreads, progress, r);
    if (rc.luma == Luma::Own) return r;

    std::vector<float> luma;
    core::ImageView luma_view = rc.luma == Luma::Input ? in.color : external_luma;
    if (rc.luma == Luma::SecondNetwork) {
        luma.resize(size_t(dst.width) * dst.height * 3);
        luma_view = core::ImageView::packed(luma.data(), dst.width, dst.height, 3);
        execute(rc.luma_network, mode, in, luma_view, nthreads, progress, r);
    }
    const auto t0 = std::chrono::steady_clock::now();
    r.merge_fallbacks = ocio::merge_luma(m_yuv, dst, luma_view);
    r.merge_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
}

PipelineReport Pipeline::run_networks(const core::InputImages& in, const core::ImageView& srd_dst,
                                      const core::ImageView& mc_dst, int nthreads)
{
    PipelineReport r;
    execute(Role::Colour, Mode::SRd, in, srd_dst, nthreads, {}, r);
    // As in the merge, whose row evaluation builds from this: mc plain.
    execute(Role::Luminance, Mode::Merged, in, mc_dst, nthreads, {}, r);
    return r;
}

}  // namespace specden::pipeline
