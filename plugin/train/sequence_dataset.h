// SPDX-License-Identifier: Apache-2.0
// Training data for the temporal network: rendered sequences (scene folders of
// consecutive ids, one frame each), with each frame's history made by running the
// product's own sequence loop over them (the still network on a first frame, the network
// being trained on the next, each reading the previous output warped along the motion),
// so the network learns from its own outputs and recovers from its own errors.
#pragma once

#include "core/train/trainer.h"
#include "specden/options.h"

#include <OpenImageIO/imagebuf.h>

#include <memory>
#include <string>
#include <vector>

namespace specden {

struct SequenceDatasetOptions {
    /// Folders of frames: scene_<id>/sppNNNN.exr with target.exr (an independent render:
    /// Noise2Noise) or ref.exr beside it. A sequence is a run of consecutive ids.
    std::vector<std::string> dirs;
    /// Frame ids and ranges held out ("5120-5127"); never trained on.
    std::string val_scenes;
    core::Features features = core::Features::all();
    bool demodulate = false;      ///< as DatasetOptions
    bool compress_gamut = false;  ///< as DatasetOptions
    /// Share of sequence crops given holes in their history: a few ellipses where the
    /// trust is 0 and the history is the frame's own colour, as a disocclusion leaves it.
    /// Real disocclusions are thin and rare, too rare to teach the network what trust 0
    /// beside trust 1 means.
    double holes = 0;
    uint64_t seed = 1;
};

class SequenceDataset : public core::train::CropSource {
public:
    /// Reads every frame; throws specden::Error naming a file that is missing, a frame
    /// without camera matrices or depth (no motion), or a target of another size.
    explicit SequenceDataset(const SequenceDatasetOptions& options);
    ~SequenceDataset() override;

    size_t sequence_count() const;  ///< (scene run, spp) pairs
    size_t frame_count() const;
    int min_size() const;

    /// Runs every sequence in frame order through the pipeline `options` give, with
    /// `still` on frames without a history and `temporal` (features with history) on the
    /// others, as the command runs a sequence, and keeps each frame's history for the
    /// crops. Returns the seconds it took. Not concurrent with sample().
    double refresh(const core::Model& still, const core::Model& temporal, const Options& options);

    /// A random crop of a random frame after the first of a random sequence, with its
    /// history, trust and the previous target warped here, augmented as Dataset's.
    /// A frame whose history was dropped (a cut) gives a still crop. With `holes`, some
    /// crops have holes punched in their history (see SequenceDatasetOptions).
    void sample(int64_t step, int index, int size, core::train::TrainCrop& crop) const override;

private:
    struct Frame;
    struct Sequence;
    SequenceDatasetOptions m_options;
    std::vector<std::unique_ptr<Sequence>> m_sequences;
};

/// Draws a crop from `sequences` with probability `fraction`, else from `stills`:
/// still crops keep the temporal network a good still network where nothing follows.
class MixedCropSource : public core::train::CropSource {
public:
    MixedCropSource(const core::train::CropSource& stills, const core::train::CropSource& sequences, double fraction,
                    uint64_t seed)
        : m_stills(stills), m_sequences(sequences), m_fraction(fraction), m_seed(seed)
    {
    }
    void sample(int64_t step, int index, int size, core::train::TrainCrop& crop) const override;

private:
    const core::train::CropSource& m_stills;
    const core::train::CropSource& m_sequences;
    double m_fraction;
    uint64_t m_seed;
};

}  // namespace specden
