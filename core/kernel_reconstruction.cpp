// SPDX-License-Identifier: Apache-2.0
#include "kernel_reconstruction.h"

#include "error.h"

#include <algorithm>
#include <cmath>

namespace specden::core::kernel {

namespace {

float sigmoid(float v) { return 1.f / (1.f + std::exp(-v)); }

/// `planes` planes of `shape`'s size, downsampled `times` times.
std::vector<float> downsampled(const float* src, int planes, PlaneShape shape, int times, PlaneShape* result)
{
    shape.channels = planes;
    std::vector<float> cur(src, src + shape.size());
    for (int i = 0; i < times; ++i) {
        const PlaneShape half{planes, half_size(shape.height), half_size(shape.width)};
        std::vector<float> next(half.size());
        downsample(cur.data(), shape, next.data());
        cur.swap(next);
        shape = half;
    }
    if (result) *result = shape;
    return cur;
}

/// Adds to `d_src` (full size) the gradient of downsampled(src, ..., times) given
/// that of its result.
void downsampled_backward(const std::vector<float>& d_result, int planes, const PlaneShape& full, int times,
                          float* d_src)
{
    std::vector<PlaneShape> shapes{{planes, full.height, full.width}};
    for (int i = 0; i < times; ++i)
        shapes.push_back({planes, half_size(shapes.back().height), half_size(shapes.back().width)});
    std::vector<float> cur = d_result;
    for (int i = times; i > 0; --i) {
        std::vector<float> finer(shapes[size_t(i) - 1].size(), 0.f);
        downsample_backward(cur.data(), shapes[size_t(i) - 1], finer.data());
        cur.swap(finer);
    }
    for (size_t j = 0; j < cur.size(); ++j) d_src[j] += cur[j];
}

}  // namespace

void reconstruct(const ReconstructionDesc& d, const float* head, const float* color, float* out,
                 ReconstructionState* state)
{
    SPECDEN_CHECK(d.scales >= 1 && d.kernel_size >= 1 && d.height > 0 && d.width > 0);
    ReconstructionState local;
    ReconstructionState& st = state ? *state : local;
    const int k = d.kernel_size, taps = k * k, S = d.scales;
    const PlaneShape full{d.channels, d.height, d.width};
    const size_t plane = full.plane();
    st.shapes.assign(size_t(S), full);
    st.color.assign(size_t(S), {});
    st.weights.assign(size_t(S), {});
    st.filtered.assign(size_t(S), {});
    st.combined.assign(size_t(S), {});
    st.alpha.assign(size_t(S), {});
    const TransferFunction tf(d.transfer);
    std::vector<float> linear;
    if (d.transfer != TransferKind::Linear) {
        linear.assign(color, color + full.size());
        tf.inverse_n(linear.data(), int(linear.size()));
        color = linear.data();
    }
    for (int s = 0; s < S; ++s) {
        // The full-resolution logits are the head's own planes: no copy of them.
        const float* scale_head = head + size_t(s) * taps * plane;
        std::vector<float> coarse_logits;
        if (s > 0) coarse_logits = downsampled(scale_head, taps, full, s, nullptr);
        st.color[size_t(s)] = downsampled(color, d.channels, full, s, &st.shapes[size_t(s)]);
        const PlaneShape& sh = st.shapes[size_t(s)];
        st.weights[size_t(s)].resize(size_t(taps) * sh.plane());
        st.filtered[size_t(s)].resize(sh.size());
        apply(s > 0 ? coarse_logits.data() : scale_head, k, st.color[size_t(s)].data(), sh,
              st.filtered[size_t(s)].data(), st.weights[size_t(s)].data());
        if (s < S - 1) {
            std::vector<float> a = downsampled(head + (size_t(S) * taps + s) * plane, 1, full, s, nullptr);
            for (float& v : a) v = sigmoid(v);
            st.alpha[size_t(s)] = std::move(a);
        }
    }
    st.combined[size_t(S) - 1] = st.filtered[size_t(S) - 1];
    for (int s = S - 2; s >= 0; --s) {
        st.combined[size_t(s)].resize(st.shapes[size_t(s)].size());
        combine_scales(st.filtered[size_t(s)].data(), st.combined[size_t(s) + 1].data(), st.alpha[size_t(s)].data(),
                       st.shapes[size_t(s)], st.combined[size_t(s)].data());
    }
    std::copy(st.combined[0].begin(), st.combined[0].end(), out);
    tf.forward_n(out, int(full.size()));
}

void reconstruct_backward(const ReconstructionDesc& d, const ReconstructionState& st, const float* d_out,
                          float* d_head)
{
    const int k = d.kernel_size, taps = k * k, S = d.scales;
    const PlaneShape full{d.channels, d.height, d.width};
    const size_t plane = full.plane();
    std::fill(d_head, d_head + size_t(d.head_channels()) * plane, 0.f);
    // From the transfer space back to linear radiance, then d_combined[s] flows into
    // d_filtered[s], d_combined[s + 1] and d_alpha[s].
    std::vector<float> d_combined(d_out, d_out + full.size());
    if (d.transfer != TransferKind::Linear) {
        const TransferFunction tf(d.transfer);
        for (size_t i = 0; i < d_combined.size(); ++i) d_combined[i] *= tf.slope(st.combined[0][i]);
    }
    for (int s = 0; s < S; ++s) {
        const PlaneShape& sh = st.shapes[size_t(s)];
        std::vector<float> d_filtered;
        std::vector<float> d_coarse;
        if (s < S - 1) {
            d_filtered.assign(sh.size(), 0.f);
            d_coarse.assign(st.shapes[size_t(s) + 1].size(), 0.f);
            std::vector<float> d_alpha(sh.plane(), 0.f);
            combine_scales_backward(st.filtered[size_t(s)].data(), st.combined[size_t(s) + 1].data(),
                                    st.alpha[size_t(s)].data(), sh, d_combined.data(), d_filtered.data(),
                                    d_coarse.data(), d_alpha.data());
            // Through the sigmoid, then the blend logits' downsampling.
            for (size_t i = 0; i < d_alpha.size(); ++i) {
                const float a = st.alpha[size_t(s)][i];
                d_alpha[i] *= a * (1.f - a);
            }
            downsampled_backward(d_alpha, 1, full, s, d_head + (size_t(S) * taps + s) * plane);
        } else {
            d_filtered = d_combined;
        }
        std::vector<float> d_logits(size_t(taps) * sh.plane());
        apply_backward(st.weights[size_t(s)].data(), k, st.color[size_t(s)].data(), sh, d_filtered.data(),
                       d_logits.data(), nullptr);
        downsampled_backward(d_logits, taps, full, s, d_head + size_t(s) * taps * plane);
        d_combined.swap(d_coarse);
    }
}

}  // namespace specden::core::kernel
