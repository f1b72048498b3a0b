// SPDX-License-Identifier: Apache-2.0
// Adam with a linear warm-up and a cosine decay (one-cycle) learning-rate schedule.
#pragma once

#include "core/train/train_network.h"

#include <cstdint>
#include <vector>

namespace specden::core::train {

struct AdamOptions {
    double learning_rate = 1e-3;  ///< peak, reached at the end of the warm-up
    int64_t warmup_steps = 100;
    int64_t total_steps = 1000;
    double final_ratio = 0.01;  ///< the rate decays to learning_rate * final_ratio
    double beta1 = 0.9, beta2 = 0.999, epsilon = 1e-8;
};

/// Learning rate for 0-based `step`: linear from 0 over the warm-up, then a cosine
/// from the peak down to peak * final_ratio at total_steps.
double learning_rate(const AdamOptions& o, int64_t step);

class Adam {
public:
    Adam(const AdamOptions& options, const std::vector<Param>& params);

    /// Applies one update (0-based step `step`) to every Param from its gradients.
    void update(std::vector<Param>& params, int64_t step);

    /// First and second moments, per Param: weights then bias (for checkpoints).
    std::vector<std::vector<float>>& first_moments() { return m_m; }
    std::vector<std::vector<float>>& second_moments() { return m_v; }

private:
    AdamOptions m_options;
    std::vector<std::vector<float>> m_m, m_v;  // 2 per Param
};

/// True when every gradient is finite; a step with NaN or Inf must be skipped.
bool gradients_finite(const std::vector<Param>& params);

}  // namespace specden::core::train
