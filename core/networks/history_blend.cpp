// SPDX-License-Identifier: Apache-2.0
#include "core/networks/history_blend.h"

#include "core/util/error.h"

#include <algorithm>
#include <cmath>

namespace specden::core::history {

namespace {

float sigmoid(float v) { return 1.f / (1.f + std::exp(-v)); }

}  // namespace

void blend(const BlendDesc& d, const float* head, const float* history, const float* trust, float* out,
           BlendState* state)
{
    SPECDEN_CHECK(d.kernel_size >= 1 && d.kernel_size % 2 == 1 && d.height > 0 && d.width > 0);
    BlendState local;
    BlendState& st = state ? *state : local;
    const int w = d.width, h = d.height, taps = d.kernel_size * d.kernel_size;
    const size_t plane = size_t(w) * h;
    const float* estimate = head;
    const float* logits = head + 3 * plane;
    const float* b = head + size_t(3 + taps) * plane;
    const float* b_moved = b + plane;
    st.weights.resize(size_t(taps) * plane);
    st.filtered.resize(3 * plane);
    st.kept.resize(3 * plane);
    st.sig.resize(plane);
    st.inside.resize(3 * plane);
    st.moved.resize(plane);
    kernel::apply(logits, d.kernel_size, history, {3, h, w}, st.filtered.data(), st.weights.data());
#pragma omp parallel for schedule(static)
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const size_t p = size_t(y) * w + x;
            bool moved = false;
            for (int c = 0; c < 3; ++c) {
                const float* e = estimate + size_t(c) * plane;
                // The box of the estimate's 3x3 neighbourhood (edges take the pixels there are).
                float sum = 0, sum2 = 0;
                int n = 0;
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dx = -1; dx <= 1; ++dx) {
                        const int nx = x + dx, ny = y + dy;
                        if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
                        const float v = e[size_t(ny) * w + nx];
                        sum += v, sum2 += v * v, ++n;
                    }
                const float mean = sum / float(n);
                const float sd = std::sqrt(std::max(0.f, sum2 / float(n) - mean * mean));
                const float half = d.spread * sd + d.tolerance * std::fabs(mean);
                const float lo = std::min(mean - half, e[p]), hi = std::max(mean + half, e[p]);
                const size_t i = size_t(c) * plane + p;
                const float hf = st.filtered[i];
                const float kept = std::isfinite(hf) ? std::min(std::max(hf, lo), hi) : e[p];
                st.kept[i] = kept;
                st.inside[i] = kept == hf;
                moved |= kept != hf;
            }
            st.moved[p] = moved;
            const float t = std::clamp(trust[p], 0.f, 1.f);
            st.sig[p] = sigmoid(b[p] + (moved ? b_moved[p] : 0.f));
            const float a = st.sig[p] * t;
            for (int c = 0; c < 3; ++c) {
                const size_t i = size_t(c) * plane + p;
                out[i] = estimate[i] + a * (st.kept[i] - estimate[i]);
            }
        }
}

void blend_backward(const BlendDesc& d, const float* head, const float* history, const float* trust,
                    const BlendState& st, const float* d_out, float* d_head)
{
    const int w = d.width, h = d.height, taps = d.kernel_size * d.kernel_size;
    const size_t plane = size_t(w) * h;
    const float* estimate = head;
    float* d_estimate = d_head;
    float* d_logits = d_head + 3 * plane;
    float* d_b = d_head + size_t(3 + taps) * plane;
    float* d_b_moved = d_b + plane;
    std::vector<float> d_filtered(3 * plane);
    for (size_t p = 0; p < plane; ++p) {
        const float t = std::clamp(trust[p], 0.f, 1.f), s = st.sig[p], a = s * t;
        float db = 0;
        for (int c = 0; c < 3; ++c) {
            const size_t i = size_t(c) * plane + p;
            d_estimate[i] = (1 - a) * d_out[i];
            db += d_out[i] * (st.kept[i] - estimate[i]);
            d_filtered[i] = st.inside[i] ? a * d_out[i] : 0.f;
        }
        d_b[p] = db * t * s * (1 - s);
        d_b_moved[p] = st.moved[p] ? d_b[p] : 0.f;
    }
    kernel::apply_backward(st.weights.data(), d.kernel_size, history, {3, h, w}, d_filtered.data(), d_logits,
                           nullptr);
}

}  // namespace specden::core::history
