// SPDX-License-Identifier: Apache-2.0
#include "plugin/pipeline/pipeline.h"

#include "core/util/error.h"

#include <chrono>
#include <vector>

namespace specden::ocio {

namespace {

/// The networks a pipeline may hold.
enum class Net { SRd, MC, Single, Fast };

/// Where a mode's luminance comes from: the colour network's own, or a merge with
/// a second network's, the noisy input's, or an image made elsewhere.
enum class Luma { Own, SecondNetwork, Input, External };

/// A mode is a recipe: the network whose colour is the output, and where its
/// luminance comes from. A new mode is a row here, not a branch in run().
struct Recipe {
    Mode mode;
    const char* name;
    Net colour;
    Luma luma;
    Net luma_network = Net::MC;  ///< with Luma::SecondNetwork
};

constexpr Recipe recipes[] = {
    {Mode::Single, "single", Net::Single, Luma::Own},
    {Mode::Merged, "merged", Net::SRd, Luma::SecondNetwork, Net::MC},
    {Mode::Fast, "fast", Net::Fast, Luma::Own},
    {Mode::SRd, "srd", Net::SRd, Luma::Own},
    {Mode::MC, "mc", Net::MC, Luma::Own},
    {Mode::KeepLuma, "keep-luma", Net::SRd, Luma::Input},
    {Mode::ExternalLuma, "external-luma", Net::SRd, Luma::External},
};

const Recipe& recipe(Mode m)
{
    for (const Recipe& r : recipes)
        if (r.mode == m) return r;
    SPECDEN_ERROR("mode ", int(m), " has no recipe");
}

bool uses(Mode m, Net n)
{
    const Recipe& r = recipe(m);
    return r.colour == n || (r.luma == Luma::SecondNetwork && r.luma_network == n);
}

}  // namespace

const char* name_of(Mode m) { return recipe(m).name; }

core::ColourAnchor preview_anchor()
{
    core::ColourAnchor a;
    a.max_gain = 1.5f;
    a.max_luminance_gain = 1.5f;
    return a;
}

Mode parse_mode(const std::string& text)
{
    std::string names;
    for (const Recipe& r : recipes) {
        if (text == r.name) return r.mode;
        names += std::string(names.empty() ? "" : ", ") + r.name;
    }
    SPECDEN_ERROR("unknown mode \"", text, "\" (expected one of ", names, ")");
}

bool needs_srd(Mode m) { return uses(m, Net::SRd); }
bool needs_mc(Mode m) { return uses(m, Net::MC); }
bool needs_single(Mode m) { return uses(m, Net::Single); }
bool needs_fast(Mode m) { return uses(m, Net::Fast); }

std::string PipelineReport::summary() const
{
    std::string s;
    for (const auto& [name, why] : choices) s += name + " weights: " + why + "\n";
    if (srd) s += "srd: " + srd->summary();
    if (mc) s += (s.empty() ? "" : "\n") + std::string("mc: ") + mc->summary();
    if (single) s += (s.empty() ? "" : "\n") + std::string("single: ") + single->summary();
    if (fast) s += (s.empty() ? "" : "\n") + std::string("fast: ") + fast->summary();
    if (merge_fallbacks > 0)
        s += (s.empty() ? "" : "\n") + std::string("merge: ") + std::to_string(merge_fallbacks) +
             " pixels took the luminance source's colour (their chrominance image's luminance is near 0)";
    return s;
}

Pipeline::Pipeline(PipelineModels models, const PipelineOptions& options)
    : m_progress(options.progress), m_symmetric(options.symmetric), m_config(options.ocio_config),
      m_yuv(m_config, options.working_space, options.yuv_space)
{
    // The anchor on every network, the preview's with its own bounds; on mc too, whose luminance
    // the merge takes: its luminance gain corrects that where it strays from the
    // input's local mean (merge 0.90x / 0.83x the error).
    core::FilterOptions anchored = options.filter;
    anchored.anchor_colour = options.anchor_colour;
    core::FilterOptions colour = anchored;
    colour.rotate_channels = options.symmetric;
    core::FilterOptions preview = options.filter;
    preview.rotate_channels = options.symmetric_fast;
    preview.anchor_colour = options.anchor_colour;
    preview.anchor = preview_anchor();
    m_srd = core::FilterSet(std::move(models.srd), colour);
    m_mc = core::FilterSet(std::move(models.mc), anchored);
    m_single = core::FilterSet(std::move(models.single), colour);
    m_fast = core::FilterSet(std::move(models.fast), preview);
}

std::vector<const core::UNetFilter*> Pipeline::filters() const
{
    std::vector<const core::UNetFilter*> all;
    for (const core::FilterSet* set : {&m_srd, &m_mc, &m_single, &m_fast})
        for (const auto& f : set->filters()) all.push_back(f.get());
    return all;
}

core::Features Pipeline::required_features() const
{
    core::Features f{true, false, false, false, false};
    for (const core::FilterSet* set : {&m_srd, &m_mc, &m_single, &m_fast}) f = core::either(f, set->required());
    return f;
}

core::Features Pipeline::wanted_features() const
{
    core::Features f{true, false, false, false, false};
    for (const core::FilterSet* set : {&m_srd, &m_mc, &m_single, &m_fast}) f = core::either(f, set->wanted());
    return f;
}

core::FilterReport Pipeline::execute(core::FilterSet& set, const char* name, Mode mode, const core::InputImages& in,
                                     const core::ImageView& dst, int nthreads, const Progress& progress,
                                     PipelineReport& report)
{
    if (set.empty()) SPECDEN_ERROR("mode ", name_of(mode), " needs the ", name, " model, which was not loaded");
    const core::FilterSet::Choice choice = set.choose(core::features_present(in));
    if (set.filters().size() > 1) report.choices.emplace_back(name, choice.why);
    report.missing = core::either(report.missing, choice.missing);
    const Progress& tell = progress ? progress : m_progress;
    core::TileProgress tiles;
    if (tell) tiles = [&tell, name](int done, int total) { return tell(name, done, total); };
    return choice.filter->execute(in, dst, nthreads, tiles);
}

PipelineReport Pipeline::run(Mode mode, const core::InputImages& in, const core::ImageView& dst,
                             const core::ImageView& external_luma, int nthreads, const Progress& progress)
{
    const Recipe& rc = recipe(mode);
    PipelineReport r;
    if (rc.luma == Luma::External && external_luma.empty())
        SPECDEN_ERROR("mode ", rc.name, " needs a luminance image");
    // Runs network n into `to`, its report in its slot; each network runs the
    // model that fits the input's AOVs.
    auto run_network = [&](Net n, const core::ImageView& to) {
        switch (n) {
        case Net::SRd: r.srd = execute(m_srd, "srd", mode, in, to, nthreads, progress, r); break;
        case Net::MC: r.mc = execute(m_mc, "mc", mode, in, to, nthreads, progress, r); break;
        case Net::Single: r.single = execute(m_single, "single", mode, in, to, nthreads, progress, r); break;
        case Net::Fast: r.fast = execute(m_fast, "fast", mode, in, to, nthreads, progress, r); break;
        }
    };
    // mc's colour is the output only where it is the colour network; in a merge only
    // its luminance is, and that needs no symmetry.
    m_mc.set_rotate_channels(m_symmetric && rc.colour == Net::MC);
    run_network(rc.colour, dst);
    if (rc.luma == Luma::Own) return r;

    std::vector<float> luma;
    core::ImageView luma_view = rc.luma == Luma::Input ? in.color : external_luma;
    if (rc.luma == Luma::SecondNetwork) {
        luma.resize(size_t(dst.width) * dst.height * 3);
        luma_view = core::ImageView::packed(luma.data(), dst.width, dst.height, 3);
        run_network(rc.luma_network, luma_view);
    }
    const auto t0 = std::chrono::steady_clock::now();
    r.merge_fallbacks = merge_luma(m_yuv, dst, luma_view);
    r.merge_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
}

PipelineReport Pipeline::run_networks(const core::InputImages& in, const core::ImageView& srd_dst,
                                      const core::ImageView& mc_dst, int nthreads)
{
    PipelineReport r;
    r.srd = execute(m_srd, "srd", Mode::SRd, in, srd_dst, nthreads, {}, r);
    // As in the merge, whose row evaluation builds from this: mc plain.
    m_mc.set_rotate_channels(false);
    r.mc = execute(m_mc, "mc", Mode::MC, in, mc_dst, nthreads, {}, r);
    return r;
}

}  // namespace specden::ocio
