// SPDX-License-Identifier: Apache-2.0
// The training loop: batches of crops, loss in the network's space, Adam, and
// checkpoints that resume exactly.
#pragma once

#include "core/train/adam.h"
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
    std::vector<float> color, albedo, normal, depth;  ///< packed RGB / XYZ / 1 channel
    std::vector<float> target;                       ///< reference RGB, linear
    InputScale scale;  ///< exposure (from the reference) and depth scale (whole image)
};

/// Where crops come from. sample() must be deterministic in (step, index), so that
/// a resumed run sees the same data, and safe to call from a worker thread.
class CropSource {
public:
    virtual ~CropSource() = default;
    virtual void sample(int64_t step, int index, int size, TrainCrop& crop) const = 0;
};

struct TrainerOptions {
    int batch = 8;
    int crop = 128;
    /// Auto: bf16 activations and gradients (fp32 master weights, fp32 weight
    /// gradients, fp32 accumulation) where the CPU has bf16; fp32 otherwise.
    Precision precision = Precision::FP32;
    AdamOptions adam;
    LossOptions loss;
};

struct StepResult {
    int64_t step = 0;
    double loss = 0;
    bool skipped = false;  ///< NaN or Inf gradients: the update was not applied
    double seconds = 0;
};

class Trainer {
public:
    Trainer(Model initial, const TrainerOptions& options, const CropSource& source);
    ~Trainer();

    StepResult step();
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

    Engine m_engine;
    DataType m_dtype;
    Model m_initial;
    TrainerOptions m_options;
    const CropSource& m_source;
    std::unique_ptr<TrainNetwork> m_net;
    std::unique_ptr<Adam> m_adam;
    int64_t m_step = 0;
    struct Prefetch;
    std::unique_ptr<Prefetch> m_prefetch;
};

}  // namespace specden::core::train
