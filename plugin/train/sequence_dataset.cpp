// SPDX-License-Identifier: Apache-2.0
#include "plugin/train/sequence_dataset.h"

#include "core/image/demodulation.h"
#include "core/image/gamut_compression.h"
#include "core/image/image_stats.h"
#include "core/util/error.h"
#include "plugin/eval/eval.h"
#include "plugin/pipeline/pipeline.h"
#include "plugin/steps/prepare.h"
#include "plugin/steps/temporal.h"
#include "plugin/train/crop_transform.h"

#include <OpenImageIO/strutil.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <random>
#include <regex>

namespace specden {

namespace fs = std::filesystem;

struct SequenceDataset::Frame {
    std::string path;
    int width = 0, height = 0;
    OIIO::ImageBuf noisy;  ///< the render, in memory: the sequence loop reads it as the command does
    Prepared prep;         ///< its colour and AOVs as the training network reads them
    std::vector<float> target_linear;  ///< the target as rendered
    std::vector<float> raw_albedo, gamut;  ///< for taking RGB into the network's space
    /// In the network's space (gamut, demodulation): what a crop takes.
    std::vector<float> color, target, previous_target, history, trust;
    core::InputScale scale;
};

struct SequenceDataset::Sequence {
    std::vector<Frame> frames;
};

namespace {

/// RGB taken where the network sees colour: inside the gamut by the frame's own scales,
/// then divided by its albedo, as inference and Dataset take colour and target.
std::vector<float> network_space(std::vector<float> rgb, int w, int h, const std::vector<float>& gamut,
                                 const std::vector<float>& albedo)
{
    const core::ImageView v = core::ImageView::packed(rgb.data(), w, h, 3);
    if (!gamut.empty()) core::compress_gamut(v, gamut);
    if (!albedo.empty()) return core::demodulated(v, core::ImageView::packed(const_cast<float*>(albedo.data()), w, h, 3));
    return rgb;
}

}  // namespace

SequenceDataset::~SequenceDataset() = default;

SequenceDataset::SequenceDataset(const SequenceDatasetOptions& options) : m_options(options)
{
    // Every scene_<id> folder with a target, by id: a sequence is a run of consecutive ids.
    const std::regex scene_name("scene_(\\d+)"), spp_name("spp(\\d+)\\.exr");
    std::map<int, fs::path> folders;
    for (const std::string& d : options.dirs) {
        if (!fs::is_directory(d)) SPECDEN_ERROR(d, ": not a folder (--sequences)");
        for (const auto& e : fs::directory_iterator(d)) {
            std::smatch m;
            const std::string name = e.path().filename().string();
            if (!e.is_directory() || !std::regex_match(name, m, scene_name)) continue;
            if (!options.val_scenes.empty() && scene_selected(name, options.val_scenes)) continue;
            const int id = std::stoi(m[1]);
            if (folders.count(id)) SPECDEN_ERROR("frame ", id, " is in two folders: ", folders[id].string(), " and ", e.path().string());
            folders[id] = e.path();
        }
    }
    core::Features needed = options.features;
    needed.history = false;
    needed.albedo |= options.demodulate;
    needed.depth = true;  // the motion: camera matrices and depth
    std::vector<std::vector<int>> runs;
    for (const auto& [id, path] : folders) {
        if (runs.empty() || runs.back().back() + 1 != id) runs.emplace_back();
        runs.back().push_back(id);
    }
    for (const std::vector<int>& run : runs) {
        if (run.size() < 2) continue;  // a still: nothing to follow
        // The spp levels every frame of the run has.
        std::map<std::string, int> count;
        for (int id : run)
            for (const auto& e : fs::directory_iterator(folders[id])) {
                std::smatch m;
                const std::string name = e.path().filename().string();
                if (std::regex_match(name, m, spp_name)) ++count[name];
            }
        for (const auto& [file, n] : count) {
            if (n != int(run.size())) continue;
            auto seq = std::make_unique<Sequence>();
            for (int id : run) {
                Frame f;
                f.path = (folders[id] / file).string();
                fs::path target = folders[id] / "target.exr";
                if (!fs::is_regular_file(target)) target = folders[id] / "ref.exr";
                if (!fs::is_regular_file(target))
                    SPECDEN_ERROR(folders[id].string(), ": no target.exr or ref.exr beside ", file);
                f.noisy.reset(f.path);
                if (!f.noisy.read(0, 0, true, OIIO::TypeDesc::FLOAT))
                    SPECDEN_ERROR(f.path, ": ", f.noisy.geterror());
                if (!f.noisy.spec().find_attribute("worldToCamera"))
                    SPECDEN_ERROR(f.path, ": no camera matrices (worldToCamera): the motion to the frame before is unknown");
                f.prep = prepare_denoise(f.noisy, Aux{}, needed, {});
                f.width = f.prep.roi.width();
                f.height = f.prep.roi.height();
                OIIO::ImageBuf t(target.string());
                Prepared tp = prepare_denoise(t, Aux{}, core::Features{}, {});
                if (tp.roi.width() != f.width || tp.roi.height() != f.height)
                    SPECDEN_ERROR(target.string(), ": ", tp.roi.width(), "x", tp.roi.height(), ", the frame ", f.path,
                                  " is ", f.width, "x", f.height);
                f.target_linear = std::move(tp.color);
                const core::ImageView colour = core::ImageView::packed(f.prep.color.data(), f.width, f.height, 3);
                if (options.compress_gamut) {
                    f.gamut = core::gamut_scales(colour);
                    if (!core::any_out_of_gamut(f.gamut)) f.gamut.clear();
                }
                if (options.demodulate) f.raw_albedo = f.prep.albedo;
                f.color = network_space(f.prep.color, f.width, f.height, f.gamut, f.raw_albedo);
                f.target = network_space(f.target_linear, f.width, f.height, f.gamut, f.raw_albedo);
                f.scale.exposure = core::auto_exposure(core::ImageView::packed(f.target.data(), f.width, f.height, 3));
                const float d = core::max_depth(core::ImageView::packed(f.prep.depth.data(), f.width, f.height, 1));
                f.scale.depth_scale = d > 0 ? 1.f / d : 1.f;
                if (!options.features.albedo) f.prep.albedo.clear();
                if (!options.features.depth) f.prep.depth.clear();
                seq->frames.push_back(std::move(f));
            }
            // The previous target followed here along the same motion the history takes.
            Prepared before = prepare_denoise(seq->frames[0].noisy, Aux{}, core::Features::all(), {});
            for (size_t k = 1; k < seq->frames.size(); ++k) {
                Frame& f = seq->frames[k];
                Prepared now = prepare_denoise(f.noisy, Aux{}, core::Features::all(), {});
                Aux aux;
                aux.previous = image_with_rgb(seq->frames[k - 1].noisy, before, seq->frames[k - 1].target_linear);
                std::string why;
                if (const auto h = follow_history(f.noisy, now, aux, {}, why))
                    f.previous_target = network_space(h->radiance(f.target_linear), f.width, f.height, f.gamut, f.raw_albedo);
                before = std::move(now);
            }
            m_sequences.push_back(std::move(seq));
        }
    }
    if (m_sequences.empty())
        SPECDEN_ERROR(OIIO::Strutil::join(options.dirs, ", "),
                      ": no sequences (runs of consecutive scene_<id> folders with sppNNNN.exr and target.exr)");
}

size_t SequenceDataset::sequence_count() const { return m_sequences.size(); }

size_t SequenceDataset::frame_count() const
{
    size_t n = 0;
    for (const auto& s : m_sequences) n += s->frames.size();
    return n;
}

int SequenceDataset::min_size() const
{
    int s = 1 << 30;
    for (const auto& q : m_sequences)
        for (const Frame& f : q->frames) s = std::min({s, f.width, f.height});
    return s;
}

namespace {

/// One to three ellipses, each 1/16 to 1/4 of the crop across, where the history is
/// untrusted: trust 0, the frame's own colour (network space) in place of the history.
void punch_holes(std::mt19937_64& rng, core::train::TrainCrop& crop)
{
    auto uniform = [&](double lo, double hi) { return lo + (hi - lo) * double(rng() >> 11) * 0x1p-53; };
    const int s = crop.size;
    const int count = 1 + int(rng() % 3);
    for (int k = 0; k < count; ++k) {
        const double cx = uniform(0, s), cy = uniform(0, s);
        const double rx = uniform(s / 32.0, s / 8.0), ry = uniform(s / 32.0, s / 8.0);
        for (int y = std::max(0, int(cy - ry)); y < std::min(s, int(cy + ry) + 1); ++y)
            for (int x = std::max(0, int(cx - rx)); x < std::min(s, int(cx + rx) + 1); ++x) {
                const double u = (x + 0.5 - cx) / rx, v = (y + 0.5 - cy) / ry;
                if (u * u + v * v > 1) continue;
                const size_t p = size_t(y) * s + size_t(x);
                crop.history_trust[p] = 0;
                for (int c = 0; c < 3; ++c) crop.history[p * 3 + c] = crop.color[p * 3 + c];
            }
    }
}

}  // namespace

double SequenceDataset::refresh(const core::Model& still, const core::Model& temporal, const Options& options)
{
    const auto start = std::chrono::steady_clock::now();
    if (!temporal.features().history)
        SPECDEN_ERROR(temporal.source(), ": takes no history (features ", temporal.features().to_string(), ")");
    pipeline::PipelineModels models;
    models[pipeline::Role::AllInOne] = {still, temporal};
    pipeline::Pipeline pipe(std::move(models), pipeline_options(options));
    const core::Features required = pipe.required_features();
    core::Features wanted = pipe.wanted_features();
    wanted.history = false;
    for (auto& seq : m_sequences) {
        OIIO::ImageBuf previous;
        for (size_t k = 0; k < seq->frames.size(); ++k) {
            Frame& f = seq->frames[k];
            Prepared p = prepare_denoise(f.noisy, Aux{}, required, {}, false, wanted);
            std::optional<History> h;
            if (k > 0) {
                Aux aux;
                aux.previous = previous;
                std::string why;
                h = follow_history(f.noisy, p, aux, {}, why);
            }
            core::InputImages in = p.images();
            std::vector<float> radiance;
            if (h) {
                radiance = h->radiance(p.color);
                in.history = core::ImageView::packed(radiance.data(), f.width, f.height, 3);
                in.history_trust = core::ImageView::packed(h->trust.data(), f.width, f.height, 1);
            }
            std::vector<float> out(size_t(f.width) * f.height * 3);
            pipe.run(pipeline::Mode::Single, in, core::ImageView::packed(out.data(), f.width, f.height, 3));
            previous = image_with_rgb(f.noisy, p, out);
            if (h) {
                f.history = network_space(std::move(radiance), f.width, f.height, f.gamut, f.raw_albedo);
                f.trust = h->trust;
            } else {
                f.history.clear();
                f.trust.clear();
            }
        }
    }
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void SequenceDataset::sample(int64_t step, int index, int size, core::train::TrainCrop& crop) const
{
    std::mt19937_64 rng(m_options.seed * 0xD1B54A32D192ED03ull + uint64_t(step) * 1000003ull + uint64_t(index));
    auto pick = [&](uint64_t n) { return uint64_t(rng() % n); };
    const Sequence& seq = *m_sequences[pick(m_sequences.size())];
    const Frame& f = seq.frames[1 + pick(seq.frames.size() - 1)];
    if (size > f.width || size > f.height)
        SPECDEN_ERROR(f.path, ": ", f.width, "x", f.height, " is smaller than the crop size ", size);
    const CropTransform t = CropTransform::random(rng, f.width, f.height, size);
    crop.size = size;
    crop.scale = f.scale;
    auto take = [&](const std::vector<float>& src, int channels, std::vector<float>& dst, bool permute,
                    bool normal) { t.take(src, f.width, channels, dst, permute, normal); };
    take(f.color, 3, crop.color, true, false);
    take(f.prep.albedo, 3, crop.albedo, true, false);
    take(f.prep.normal, 3, crop.normal, false, true);
    take(f.prep.depth, 1, crop.depth, false, false);
    take(m_options.features.variance ? f.prep.variance : std::vector<float>{}, 3, crop.variance, false, false);
    take(f.target, 3, crop.target, true, false);
    take(f.history, 3, crop.history, true, false);
    take(f.trust, 1, crop.history_trust, false, false);
    take(f.history.empty() ? std::vector<float>{} : f.previous_target, 3, crop.previous_target, true, false);
    if (!crop.history.empty() && m_options.holes > 0 && double(rng() >> 11) * 0x1p-53 < m_options.holes)
        punch_holes(rng, crop);
}

void MixedCropSource::sample(int64_t step, int index, int size, core::train::TrainCrop& crop) const
{
    std::mt19937_64 rng(m_seed * 0x94D049BB133111EBull + uint64_t(step) * 7919ull + uint64_t(index));
    const double u = double(rng() >> 11) * (1.0 / 9007199254740992.0);
    (u < m_fraction ? m_sequences : m_stills).sample(step, index, size, crop);
}

}  // namespace specden
