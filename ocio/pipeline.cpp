// SPDX-License-Identifier: Apache-2.0
#include "pipeline.h"

#include "core/error.h"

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
    if (!srd_choice.empty()) s += "srd weights: " + srd_choice + "\n";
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
    core::FilterOptions colour = options.filter;
    colour.rotate_channels = options.symmetric;
    if (models.srd) m_srd = std::make_unique<core::UNetFilter>(std::move(*models.srd), colour);
    if (models.mc) m_mc = std::make_unique<core::UNetFilter>(std::move(*models.mc), options.filter);
    if (models.single) m_single = std::make_unique<core::UNetFilter>(std::move(*models.single), colour);
    if (models.srd_variance)
        m_srd_variance = std::make_unique<core::UNetFilter>(std::move(*models.srd_variance), colour);
    core::FilterOptions preview = options.filter;
    preview.rotate_channels = options.symmetric_fast;
    if (models.fast) m_fast = std::make_unique<core::UNetFilter>(std::move(*models.fast), preview);
}

core::Features Pipeline::features() const
{
    core::Features f{true, false, false, false};
    for (const core::UNetFilter* filter : {srd(), mc(), single(), fast(), srd_variance()})
        if (filter) {
            const core::Features m = filter->model().images_needed();
            f.albedo |= m.albedo;
            f.normal |= m.normal;
            f.depth |= m.depth;
            // Only the variance model's variance is optional (see srd_for).
            f.variance |= m.variance && filter != srd_variance();
        }
    return f;
}

core::UNetFilter& Pipeline::require(std::unique_ptr<core::UNetFilter>& f, const char* what,
                                    Mode mode)
{
    if (!f)
        SPECDEN_ERROR("mode ", name_of(mode), " needs the ", what, " model, which was not loaded");
    return *f;
}

core::FilterReport Pipeline::execute(std::unique_ptr<core::UNetFilter>& f, const char* name, Mode mode,
                                     const core::InputImages& in, const core::ImageView& dst, int nthreads,
                                     const Progress& progress)
{
    const Progress& report = progress ? progress : m_progress;
    core::TileProgress tiles;
    if (report)
        tiles = [&report, name](int done, int total) { return report(name, done, total); };
    return require(f, name, mode).execute(in, dst, nthreads, tiles);
}

std::unique_ptr<core::UNetFilter>& Pipeline::srd_for(const core::InputImages& in, std::string& why)
{
    if (!m_srd_variance) return m_srd;
    if (!in.variance.empty() || !m_srd) {
        why = m_srd_variance->model().source() + " (the render has variance, which this model takes)";
        return m_srd_variance;
    }
    why = m_srd->model().source() + " (the render has no variance channels, so the model without them)";
    return m_srd;
}

PipelineReport Pipeline::run(Mode mode, const core::InputImages& in, const core::ImageView& dst,
                             const core::ImageView& external_luma, int nthreads, const Progress& progress)
{
    const Recipe& rc = recipe(mode);
    PipelineReport r;
    if (rc.luma == Luma::External && external_luma.empty())
        SPECDEN_ERROR("mode ", rc.name, " needs a luminance image");
    // Runs network n into `to`, its report in its slot. SRd is the plain or the
    // variance model, whichever fits the input.
    auto run_network = [&](Net n, const core::ImageView& to) {
        switch (n) {
        case Net::SRd: r.srd = execute(srd_for(in, r.srd_choice), "srd", mode, in, to, nthreads, progress); break;
        case Net::MC: r.mc = execute(m_mc, "mc", mode, in, to, nthreads, progress); break;
        case Net::Single: r.single = execute(m_single, "single", mode, in, to, nthreads, progress); break;
        case Net::Fast: r.fast = execute(m_fast, "fast", mode, in, to, nthreads, progress); break;
        }
    };
    // mc's colour is the output only where it is the colour network; in a merge only
    // its luminance is, and that needs no symmetry.
    if (m_mc) m_mc->set_rotate_channels(m_symmetric && rc.colour == Net::MC);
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
    r.srd = execute(srd_for(in, r.srd_choice), "srd", Mode::SRd, in, srd_dst, nthreads, {});
    // As in the merge, whose row evaluation builds from this: mc plain.
    if (m_mc) m_mc->set_rotate_channels(false);
    r.mc = execute(m_mc, "mc", Mode::MC, in, mc_dst, nthreads, {});
    return r;
}

}  // namespace specden::ocio
