// SPDX-License-Identifier: Apache-2.0
// The training loop: batches of crops, loss in the network's space, Adam, and
// checkpoints that resume exactly.
#pragma once

#include "core/train/adam.h"
#include "core/train/collective.h"
#include "core/train/loss.h"
#include "core/train/train_network.h"

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace specden::core::train {

/// One training example: the inputs the network takes and the linear reference.
struct TrainCrop {
    int size = 0;  ///< square crop, pixels
    std::vector<float> color, albedo, normal, depth, variance;  ///< packed RGB / XYZ / 1 channel / noise
    std::vector<float> target;                       ///< reference RGB, linear
    InputScale scale;  ///< exposure (from the reference) and depth scale (whole image)
    /// A frame of a sequence, for a network that takes the history: the previous
    /// output warped here (RGB, linear, as colour) and the warp's trust (1 channel).
    /// Empty for a still crop: the network then sees its colour as the history, trust 0.
    std::vector<float> history, history_trust;
    /// The previous frame's target warped here (RGB, linear, as target), for the
    /// temporal term; empty: no temporal term for this crop.
    std::vector<float> previous_target;
};

/// Where crops come from. sample() must be deterministic in (step, index), so that
/// a resumed run sees the same data, and safe to call from a worker thread.
class CropSource {
public:
    virtual ~CropSource() = default;
    virtual void sample(int64_t step, int index, int size, TrainCrop& crop) const = 0;
};

struct TrainerOptions {
    /// Crops per step over all processes; each of N processes takes batch / N.
    int batch = 8;
    int crop = 128;
    /// Auto: bf16 activations and gradients (fp32 master weights, fp32 weight
    /// gradients, fp32 accumulation) where the CPU has bf16; fp32 otherwise.
    Precision precision = Precision::FP32;
    AdamOptions adam;
    LossOptions loss;
    /// Weight of the temporal term (Chaitanya et al. 2017): the squared error of the
    /// output's change from the history against the target's change from the previous
    /// target, where the warp is trusted. Squared, so that independent targets a frame
    /// (Noise2Noise) keep their mean as its minimiser. 0: off.
    double temporal_weight = 0.0;
};

struct StepResult {
    int64_t step = 0;
    double loss = 0;
    bool skipped = false;  ///< NaN or Inf gradients: the update was not applied
    double seconds = 0;
    double reduce_seconds = 0;  ///< of which summing gradients over the processes
};

/// Data parallelism: with a Collective of N processes, process r takes crops
/// r * batch/N ... (r + 1) * batch/N - 1 of every step, the same crops one process
/// would take, and the gradients are averaged over the processes before every
/// Adam step, so each process takes the same step. Only the caller decides who
/// writes files (checkpoints are the same on every process).
class Trainer {
public:
    Trainer(Model initial, const TrainerOptions& options, const CropSource& source,
            Collective* collective = nullptr);
    ~Trainer();

    StepResult step();
    /// Waits for the batch prepared ahead and drops it: call before the crop source
    /// changes (a sequence source's history refreshed), so the next step draws anew.
    void discard_prefetch();
    int64_t next_step() const { return m_step; }
    double forward_flops_per_step() const { return m_net->forward_flops(); }
    DataType dtype() const { return m_dtype; }

    /// The current weights as a model whose metadata is `initial`'s plus `extra`.
    Model model(const std::map<std::string, std::string>& extra = {}) const;

    /// Weights, Adam moments and the step, in the safetensors layout; written to a
    /// temporary file and renamed.
    void save_checkpoint(const std::string& path) const;
    /// Restores a checkpoint of the same network; throws specden::Error naming the
    /// file and what does not match.
    void load_checkpoint(const std::string& path);

private:
    void fill_batch(int64_t step, std::vector<TrainCrop>& crops) const;
    /// Adds the temporal term's gradient to `grad`; returns its loss.
    double temporal_term(const std::vector<TrainCrop>& crops, const std::vector<float>& out,
                         const std::vector<float>& target, std::vector<float>& grad) const;
    /// Averages gradients and the loss over the processes; returns the seconds it took.
    double average_over_processes(double& loss);

    Engine m_engine;
    DataType m_dtype;
    Model m_initial;
    TrainerOptions m_options;
    const CropSource& m_source;
    Collective* m_collective;
    int m_local_batch;
    std::vector<float> m_gradient_buffer;  // every gradient, back to back, for one sum
    std::unique_ptr<TrainNetwork> m_net;
    std::unique_ptr<Adam> m_adam;
    int64_t m_step = 0;
    struct Prefetch;
    std::unique_ptr<Prefetch> m_prefetch;
};

}  // namespace specden::core::train
