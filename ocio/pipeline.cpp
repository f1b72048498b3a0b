// SPDX-License-Identifier: Apache-2.0
#include "pipeline.h"

#include "core/error.h"

#include <chrono>
#include <vector>

namespace specden::ocio {

const char* name_of(Mode m)
{
    switch (m) {
    case Mode::SRd: return "srd";
    case Mode::MC: return "mc";
    case Mode::Merged: return "merged";
    case Mode::KeepLuma: return "keep-luma";
    case Mode::ExternalLuma: return "external-luma";
    case Mode::Single: return "single";
    case Mode::Fast: return "fast";
    }
    return "?";
}

Mode parse_mode(const std::string& text)
{
    for (Mode m : {Mode::SRd, Mode::MC, Mode::Merged, Mode::KeepLuma, Mode::ExternalLuma, Mode::Single, Mode::Fast})
        if (text == name_of(m))
            return m;
    SPECDEN_ERROR("unknown mode \"", text, "\" (expected srd, mc, merged, keep-luma, external-luma, single or fast)");
}

bool needs_srd(Mode m) { return m != Mode::MC && m != Mode::Single && m != Mode::Fast; }
bool needs_mc(Mode m) { return m == Mode::MC || m == Mode::Merged; }
bool needs_single(Mode m) { return m == Mode::Single; }
bool needs_fast(Mode m) { return m == Mode::Fast; }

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
    PipelineReport r;
    // mc's colour is the output only in mode mc; in a merge only its luminance is.
    if (m_mc) m_mc->set_rotate_channels(m_symmetric && mode == Mode::MC);
    if (mode == Mode::MC) {
        r.mc = execute(m_mc, "mc", mode, in, dst, nthreads, progress);
        return r;
    }
    if (mode == Mode::Single) {
        r.single = execute(m_single, "single", mode, in, dst, nthreads, progress);
        return r;
    }
    if (mode == Mode::Fast) {
        r.fast = execute(m_fast, "fast", mode, in, dst, nthreads, progress);
        return r;
    }
    if (mode == Mode::ExternalLuma && external_luma.empty())
        SPECDEN_ERROR("mode external-luma needs a luminance image");
    r.srd = execute(srd_for(in, r.srd_choice), "srd", mode, in, dst, nthreads, progress);
    switch (mode) {
    case Mode::Merged: {
        std::vector<float> luma(size_t(dst.width) * dst.height * 3);
        const auto luma_view = core::ImageView::packed(luma.data(), dst.width, dst.height, 3);
        r.mc = execute(m_mc, "mc", mode, in, luma_view, nthreads, progress);
        const auto t0 = std::chrono::steady_clock::now();
        r.merge_fallbacks = merge_luma(m_yuv, dst, luma_view);
        r.merge_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        break;
    }
    case Mode::KeepLuma:
    case Mode::ExternalLuma: {
        const auto t0 = std::chrono::steady_clock::now();
        r.merge_fallbacks = merge_luma(m_yuv, dst, mode == Mode::KeepLuma ? in.color : external_luma);
        r.merge_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        break;
    }
    default: break;
    }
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
