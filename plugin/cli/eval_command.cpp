// SPDX-License-Identifier: Apache-2.0
#include "plugin/cli/eval_command.h"

#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "plugin/eval/eval.h"
#include "plugin/eval/eval_report.h"
#include "plugin/steps/prepare.h"
#include "plugin/eval/spectral_eval.h"
#include "specden/denoise.h"

#include <OpenImageIO/argparse.h>

#include <cstdio>
#include <filesystem>
#include <unistd.h>
#include <map>
#include <optional>

namespace specden::cli {

namespace {

/// The table to stdout, or to `output` (a temporary file, then renamed).
void emit(const std::string& text, const std::string& output)
{
    if (output.empty()) {
        std::fputs(text.c_str(), stdout);
    } else {
        core::write_file_atomically(output, text);
        std::printf("specden eval: wrote %s\n", output.c_str());
    }
}

}  // namespace

int run_eval(const std::vector<std::string>& args)
{
    std::vector<std::string> noisy;
    OIIO::ArgParse ap;
    ap.intro("specden eval -- the paper's Table 1: MSE, PSNR, SSIM, luminance and chrominance\n"
             "errors of SRd, the secondary denoiser, the merge and the swaps with ground truth")
        .usage("specden eval NOISY.exr... --ref REF.exr | --dataset DIR [options]\n"
               "       specden eval --bands IMAGE.exr... --ref REF.exr [--ref-b REF_B.exr] [--format FMT] [-o FILE]")
        .exit_on_error(false);
    ap.arg("filename").hidden().action([&](OIIO::cspan<const char*> a) { noisy.emplace_back(a[0]); });
    ap.arg("--ref FILE").help("Reference for the noisy images given").defaultval("");
    ap.arg("--ref-b FILE").dest("ref_b")
        .help("A second, independent reference of the same spp: adds the noise-corrected scores")
        .defaultval("");
    std::vector<std::string> datasets;
    ap.arg("--dataset DIR")
        .help("Evaluate every scene folder below DIR (ref.exr + sppNNNN.exr); repeat for several")
        .action([&](OIIO::cspan<const char*> a) { datasets.emplace_back(a[1]); });
    ap.arg("--scenes LIST").help("Scene ids and ranges to take, e.g. 1012-1015").defaultval("");
    ap.arg("--second-ref NAME").dest("second_ref")
        .help("File name of a scene's second reference, beside ref.exr (default ref_b.exr; \"\": none)")
        .defaultval(second_reference_name);
    ap.arg("--bands")
        .help("Score the spectral bands (S0.*) of the images as they are (denoised outputs, the noisy input) "
              "against the spectral --ref: band MSE, relative MSE, spectral angle, the RGB of the bands, their "
              "agreement with the image's own RGB, negative values, an emission line's height")
        .store_true();
    ap.arg("--per-scene").dest("per_scene").help("A table per scene and spp, not only per spp").store_true();
    ap.arg("--format FMT").help("md, csv or json").defaultval("md");
    ap.arg("-o FILE").dest("output").help("Write the table to FILE instead of stdout").defaultval("");
    ap.arg("--report DIR").dest("report")
        .help("Also write DIR/index.html: the table, and per image crops of the input, each output, the reference "
              "and the albedo with error heat maps and a 1:1 / 4:1 zoom (self-contained)")
        .defaultval("");
    ap.arg("--model FILE").help("SRd weights (default: shipped srd)").defaultval("");
    ap.arg("--variance-model FILE").dest("variance_model").help("SRd weights trained with variance, for renders that have it (none ships)").defaultval("");
    ap.arg("--anchor 0|1").help("Anchor the colour networks' local mean colour and luminance to the input's (see --denoise:anchor)").defaultval("1");
    ap.arg("--gamut 0|1").help("Take out-of-gamut colour inside the gamut for the networks (see --denoise:gamut)").defaultval("1");
    ap.arg("--emitters 0|1").help("Light sources seen directly from the input (see --denoise:emitters)").defaultval("1");
    ap.arg("--symmetric 0|1").help("Average the colour networks over the rotations of R, G, B (see --denoise:symmetric; default as there)").defaultval("auto");
    ap.arg("--mc-model FILE").dest("mc_model").help("Secondary denoiser weights (default: shipped mc)").defaultval("");
    ap.arg("--fast-model FILE").dest("fast_model").help("Preview network weights: adds its row (default: models/fast.safetensors if present)").defaultval("");
    ap.arg("--single-model FILE").dest("single_model").help("All-in-one network weights: adds its row (default: models/aio.safetensors if present)").defaultval("");
    ap.arg("--precision P").help("auto, fp32 or bf16").defaultval("auto");
    ap.arg("--threads N").help("Threads (0 = all cores)").defaultval(0);
    ap.arg("--ocio FILE").help("OCIO config (default: $OCIO, else specden's)").defaultval("");
    ap.arg("--colorspace NAME").help("Working colour space").defaultval("lin_rec709");
    ap.arg("--yuv NAME").help("YUV colour space of the merge").defaultval("yxy_bt709");

    std::vector<const char*> argv{"specden eval"};
    for (const auto& a : args) argv.push_back(a.c_str());
    if (ap.parse_args(int(argv.size()), argv.data()) < 0)
        SPECDEN_ERROR("eval: ", ap.geterror());
    // With exit_on_error off, ArgParse prints --help and returns: the help is the whole answer.
    for (const std::string& a : args)
        if (a == "--help" || a == "-h") return 0;

    const std::string ref = ap["ref"].get();
    if (ref.empty() == datasets.empty())
        SPECDEN_ERROR("eval: give either --ref REF.exr with noisy images, or --dataset DIR");
    if (!ref.empty() && noisy.empty())
        SPECDEN_ERROR("eval: --ref needs at least one noisy image");
    const std::string ref_b = ap["ref_b"].get();
    if (!ref_b.empty() && ref.empty())
        SPECDEN_ERROR("eval: --ref-b goes with --ref (in a dataset, a scene's second reference is its ",
                      second_reference_name, ", or --second-ref NAME)");
    const std::string format = ap["format"].get();
    if (format != "md" && format != "csv" && format != "json")
        SPECDEN_ERROR("eval: unknown format \"", format, "\" (expected md, csv or json)");
    if (ap["bands"].get<int>() != 0) {
        if (ref.empty()) SPECDEN_ERROR("eval --bands: give the spectral reference with --ref REF.exr");
        emit(format_band_eval(evaluate_bands(noisy, ref, ref_b), format), ap["output"].get());
        return 0;
    }

    std::vector<EvalCase> cases;
    if (!datasets.empty()) {
        cases = find_eval_cases(datasets, ap["scenes"].get(), ap["second_ref"].get());
    } else {
        for (const auto& n : noisy) {
            if (!std::filesystem::exists(n)) SPECDEN_ERROR(n, ": no such file");
            OIIO::ImageBuf buf(n);
            const int spp = buf.spec().get_int_attribute("samplesPerPixel", 0);
            cases.push_back({n, n, ref, spp, ref_b});
        }
        if (!std::filesystem::exists(ref)) SPECDEN_ERROR(ref, ": no such file");
        if (!ref_b.empty() && !std::filesystem::exists(ref_b)) SPECDEN_ERROR(ref_b, ": no such file");
    }

    Options opt;
    opt.model = ap["model"].get();
    opt.mc_model = ap["mc_model"].get();
    opt.variance_model = ap["variance_model"].get();
    opt.symmetric = ap["symmetric"].get() == "auto" ? -1 : ap["symmetric"].get() == "1" ? 1 : 0;
    if (ap["symmetric"].get() != "auto" && ap["symmetric"].get() != "0" && ap["symmetric"].get() != "1")
        SPECDEN_ERROR("--symmetric ", ap["symmetric"].get(), ": expected 0, 1 or auto");
    if (ap["anchor"].get() != "0" && ap["anchor"].get() != "1")
        SPECDEN_ERROR("--anchor ", ap["anchor"].get(), ": expected 0 or 1");
    opt.anchor = ap["anchor"].get() == "1" ? 1 : 0;
    for (const char* name : {"gamut", "emitters"})
        if (ap[name].get() != "0" && ap[name].get() != "1") SPECDEN_ERROR("--", name, " ", ap[name].get(), ": expected 0 or 1");
    opt.gamut = ap["gamut"].get() == "1";
    opt.emitters = ap["emitters"].get() == "1";
    opt.single_model = ap["single_model"].get();
    opt.fast_model = ap["fast_model"].get();
    opt.precision = ap["precision"].get();
    opt.ocio_config = ap["ocio"].get();
    opt.working_space = ap["colorspace"].get();
    opt.yuv_space = ap["yuv"].get();
    const bool single = !opt.single_model.empty() || std::filesystem::exists(shipped_model_path("aio"));
    const bool fast = !opt.fast_model.empty() || std::filesystem::exists(shipped_model_path("fast"));
    auto pipeline = load_pipeline(opt, {true, true, single, fast});
    const int threads = ap["threads"].get<int>();
    if (threads < 0)
        SPECDEN_ERROR("eval: --threads ", threads, " is out of range: expected 0 (all cores) or more");
    const bool progress = isatty(2);
    std::optional<EvalReport> report;
    if (!ap["report"].get().empty()) report.emplace(ap["report"].get());
    // The report crops where the default output errs most.
    const std::string crop_by = pipeline->richest(pipeline::Role::AllInOne) ? "all-in-one" : "merged";

    // Groups by spp (and scene with --per-scene), in spp order.
    const bool per_scene = ap["per_scene"].get<int>() != 0;
    std::map<std::pair<int, std::string>, std::vector<std::vector<MetricRow>>> by_group;
    int with_ref_b = 0;
    for (size_t i = 0; i < cases.size(); ++i) {
        const EvalCase& c = cases[i];
        if (progress)
            std::fprintf(stderr, "\r[%zu/%zu] %s", i + 1, cases.size(), c.noisy_path.c_str());
        std::optional<OIIO::ImageBuf> second;
        if (!c.ref_b_path.empty()) second.emplace(c.ref_b_path), ++with_ref_b;
        EvalPictures pictures;
        by_group[{c.spp, per_scene ? c.scene : ""}].push_back(
            evaluate(*pipeline, OIIO::ImageBuf(c.noisy_path), OIIO::ImageBuf(c.ref_path), {}, threads,
                     second ? &*second : nullptr, report ? &pictures : nullptr));
        if (report)
            report->add(datasets.empty() ? c.noisy_path : c.scene + ", " + std::to_string(c.spp) + " spp", pictures,
                        crop_by);
    }
    if (progress) std::fprintf(stderr, "\n");
    if (!datasets.empty())
        std::fprintf(stderr, "specden eval: %d of %zu images have a second reference (%s)\n", with_ref_b,
                     cases.size(), ap["second_ref"].get().c_str());
    std::vector<EvalGroup> groups;
    for (const auto& [key, images] : by_group) {
        std::string label = key.first > 0 ? std::to_string(key.first) + " spp" : "unknown spp";
        if (!key.second.empty()) label = key.second + ", " + label;
        groups.push_back({label, int(images.size()), average_rows(images)});
    }
    const std::string text = format_eval(groups, format);
    if (report) {
        report->finish(format_eval(groups, "md"));
        std::fprintf(stderr, "specden eval: wrote %s/index.html\n", ap["report"].get().c_str());
    }
    emit(text, ap["output"].get());
    return 0;
}

}  // namespace specden::cli
