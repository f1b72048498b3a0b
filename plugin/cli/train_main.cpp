// SPDX-License-Identifier: Apache-2.0
// specden-train: trains a specden network on a dataset folder, with progress,
// validation, checkpoints that resume exactly, and export to a weights file.
#include "core/util/error.h"
#include "core/image/image_stats.h"
#include "core/image/metrics.h"
#include "ocio/yuv.h"
#include "plugin/steps/prepare.h"
#include "plugin/train/dataset.h"
#include "plugin/train/sequence_dataset.h"
#include "plugin/steps/shipped_models.h"
#include "specden/build_info.h"
#ifdef SPECDEN_WITH_MPI
#include "plugin/train/mpi_collective.h"
#endif

#include <OpenImageIO/argparse.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>

using namespace specden;
namespace fs = std::filesystem;

namespace {

struct Scores {
    double psnr = 0, ssim = 0;
    int images = 0;
};

/// PSNR and SSIM of the model on whole validation images, with the engine's tiled
/// inference (fp32, so the scores do not depend on the CPU).
Scores validate(const core::Model& model, const std::vector<EvalCase>& cases, const Aux& channels)
{
    Scores s;
    core::FilterOptions fo;
    fo.precision = core::Precision::FP32;
    core::UNetFilter filter(model, fo);
    for (const EvalCase& c : cases) {
        OIIO::ImageBuf noisy(c.noisy_path), ref(c.ref_path);
        Prepared p = prepare_denoise(noisy, channels, model.images_needed(), {});
        Prepared r = prepare_denoise(ref, channels, core::Features{}, p.roi);
        const int w = p.roi.width(), h = p.roi.height();
        std::vector<float> out(size_t(w) * h * 3);
        filter.execute(p.images(), core::ImageView::packed(out.data(), w, h, 3));
        const auto gt = core::ImageView::packed(r.color.data(), w, h, 3);
        const float exposure = core::auto_exposure(gt);
        const std::vector<float> a = core::display_from_linear(core::ImageView::packed(out.data(), w, h, 3), exposure);
        const std::vector<float> b = core::display_from_linear(gt, exposure);
        s.psnr += core::psnr_from_mse(core::mse(a, b));
        s.ssim += core::ssim(a, b, w, h, 3);
        ++s.images;
    }
    if (s.images) {
        s.psnr /= s.images;
        s.ssim /= s.images;
    }
    return s;
}

std::string duration(double seconds)
{
    const long t = long(seconds);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%02ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
    return buf;
}

/// The YUV matrix of the config's YUV space, read off OCIO by converting the basis.
std::array<double, 9> yuv_matrix(const std::string& config, const std::string& working, const std::string& yuv)
{
    ocio::ColorConfig cfg(config);
    ocio::YuvTransform t(cfg, working, yuv);
    std::vector<float> basis = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    t.yuv_from_working(core::ImageView::packed(basis.data(), 3, 1, 3));
    std::array<double, 9> m{};
    for (int col = 0; col < 3; ++col)
        for (int row = 0; row < 3; ++row)
            m[row * 3 + col] = basis[col * 3 + row];
    return m;
}

/// Every process of a data-parallel run does the same steps; only the first one
/// (rank 0) prints, validates and writes checkpoints and the exported file.
int run(int argc, const char** argv, core::train::Collective* processes)
{
    const int rank = processes ? processes->rank() : 0, ranks = processes ? processes->size() : 1;
    const bool leader = rank == 0;
    if (!leader && !std::freopen("/dev/null", "w", stdout))
        SPECDEN_ERROR("cannot silence the output of process ", rank);
    OIIO::ArgParse ap;
    ap.intro("specden-train -- trains a specden network on spectral renders")
        .usage("specden-train --data DIR -o OUT.safetensors [options]")
        .exit_on_error(false);
    std::vector<std::string> data;
    ap.arg("--data DIR")
        .help("Dataset folder: scene folders with ref.exr and sppNNNN.exr (repeat for several, e.g. your own renders)")
        .action([&](OIIO::cspan<const char*> a) { data.emplace_back(a[1]); });  // a[0]: the option
    std::vector<std::string> realisations;
    ap.arg("--realisations DIR")
        .help("Folder of further noisy realisations (scene_<id>/sppNNNN_seedK.exr, the same view with another seed; repeat for several): a crop takes one of a scene's at random")
        .action([&](OIIO::cspan<const char*> a) { realisations.emplace_back(a[1]); });
    std::vector<std::string> sequences;
    ap.arg("--sequences DIR")
        .help("Folder of rendered sequences (scene_<id>/sppNNNN.exr with target.exr, consecutive ids a sequence; repeat for several), for a model whose features take history: crops of frames after the first, each with the previous output as the product's sequence loop makes it")
        .action([&](OIIO::cspan<const char*> a) { sequences.emplace_back(a[1]); });
    ap.arg("--sequence-fraction F").dest("sequence_fraction").help("With --sequences: the share of crops from sequences; the rest are stills from --data, with no history").defaultval(0.5f);
    ap.arg("--history-every N").dest("history_every").help("With --sequences: run the sequences again with the current weights every N steps (the history follows the network; keep --checkpoint-every a multiple of it for an exact resume)").defaultval(200);
    ap.arg("--still-model FILE").dest("still_model").help("With --sequences: the network a sequence's first frame runs (default: the shipped models/aio.safetensors)").defaultval("");
    ap.arg("--history-blend A").dest("history_blend").help("With --init and a history newly given: start the input layers on (1 - A) x colour + A x history (A in 0-1; 0: the history's weights start at 0)").defaultval(0.0f);
    ap.arg("--history-holes P").dest("history_holes").help("With --sequences: the share of sequence crops with holes punched in their history (trust 0, the frame's own colour), so the network learns what an untrusted pixel beside trusted ones means (default 0)").defaultval(0.0f);
    ap.arg("--history-kernel K").dest("history_kernel").help("For a temporal model with a direct head: give it the head that blends its estimate with the history through a KxK kernel and a per-pixel weight, both predicted (K odd, 1-7; 0: none)").defaultval(0);
    ap.arg("--history-weight W").dest("history_weight").help("With --history-kernel: the history's blend weight where the warp is trusted, at the start (default 0.6, the training-free blend's)").defaultval(0.6f);
    ap.arg("--history-moved-weight W").dest("history_moved_weight").help("With --history-kernel: the same where the clamp moved the history (default 0.5, the training-free blend's)").defaultval(0.5f);
    ap.arg("--temporal-weight W").dest("temporal_weight").help("With --sequences: weight of the temporal term, the squared error of the output's change from the history against the target's change (default 1)").defaultval(1.0f);
    ap.arg("--val-scenes LIST").dest("val_scenes").help("Scene ids held out for validation, e.g. 1012-1015").defaultval("");
    ap.arg("--grey-scenes LIST").dest("grey_scenes").help("Scene ids whose target is made achromatic (R = G = B = Y of the reference): the dataset's grey scenes; \"\" for none").defaultval("2000-2999");
    ap.arg("--net NAME").help("srd, balanced, fast, balanced-kernel (kernel-predicting), balanced-kernel-yxy (two kernel reconstructions: luminance and chromaticity), or a JSON file with a network description").defaultval("srd");
    ap.arg("--features LIST").help("Input features: color,albedo,normal,depth (default; with --init, the model's own), variance; with --init, new ones start at weight 0").defaultval("");
    ap.arg("--transfer NAME").help("pu, log or linear").defaultval("pu");
    ap.arg("--loss NAME").help("mix (0.84 MS-SSIM + 0.16 L1), l1, l2, luma-chroma, mix-luma-chroma (mix on Y, U, V) or rel-l2 (Noise2Noise's relative squared error on radiance, unbiased under a noisy reference)").defaultval("mix");
    ap.arg("--luma-weight W").dest("luma_weight").help("luma-chroma, mix-luma-chroma: weight of Y").defaultval(1.0f);
    ap.arg("--chroma-weight W").dest("chroma_weight").help("luma-chroma, mix-luma-chroma: weight of U, V").defaultval(1.0f);
    ap.arg("--colour-shift-weight W").dest("colour_shift_weight").help("Adds W times the squared error of U, V after a sigma-4 blur (eval's colour shift): charges blotches and hue shifts (default 0: off)").defaultval(0.0f);
    ap.arg("--detail-weight W").dest("detail_weight").help("Adds W times an L1 on the high-pass of luminance (Y minus its sigma-2 blur): charges softened texture (default 0: off)").defaultval(0.0f);
    ap.arg("--steps N").help("Optimiser steps").defaultval(1000);
    ap.arg("--batch N").help("Crops per step").defaultval(8);
    ap.arg("--crop PX").help("Crop size (multiple of the network's alignment)").defaultval(128);
    ap.arg("--lr RATE").help("Peak learning rate").defaultval(1e-3f);
    ap.arg("--warmup N").help("Warm-up steps").defaultval(100);
    ap.arg("--seed N").help("Seed of initialisation and sampling").defaultval(1);
    ap.arg("--precision P").help("auto (bf16 with fp32 master weights where the CPU has bf16), fp32 or bf16").defaultval("auto");
    ap.arg("--log-every N").dest("log_every").help("Progress line every N steps").defaultval(10);
    ap.arg("--val-every N").dest("val_every").help("Validate every N steps (0 = only at the end)").defaultval(0);
    ap.arg("--checkpoint FILE").help("Checkpoint file (default: OUT with .ckpt)").defaultval("");
    ap.arg("--checkpoint-every N").dest("checkpoint_every").help("Checkpoint every N steps").defaultval(100);
    ap.arg("--stop-at STEP").dest("stop_at").help("End this run after STEP with a checkpoint and no export, to resume later (jobs with a time limit)").defaultval(0);
    ap.arg("--resume FILE").help("Continue from a checkpoint").defaultval("");
    ap.arg("--gamut-compression").dest("gamut_compression").store_true()
        .help("Train on colour and reference taken inside the gamut as inference takes them (out-of-gamut light)");
    ap.arg("--demodulate").store_true().help("Denoise colour divided by the albedo and multiply it back (kept texture; the model then needs albedo)");
    ap.arg("--init FILE").help("Start from these weights instead of He initialisation").defaultval("");
    ap.arg("--init-backbone FILE").dest("init_backbone")
        .help("Start --net from FILE's weights wherever a layer has the same shape (e.g. a kernel-predicting head on a trained direct network); the other layers start as --net's own")
        .defaultval("");
    ap.arg("--ocio FILE").help("OCIO config for the luma-chroma matrix").defaultval("");
    std::vector<std::pair<std::string, std::string>> meta;
    ap.arg("--meta KEY=VALUE")
        .help("Extra metadata for the exported weights (repeat for several): a recipe's name and its data list's checksum")
        .action([&](OIIO::cspan<const char*> a) {
            const std::string kv = a[1];
            const size_t eq = kv.find('=');
            if (eq == 0 || eq == std::string::npos) SPECDEN_ERROR("--meta ", kv, ": expected KEY=VALUE");
            meta.emplace_back(kv.substr(0, eq), kv.substr(eq + 1));
        });
    ap.arg("-o FILE").dest("output").help("Trained weights file to write").defaultval("");
    ap.arg("--version").store_true().help("Print the version, the build and the shipped models, and exit");
    if (ap.parse_args(argc, argv) < 0)
        SPECDEN_ERROR(ap.geterror());
    // With exit_on_error off, ArgParse prints --help and returns: the help is the whole answer.
    for (int i = 1; i < argc; ++i)
        if (std::string(argv[i]) == "--help" || std::string(argv[i]) == "-h") return 0;
    if (ap["version"].get<int>()) {
        std::fputs(build_info().text("specden-train").c_str(), stdout);
        return 0;
    }
    // A label must not change what the weights are, or hide what the run wrote: checked
    // before training, not after it.
    static const char* own_keys[] = {"format", "format_version", "network", "features", "transfer",
                                     "albedo_demodulation", "checkpoint_step", "trained", "provenance",
                                     "train_steps", "train_loss", "val_psnr", "val_ssim"};
    for (const auto& kv : meta)
        if (std::find(std::begin(own_keys), std::end(own_keys), kv.first) != std::end(own_keys))
            SPECDEN_ERROR("--meta ", kv.first, ": a key specden-train writes itself");
    const std::string output = ap["output"].get();
    if (data.empty() || output.empty())
        SPECDEN_ERROR("--data DIR and -o OUT.safetensors are required (see --help)");
    const std::string checkpoint_opt = ap["checkpoint"].get();
    const std::string checkpoint = checkpoint_opt.empty() ? output + ".ckpt" : checkpoint_opt;
    for (const std::string& d : data)
        if (fs::exists(output) && fs::exists(d) && fs::equivalent(output, d))
            SPECDEN_ERROR(output, ": output is the dataset folder");

    core::UNetDesc net;
    const std::string net_name = ap["net"].get();
    const std::vector<std::string>& builtin = core::UNetDesc::names();
    if (std::find(builtin.begin(), builtin.end(), net_name) != builtin.end()) {
        net = core::UNetDesc::by_name(net_name);
    } else {
        std::ifstream in(net_name);
        if (!in) SPECDEN_ERROR(net_name, ": not a built-in network's name or a readable network description");
        std::stringstream ss;
        ss << in.rdbuf();
        net = core::UNetDesc::from_json(ss.str(), net_name);
    }
    const std::string features_text = ap["features"].get();
    const core::Features features = core::Features::parse(features_text.empty() ? "color,albedo,normal,depth" : features_text);
    const core::TransferKind transfer = core::parse_transfer(ap["transfer"].get());
    const uint32_t seed = uint32_t(ap["seed"].get<int>());
    core::Model initial = ap["init"].get().empty() ? core::Model::untrained(net, features, transfer, seed)
                                                   : core::Model::load(ap["init"].get());
    if (const std::string backbone = ap["init_backbone"].get(); !backbone.empty()) {
        if (!ap["init"].get().empty()) SPECDEN_ERROR("--init and --init-backbone exclude each other");
        const core::Model from = core::Model::load(backbone);
        if (!(from.features() == features))
            SPECDEN_ERROR(backbone, ": takes ", from.features().to_string(), ", not ", features.to_string(),
                          " (give --features to match)");
        core::Weights w = initial.weights();
        std::vector<std::string> copied, kept;
        for (auto& [key, tensor] : w.tensors) {
            const auto it = from.weights().tensors.find(key);
            if (it != from.weights().tensors.end() && it->second.shape == tensor.shape) {
                tensor.values = it->second.values;
                copied.push_back(key);
            } else {
                kept.push_back(key);
            }
        }
        if (copied.empty()) SPECDEN_ERROR(backbone, ": no layer has the shape of one of ", net.name, "'s");
        w.metadata["provenance"] = "backbone of " + backbone + " (" + std::to_string(copied.size()) +
                                   " tensors; " + OIIO::Strutil::join(kept, ", ") + " initialised as " + net.name + ")";
        std::printf("specden-train: %zu tensors from %s; %s start as %s's own\n", copied.size(), backbone.c_str(),
                    OIIO::Strutil::join(kept, ", ").c_str(), net.name.c_str());
        initial = core::Model::from_weights(std::move(w));
    }
    if (!ap["init"].get().empty() && !features_text.empty() && !(features == initial.features())) {
        std::printf("specden-train: %s takes %s; given %s\n", ap["init"].get().c_str(),
                    initial.features().to_string().c_str(), features.to_string().c_str());
        const bool new_history = features.history && !initial.features().history;
        initial = initial.with_features(features);
        if (new_history && ap["history_blend"].get<float>() > 0) {
            initial = initial.with_history_blend(ap["history_blend"].get<float>());
            std::printf("specden-train: the input layers start on %g x colour + %g x history\n",
                        1.0 - ap["history_blend"].get<float>(), double(ap["history_blend"].get<float>()));
        }
    }
    if (ap["history_kernel"].get<int>() > 0 && !initial.net().history_blend()) {
        initial = initial.with_history_head(ap["history_kernel"].get<int>(), ap["history_weight"].get<float>(),
                                            ap["history_moved_weight"].get<float>());
        std::printf("specden-train: the head blends its estimate with the history (%dx%d kernel, weight %g where "
                    "trusted, %g where the clamp moved it, at the start)\n",
                    ap["history_kernel"].get<int>(), ap["history_kernel"].get<int>(),
                    double(ap["history_weight"].get<float>()), double(ap["history_moved_weight"].get<float>()));
    }
    if (ap["demodulate"].get<int>() && !initial.demodulates()) {
        // The flag is part of the model: it travels in the metadata of every
        // checkpoint and export, and inference follows it.
        core::Weights w = initial.weights();
        w.metadata["albedo_demodulation"] = "true";
        initial = core::Model::from_weights(std::move(w));
    }

    core::train::TrainerOptions to;
    to.batch = ap["batch"].get<int>();
    to.crop = ap["crop"].get<int>();
    to.loss.kind = core::train::parse_loss(ap["loss"].get());
    to.precision = core::parse_precision(ap["precision"].get());
    to.loss.luma_weight = ap["luma_weight"].get<float>();
    to.loss.chroma_weight = ap["chroma_weight"].get<float>();
    to.loss.detail_weight = ap["detail_weight"].get<float>();
    if (!(to.loss.detail_weight >= 0))
        SPECDEN_ERROR("--detail-weight ", to.loss.detail_weight, ": must be 0 or more");
    to.loss.colour_shift_weight = ap["colour_shift_weight"].get<float>();
    if (!(to.loss.colour_shift_weight >= 0))
        SPECDEN_ERROR("--colour-shift-weight ", to.loss.colour_shift_weight, ": must be 0 or more");
    // The loss as the log and the model's provenance name it: kind, weights and terms.
    std::string loss_text = core::train::name_of(to.loss.kind);
    if (to.loss.kind == core::train::LossKind::LumaChroma || to.loss.kind == core::train::LossKind::MixLumaChroma)
        loss_text += OIIO::Strutil::fmt::format(" (Y {:g}, U V {:g})", to.loss.luma_weight, to.loss.chroma_weight);
    if (to.loss.detail_weight > 0)
        loss_text += OIIO::Strutil::fmt::format(" + {:g} detail L1", to.loss.detail_weight);
    if (to.loss.colour_shift_weight > 0)
        loss_text += OIIO::Strutil::fmt::format(" + {:g} colour shift L2", to.loss.colour_shift_weight);
    if (to.loss.kind == core::train::LossKind::LumaChroma || to.loss.kind == core::train::LossKind::MixLumaChroma ||
        to.loss.detail_weight > 0 || to.loss.colour_shift_weight > 0)
        to.loss.yuv_from_rgb = yuv_matrix(ap["ocio"].get(), "lin_rec709", "yuv_bt709");
    const int64_t steps = ap["steps"].get<int>();
    to.adam.learning_rate = ap["lr"].get<float>();
    to.adam.warmup_steps = ap["warmup"].get<int>();
    to.adam.total_steps = steps;
    if (to.batch < 1 || to.crop < initial.net().alignment_px() || steps < 1)
        SPECDEN_ERROR("batch, crop and steps must be positive (crop at least ", initial.net().alignment_px(), ")");

    DatasetOptions dopt;
    dopt.dirs = data;
    dopt.realisation_dirs = realisations;
    dopt.val_scenes = ap["val_scenes"].get();
    dopt.grey_scenes = ap["grey_scenes"].get();
    dopt.features = initial.features();
    dopt.demodulate = initial.demodulates();
    dopt.compress_gamut = ap["gamut_compression"].get<int>() != 0;
    dopt.seed = seed;
    std::string data_names;  // folder names, for the log and the model's provenance
    for (const std::string& d : data) {
        fs::path n = fs::path(d).lexically_normal();
        if (n.filename().empty()) n = n.parent_path();  // "train/" names train
        data_names += (data_names.empty() ? "" : "+") + n.filename().string();
    }
    std::printf("specden-train: reading %s\n", OIIO::Strutil::join(data, ", ").c_str());
    std::fflush(stdout);
    Dataset dataset(dopt);
    if (to.crop > dataset.min_size())
        SPECDEN_ERROR("crop ", to.crop, " is larger than the smallest training image (", dataset.min_size(), " px)");
    if (dataset.realisation_count() > 0) data_names += OIIO::Strutil::fmt::format(" with {} extra realisations", dataset.realisation_count());
    std::printf("specden-train: %zu training scenes (%zu grey, target R = G = B = Y) (%zu images, %zu of them extra realisations), %zu validation images; network %s on %s, loss %s\n",
                dataset.scene_count(), dataset.grey_scene_count(), dataset.image_count(), dataset.realisation_count(), dataset.validation_cases().size(),
                initial.net().name.c_str(),
                (initial.features().to_string() + (initial.demodulates() ? " (colour demodulated by albedo)" : "")).c_str(),
                loss_text.c_str());

    // Sequences: the temporal network's crops, with their history from its own outputs.
    std::unique_ptr<SequenceDataset> seq_data;
    std::unique_ptr<MixedCropSource> mixed;
    std::optional<core::Model> still_model;
    if (!sequences.empty()) {
        if (!initial.features().history)
            SPECDEN_ERROR("--sequences: the model takes ", initial.features().to_string(),
                          ", no history (give --features ...,history)");
        SequenceDatasetOptions so;
        so.dirs = sequences;
        so.val_scenes = dopt.val_scenes;
        so.features = initial.features();
        so.demodulate = initial.demodulates();
        so.compress_gamut = dopt.compress_gamut;
        so.seed = seed;
        so.holes = ap["history_holes"].get<float>();
        if (!(so.holes >= 0 && so.holes <= 1)) SPECDEN_ERROR("--history-holes ", so.holes, ": expected 0 to 1");
        seq_data = std::make_unique<SequenceDataset>(so);
        if (to.crop > seq_data->min_size())
            SPECDEN_ERROR("crop ", to.crop, " is larger than the smallest frame (", seq_data->min_size(), " px)");
        const float fraction = ap["sequence_fraction"].get<float>();
        if (!(fraction >= 0 && fraction <= 1)) SPECDEN_ERROR("--sequence-fraction ", fraction, ": expected 0 to 1");
        mixed = std::make_unique<MixedCropSource>(dataset, *seq_data, fraction, seed);
        const std::string still = ap["still_model"].get();
        still_model = core::Model::load(still.empty() ? find_shipped_model("aio") : still);
        to.temporal_weight = ap["temporal_weight"].get<float>();
        if (!(to.temporal_weight >= 0)) SPECDEN_ERROR("--temporal-weight ", to.temporal_weight, ": must be 0 or more");
        data_names += OIIO::Strutil::fmt::format(" + {} sequences ({} frames, {:g} of the crops{})",
                                                 seq_data->sequence_count(), seq_data->frame_count(), fraction,
                                                 so.holes > 0 ? OIIO::Strutil::fmt::format(", {:g} with holes in the history", so.holes) : std::string());
        loss_text += OIIO::Strutil::fmt::format(" + {:g} temporal L2", to.temporal_weight);
        std::printf("specden-train: %zu sequences, %zu frames from %s; first frames by %s\n",
                    seq_data->sequence_count(), seq_data->frame_count(), OIIO::Strutil::join(sequences, ", ").c_str(),
                    still_model->source().c_str());
    }
    const core::train::CropSource& source = mixed ? static_cast<const core::train::CropSource&>(*mixed) : dataset;
    core::train::Trainer trainer(initial, to, source, processes);
    const int history_every = std::max(1, ap["history_every"].get<int>());
    auto refresh_history = [&]() {
        if (!seq_data) return;
        trainer.discard_prefetch();
        const double seconds = seq_data->refresh(*still_model, trainer.model(), Options{});
        std::printf("specden-train: history of step %lld: %zu frames run in %.1f s\n", (long long)trainer.next_step(),
                    seq_data->frame_count(), seconds);
        std::fflush(stdout);
    };
    // Validation scores stills: the temporal network as it runs where nothing follows.
    auto for_validation = [&](const core::Model& m) { return m.features().history ? m.without_history() : m; };
    std::printf("specden-train: %s compute, fp32 master weights", core::name_of(trainer.dtype()));
    if (ranks > 1) {
        size_t params = 0;
        for (const auto& layer : initial.weights().tensors) params += layer.second.values.size();
        std::printf("; %d processes, %d crops each per step, gradients summed with MPI_Allreduce (%zu floats, "
                    "%.2f MiB per step)", ranks, to.batch / ranks, params, double(params) * 4 / (1 << 20));
    }
    std::printf("\n");
    if (!ap["resume"].get().empty()) {
        trainer.load_checkpoint(ap["resume"].get());
        std::printf("specden-train: resumed %s at step %lld\n", ap["resume"].get().c_str(),
                    (long long)trainer.next_step());
    }
    const int log_every = std::max(1, ap["log_every"].get<int>());
    const int val_every = ap["val_every"].get<int>(), ckpt_every = ap["checkpoint_every"].get<int>();
    const auto start = std::chrono::steady_clock::now();
    const int64_t first = trainer.next_step();
    double loss_sum = 0, window_seconds = 0, window_reduce = 0;
    int window = 0, skipped = 0;
    double last_loss = 0;
    const int64_t stop_at = ap["stop_at"].get<int>() > 0 ? std::min<int64_t>(ap["stop_at"].get<int>(), steps) : steps;
    while (trainer.next_step() < stop_at) {
        if (trainer.next_step() % history_every == 0 || trainer.next_step() == first) refresh_history();
        core::train::StepResult r = trainer.step();
        if (r.skipped) {
            ++skipped;
            std::printf("specden-train: step %lld skipped: NaN or Inf gradients\n", (long long)r.step);
        }
        loss_sum += r.loss;
        window_seconds += r.seconds;
        window_reduce += r.reduce_seconds;
        ++window;
        const int64_t done = trainer.next_step();
        if (done % log_every == 0 || done == steps) {
            last_loss = loss_sum / window;
            const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            const double per_step = elapsed / double(done - first);
            std::printf("step %lld/%lld  loss %.5f  %.1f samples/s  lr %.2e  ETA %s", (long long)done,
                        (long long)steps, last_loss, window * to.batch / window_seconds,
                        core::train::learning_rate(to.adam, done - 1), duration(per_step * double(steps - done)).c_str());
            if (ranks > 1)
                std::printf("  allreduce %.1f ms/step (%.1f%%)", 1e3 * window_reduce / window,
                            100.0 * window_reduce / window_seconds);
            std::printf("\n");
            std::fflush(stdout);
            loss_sum = window_seconds = window_reduce = 0;
            window = 0;
        }
        if (leader && ckpt_every > 0 && done % ckpt_every == 0)
            trainer.save_checkpoint(checkpoint);
        if (leader && val_every > 0 && done % val_every == 0 && !dataset.validation_cases().empty()) {
            Scores v = validate(for_validation(trainer.model()), dataset.validation_cases(), dopt.channels);
            std::printf("validation at step %lld: PSNR %.3f dB, SSIM %.4f over %d images\n", (long long)done, v.psnr,
                        v.ssim, v.images);
            std::fflush(stdout);
        }
    }
    if (!leader)
        return 0;  // the same weights as rank 0's; it writes them
    trainer.save_checkpoint(checkpoint);
    if (stop_at < steps) {
        std::printf("specden-train: stopped at step %lld of %lld; resume with --resume %s\n", (long long)stop_at,
                    (long long)steps, checkpoint.c_str());
        return 0;
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    Scores v;
    if (!dataset.validation_cases().empty())
        v = validate(for_validation(trainer.model()), dataset.validation_cases(), dopt.channels);

    char provenance[1024];
    std::snprintf(provenance, sizeof provenance,
                  "specden-train: dataset %s (%zu scenes, %zu with achromatic targets, validation %s)%s; loss %s; %s; %lld steps, batch %d, "
                  "crop %d, lr %.3g, warm-up %lld, seed %u; this run %.0f s on %d process(es) at %.1f samples/s; final training "
                  "loss %.5f; validation PSNR %.3f dB, SSIM %.4f over %d images",
                  data_names.c_str(), dataset.scene_count(), dataset.grey_scene_count(),
                  dopt.val_scenes.empty() ? "none" : dopt.val_scenes.c_str(),
                  dopt.compress_gamut ? ", taken inside the gamut" : "", loss_text.c_str(),
                  core::name_of(trainer.dtype()),
                  (long long)steps, to.batch, to.crop, to.adam.learning_rate, (long long)to.adam.warmup_steps, seed,
                  wall, ranks, double(steps - first) * to.batch / wall, last_loss, v.psnr, v.ssim, v.images);
    // Fine-tuning: the exported file counts the steps of the weights it started from
    // too, and says what they were, so that a model's whole budget stays on record.
    std::string history = provenance;
    long long total_steps = steps;
    const std::string init = ap["init"].get();
    if (!init.empty()) {
        const auto& before = initial.weights().metadata;
        const auto steps_before = before.find("train_steps");
        if (steps_before != before.end())
            total_steps += std::atoll(steps_before->second.c_str());
        const auto provenance_before = before.find("provenance");
        history += "; started from " + fs::path(init).filename().string() + " (" +
                   (provenance_before != before.end() ? provenance_before->second : "no provenance") + ")";
    }
    std::map<std::string, std::string> exported{{"trained", "true"},
                                                {"provenance", history},
                                                {"train_steps", std::to_string(total_steps)},
                                                {"train_loss", loss_text},
                                                {"val_psnr", std::to_string(v.psnr)},
                                                {"val_ssim", std::to_string(v.ssim)}};
    for (const auto& [key, value] : meta)
        exported[key] = value;
    core::Model trained = trainer.model(exported);
    trained.weights().save(output);
    std::printf("specden-train: wrote %s (%d skipped steps)\n%s\n", output.c_str(), skipped, history.c_str());
    return 0;
}

}  // namespace

int main(int argc, const char** argv)
{
#ifdef SPECDEN_WITH_MPI
    std::unique_ptr<MpiCollective> mpi;
    try {
        mpi = MpiCollective::start_if_launched(&argc, const_cast<char***>(&argv));
    } catch (const std::exception& e) {
        std::fprintf(stderr, "specden-train: error: %s\n", e.what());
        return 1;
    }
    core::train::Collective* processes = mpi.get();
#else
    core::train::Collective* processes = nullptr;
#endif
    try {
        return run(argc, argv, processes);
    } catch (const std::exception& e) {
        if (processes && processes->size() > 1) {
            std::fprintf(stderr, "specden-train: error on process %d of %d: %s\n", processes->rank(),
                         processes->size(), e.what());
#ifdef SPECDEN_WITH_MPI
            mpi->abort_all(1);  // the others would wait for this one in the next sum
#endif
        }
        std::fprintf(stderr, "specden-train: error: %s\n", e.what());
        return 1;
    }
}
