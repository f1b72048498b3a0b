// SPDX-License-Identifier: Apache-2.0
#include "core/train/adam.h"

#include <cmath>

namespace specden::core::train {

double learning_rate(const AdamOptions& o, int64_t step)
{
    if (step < o.warmup_steps)
        return o.learning_rate * double(step + 1) / double(o.warmup_steps);
    const double span = double(std::max<int64_t>(1, o.total_steps - o.warmup_steps));
    const double t = std::min(1.0, double(step - o.warmup_steps) / span);
    const double low = o.learning_rate * o.final_ratio;
    return low + 0.5 * (o.learning_rate - low) * (1 + std::cos(M_PI * t));
}

Adam::Adam(const AdamOptions& options, const std::vector<Param>& params) : m_options(options)
{
    for (const Param& p : params) {
        m_m.emplace_back(p.weights.size(), 0.f);
        m_m.emplace_back(p.bias.size(), 0.f);
        m_v.emplace_back(p.weights.size(), 0.f);
        m_v.emplace_back(p.bias.size(), 0.f);
    }
}

void Adam::update(std::vector<Param>& params, int64_t step)
{
    const AdamOptions& o = m_options;
    const double lr = learning_rate(o, step);
    const double bc1 = 1 - std::pow(o.beta1, double(step + 1));
    const double bc2 = 1 - std::pow(o.beta2, double(step + 1));
    for (size_t i = 0; i < params.size(); ++i)
        for (int part = 0; part < 2; ++part) {
            std::vector<float>& w = part ? params[i].bias : params[i].weights;
            const std::vector<float>& g = part ? params[i].grad_bias : params[i].grad_weights;
            std::vector<float>& m = m_m[2 * i + part];
            std::vector<float>& v = m_v[2 * i + part];
            for (size_t k = 0; k < w.size(); ++k) {
                m[k] = float(o.beta1 * m[k] + (1 - o.beta1) * g[k]);
                v[k] = float(o.beta2 * v[k] + (1 - o.beta2) * double(g[k]) * g[k]);
                w[k] -= float(lr * (m[k] / bc1) / (std::sqrt(v[k] / bc2) + o.epsilon));
            }
        }
}

bool gradients_finite(const std::vector<Param>& params)
{
    for (const Param& p : params) {
        for (float g : p.grad_weights)
            if (!std::isfinite(g)) return false;
        for (float g : p.grad_bias)
            if (!std::isfinite(g)) return false;
    }
    return true;
}

}  // namespace specden::core::train
