// SPDX-License-Identifier: Apache-2.0
#include "plugin/eval/eval.h"

#include "core/util/error.h"
#include "core/image/emitter_passthrough.h"
#include "core/image/image_stats.h"
#include "core/image/luminance.h"
#include "core/image/metrics.h"
#include "plugin/steps/prepare.h"

#include <OpenImageIO/strutil.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <regex>
#include <set>

namespace fs = std::filesystem;

namespace specden {

namespace {

using core::ImageView;

/// Exposed luminance above which a pixel of the reference (and three of its
/// neighbours) counts as an emitter seen directly: where --denoise:emitters takes over.
constexpr float emitter_threshold = core::EmitterPassthrough{}.full;

/// A reference prepared once for every row: its display images and YUV split, and
/// with a second reference, their mean and the noise terms that correct the scores.
struct Reference {
    int w = 0, h = 0;
    float exposure = 1;
    std::vector<float>* linear = nullptr;  ///< reference a, linear, for relMSE
    std::vector<float> display, yuv;              ///< of a
    bool two = false;
    std::vector<float> display_b, yuv_b, mean_display, mean_yuv;
    double mean_luma = 0;           ///< of a, linear
    std::vector<char> emitter;      ///< a's emitters seen directly
    double emitter_luma = 0;        ///< a's mean linear luminance over them; NaN where it has none
    // |a - b|^2 / 4 of each squared-error column: the variance of the mean of a and b.
    double noise_mse = 0, noise_luma = 0, noise_chroma = 0, noise_shift = 0;

    Reference(std::vector<float>& ref, std::vector<float>* ref_b, int width, int height,
              const ocio::YuvTransform& split)
        : w(width), h(height), linear(&ref)
    {
        // "Exposed from the reference": one exposure for every row of this image (and
        // for both references, so that their difference is noise only).
        exposure = core::auto_exposure(ImageView::packed(ref.data(), w, h, 3));
        display = core::display_from_linear(ImageView::packed(ref.data(), w, h, 3), exposure);
        yuv = to_yuv(display, split);
        mean_luma = mean_luminance(ref, nullptr);
        const std::vector<float> bright = core::emitter_brightness(ImageView::packed(ref.data(), w, h, 3), exposure);
        emitter.resize(bright.size());
        for (size_t i = 0; i < bright.size(); ++i) emitter[i] = bright[i] > emitter_threshold;
        emitter_luma = mean_luminance(ref, &emitter);
        if (!ref_b) return;
        two = true;
        display_b = core::display_from_linear(ImageView::packed(ref_b->data(), w, h, 3), exposure);
        yuv_b = to_yuv(display_b, split);
        mean_display.resize(display.size());
        mean_yuv.resize(yuv.size());
        for (size_t i = 0; i < display.size(); ++i) {
            mean_display[i] = 0.5f * (display[i] + display_b[i]);
            mean_yuv[i] = 0.5f * (yuv[i] + yuv_b[i]);
        }
        noise_mse = core::mse(display, display_b) / 4;
        noise_luma = core::channel_mse(yuv, yuv_b, 3, 0) / 4;
        noise_chroma = core::chroma_mse(yuv, yuv_b) / 4;
        noise_shift = core::colour_shift(yuv, yuv_b, w, h) / 4;
    }

    /// Mean linear Rec.709 luminance of `rgb`, over `mask`'s pixels where given.
    double mean_luminance(const std::vector<float>& rgb, const std::vector<char>* mask) const
    {
        double sum = 0;
        size_t n = 0;
        for (size_t i = 0; i < size_t(w) * h; ++i)
            if (!mask || (*mask)[i]) {
                const double v = core::rec709_luminance(&rgb[i * 3]);
                if (std::isfinite(v)) sum += v, ++n;
            }
        return n ? sum / double(n) : std::nan("");
    }

    /// The display images' BT.709 split: the matrix applies to 0..255 values as is.
    std::vector<float> to_yuv(std::vector<float> display_rgb, const ocio::YuvTransform& split) const
    {
        split.yuv_from_working(ImageView::packed(display_rgb.data(), w, h, 3));
        return display_rgb;
    }
};

/// Metrics of one linear RGB image against the reference; `a` is its display image,
/// computed once by the caller (the report keeps it as the picture).
MetricRow measure(const std::string& section, const std::string& name, std::vector<float>& rgb,
                  const std::vector<float>& a, const Reference& ref, const ocio::YuvTransform& split)
{
    const int w = ref.w, h = ref.h;
    const ImageView img = ImageView::packed(rgb.data(), w, h, 3);
    const std::vector<float> yuv = ref.to_yuv(a, split);
    MetricRow r;
    r.section = section;
    r.name = name;
    r.mse = core::mse(a, ref.display);
    r.psnr = core::psnr_from_mse(r.mse);
    r.ssim = core::ssim(a, ref.display, w, h, 3);
    r.rel_mse = core::relative_mse(img, ImageView::packed(ref.linear->data(), w, h, 3), ref.exposure);
    r.luma_mse = core::channel_mse(yuv, ref.yuv, 3, 0);
    r.chroma_mse = core::chroma_mse(yuv, ref.yuv);
    r.colour_shift = core::colour_shift(yuv, ref.yuv, w, h);
    const core::DetailScores detail = core::detail_scores(yuv, ref.yuv, w, h, 3, 0);
    r.light = ref.mean_luma > 0 ? ref.mean_luminance(rgb, nullptr) / ref.mean_luma : std::nan("");
    if (!std::isnan(ref.emitter_luma)) r.emitter_light = ref.mean_luminance(rgb, &ref.emitter) / ref.emitter_luma;
    r.detail_energy = detail.energy_ratio;
    r.detail_corr = detail.correlation;
    // The swaps with ground truth carry reference a's own noise, which the correction
    // assumes independent of the image scored: they get no truth scores.
    if (!ref.two || section == "b") return r;

    MetricRow::Truth& t = r.truth;
    t.images = 1;
    t.mse = core::mse(a, ref.mean_display) - ref.noise_mse;
    // 60 dB: where the estimate reaches 0 the output is within the references' noise.
    constexpr double psnr_cap = 60.0;
    t.psnr = std::min(psnr_cap, core::psnr_from_mse(std::max(t.mse, 0.0)));
    t.luma_mse = core::channel_mse(yuv, ref.mean_yuv, 3, 0) - ref.noise_luma;
    t.chroma_mse = core::chroma_mse(yuv, ref.mean_yuv) - ref.noise_chroma;
    t.colour_shift = core::colour_shift(yuv, ref.mean_yuv, w, h) - ref.noise_shift;
    const core::DetailScores truth_detail = core::detail_scores_two_refs(yuv, ref.yuv, ref.yuv_b, w, h, 3, 0);
    t.detail_energy = truth_detail.energy_ratio;
    t.detail_corr = truth_detail.correlation;
    t.raw_mse = r.mse;
    t.raw_chroma_mse = r.chroma_mse;
    t.raw_colour_shift = r.colour_shift;
    return r;
}

/// Chrominance of `chroma` with the luminance of `luma`.
std::vector<float> swap(const ocio::YuvTransform& yuv, std::vector<float> chroma,
                        std::vector<float>& luma, int w, int h)
{
    ocio::merge_luma(yuv, ImageView::packed(chroma.data(), w, h, 3),
                     ImageView::packed(luma.data(), w, h, 3));
    return chroma;
}

std::string number(double v, int decimals)
{
    if (std::isinf(v)) return "inf";
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
    return buf;
}

}  // namespace

bool scene_selected(const std::string& folder, const std::string& scenes)
{
    if (scenes.empty()) return true;
    std::smatch m;
    if (!std::regex_search(folder, m, std::regex("(\\d+)$"))) return false;
    const long id = std::stol(m[1]);
    for (auto part : OIIO::Strutil::splits(scenes, ",")) {
        auto dash = part.find('-');
        long lo, hi;
        try {
            lo = std::stol(std::string(part.substr(0, dash)));
            hi = dash == std::string::npos ? lo : std::stol(std::string(part.substr(dash + 1)));
        } catch (const std::exception&) {
            SPECDEN_ERROR("scenes \"", scenes, "\": \"", part, "\" is not an id or a range");
        }
        if (id >= lo && id <= hi) return true;
    }
    return false;
}

std::vector<MetricRow> evaluate(pipeline::Pipeline& pipeline, const OIIO::ImageBuf& noisy,
                                const OIIO::ImageBuf& ref, const Aux& aux, int nthreads,
                                const OIIO::ImageBuf* ref_b, EvalPictures* pictures)
{
    Prepared p = prepare_denoise(noisy, aux, pipeline.required_features(), {}, false, pipeline.wanted_features());
    Prepared r = prepare_denoise(ref, {}, core::Features{}, p.roi);
    // Pixels only: a reference may hold fewer channels (colour alone) than the render.
    auto same_window = [](const OIIO::ROI& x, const OIIO::ROI& y) {
        return x.xbegin == y.xbegin && x.xend == y.xend && x.ybegin == y.ybegin && x.yend == y.yend;
    };
    if (!same_window(r.roi, p.roi) || !same_window(ref.roi(), noisy.roi()))
        SPECDEN_ERROR(image_name(ref, "reference"), ": reference is ", ref.roi().width(), "x",
                      ref.roi().height(), ", noisy image ", image_name(noisy, "noisy"), " is ",
                      noisy.roi().width(), "x", noisy.roi().height());
    std::optional<Prepared> rb;
    if (ref_b) {
        if (!same_window(ref_b->roi(), ref.roi()))
            SPECDEN_ERROR(image_name(*ref_b, "second reference"), ": second reference is ",
                          ref_b->roi().width(), "x", ref_b->roi().height(), ", reference ",
                          image_name(ref, "reference"), " is ", ref.roi().width(), "x", ref.roi().height());
        // The correction holds for two references of equal noise only.
        const int spp_a = ref.spec().get_int_attribute("samplesPerPixel", 0);
        const int spp_b = ref_b->spec().get_int_attribute("samplesPerPixel", 0);
        if (spp_a != spp_b)
            SPECDEN_ERROR(image_name(*ref_b, "second reference"), ": ", spp_b, " spp, but the reference ",
                          image_name(ref, "reference"), " has ", spp_a,
                          " spp; the noise correction needs two references of equal spp");
        rb = prepare_denoise(*ref_b, {}, core::Features{}, p.roi);
    }
    const int w = p.roi.width(), h = p.roi.height();
    std::vector<float> srd(size_t(w) * h * 3), mc(srd.size());
    pipeline.run_networks(p.images(), ImageView::packed(srd.data(), w, h, 3),
                          ImageView::packed(mc.data(), w, h, 3), nthreads);
    std::vector<float> single;
    if (pipeline.richest(pipeline::Role::AllInOne)) {
        single.resize(srd.size());
        pipeline.run(pipeline::Mode::Single, p.images(), ImageView::packed(single.data(), w, h, 3), {}, nthreads);
    }
    // The default network's models for renders with fewer AOVs, each on the input
    // cut down to what it takes: the cost of a missing AOV, row by row.
    std::vector<std::pair<std::string, std::vector<float>>> reduced;
    // Stills: a temporal network (it takes the history) has no row here (scripts/eval/sequences.sh).
    std::vector<const core::UNetFilter*> single_models;
    for (const auto& m : pipeline.models(pipeline::Role::AllInOne).filters())
        if (!m->model().features().history) single_models.push_back(m.get());
    for (size_t i = 1; i < single_models.size(); ++i) {
        const core::Features f = single_models[i]->model().images_needed();
        core::InputImages cut = p.images();
        if (!f.albedo) cut.albedo = {};
        if (!f.normal) cut.normal = {};
        if (!f.depth) cut.depth = {};
        if (!f.variance) cut.variance = {};
        std::vector<float> out(srd.size());
        pipeline.run(pipeline::Mode::Single, cut, ImageView::packed(out.data(), w, h, 3), {}, nthreads);
        const std::string aovs = OIIO::Strutil::replace(core::aov_list(f), ", ", " + ", true);
        reduced.emplace_back("all-in-one, colour" + (aovs.empty() ? std::string(" only") : " + " + aovs), std::move(out));
    }
    std::vector<float> fast;
    if (pipeline.richest(pipeline::Role::Preview)) {
        fast.resize(srd.size());
        pipeline.run(pipeline::Mode::Fast, p.images(), ImageView::packed(fast.data(), w, h, 3), {}, nthreads);
    }

    std::vector<float>& gt = r.color;
    const ocio::YuvTransform& yuv = pipeline.yuv();
    // The L/C columns split display images with the plain BT.709 matrix, whatever
    // space the merge uses, so that they mean the same in every run.
    const ocio::YuvTransform split(pipeline.config(), "lin_rec709", "yuv_bt709");
    const Reference reference(gt, rb ? &rb->color : nullptr, w, h, split);
    std::vector<float> merged = swap(yuv, srd, mc, w, h);
    std::vector<float> gt_color_srd_l = swap(yuv, gt, srd, w, h);
    std::vector<float> gt_color_mc_l = swap(yuv, gt, mc, w, h);
    std::vector<float> gt_l_srd_color = swap(yuv, srd, gt, w, h);
    std::vector<float> gt_l_mc_color = swap(yuv, mc, gt, w, h);
    std::vector<float> srd_color_mc_l = swap(yuv, srd, mc, w, h);
    if (pictures) *pictures = EvalPictures{w, h, {}};
    auto row = [&](const char* section, const char* name, std::vector<float>& img) {
        std::vector<float> display =
            core::display_from_linear(ImageView::packed(img.data(), w, h, 3), reference.exposure);
        MetricRow r = measure(section, name, img, display, reference, split);
        if (pictures && std::string(section) != "b" && std::string(section) != "c")
            pictures->images.emplace_back(name, std::move(display));
        return r;
    };
    std::vector<MetricRow> rows{row("", "noisy input", p.color), row("a", "SRd", srd), row("a", "MC", mc),
                                row("a", "merged", merged)};
    if (!single.empty())
        rows.push_back(row("a", "all-in-one", single));
    for (auto& [name, img] : reduced) rows.push_back(row("a", name.c_str(), img));
    if (!fast.empty())
        rows.push_back(row("a", "fast preview", fast));
    for (MetricRow r : {row("b", "GT.color + SRd.L", gt_color_srd_l),
            row("b", "GT.color + MC.L", gt_color_mc_l),
            row("b", "GT.L + SRd.color", gt_l_srd_color),
            row("b", "GT.L + MC.color", gt_l_mc_color),
            row("c", "SRd.color + MC.L", srd_color_mc_l)})
        rows.push_back(std::move(r));
    if (pictures) {
        pictures->images.emplace_back("reference", reference.display);
        if (!p.albedo.empty())
            pictures->images.emplace_back("albedo",
                                          core::display_from_linear(ImageView::packed(p.albedo.data(), w, h, 3), 1.f));
    }
    return rows;
}

MetricRow measure_image(const std::string& name, const OIIO::ImageBuf& image, const OIIO::ImageBuf& ref,
                        const ocio::ColorConfig& config)
{
    Prepared p = prepare_denoise(image, {}, core::Features{}, {});
    Prepared r = prepare_denoise(ref, {}, core::Features{}, p.roi);
    if (ref.roi().width() != p.roi.width() || ref.roi().height() != p.roi.height())
        SPECDEN_ERROR(image_name(ref, "reference"), ": reference is ", ref.roi().width(), "x",
                      ref.roi().height(), ", the image is ", p.roi.width(), "x", p.roi.height());
    const int w = p.roi.width(), h = p.roi.height();
    const ocio::YuvTransform split(config, "lin_rec709", "yuv_bt709");
    const Reference reference(r.color, nullptr, w, h, split);
    return measure("", name, p.color,
                   core::display_from_linear(ImageView::packed(p.color.data(), w, h, 3), reference.exposure),
                   reference, split);
}

std::vector<EvalCase> find_eval_cases(const std::string& dir, const std::string& scenes,
                                      const std::string& second_ref)
{
    if (!fs::is_directory(dir))
        SPECDEN_ERROR(dir, ": not a folder");
    std::vector<EvalCase> cases;
    const std::regex spp_name("spp0*(\\d+)\\.exr");
    for (auto it = fs::recursive_directory_iterator(dir); it != fs::recursive_directory_iterator();
         ++it) {
        if (it.depth() > 3) {
            it.disable_recursion_pending();
            continue;
        }
        if (!it->is_directory() || !fs::exists(it->path() / "ref.exr"))
            continue;
        const std::string scene = it->path().filename().string();
        if (!scene_selected(scene, scenes))
            continue;
        for (const auto& f : fs::directory_iterator(it->path())) {
            std::smatch m;
            const std::string name = f.path().filename().string();
            if (std::regex_match(name, m, spp_name)) {
                const fs::path ref_b = it->path() / second_ref;
                cases.push_back({scene, f.path().string(), (it->path() / "ref.exr").string(),
                                 std::stoi(m[1]), !second_ref.empty() && fs::exists(ref_b) ? ref_b.string() : ""});
            }
        }
    }
    std::sort(cases.begin(), cases.end(), [](const EvalCase& a, const EvalCase& b) {
        return std::tie(a.spp, a.scene) < std::tie(b.spp, b.scene);
    });
    if (cases.empty())
        SPECDEN_ERROR(dir, ": no scene folders with ref.exr and sppNNNN.exr",
                      scenes.empty() ? "" : " among scenes " + scenes);
    return cases;
}

std::vector<EvalCase> find_eval_cases(const std::vector<std::string>& dirs, const std::string& scenes,
                                      const std::string& second_ref)
{
    if (dirs.size() == 1) return find_eval_cases(dirs.front(), scenes, second_ref);
    SPECDEN_CHECK(!dirs.empty());
    std::vector<EvalCase> cases;
    std::map<std::string, std::string> folder_of;  // scene name -> its folder
    for (const std::string& dir : dirs) {
        std::vector<EvalCase> found;
        try {
            found = find_eval_cases(dir, scenes, second_ref);
        } catch (const Error&) {
            // A folder may hold none of the selected scenes; only all of them empty is an error.
            if (!fs::is_directory(dir)) throw;
            continue;
        }
        for (const EvalCase& c : found) {
            const std::string folder = fs::path(c.ref_path).parent_path().string();
            auto [it, added] = folder_of.emplace(c.scene, folder);
            if (!added && it->second != folder)
                SPECDEN_ERROR("scene ", c.scene, " is in two datasets: ", it->second, " and ", folder);
            cases.push_back(c);
        }
    }
    if (cases.empty())
        SPECDEN_ERROR(OIIO::Strutil::join(dirs, ", "), ": no scene folders with ref.exr and sppNNNN.exr",
                      scenes.empty() ? "" : " among scenes " + scenes);
    std::sort(cases.begin(), cases.end(), [](const EvalCase& a, const EvalCase& b) {
        return std::tie(a.spp, a.scene) < std::tie(b.spp, b.scene);
    });
    return cases;
}

std::vector<MetricRow> average_rows(const std::vector<std::vector<MetricRow>>& per_image)
{
    SPECDEN_CHECK(!per_image.empty());
    std::vector<MetricRow> mean(per_image.front().size());
    for (size_t r = 0; r < mean.size(); ++r) {
        // A fresh row, so that every metric starts at 0, those added later included.
        MetricRow& m = mean[r];
        m.section = per_image.front()[r].section;
        m.name = per_image.front()[r].name;
        double emitter_sum = 0;
        int emitter_images = 0;
        for (const auto& rows : per_image) {
            m.mse += rows[r].mse;
            m.psnr += rows[r].psnr;
            m.ssim += rows[r].ssim;
            m.luma_mse += rows[r].luma_mse;
            m.chroma_mse += rows[r].chroma_mse;
            m.rel_mse += rows[r].rel_mse;
            m.detail_energy += rows[r].detail_energy;
            m.detail_corr += rows[r].detail_corr;
            m.colour_shift += rows[r].colour_shift;
            m.light += rows[r].light;
            if (!std::isnan(rows[r].emitter_light)) {
                emitter_sum += rows[r].emitter_light;
                ++emitter_images;
            }
            const MetricRow::Truth& t = rows[r].truth;
            if (t.images == 0) continue;
            MetricRow::Truth& mt = m.truth;
            mt.images += t.images;
            mt.mse += t.mse, mt.psnr += t.psnr, mt.luma_mse += t.luma_mse, mt.chroma_mse += t.chroma_mse;
            mt.colour_shift += t.colour_shift, mt.detail_energy += t.detail_energy;
            mt.detail_corr += t.detail_corr, mt.raw_mse += t.raw_mse, mt.raw_chroma_mse += t.raw_chroma_mse;
            mt.raw_colour_shift += t.raw_colour_shift;
        }
        const double n = double(per_image.size());
        m.mse /= n, m.psnr /= n, m.ssim /= n, m.luma_mse /= n, m.chroma_mse /= n, m.rel_mse /= n;
        m.detail_energy /= n, m.detail_corr /= n, m.colour_shift /= n, m.light /= n;
        m.emitter_light = emitter_images ? emitter_sum / emitter_images : std::nan("");
        if (MetricRow::Truth& mt = m.truth; mt.images > 0) {
            const double k = mt.images;
            mt.mse /= k, mt.psnr /= k, mt.luma_mse /= k, mt.chroma_mse /= k, mt.colour_shift /= k;
            mt.detail_energy /= k, mt.detail_corr /= k, mt.raw_mse /= k, mt.raw_chroma_mse /= k;
            mt.raw_colour_shift /= k;
        }
    }
    return mean;
}

namespace {

/// The part of a raw score that is the reference's own noise.
double noise_share(double corrected, double raw) { return raw > 0 ? 1.0 - corrected / raw : 0.0; }

/// Colour shift relative to the noisy input's (the group's first row), or NaN.
double shift_vs_input(const EvalGroup& g, const MetricRow& r)
{
    const MetricRow& input = g.mean.front();
    return input.name == "noisy input" && input.truth.colour_shift > 0
               ? r.truth.colour_shift / input.truth.colour_shift
               : std::nan("");
}

}  // namespace

std::string format_eval(const std::vector<EvalGroup>& groups, const std::string& format)
{
    std::string out;
    if (format == "md") {
        for (const EvalGroup& g : groups) {
            out += "### " + g.label + " (" + std::to_string(g.images) + " images)\n\n";
            out += "| | output | MSE | PSNR | SSIM | L MSE | C MSE | colour shift | relMSE | detail energy | detail corr | "
                   "light | emitters |\n";
            out += "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
            for (const MetricRow& r : g.mean)
                out += "| " + r.section + " | " + r.name + " | " + number(r.mse, 3) + " | " +
                       number(r.psnr, 3) + " | " + number(r.ssim, 3) + " | " +
                       number(r.luma_mse, 3) + " | " + number(r.chroma_mse, 3) + " | " +
                       number(r.colour_shift, 3) + " | " + number(r.rel_mse, 4) + " | " +
                       number(r.detail_energy, 3) + " | " + number(r.detail_corr, 3) + " | " + number(r.light, 3) +
                       " | " + (std::isnan(r.emitter_light) ? "" : number(r.emitter_light, 3)) + " |\n";
            out += "\n";
            if (g.mean.front().truth.images == 0) continue;
            out += "#### " + g.label + ", against the truth (noise-corrected with a second reference, " +
                   std::to_string(g.mean.front().truth.images) + " images)\n\n";
            out += "| | output | MSE | PSNR | L MSE | C MSE | colour shift | shift / input's | detail energy | "
                   "detail corr | ref. noise in MSE | in C MSE | in colour shift |\n";
            out += "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
            for (const MetricRow& r : g.mean) {
                const MetricRow::Truth& t = r.truth;
                if (t.images == 0) continue;  // a swap with the reference: see MetricRow::Truth
                const double ratio = shift_vs_input(g, r);
                out += "| " + r.section + " | " + r.name + " | " + number(t.mse, 3) + " | " + number(t.psnr, 3) +
                       " | " + number(t.luma_mse, 3) + " | " + number(t.chroma_mse, 3) + " | " +
                       number(t.colour_shift, 3) + " | " + (std::isnan(ratio) ? "" : number(ratio, 3)) + " | " +
                       number(t.detail_energy, 3) + " | " + number(t.detail_corr, 3) + " | " +
                       number(100 * noise_share(t.mse, t.raw_mse), 0) + "% | " +
                       number(100 * noise_share(t.chroma_mse, t.raw_chroma_mse), 0) + "% | " +
                       number(100 * noise_share(t.colour_shift, t.raw_colour_shift), 0) + "% |\n";
            }
            out += "\n";
        }
    } else if (format == "csv") {
        out = "group,images,section,output,mse,psnr,ssim,luma_mse,chroma_mse,rel_mse,detail_energy,detail_corr,"
              "colour_shift,truth_images,truth_mse,truth_psnr,truth_luma_mse,truth_chroma_mse,truth_colour_shift,"
              "truth_detail_energy,truth_detail_corr,ref_noise_share_mse,ref_noise_share_chroma_mse,"
              "ref_noise_share_colour_shift,light,emitter_light\n";
        for (const EvalGroup& g : groups)
            for (const MetricRow& r : g.mean) {
                const MetricRow::Truth& t = r.truth;
                out += "\"" + g.label + "\"," + std::to_string(g.images) + "," + r.section + ",\"" + r.name +
                       "\"," + number(r.mse, 4) + "," + number(r.psnr, 4) + "," + number(r.ssim, 5) +
                       "," + number(r.luma_mse, 4) + "," + number(r.chroma_mse, 4) + "," +
                       number(r.rel_mse, 5) + "," + number(r.detail_energy, 4) + "," +
                       number(r.detail_corr, 4) + "," + number(r.colour_shift, 4) + "," +
                       std::to_string(t.images);
                // Empty fields where no image of the group has a second reference.
                const std::string light = "," + number(r.light, 4) + "," +
                                          (std::isnan(r.emitter_light) ? "" : number(r.emitter_light, 4)) + "\n";
                if (t.images == 0) {
                    out += ",,,,,,,,,," + light;
                    continue;
                }
                out += "," + number(t.mse, 4) + "," + number(t.psnr, 4) + "," + number(t.luma_mse, 4) + "," +
                       number(t.chroma_mse, 4) + "," + number(t.colour_shift, 4) + "," +
                       number(t.detail_energy, 4) + "," + number(t.detail_corr, 4) + "," +
                       number(noise_share(t.mse, t.raw_mse), 4) + "," +
                       number(noise_share(t.chroma_mse, t.raw_chroma_mse), 4) + "," +
                       number(noise_share(t.colour_shift, t.raw_colour_shift), 4) + light;
            }
    } else if (format == "json") {
        // JSON has no infinity: an infinite PSNR is the string "inf".
        // A light ratio of an image without light is NaN: null.
        auto num = [](double v, int d) { return std::isinf(v) ? "\"inf\"" : std::isnan(v) ? "null" : number(v, d); };
        out = "[";
        for (size_t i = 0; i < groups.size(); ++i) {
            const EvalGroup& g = groups[i];
            out += std::string(i ? "," : "") + "{\"group\":\"" + g.label +
                   "\",\"images\":" + std::to_string(g.images) + ",\"rows\":[";
            for (size_t j = 0; j < g.mean.size(); ++j) {
                const MetricRow& r = g.mean[j];
                const MetricRow::Truth& t = r.truth;
                out += std::string(j ? "," : "") + "{\"section\":\"" + r.section + "\",\"output\":\"" +
                       r.name + "\",\"mse\":" + num(r.mse, 4) + ",\"psnr\":" + num(r.psnr, 4) +
                       ",\"ssim\":" + num(r.ssim, 5) + ",\"luma_mse\":" + num(r.luma_mse, 4) +
                       ",\"chroma_mse\":" + num(r.chroma_mse, 4) + ",\"rel_mse\":" +
                       num(r.rel_mse, 5) + ",\"detail_energy\":" + num(r.detail_energy, 4) +
                       ",\"detail_corr\":" + num(r.detail_corr, 4) +
                       ",\"colour_shift\":" + num(r.colour_shift, 4) + ",\"light\":" + num(r.light, 4) +
                       (std::isnan(r.emitter_light) ? "" : ",\"emitter_light\":" + num(r.emitter_light, 4));
                if (t.images > 0)
                    out += ",\"truth\":{\"images\":" + std::to_string(t.images) + ",\"mse\":" + num(t.mse, 4) +
                           ",\"psnr\":" + num(t.psnr, 4) + ",\"luma_mse\":" + num(t.luma_mse, 4) +
                           ",\"chroma_mse\":" + num(t.chroma_mse, 4) + ",\"colour_shift\":" +
                           num(t.colour_shift, 4) + ",\"detail_energy\":" + num(t.detail_energy, 4) +
                           ",\"detail_corr\":" + num(t.detail_corr, 4) + ",\"ref_noise_share\":{\"mse\":" +
                           num(noise_share(t.mse, t.raw_mse), 4) + ",\"chroma_mse\":" +
                           num(noise_share(t.chroma_mse, t.raw_chroma_mse), 4) + ",\"colour_shift\":" +
                           num(noise_share(t.colour_shift, t.raw_colour_shift), 4) + "}}";
                out += "}";
            }
            out += "]}";
        }
        out += "]\n";
    } else {
        SPECDEN_ERROR("unknown format \"", format, "\" (expected md, csv or json)");
    }
    return out;
}

}  // namespace specden
