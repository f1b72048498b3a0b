// SPDX-License-Identifier: Apache-2.0
#include "plugin/eval/spectral_eval.h"

#include "core/util/error.h"
#include "plugin/steps/prepare.h"
#include "plugin/steps/spectral_denoise.h"
#include "plugin/steps/spectral_layout.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/strutil.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>

namespace specden {

namespace {

struct SpectralFile {
    std::string path;
    OIIO::ImageBuf image;
    SpectralLayout layout;
    std::vector<float> planes, rgb;
};

SpectralFile open_spectral(const std::string& path)
{
    if (!std::filesystem::exists(path)) SPECDEN_ERROR(path, ": no such file");
    SpectralFile f{path, OIIO::ImageBuf(path), {}, {}, {}};
    if (!f.image.init_spec(path, 0, 0)) SPECDEN_ERROR(path, ": ", f.image.geterror());
    force_read(f.image, path);
    try {
        f.layout = find_spectral_layout(f.image.spec());
    } catch (const Error& e) {
        SPECDEN_ERROR(path, ": ", e.what());
    }
    if (f.layout.empty())
        SPECDEN_ERROR(path, ": no emissive bands (S0.* channels of the spectral layout; found ",
                      OIIO::Strutil::join(f.image.spec().channelnames, ", "), ")");
    const OIIO::ROI roi = f.image.roi();
    f.planes = band_planes(f.image, f.layout, roi);
    // Its RGB, when it has R, G, B: the bands' agreement with it is scored.
    std::vector<int> idx;
    for (const char* c : {"R", "G", "B"}) {
        const int i = f.image.spec().channelindex(c);
        if (i >= 0) idx.push_back(i);
    }
    if (idx.size() == 3) f.rgb = packed_channels(f.image, idx, roi);
    return f;
}

void check_same(const SpectralFile& f, const SpectralFile& ref)
{
    if (f.image.spec().width != ref.image.spec().width || f.image.spec().height != ref.image.spec().height)
        SPECDEN_ERROR(f.path, ": ", f.image.spec().width, "x", f.image.spec().height, ", the reference ", ref.path,
                      " is ", ref.image.spec().width, "x", ref.image.spec().height);
    if (f.layout.bands.size() != ref.layout.bands.size())
        SPECDEN_ERROR(f.path, ": ", f.layout.bands.size(), " bands, the reference ", ref.path, " has ",
                      ref.layout.bands.size());
    for (size_t i = 0; i < f.layout.bands.size(); ++i)
        if (std::fabs(f.layout.bands[i].wavelength_nm - ref.layout.bands[i].wavelength_nm) > 1e-3)
            SPECDEN_ERROR(f.path, ": band ", f.image.spec().channel_name(f.layout.bands[i].channel), " is not the ",
                          "reference's ", ref.image.spec().channel_name(ref.layout.bands[i].channel));
}

core::Planes planes_of(SpectralFile& f)
{
    return {f.planes.data(), int(f.layout.bands.size()), f.image.spec().width, f.image.spec().height};
}

}  // namespace

BandEval evaluate_bands(const std::vector<std::string>& images, const std::string& ref_path, const std::string& ref_b_path)
{
    if (images.empty()) SPECDEN_ERROR("eval --bands: no images to score");
    SpectralFile ref = open_spectral(ref_path);
    std::optional<SpectralFile> ref_b;
    if (!ref_b_path.empty()) {
        ref_b.emplace(open_spectral(ref_b_path));
        check_same(*ref_b, ref);
    }
    BandEval eval;
    for (const SpectralBand& b : ref.layout.bands) eval.wavelengths_nm.push_back(b.wavelength_nm);
    // The reference's weights: its own RGB calibrates the bands' scale best (the least noise).
    const std::vector<float> rgb = ref.rgb.empty() ? std::vector<float>(ref.planes.size() / ref.layout.bands.size() * 3, 0.f)
                                                   : ref.rgb;
    const BandWeights bw = band_weights(ref.image, ref.layout, ref.image.roi(), ref.planes, rgb);
    core::Planes a = planes_of(ref);
    std::optional<core::Planes> b;
    if (ref_b) b = planes_of(*ref_b);
    {
        const core::BandScores own = core::score_bands(a, b ? *b : a, nullptr, bw.weights,
                                                       ref.rgb.empty() ? nullptr : ref.rgb.data(), bw.luminance);
        eval.reference_consistency = own.consistency;
        eval.reference_consistency_blocks = own.consistency_blocks;
        eval.reference_chroma_consistency_blocks = own.chroma_consistency_blocks;
        if (b) eval.reference_angle_deg = core::score_bands(a, *b, nullptr, bw.weights, nullptr, bw.luminance).angle_deg;
    }
    for (const std::string& path : images) {
        SpectralFile f = open_spectral(path);
        check_same(f, ref);
        eval.rows.push_back({path, core::score_bands(planes_of(f), a, b ? &*b : nullptr, bw.weights,
                                                     f.rgb.empty() ? nullptr : f.rgb.data(), bw.luminance)});
    }
    return eval;
}

std::string format_band_eval(const BandEval& e, const std::string& kind)
{
    using OIIO::Strutil::fmt::format;
    auto pct = [](double v) { return v < 0 ? std::string("-") : format("{:.2f} %", 100 * v); };
    const bool truth = !e.rows.empty() && e.rows.front().scores.truth;
    if (kind == "json") {
        nlohmann::json j;
        j["wavelengths_nm"] = e.wavelengths_nm;
        j["reference"] = {{"consistency", e.reference_consistency},
                          {"consistency_blocks", e.reference_consistency_blocks},
                          {"chroma_consistency_blocks", e.reference_chroma_consistency_blocks}};
        if (e.reference_angle_deg >= 0) j["reference"]["angle_to_second_deg"] = e.reference_angle_deg;
        for (const BandEvalRow& r : e.rows) {
            const core::BandScores& s = r.scores;
            nlohmann::json row = {{"image", r.name},       {"band_mse", s.band_mse},   {"mse", s.mse},
                                  {"rel_mse", s.rel_mse},  {"angle_deg", s.angle_deg}, {"rgb_mse", s.rgb_mse},
                                  {"negative", s.negative}};
            if (s.consistency >= 0) {
                row["consistency"] = s.consistency;
                row["consistency_blocks"] = s.consistency_blocks;
                row["chroma_consistency_blocks"] = s.chroma_consistency_blocks;
            }
            if (s.line_band >= 0)
                row["line"] = {{"wavelength_nm", e.wavelengths_nm[s.line_band]}, {"height_ratio", s.line_height_ratio}};
            if (s.truth)
                row["truth"] = {{"band_mse", s.band_mse_truth}, {"mse", s.mse_truth}, {"rel_mse", s.rel_mse_truth},
                                {"angle_deg", s.angle_truth_deg}, {"rgb_mse", s.rgb_mse_truth}};
            j["images"].push_back(row);
        }
        return j.dump(1) + "\n";
    }
    if (kind == "csv") {
        std::string out = "image,mse,rel_mse,angle_deg,rgb_mse,consistency,consistency_blocks,chroma_consistency_blocks,negative,line_nm,line_height_ratio";
        if (truth) out += ",truth_mse,truth_rel_mse,truth_angle_deg,truth_rgb_mse";
        for (double nm : e.wavelengths_nm) out += format(",mse_{:.1f}nm", nm);
        out += "\n";
        for (const BandEvalRow& r : e.rows) {
            const core::BandScores& s = r.scores;
            out += format("\"{}\",{:.6g},{:.6g},{:.4f},{:.6g},{},{},{},{},{},{}", r.name, s.mse, s.rel_mse, s.angle_deg,
                          s.rgb_mse, s.consistency >= 0 ? format("{:.5f}", s.consistency) : "",
                          s.consistency >= 0 ? format("{:.5f}", s.consistency_blocks) : "",
                          s.consistency >= 0 ? format("{:.5f}", s.chroma_consistency_blocks) : "",
                          s.negative, s.line_band >= 0 ? format("{:.1f}", e.wavelengths_nm[s.line_band]) : "",
                          s.line_band >= 0 ? format("{:.4f}", s.line_height_ratio) : "");
            if (truth)
                out += format(",{:.6g},{:.6g},{:.4f},{:.6g}", s.mse_truth, s.rel_mse_truth, s.angle_truth_deg,
                              s.rgb_mse_truth);
            for (double v : s.band_mse) out += format(",{:.6g}", v);
            out += "\n";
        }
        return out;
    }
    if (kind != "md") SPECDEN_ERROR("unknown format \"", kind, "\" (expected md, csv or json)");
    std::string out = format("{} bands from {:.1f} to {:.1f} nm. The reference's own bands are {} from its RGB "
                             "in luminance per pixel, {} over 8x8 blocks, {:.4f} in rg chromaticity",
                             e.wavelengths_nm.size(), e.wavelengths_nm.front(), e.wavelengths_nm.back(),
                             pct(e.reference_consistency), pct(e.reference_consistency_blocks),
                             e.reference_chroma_consistency_blocks);
    if (e.reference_angle_deg >= 0) out += format("; the two references are {:.2f} degrees apart", e.reference_angle_deg);
    out += ".\n\n";
    const char* t = truth ? " (truth)" : "";
    out += format("| image | band MSE{0} | band relMSE{0} | spectral angle{0} | RGB of the bands, MSE{0} | bands vs own RGB "
                  "(pixels / 8x8 blocks / rg chromaticity) | negative | emission line |\n|---|---|---|---|---|---|---|---|\n", t);
    for (const BandEvalRow& r : e.rows) {
        const core::BandScores& s = r.scores;
        out += format("| {} | {:.5g} | {:.5g} | {:.2f} deg | {:.5g} | {} / {} / {} | {} | {} |\n", r.name,
                      truth ? s.mse_truth : s.mse, truth ? s.rel_mse_truth : s.rel_mse,
                      truth ? s.angle_truth_deg : s.angle_deg, truth ? s.rgb_mse_truth : s.rgb_mse, pct(s.consistency),
                      pct(s.consistency_blocks),
                      s.consistency >= 0 ? format("{:.4f}", s.chroma_consistency_blocks) : std::string("-"),
                      s.negative,
                      s.line_band >= 0 ? format("{:.1f} nm: {:.3f} x the reference's height", e.wavelengths_nm[s.line_band],
                                                s.line_height_ratio)
                                       : std::string("none"));
    }
    if (truth)
        out += "\n(truth): estimated against the references' expectation from the two references (their own noise "
               "taken out); a noise-free image can score below 0 by chance.\n";
    return out;
}

}  // namespace specden
