// SPDX-License-Identifier: Apache-2.0
#include "plugin/eval.h"

#include "core/error.h"
#include "core/image_stats.h"
#include "core/metrics.h"
#include "plugin/prepare.h"

#include <OpenImageIO/strutil.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <regex>
#include <set>

namespace fs = std::filesystem;

namespace specden {

namespace {

using core::ImageView;

/// Metrics of one linear RGB image against the reference.
MetricRow measure(const std::string& section, const std::string& name, std::vector<float>& rgb,
                  std::vector<float>& ref, int w, int h, float exposure,
                  const ocio::YuvTransform& yuv)
{
    const ImageView img = ImageView::packed(rgb.data(), w, h, 3);
    const ImageView gt = ImageView::packed(ref.data(), w, h, 3);
    std::vector<float> a = core::display_from_linear(img, exposure);
    std::vector<float> b = core::display_from_linear(gt, exposure);
    MetricRow r;
    r.section = section;
    r.name = name;
    r.mse = core::mse(a, b);
    r.psnr = core::psnr_from_mse(r.mse);
    r.ssim = core::ssim(a, b, w, h, 3);
    r.rel_mse = core::relative_mse(img, gt, exposure);
    // The YUV split of the display images: the matrix applies to 0..255 values as is.
    yuv.yuv_from_working(ImageView::packed(a.data(), w, h, 3));
    yuv.yuv_from_working(ImageView::packed(b.data(), w, h, 3));
    r.luma_mse = core::channel_mse(a, b, 3, 0);
    const core::DetailScores detail = core::detail_scores(a, b, w, h, 3, 0);
    r.detail_energy = detail.energy_ratio;
    r.detail_corr = detail.correlation;
    r.chroma_mse = 0.5 * (core::channel_mse(a, b, 3, 1) + core::channel_mse(a, b, 3, 2));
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

std::vector<MetricRow> evaluate(ocio::Pipeline& pipeline, const OIIO::ImageBuf& noisy,
                                const OIIO::ImageBuf& ref, const Aux& aux, int nthreads)
{
    Prepared p = prepare_denoise(noisy, aux, pipeline.features(), {}, false, pipeline.wants_variance());
    Prepared r = prepare_denoise(ref, {}, core::Features{}, p.roi);
    if (r.roi != p.roi || ref.roi() != noisy.roi())
        SPECDEN_ERROR(image_name(ref, "reference"), ": reference is ", ref.roi().width(), "x",
                      ref.roi().height(), ", noisy image ", image_name(noisy, "noisy"), " is ",
                      noisy.roi().width(), "x", noisy.roi().height());
    const int w = p.roi.width(), h = p.roi.height();
    std::vector<float> srd(size_t(w) * h * 3), mc(srd.size());
    pipeline.run_networks(p.images(), ImageView::packed(srd.data(), w, h, 3),
                          ImageView::packed(mc.data(), w, h, 3), nthreads);
    std::vector<float> single;
    if (pipeline.single()) {
        single.resize(srd.size());
        pipeline.run(ocio::Mode::Single, p.images(), ImageView::packed(single.data(), w, h, 3), {}, nthreads);
    }
    std::vector<float> fast;
    if (pipeline.fast()) {
        fast.resize(srd.size());
        pipeline.run(ocio::Mode::Fast, p.images(), ImageView::packed(fast.data(), w, h, 3), {}, nthreads);
    }

    std::vector<float>& gt = r.color;
    const ocio::YuvTransform& yuv = pipeline.yuv();
    // The L/C columns split display images with the plain BT.709 matrix, whatever
    // space the merge uses, so that they mean the same in every run.
    const ocio::YuvTransform split(pipeline.config(), "lin_rec709", "yuv_bt709");
    // "Exposed from the reference": one exposure for every row of this image.
    const float exposure = core::auto_exposure(ImageView::packed(gt.data(), w, h, 3));
    std::vector<float> merged = swap(yuv, srd, mc, w, h);
    std::vector<float> gt_color_srd_l = swap(yuv, gt, srd, w, h);
    std::vector<float> gt_color_mc_l = swap(yuv, gt, mc, w, h);
    std::vector<float> gt_l_srd_color = swap(yuv, srd, gt, w, h);
    std::vector<float> gt_l_mc_color = swap(yuv, mc, gt, w, h);
    std::vector<float> srd_color_mc_l = swap(yuv, srd, mc, w, h);
    auto row = [&](const char* section, const char* name, std::vector<float>& img) {
        return measure(section, name, img, gt, w, h, exposure, split);
    };
    std::vector<MetricRow> rows{row("", "noisy input", p.color), row("a", "SRd", srd), row("a", "MC", mc),
                                row("a", "merged", merged)};
    if (!single.empty())
        rows.push_back(row("a", "all-in-one", single));
    if (!fast.empty())
        rows.push_back(row("a", "fast preview", fast));
    for (MetricRow r : {row("b", "GT.color + SRd.L", gt_color_srd_l),
            row("b", "GT.color + MC.L", gt_color_mc_l),
            row("b", "GT.L + SRd.color", gt_l_srd_color),
            row("b", "GT.L + MC.color", gt_l_mc_color),
            row("c", "SRd.color + MC.L", srd_color_mc_l)})
        rows.push_back(std::move(r));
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
    const float exposure = core::auto_exposure(ImageView::packed(r.color.data(), w, h, 3));
    const ocio::YuvTransform split(config, "lin_rec709", "yuv_bt709");
    return measure("", name, p.color, r.color, w, h, exposure, split);
}

std::vector<EvalCase> find_eval_cases(const std::string& dir, const std::string& scenes)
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
            if (std::regex_match(name, m, spp_name))
                cases.push_back({scene, f.path().string(), (it->path() / "ref.exr").string(),
                                 std::stoi(m[1])});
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

std::vector<EvalCase> find_eval_cases(const std::vector<std::string>& dirs, const std::string& scenes)
{
    if (dirs.size() == 1) return find_eval_cases(dirs.front(), scenes);
    SPECDEN_CHECK(!dirs.empty());
    std::vector<EvalCase> cases;
    std::map<std::string, std::string> folder_of;  // scene name -> its folder
    for (const std::string& dir : dirs) {
        std::vector<EvalCase> found;
        try {
            found = find_eval_cases(dir, scenes);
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
        for (const auto& rows : per_image) {
            m.mse += rows[r].mse;
            m.psnr += rows[r].psnr;
            m.ssim += rows[r].ssim;
            m.luma_mse += rows[r].luma_mse;
            m.chroma_mse += rows[r].chroma_mse;
            m.rel_mse += rows[r].rel_mse;
            m.detail_energy += rows[r].detail_energy;
            m.detail_corr += rows[r].detail_corr;
        }
        const double n = double(per_image.size());
        m.mse /= n, m.psnr /= n, m.ssim /= n, m.luma_mse /= n, m.chroma_mse /= n, m.rel_mse /= n;
        m.detail_energy /= n, m.detail_corr /= n;
    }
    return mean;
}

std::string format_eval(const std::vector<EvalGroup>& groups, const std::string& format)
{
    std::string out;
    if (format == "md") {
        for (const EvalGroup& g : groups) {
            out += "### " + g.label + " (" + std::to_string(g.images) + " images)\n\n";
            out += "| | output | MSE | PSNR | SSIM | L MSE | C MSE | relMSE | detail energy | detail corr |\n";
            out += "|---|---|---|---|---|---|---|---|---|---|\n";
            for (const MetricRow& r : g.mean)
                out += "| " + r.section + " | " + r.name + " | " + number(r.mse, 3) + " | " +
                       number(r.psnr, 3) + " | " + number(r.ssim, 3) + " | " +
                       number(r.luma_mse, 3) + " | " + number(r.chroma_mse, 3) + " | " +
                       number(r.rel_mse, 4) + " | " + number(r.detail_energy, 3) + " | " +
                       number(r.detail_corr, 3) + " |\n";
            out += "\n";
        }
    } else if (format == "csv") {
        out = "group,images,section,output,mse,psnr,ssim,luma_mse,chroma_mse,rel_mse,detail_energy,detail_corr\n";
        for (const EvalGroup& g : groups)
            for (const MetricRow& r : g.mean)
                out += g.label + "," + std::to_string(g.images) + "," + r.section + ",\"" + r.name +
                       "\"," + number(r.mse, 4) + "," + number(r.psnr, 4) + "," + number(r.ssim, 5) +
                       "," + number(r.luma_mse, 4) + "," + number(r.chroma_mse, 4) + "," +
                       number(r.rel_mse, 5) + "," + number(r.detail_energy, 4) + "," +
                       number(r.detail_corr, 4) + "\n";
    } else if (format == "json") {
        // JSON has no infinity: an infinite PSNR is the string "inf".
        auto num = [](double v, int d) { return std::isinf(v) ? "\"inf\"" : number(v, d); };
        out = "[";
        for (size_t i = 0; i < groups.size(); ++i) {
            const EvalGroup& g = groups[i];
            out += std::string(i ? "," : "") + "{\"group\":\"" + g.label +
                   "\",\"images\":" + std::to_string(g.images) + ",\"rows\":[";
            for (size_t j = 0; j < g.mean.size(); ++j) {
                const MetricRow& r = g.mean[j];
                out += std::string(j ? "," : "") + "{\"section\":\"" + r.section + "\",\"output\":\"" +
                       r.name + "\",\"mse\":" + num(r.mse, 4) + ",\"psnr\":" + num(r.psnr, 4) +
                       ",\"ssim\":" + num(r.ssim, 5) + ",\"luma_mse\":" + num(r.luma_mse, 4) +
                       ",\"chroma_mse\":" + num(r.chroma_mse, 4) + ",\"rel_mse\":" +
                       num(r.rel_mse, 5) + ",\"detail_energy\":" + num(r.detail_energy, 4) +
                       ",\"detail_corr\":" + num(r.detail_corr, 4) + "}";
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
