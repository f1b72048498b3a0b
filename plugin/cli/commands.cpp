// SPDX-License-Identifier: Apache-2.0
// The specden command's commands: the table (name, arguments, modifiers, help) and the
// bodies it runs, each a library call on the image stack.
#include "core/util/error.h"
#include "plugin/cli/session.h"
#include "plugin/eval/eval.h"
#include "plugin/steps/prepare.h"
#include "specden/denoise.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/strutil.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <future>
#include <memory>
#include <optional>
#include <unistd.h>

namespace specden::cli {

namespace fs = std::filesystem;

namespace {

void write_image(State& s, const std::vector<std::string>& args, const Modifiers& m)
{
    const std::string& path = args[0];
    std::error_code ec;
    const std::string canonical = fs::weakly_canonical(path, ec).string();
    for (const auto& in : s.inputs)
        if (in == canonical && !s.inplace)
            SPECDEN_ERROR("-o ", path, ": this is an input file; refusing to overwrite it "
                          "(give --inplace to allow)");
    if (s.stack.empty())
        SPECDEN_ERROR("-o ", path, ": no image to write");
    OIIO::ImageBuf& img = s.stack.back();
    if (m.count("datatype")) {
        OIIO::TypeDesc t(m.at("datatype"));
        if (t == OIIO::TypeUnknown)
            SPECDEN_ERROR("-o: unknown datatype \"", m.at("datatype"), "\" (e.g. half, float)");
        img.set_write_format(t);
    }
    if (m.count("compression"))
        img.specmod().attribute("compression", m.at("compression"));
    // Write beside the target, then rename: a failure never leaves a partial file
    // and never damages one already there.
    const fs::path target(path);
    const std::string tmp =
        (target.parent_path() / ("." + target.filename().string() + ".tmp" +
                                 std::to_string(::getpid()) + target.extension().string()))
            .string();
    const bool info = s.info;
    auto write = [path, tmp, info](const OIIO::ImageBuf& image) {
        const auto write_start = std::chrono::steady_clock::now();
        if (!image.write(tmp)) {
            std::remove(tmp.c_str());
            SPECDEN_ERROR(path, ": cannot write: ", image.geterror());
        }
        std::error_code rename_error;
        fs::rename(tmp, path, rename_error);
        if (rename_error) {
            std::remove(tmp.c_str());
            SPECDEN_ERROR(path, ": cannot rename temporary file into place: ", rename_error.message());
        }
        if (info)
            std::printf("specden: wrote %s (write %.3f s)\n", path.c_str(),
                        std::chrono::duration<double>(std::chrono::steady_clock::now() - write_start).count());
        else
            std::printf("specden: wrote %s\n", path.c_str());
    };
    Session& session = *s.session;
    // A frame's last step in a sequence: written while the next frame runs, one
    // write in flight. Nothing after it uses the image, so it moves, uncopied.
    if (session.overlap_io && s.last_step) {
        session.finish_write();
        auto image = std::make_shared<OIIO::ImageBuf>(std::move(img));
        s.stack.pop_back();
        session.pending_write =
            PendingWrite{std::async(std::launch::async, [write, image] { write(*image); }), session.frame};
        return;
    }
    write(img);
}

/// In a sequence, the -o that writes `frame`'s result of the --denoise at `step`: the first
/// -o after it (before another --denoise), if any.
std::optional<Step> output_of(const Session& session, int frame, size_t step)
{
    const std::vector<Step> steps = steps_for_frame(*session.chain, frame);
    for (size_t i = step + 1; i < steps.size(); ++i) {
        if (steps[i].command == "--denoise") break;
        if (steps[i].command == "-o") return steps[i];
    }
    return std::nullopt;
}

/// Whether this frame follows N-1: N-1 came just before it in this run's list, or this is
/// the run's first frame (a restarted job reads what the last one wrote). Not for frames
/// that skip (1-100x2) or run backwards (100-1), whose N-1 is not written yet.
bool follows_previous(const Session& session)
{
    return !session.frame_before || *session.frame_before == session.frame - 1;
}

/// `result` as `out` (an -o step) writes it, where a read of that file gives exactly
/// those values: an EXR in half or float, losslessly compressed. Nullopt otherwise.
std::optional<OIIO::ImageBuf> as_written(const OIIO::ImageBuf& result, const Step& out, OIIO::TypeDesc format)
{
    const std::string ext = OIIO::Strutil::lower(fs::path(out.args[0]).extension().string());
    if (ext != ".exr") return std::nullopt;
    if (out.modifiers.count("datatype")) format = OIIO::TypeDesc(out.modifiers.at("datatype"));
    if (format != OIIO::TypeDesc::HALF && format != OIIO::TypeDesc::FLOAT) return std::nullopt;
    const std::string compression = OIIO::Strutil::lower(
        out.modifiers.count("compression") ? out.modifiers.at("compression")
                                           : std::string(result.spec().get_string_attribute("compression", "zip")));
    // Lossy: b44 and dwa always, pxr24 for float.
    const bool lossy = OIIO::Strutil::starts_with(compression, "b44") || OIIO::Strutil::starts_with(compression, "dwa") ||
                       (OIIO::Strutil::starts_with(compression, "pxr24") && format == OIIO::TypeDesc::FLOAT);
    if (lossy) return std::nullopt;
    OIIO::ImageBuf kept;
    if (!OIIO::ImageBufAlgo::copy(kept, result, format)) return std::nullopt;
    return kept;
}

void denoise_command(State& s, const std::vector<std::string>&, const Modifiers& m)
{
    OIIO::ImageBuf color = pop(s, "--denoise");
    Options opt;
    opt.max_memory_mb = s.max_memory_mb;
    opt.tile = s.tile;
    if (m.count("mode")) opt.mode = m.at("mode");
    if (m.count("model")) {
        // :model= names the mode's own network, as the Python module's model= does: a
        // chain written for SRd keeps working, its weights run alone in mode single.
        (opt.mode == "single" ? opt.single_model : opt.mode == "fast" ? opt.fast_model : opt.model) = m.at("model");
    }
    if (m.count("mcmodel")) opt.mc_model = m.at("mcmodel");
    if (m.count("singlemodel")) opt.single_model = m.at("singlemodel");
    if (m.count("fastmodel")) opt.fast_model = m.at("fastmodel");
    if (m.count("ocio")) opt.ocio_config = m.at("ocio");
    if (m.count("colorspace")) opt.working_space = m.at("colorspace");
    if (m.count("yuv")) opt.yuv_space = m.at("yuv");
    if (m.count("layer")) opt.layer = m.at("layer");
    if (m.count("inlayer")) s.aux.input_layer = m.at("inlayer");
    if (m.count("colorch")) s.aux.color_channels = m.at("colorch");
    if (m.count("albedoch")) s.aux.albedo_channels = m.at("albedoch");
    if (m.count("normalch")) s.aux.normal_channels = m.at("normalch");
    if (m.count("depthch")) s.aux.depth_channels = m.at("depthch");
    if (m.count("variancech")) s.aux.variance_channels = m.at("variancech");
    if (m.count("spp")) {
        s.aux.samples_per_pixel = to_int("--denoise", "spp", m.at("spp"));
        if (s.aux.samples_per_pixel <= 0) SPECDEN_ERROR("--denoise:spp=", m.at("spp"), ": expected a positive count");
    }
    if (m.count("varmodel")) opt.variance_model = m.at("varmodel");
    if (m.count("symmetric")) opt.symmetric = to_switch("--denoise", "symmetric", m.at("symmetric"));
    if (m.count("anchor")) opt.anchor = to_switch("--denoise", "anchor", m.at("anchor"));
    if (m.count("gamut")) opt.gamut = to_switch("--denoise", "gamut", m.at("gamut"));
    if (m.count("emitters")) opt.emitters = to_switch("--denoise", "emitters", m.at("emitters"));
    if (m.count("precision")) opt.precision = m.at("precision");
    if (m.count("exposure")) opt.exposure = to_float("--denoise", "exposure", m.at("exposure"));
    if (m.count("maxmem"))
        opt.max_memory_mb = to_count("--denoise", "maxmem", m.at("maxmem"), 1, "1 MiB or more");
    if (m.count("tile")) opt.tile = to_count("--denoise", "tile", m.at("tile"), 0, "0 (auto) or more pixels");
    if (m.count("motionch")) s.aux.motion_channels = m.at("motionch");
    if (m.count("spectral")) opt.spectral = m.at("spectral");
    if (m.count("bandmatch")) opt.spectral_match = to_switch("--denoise", "bandmatch", m.at("bandmatch"));
    // temporal=network|blend picks how a frame uses its history, 0|1 whether it has one.
    bool temporal = true;
    if (m.count("temporal")) {
        const std::string& v = m.at("temporal");
        if (v == "network" || v == "blend") opt.temporal_method = v;
        else temporal = to_switch("--denoise", "temporal", v);
    }
    if (m.count("temporalmodel")) opt.temporal_model = m.at("temporalmodel");
    // The key of the Denoiser below leaves temporal= out: it changes no network.
    std::string temporal_note;
    if (s.session->chain && s.session->chain->sequence) {
        if (!temporal) {
            temporal_note = "temporal: off (:temporal=0)";
        } else if (const auto out = follows_previous(*s.session)
                                        ? output_of(*s.session, s.session->frame - 1, s.step_index)
                                        : std::nullopt) {
            const std::string& path = out->args[0];
            Session::Kept* kept = s.session->kept ? &*s.session->kept : nullptr;
            if (kept && kept->frame == s.session->frame - 1 && kept->path == path) {
                // What frame N-1's file holds, kept from this run: no read of it.
                s.aux.previous = OIIO::ImageBuf(kept->image.spec(), kept->image.localpixels());
            } else if (s.session->finish_write(), fs::is_regular_file(path)) {
                // Read when the frame's motion is known (its header first): a frame without
                // motion reads no pixels of it.
                s.aux.previous = OIIO::ImageBuf(path);
            } else {
                temporal_note = "temporal: first frame: no output of frame " + std::to_string(s.session->frame - 1) +
                                " (" + path + "); ran as a still";
            }
        } else {
            temporal_note = "temporal: off: no -o after --denoise holds the previous frame's output, or the "
                            "frames do not follow each other";
        }
    }
    // One Denoiser per distinct setting, kept for the following frames of a
    // sequence: the models are read and the networks built once per run.
    std::string key;
    for (const auto& [k, v] : m)
        if ((k != "temporal" || v == "network" || v == "blend") && k != "motionch") key += k + "=" + v + ":";
    key += std::to_string(s.max_memory_mb) + ":" + std::to_string(s.tile);
    Session& session = *s.session;
    std::unique_ptr<Denoiser>& denoiser = session.denoisers[key];
    double load_seconds = 0;
    if (!denoiser) {
        const auto load_start = std::chrono::steady_clock::now();
        // Progress per tile on a terminal only; logs and pipes stay quiet.
        if (isatty(2))
            opt.progress = [&session](const char* net, int done, int total) {
                std::fprintf(stderr, "\rspecden: %s%s tile %d/%d   ", session.frame_label.c_str(), net, done, total);
                session.progress_shown = true;
                return true;
            };
        denoiser = std::make_unique<Denoiser>(opt);
        ++session.stats.denoisers_loaded;
        load_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - load_start).count();
    }
    Report report;
    // The popped frame is ours alone: the result replaces its RGB in place (no copy
    // of every channel), or a new image where it cannot (a layer to add).
    const OIIO::TypeDesc file_format = color.nativespec().format;
    OIIO::ImageBuf& out = color;
    const bool ok = denoiser->run(out, color, s.aux, {}, s.threads, &report);
    if (session.progress_shown && session.frame_label.empty()) {
        std::fprintf(stderr, "\n");
        session.progress_shown = false;
    }
    if (!ok)
        SPECDEN_ERROR("--denoise: ", out.geterror());
    if (s.session->chain && s.session->chain->sequence) {
        // The next frame's history, as this frame's -o will write it.
        s.session->kept.reset();
        if (temporal)
            if (const auto o = output_of(*s.session, s.session->frame, s.step_index))
                if (auto image = as_written(out, *o, file_format))
                    s.session->kept = Session::Kept{s.session->frame, o->args[0], std::move(*image)};
    }
    if (s.info) {
        // Where a frame's time goes: reading, loading the models, each stage of the run.
        std::string times = OIIO::Strutil::fmt::format("times: read {:.3f} s, model load {:.3f} s", s.read_seconds,
                                                       load_seconds);
        for (const auto& [stage, seconds] : report.stage_seconds)
            times += OIIO::Strutil::fmt::format(", {} {:.3f} s", stage, seconds);
        std::printf("%s\n%s%s%s\n", report.summary.c_str(), temporal_note.c_str(), temporal_note.empty() ? "" : "\n",
                    times.c_str());
    } else if (report.non_finite > 0 || !report.model_trained) {
        // Say what was replaced or untrained even when quiet: nothing is silent.
        for (const auto& line : OIIO::Strutil::splits(report.summary, "\n"))
            if (OIIO::Strutil::starts_with(line, "warning:"))
                std::fprintf(stderr, "specden: %s\n", std::string(line).c_str());
        if (!report.model_trained)
            std::fprintf(stderr, "specden: warning: the model's weights are untrained\n");
    }
    if (!report.missing_inputs.empty()) {
        // A quiet fallback would hide channels that are there under names we do not
        // know: say once what was missing and how to name it.
        const std::string missing = OIIO::Strutil::join(report.missing_inputs, ", ");
        const std::string note = OIIO::Strutil::fmt::format(
            "note: {}: no {} channels; denoised with the model trained without them (if they are there "
            "under other names, give them: --denoise:albedoch=..., normalch=..., depthch=...)",
            image_name(color, "input"), missing);
        if (session.notes_given.insert(missing).second) {
            std::fprintf(stderr, "specden: %s\n", note.c_str());
            session.stats.warnings.push_back(note);
        }
    }
    s.read_seconds = 0;
    // Keep the file's own pixel type (often half) unless -o:datatype says otherwise.
    out.set_write_format(file_format);
    s.aux = {};
    s.stack.push_back(std::move(out));
}

}  // namespace

const std::vector<Command>& commands()
{
    static const std::vector<Command> table = {
        {"--albedo", 1, "FILE", "Albedo image for the next --denoise", true, {},
         [](State& s, const auto& a, const auto&) { s.aux.albedo = read_image(s, a[0]); }},
        {"--normal", 1, "FILE", "Normal image for the next --denoise", true, {},
         [](State& s, const auto& a, const auto&) { s.aux.normal = read_image(s, a[0]); }},
        {"--depth", 1, "FILE", "Depth image for the next --denoise", true, {},
         [](State& s, const auto& a, const auto&) { s.aux.depth = read_image(s, a[0]); }},
        {"--variance", 1, "FILE", "Per-sample variance image for the next --denoise", true, {},
         [](State& s, const auto& a, const auto&) { s.aux.variance = read_image(s, a[0]); }},
        {"--motion", 1, "FILE", "Motion image for the next --denoise in a sequence (see :motionch=)", true, {},
         [](State& s, const auto& a, const auto&) { s.aux.motion = read_image(s, a[0]); }},
        {"--luma", 1, "FILE", "Luminance source for the next --denoise:mode=external-luma", true, {},
         [](State& s, const auto& a, const auto&) { s.aux.luma = read_image(s, a[0]); }},
        {"--denoise", 0, "", "Denoise the top image (AOVs found in it unless given)", false,
         {{"mode", "name", "single", "single (the all-in-one network), merged (the paper's: SRd colour + secondary luminance), srd, mc, keep-luma, external-luma (needs --luma) or fast (the preview network)"},
          {"model", "path", "the mode's shipped network", "weights of the mode's own network: the all-in-one (single), the preview (fast), else SRd"},
          {"mcmodel", "path", "models/mc.safetensors", "secondary denoiser weights file"},
          {"singlemodel", "path", "models/aio.safetensors", "all-in-one network weights file (mode single)"},
          {"fastmodel", "path", "models/fast.safetensors", "preview network weights file (mode fast)"},
          {"ocio", "path", "$OCIO, else specden's", "OCIO config for the YUV merge"},
          {"colorspace", "name", "lin_rec709", "working colour space of the image"},
          {"yuv", "name", "yxy_bt709", "YUV space of the merge (or ycbcr_bt709_srgb, yuv_bt709, yuv_bt2020)"},
          {"precision", "auto|fp32|bf16", "auto", "compute precision"},
          {"exposure", "float", "0 (auto)", "exposure applied before the network"},
          {"maxmem", "MiB", "1024", "cap on the network's working memory"},
          {"tile", "px", "0 (auto)", "force a square tile size"},
          {"layer", "name", "none", "add the result as <name>.R/G/B instead of replacing RGB"},
          {"inlayer", "name", "the only layer", "render layer of a multilayer EXR to read, e.g. ViewLayer"},
          {"colorch", "names", "discovered", "colour channels, e.g. R,G,B"},
          {"albedoch", "names", "discovered", "albedo channels, e.g. Albedo.R,Albedo.G,Albedo.B"},
          {"normalch", "names", "discovered", "normal channels, e.g. N.X,N.Y,N.Z"},
          {"depthch", "name", "discovered", "depth channel, e.g. P.Z"},
          {"variancech", "names", "discovered", "per-sample variance channels, e.g. Variance.R,Variance.G,Variance.B"},
          {"spp", "N", "samplesPerPixel", "samples per pixel, which turn variance into the pixel's noise"},
          {"symmetric", "0|1", "1 (0 in mode fast)", "average the colour network over the rotations of R, G, B: a better colour estimate at 3x its cost (grey stays grey either way)"},
          {"gamut", "0|1", "1", "take out-of-gamut colour (narrow-band light: a negative channel) inside the gamut for the networks and back, keeping its luminance and saturation"},
          {"emitters", "0|1", "1", "take light sources seen directly from the input, smoothed within themselves, where the networks would dim or tint them"},
          {"anchor", "0|1", "1", "take the colour network's local mean colour and luminance back to the input's where they differ by more than its noise (mode fast: 0 is about 1.7x faster and paints colour)"},
          {"varmodel", "path|none", "none (no variance model ships)", "SRd weights trained with the variance feature, used for renders that have variance"},
          {"temporal", "0|1|network|blend", "network in a sequence", "use frame N-1's output (read from its -o file), warped along the motion, in frame N: no shimmer from frame to frame. network: the temporal network reads it beside the noisy frame (where one is loaded, else blend); blend: blended into the result, without training; 0: every frame a still"},
          {"temporalmodel", "FILE", "models/aio_temporal.safetensors", "temporal network weights (features with history) for mode single"},
          {"motionch", "names", "discovered", "motion channels: 2 (x,y to the previous frame, pixels, y down) or 4 (Blender's Vector.X,Y,Z,W)"},
          {"spectral", "shared|per-band|off", "shared", "a spectral EXR's S0 bands: denoise them with weights shared by every band (from the denoised RGB), each with its own, or pass them through"},
          {"bandmatch", "0|1", "1", "hold the denoised bands to the denoised RGB through the CIE 1931 observer"}},
         denoise_command},
        {"-o", 1, "FILE", "Write the top image (temporary file, then rename)", true,
         {{"datatype", "type", "input's", "pixel type: half, float, ..."},
          {"compression", "name", "input's", "e.g. zip, piz, dwaa, none"}},
         write_image},
        {"--eval", 1, "REF", "Print MSE, PSNR, SSIM, L/C MSE and relMSE of the top image against REF", true,
         {{"format", "md|csv|json", "md", "table format"}, {"ocio", "path", "$OCIO, else specden's", "OCIO config"}},
         [](State& s, const auto& a, const auto& m) {
             if (s.stack.empty())
                 SPECDEN_ERROR("--eval: needs an image, but none has been read");
             OIIO::ImageBuf ref = read_image(s, a[0]);
             ocio::ColorConfig config(m.count("ocio") ? m.at("ocio") : std::string());
             MetricRow row = measure_image(image_name(s.stack.back(), "top image"), s.stack.back(), ref, config);
             std::fputs(format_eval({{"against " + a[0], 1, {row}}}, m.count("format") ? m.at("format") : "md").c_str(),
                        stdout);
         }},
        {"--threads", 1, "N", "Threads (0 = all cores)", false, {},
         [](State& s, const auto& a, const auto&) {
             s.threads = to_count("--threads", "N", a[0], 0, "0 (all cores) or more");
         }},
        {"--maxmem", 1, "MiB", "Default memory cap for --denoise", false, {},
         [](State& s, const auto& a, const auto&) {
             s.max_memory_mb = to_count("--maxmem", "MiB", a[0], 1, "1 MiB or more");
         }},
        {"--tile", 1, "PX", "Default tile size for --denoise", false, {},
         [](State& s, const auto& a, const auto&) { s.tile = to_count("--tile", "PX", a[0], 0, "0 (auto) or more"); }},
        {"--info", 0, "", "Print what each --denoise did (precision, tiles, kernels)", false, {},
         [](State& s, const auto&, const auto&) { s.info = true; }},
        {"--inplace", 0, "", "Allow -o to overwrite an input file", false, {},
         [](State& s, const auto&, const auto&) { s.inplace = true; }},
        // Sequence options apply to the whole chain wherever they stand; parse_chain
        // takes them out, so they never run as steps.
        {"--frames", 1, "SPEC", "Frames for # (4 digits), @ (1 digit) or %0Nd in file names: 1-100, 1-100x2, 3,7,9",
         false, {}, nullptr},
        {"--skip-existing", 0, "", "In a sequence, skip frames whose outputs all exist (resumable farm jobs)", false,
         {}, nullptr},
    };
    return table;
}

}  // namespace specden::cli
