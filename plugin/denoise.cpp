// SPDX-License-Identifier: Apache-2.0
// The ImageBufAlgo-style entry points: find channels, resolve the ROI, run the engine.
#include "specden/denoise.h"

#include "plugin/steps/prepare.h"
#include "plugin/steps/shipped_models.h"
#include "plugin/steps/spectral_denoise.h"
#include "plugin/steps/spectral_layout.h"
#include "plugin/steps/temporal.h"
#include "core/util/error.h"

#include <OpenImageIO/imagebufalgo.h>

#include <chrono>
#include <cmath>
#include <mutex>

namespace specden {

namespace {

std::string non_finite_line(const char* what, const core::NonFiniteCount& n)
{
    if (n.total() == 0)
        return {};
    return std::string("\nwarning: ") + what + ": " + std::to_string(n.nan) + " NaN and " +
           std::to_string(n.inf) + " Inf values, replaced by 0";
}

}  // namespace

std::string shipped_model_path(const std::string& name) { return find_shipped_model(name); }

std::vector<SpectralChannel> spectral_channels(const OIIO::ImageSpec& spec)
{
    std::vector<SpectralChannel> out;
    for (const SpectralBand& b : find_spectral_layout(spec).bands) out.push_back({b.channel, b.wavelength_nm});
    return out;
}

std::vector<double> spectral_rgb_weights(const std::vector<double>& wavelengths_nm, const OIIO::ImageSpec* spec)
{
    return observer_rgb_weights(wavelengths_nm, spec);
}

struct Denoiser::Impl {
    Options opt;
    pipeline::Mode mode = pipeline::Mode::Merged;
    std::unique_ptr<pipeline::Pipeline> pipeline;
    core::Features required, wanted;  // what every loaded network needs; what some model reads
    std::string error;
    std::mutex running;  // one run at a time: the networks' arenas are reused

    /// Whether mode `m`'s output network has a model that reads the history.
    bool takes_history(pipeline::Mode m) const
    {
        for (const auto& f : pipeline->models(pipeline::colour_role(m)).filters())
            if (f->model().features().history) return true;
        return false;
    }
};

Denoiser::Denoiser(const Options& opt) : m_impl(std::make_unique<Impl>())
{
    m_impl->opt = opt;
    try {
        m_impl->mode = pipeline::parse_mode(opt.mode);
        if (opt.temporal_method != "network" && opt.temporal_method != "blend")
            SPECDEN_ERROR("temporal '", opt.temporal_method, "': expected network or blend");
        if (opt.spectral != "shared" && opt.spectral != "per-band" && opt.spectral != "off")
            SPECDEN_ERROR("spectral '", opt.spectral, "': expected shared, per-band or off");
        m_impl->pipeline = load_pipeline(opt, networks_for(opt.mode));
        m_impl->required = m_impl->pipeline->required_features();
        m_impl->wanted = m_impl->pipeline->wanted_features();
    } catch (const std::exception& e) {
        m_impl->error = e.what();
    }
}

Denoiser::~Denoiser() = default;
Denoiser::Denoiser(Denoiser&&) noexcept = default;
Denoiser& Denoiser::operator=(Denoiser&&) noexcept = default;

bool Denoiser::ok() const { return m_impl->pipeline != nullptr; }
const std::string& Denoiser::error() const { return m_impl->error; }

namespace {

std::vector<std::string> aov_names(const core::Features& f)
{
    std::vector<std::string> names;
    if (f.albedo) names.emplace_back("albedo");
    if (f.normal) names.emplace_back("normal");
    if (f.depth) names.emplace_back("depth");
    return names;
}

}  // namespace

std::vector<std::string> Denoiser::inputs() const { return aov_names(m_impl->wanted); }
std::vector<std::string> Denoiser::required_inputs() const { return aov_names(m_impl->required); }

bool Denoiser::run(OIIO::ImageBuf& dst, const OIIO::ImageBuf& color, const Aux& aux, OIIO::ROI roi,
                   int nthreads, Report* report)
{
    return run(dst, color, aux, roi, nthreads, report, {});
}

bool Denoiser::run(OIIO::ImageBuf& dst, const OIIO::ImageBuf& color, const Aux& aux, OIIO::ROI roi,
                   int nthreads, Report* report, const Progress& progress)
{
    std::lock_guard<std::mutex> lock(m_impl->running);
    if (!ok()) {
        dst.errorfmt("{}", m_impl->error);
        return false;
    }
    try {
        const pipeline::Mode mode = m_impl->mode;
        using clock = std::chrono::steady_clock;
        auto since = [](clock::time_point t) { return std::chrono::duration<double>(clock::now() - t).count(); };
        auto t = clock::now();
        // A spectral image's bands are read first: a malformed layout is an error before any work.
        const SpectralLayout spectral = find_spectral_layout(color.spec());
        Prepared p = prepare_denoise(color, aux, m_impl->required, roi, mode == pipeline::Mode::ExternalLuma,
                                     m_impl->wanted);
        const int w = p.roi.width(), h = p.roi.height();
        std::vector<float> out(size_t(w) * h * 3);
        const double input_seconds = since(t);
        // A frame of a sequence: the previous output, warped here, is either read by the
        // temporal network beside the noisy frame, or blended into the result; both even
        // out the change of the residual error from frame to frame.
        t = clock::now();
        std::string temporal;
        std::optional<History> history;
        if (m_impl->opt.temporal) history = follow_history(color, p, aux, m_impl->opt.layer, temporal);
        const bool network_history = history && m_impl->opt.temporal_method == "network" &&
                                     m_impl->takes_history(mode);
        core::InputImages in = p.images();
        std::vector<float> history_rgb;
        if (network_history) {
            history_rgb = history->radiance(p.color);
            in.history = core::ImageView::packed(history_rgb.data(), w, h, 3);
            in.history_trust = core::ImageView::packed(history->trust.data(), w, h, 1);
        }
        double temporal_seconds = since(t);
        pipeline::PipelineReport r = m_impl->pipeline->run(
            mode, in, core::ImageView::packed(out.data(), w, h, 3), p.luma_view(), nthreads, progress);
        t = clock::now();
        if (network_history)
            temporal = OIIO::Strutil::fmt::format("temporal: network: {}; {:.1f} % of the pixels followed it",
                                                  history->description,
                                                  100.0 * double(history->trusted) / double(history->pixels));
        else if (history)
            temporal = blend_history(out, *history);
        temporal_seconds += since(t);
        t = clock::now();
        // The bands after the RGB: the denoised RGB is their guide and their target.
        DenoisedBands bands;
        if (!spectral.empty() && m_impl->opt.spectral != "off") {
            BandOptions bo;
            bo.method = m_impl->opt.spectral;
            bo.match_rgb = m_impl->opt.spectral_match;
            bo.max_memory_mb = m_impl->opt.max_memory_mb;
            bo.threads = nthreads;
            bands = denoise_bands(color, spectral, p, out, bo);
        }
        const double spectral_seconds = since(t);
        t = clock::now();
        // dst == color (as ImageBufAlgo allows): RGB is replaced in place, sparing a
        // copy of every channel of the frame.
        const bool in_place = &dst == &color && can_write_in_place(dst, p, m_impl->opt.layer);
        // dst already holds a frame of this shape (a caller denoising frame after frame
        // into one ImageBuf): the copy goes into its pixels. A fresh buffer's first touch
        // of every page cost more than the copy (about a fifth of a 720p preview frame).
        const bool refill = !in_place && can_refill(dst, color, p, m_impl->opt.layer);
        OIIO::ImageBuf result;
        if (in_place)
            set_rgb(dst, p, out);
        else if (refill)
            refill_with_rgb(dst, color, p, out);
        else
            result = image_with_rgb(color, p, out, m_impl->opt.layer);
        if (!bands.planes.empty()) set_bands(in_place || refill ? dst : result, spectral, p.roi, bands.planes);
        const double output_seconds = since(t);
        if (report) {
            auto& stages = report->stage_seconds;
            stages = {{"input", input_seconds}};
            for (const pipeline::RoleInfo& role : pipeline::roles())
                if (const auto& f = r[role.role]) {
                    stages.emplace_back(role.name, f->run_seconds);
                    stages.emplace_back(std::string(role.name) + " build", f->build_seconds);
                }
            if (r.merge_seconds > 0) stages.emplace_back("merge", r.merge_seconds);
            if (!temporal.empty()) stages.emplace_back("temporal", temporal_seconds);
            if (!bands.planes.empty()) stages.emplace_back("spectral", spectral_seconds);
            stages.emplace_back("output", output_seconds);
            std::string s = std::string("mode ") + pipeline::name_of(mode);
            for (const std::string& c : p.chosen)
                s += "\n" + c;
            bool trained = true;
            for (const core::UNetFilter* f : m_impl->pipeline->filters()) {
                s += "\n" + f->model().source() + ": network " + f->model().net().name +
                     (f->model().trained() ? "" : " (UNTRAINED weights)");
                trained &= f->model().trained();
            }
            s += "\n" + r.summary();
            if (!temporal.empty()) s += "\n" + temporal;
            else if (aux.previous.initialized()) s += "\ntemporal: off (Options::temporal)";
            if (!bands.summary.empty())
                s += "\n" + bands.summary;
            else if (!spectral.empty())
                s += "\nspectral: " + spectral.summary() +
                     "; the bands are passed through as they came (Options::spectral off)";
            // Every network reads the same colour, so count the inputs once.
            if (!r.first()) SPECDEN_ERROR("mode ", pipeline::name_of(mode), " ran no network");
            const core::FilterReport& first = *r.first();
            s += non_finite_line("colour", first.color_non_finite) +
                 non_finite_line("albedo", first.albedo_non_finite) +
                 non_finite_line("normal", first.normal_non_finite) +
                 non_finite_line("depth", first.depth_non_finite) +
                 non_finite_line("variance", first.variance_non_finite);
            report->summary = s;
            report->non_finite = first.non_finite_total();
            report->model_trained = trained;
            report->missing_inputs.clear();
            const core::Features& m = r.missing;
            for (const auto& [on, name] : {std::pair{m.albedo, "albedo"}, std::pair{m.normal, "normal"},
                                           std::pair{m.depth, "depth"}, std::pair{m.variance, "variance"}})
                if (on) report->missing_inputs.emplace_back(name);
        }
        if (!in_place && !refill) dst = std::move(result);
        return true;
    } catch (const std::exception& e) {
        dst.errorfmt("{}", e.what());
        return false;
    }
}

bool denoise(OIIO::ImageBuf& dst, const OIIO::ImageBuf& color, const Aux& aux, const Options& opt,
             OIIO::ROI roi, int nthreads, Report* report)
{
    Denoiser d(opt);
    return d.run(dst, color, aux, roi, nthreads, report);
}

OIIO::ImageBuf denoise(const OIIO::ImageBuf& color, const Aux& aux, const Options& opt,
                       OIIO::ROI roi, int nthreads, Report* report)
{
    OIIO::ImageBuf dst;
    if (!denoise(dst, color, aux, opt, roi, nthreads, report) && !dst.has_error())
        dst.errorfmt("specden::denoise: unknown error");
    return dst;
}

}  // namespace specden
