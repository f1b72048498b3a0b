// SPDX-License-Identifier: Apache-2.0
// Training data from a folder in the dataset's layout (scene folders holding
// ref.exr and sppNNNN.exr), decoded once and kept in memory.
#pragma once

#include "core/train/trainer.h"
#include "plugin/eval/eval.h"

#include <string>
#include <vector>

namespace specden {

struct DatasetOptions {
    /// Dataset folders (see find_eval_cases): the shared dataset, renders of one's own.
    std::vector<std::string> dirs;
    /// Folders of further noisy realisations (scene_<id>/sppNNNN_seedK.exr: the same view
    /// rendered with another sampler seed), joined to the training scenes by folder name.
    /// Realisations beside sppNNNN.exr in a scene's own folder are read too.
    std::vector<std::string> realisation_dirs;
    /// Scene ids and ranges held out for validation ("1012-1015"); never trained on.
    std::string val_scenes;
    /// Scene ids whose exact answer is achromatic (the dataset's grey scenes, whose
    /// every spectrum is flat and every light D65): their target is R = G = B = Y of
    /// the reference, which has no colour noise at all, instead of the reference.
    std::string grey_scenes;
    core::Features features = core::Features::all();
    /// Colour and reference divided by the albedo (see core/demodulation.h), for a
    /// model that demodulates; the albedo is read even if it is not a feature.
    bool demodulate = false;
    /// Input and reference taken inside the gamut by the scales the input gives
    /// (core/image/gamut_compression.h), as inference does before the network.
    bool compress_gamut = false;
    /// Channel names overriding discovery (pbrt-v4's names are found by default).
    Aux channels;
    uint64_t seed = 1;
};

/// One render of a scene, packed: colour, AOVs and the scene's reference.
struct SceneImage {
    std::string scene, path;
    int spp = 0, width = 0, height = 0;
    std::vector<float> color, albedo, normal, depth, variance;
    const std::vector<float>* reference = nullptr;
    std::vector<float> own_reference;  ///< the reference as this render's input sees it (gamut, albedo)
    core::InputScale scale;  ///< exposure from the reference, depth from this render
};

class Dataset : public core::train::CropSource {
public:
    /// Reads every training image; throws specden::Error naming the file that is
    /// missing, truncated or lacks a channel. Validation cases are only listed.
    explicit Dataset(const DatasetOptions& options);

    const std::vector<EvalCase>& validation_cases() const { return m_val; }
    size_t scene_count() const { return m_scene_count; }
    size_t grey_scene_count() const { return m_grey_scene_count; }
    size_t image_count() const { return m_images.size(); }
    /// Images that are extra realisations (included in image_count).
    size_t realisation_count() const { return m_images.size() - m_groups.size(); }
    int min_size() const;

    /// A random crop of a random training scene at a random spp level (then one of its
    /// realisations, so that a scene weighs the same however many it has), with random
    /// flips, transpose and colour-channel permutation (colour, albedo and reference
    /// alike; normals follow the geometry). Deterministic in (seed, step, index).
    void sample(int64_t step, int index, int size, core::train::TrainCrop& crop) const override;

private:
    DatasetOptions m_options;
    std::vector<EvalCase> m_val;
    std::vector<std::unique_ptr<std::vector<float>>> m_references;
    std::vector<SceneImage> m_images;
    /// Indices into m_images of each (scene, spp): the first is sppNNNN.exr, then its
    /// realisations.
    std::vector<std::vector<size_t>> m_groups;
    size_t m_scene_count = 0, m_grey_scene_count = 0;
};

}  // namespace specden
