// SPDX-License-Identifier: Apache-2.0
#include "plugin/train/dataset.h"

#include "plugin/train/crop_transform.h"

#include "core/image/gamut_compression.h"

#include "core/image/demodulation.h"
#include "core/util/error.h"
#include "core/image/image_stats.h"
#include "core/image/luminance.h"
#include "plugin/steps/prepare.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <random>
#include <regex>

namespace specden {

namespace {

/// R = G = B = the Rec.709 luminance of each pixel: the exact answer of a scene
/// whose spectra are all flat, where the reference's remaining spread is noise.
void make_achromatic(std::vector<float>& rgb)
{
    for (size_t i = 0; i + 2 < rgb.size(); i += 3) {
        const float y = core::rec709_luminance(&rgb[i]);
        rgb[i] = rgb[i + 1] = rgb[i + 2] = y;
    }
}

/// The realisations of `c` (its scene at its spp, other seeds): sppNNNN_seedK.exr in
/// its own folder and in `dirs`/<scene>/, in seed order.
std::vector<std::string> find_realisations(const EvalCase& c, const std::vector<std::string>& dirs)
{
    namespace fs = std::filesystem;
    std::vector<fs::path> folders{fs::path(c.ref_path).parent_path()};
    for (const std::string& d : dirs) {
        if (!fs::is_directory(d))
            SPECDEN_ERROR(d, ": not a folder (--realisations)");
        folders.push_back(fs::path(d) / c.scene);
    }
    const std::regex name("spp0*(\\d+)_seed(\\d+)\\.exr");
    std::vector<std::pair<int, std::string>> found;
    for (const fs::path& folder : folders) {
        if (!fs::is_directory(folder)) continue;
        for (const auto& f : fs::directory_iterator(folder)) {
            std::smatch m;
            const std::string file = f.path().filename().string();
            if (!std::regex_match(file, m, name) || std::stoi(m[1]) != c.spp) continue;
            // Seed 1 is the dataset's own render (sppNNNN.exr): a copy of it would be drawn
            // twice as often as the other realisations without adding any noise.
            if (std::stoi(m[2]) == 1)
                SPECDEN_ERROR(f.path().string(), ": seed 1 is the seed of ", c.noisy_path,
                              " itself; a realisation needs another seed");
            found.emplace_back(std::stoi(m[2]), f.path().string());
        }
    }
    std::sort(found.begin(), found.end());
    for (size_t i = 1; i < found.size(); ++i)
        if (found[i].first == found[i - 1].first)
            SPECDEN_ERROR("scene ", c.scene, " has two realisations with seed ", found[i].first, ": ",
                          found[i - 1].second, " and ", found[i].second);
    std::vector<std::string> paths;
    for (auto& [seed, path] : found) paths.push_back(std::move(path));
    return paths;
}

}  // namespace

Dataset::Dataset(const DatasetOptions& options) : m_options(options)
{
    const std::vector<EvalCase> all = find_eval_cases(options.dirs, "");
    std::vector<EvalCase> train;
    if (!options.val_scenes.empty())
        m_val = find_eval_cases(options.dirs, options.val_scenes);
    for (const EvalCase& c : all) {
        const bool is_val = std::any_of(m_val.begin(), m_val.end(),
                                        [&](const EvalCase& v) { return v.scene == c.scene; });
        if (!is_val) train.push_back(c);
    }
    if (train.empty())
        SPECDEN_ERROR(OIIO::Strutil::join(options.dirs, ", "), ": no training scenes left after holding out ",
                      options.val_scenes);

    std::map<std::string, const std::vector<float>*> refs;
    std::map<std::string, float> exposures;
    for (const EvalCase& c : train) {
        if (!refs.count(c.ref_path)) {
            OIIO::ImageBuf ref(c.ref_path);
            Prepared r = prepare_denoise(ref, options.channels, core::Features{}, {});
            if (!options.grey_scenes.empty() && scene_selected(c.scene, options.grey_scenes))
                make_achromatic(r.color);
            m_references.push_back(std::make_unique<std::vector<float>>(std::move(r.color)));
            refs[c.ref_path] = m_references.back().get();
            // Exposure normalised from the reference, as the issue asks; inference
            // estimates it from the noisy colour, which has the same mean.
            exposures[c.ref_path] = core::auto_exposure(
                core::ImageView::packed(m_references.back()->data(), r.roi.width(), r.roi.height(), 3));
        }
        // The render of the dataset's seed first, then its realisations.
        std::vector<std::string> paths{c.noisy_path};
        for (std::string& r : find_realisations(c, options.realisation_dirs)) paths.push_back(std::move(r));
        m_groups.emplace_back();
        for (const std::string& path : paths) {
            OIIO::ImageBuf noisy(path);
            // A render saved under the wrong spp would teach the wrong noise level.
            const int spp_attr = noisy.spec().get_int_attribute("samplesPerPixel", 0);
            if (spp_attr > 0 && spp_attr != c.spp)
                SPECDEN_ERROR(path, ": samplesPerPixel is ", spp_attr, " but its name says ", c.spp);
            core::Features needed = options.features;
            needed.albedo |= options.demodulate;
            Prepared p = prepare_denoise(noisy, options.channels, needed, {});
            SceneImage img;
            img.scene = c.scene;
            img.path = path;
            img.spp = c.spp;
            img.width = p.roi.width();
            img.height = p.roi.height();
            if (refs[c.ref_path]->size() != size_t(img.width) * img.height * 3)
                SPECDEN_ERROR(c.ref_path, ": reference size differs from ", path);
            img.color = std::move(p.color);
            img.albedo = std::move(p.albedo);
            img.normal = std::move(p.normal);
            img.depth = std::move(p.depth);
            img.variance = std::move(p.variance);
            img.reference = refs[c.ref_path];
            img.scale.exposure = exposures[c.ref_path];
            if (options.compress_gamut) {
                // The scales come from this render's input, as at inference; the target
                // goes through the same ones, so the loss compares like with like.
                const core::ImageView color = core::ImageView::packed(img.color.data(), img.width, img.height, 3);
                const std::vector<float> scales = core::gamut_scales(color);
                if (core::any_out_of_gamut(scales)) {
                    core::compress_gamut(color, scales);
                    img.own_reference = *img.reference;
                    core::compress_gamut(core::ImageView::packed(img.own_reference.data(), img.width, img.height, 3),
                                         scales);
                    img.reference = nullptr;
                }
            }
            if (options.demodulate) {
                // Input and target in the space the network sees at inference: both
                // divided by this render's albedo, exposure from the demodulated target.
                const core::ImageView albedo = core::ImageView::packed(img.albedo.data(), img.width, img.height, 3);
                img.color = core::demodulated(core::ImageView::packed(img.color.data(), img.width, img.height, 3), albedo);
                std::vector<float>& target = img.reference ? const_cast<std::vector<float>&>(*img.reference) : img.own_reference;
                img.own_reference = core::demodulated(core::ImageView::packed(target.data(), img.width, img.height, 3), albedo);
                img.reference = nullptr;
                img.scale.exposure = core::auto_exposure(
                    core::ImageView::packed(img.own_reference.data(), img.width, img.height, 3));
                if (!options.features.albedo) img.albedo.clear();
            }
            if (!img.depth.empty()) {
                const float d = core::max_depth(core::ImageView::packed(img.depth.data(), img.width, img.height, 1));
                img.scale.depth_scale = d > 0 ? 1.f / d : 1.f;
            }
            m_groups.back().push_back(m_images.size());
            m_images.push_back(std::move(img));
        }
    }
    std::vector<std::string> scenes;
    for (const auto& i : m_images) scenes.push_back(i.scene);
    std::sort(scenes.begin(), scenes.end());
    m_scene_count = size_t(std::unique(scenes.begin(), scenes.end()) - scenes.begin());
    scenes.resize(m_scene_count);
    m_grey_scene_count = size_t(std::count_if(scenes.begin(), scenes.end(), [&](const std::string& s) {
        return !options.grey_scenes.empty() && scene_selected(s, options.grey_scenes);
    }));
}

int Dataset::min_size() const
{
    int s = 1 << 30;
    for (const auto& i : m_images) s = std::min({s, i.width, i.height});
    return s;
}

void Dataset::sample(int64_t step, int index, int size, core::train::TrainCrop& crop) const
{
    std::mt19937_64 rng(m_options.seed * 0x9E3779B97F4A7C15ull + uint64_t(step) * 1000003ull + uint64_t(index));
    auto pick = [&](uint64_t n) { return uint64_t(rng() % n); };
    // A second draw only where a scene has realisations, so that a dataset without
    // them gives the crops it gave before they existed.
    const std::vector<size_t>& group = m_groups[pick(m_groups.size())];
    const SceneImage& img = m_images[group.size() > 1 ? group[pick(group.size())] : group.front()];
    if (size > img.width || size > img.height)
        SPECDEN_ERROR(img.path, ": ", img.width, "x", img.height, " is smaller than the crop size ", size);
    const CropTransform t = CropTransform::random(rng, img.width, img.height, size);

    crop.size = size;
    crop.scale = img.scale;
    auto take = [&](const std::vector<float>& src, int channels, std::vector<float>& dst, bool permute,
                    bool normal) { t.take(src, img.width, channels, dst, permute, normal); };
    take(img.color, 3, crop.color, true, false);
    take(img.albedo, 3, crop.albedo, true, false);
    take(img.normal, 3, crop.normal, false, true);
    take(img.depth, 1, crop.depth, false, false);
    // pbrt's variance is in XYZ, which a permutation of R, G, B does not permute;
    // it is kept as rendered (a noise level, not a colour).
    take(img.variance, 3, crop.variance, false, false);
    take(img.reference ? *img.reference : img.own_reference, 3, crop.target, true, false);
    crop.history.clear(), crop.history_trust.clear(), crop.previous_target.clear();  // a still
}

}  // namespace specden
