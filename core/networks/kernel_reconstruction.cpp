// SPDX-License-Identifier: Apache-2.0
#include "core/networks/kernel_reconstruction.h"

#include "core/util/error.h"
#include "core/image/luminance.h"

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

/// One multi-scale reconstruction: `head` holds its part_channels(k, S) planes of
/// `full`'s size, `color` is linear; st.combined[0] is the result.
void reconstruct_stack(int k, int S, const float* head, const float* color, const PlaneShape& full,
                       ScaleStackState& st)
{
    const int taps = k * k;
    const size_t plane = full.plane();
    st.shapes.assign(size_t(S), full);
    st.color.assign(size_t(S), {});
    st.weights.assign(size_t(S), {});
    st.filtered.assign(size_t(S), {});
    st.combined.assign(size_t(S), {});
    st.alpha.assign(size_t(S), {});
    for (int s = 0; s < S; ++s) {
        // The full-resolution logits are the head's own planes: no copy of them.
        const float* scale_head = head + size_t(s) * taps * plane;
        std::vector<float> coarse_logits;
        if (s > 0) coarse_logits = downsampled(scale_head, taps, full, s, nullptr);
        st.color[size_t(s)] = downsampled(color, full.channels, full, s, &st.shapes[size_t(s)]);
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
}

/// Writes the gradient of a reconstruction's head planes from that of its linear result.
void reconstruct_stack_backward(int k, int S, const ScaleStackState& st, const PlaneShape& full,
                                std::vector<float> d_combined, float* d_head)
{
    const int taps = k * k;
    const size_t plane = full.plane();
    std::fill(d_head, d_head + size_t(ReconstructionDesc::part_channels(k, S)) * plane, 0.f);
    // d_combined[s] flows into d_filtered[s], d_combined[s + 1] and d_alpha[s].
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

/// The Yxy merge's gain of pixel p: Y_sharp / Y_wide, negative luminance read as 0,
/// bounded by max_luma_gain (where it is bound, it does not move with either Y).
struct LumaGain {
    float gain, d_sharp, d_wide;  ///< the gain and its derivatives by Y_sharp and Y_wide
};

LumaGain luma_gain(float y_sharp, float y_wide)
{
    // The floor keeps black pixels (both Y near 0) at gain ~1 rather than 0 / 0.
    constexpr float dark = 1e-4f;
    const float num = std::max(y_sharp, 0.f) + dark, den = std::max(y_wide, 0.f) + dark;
    const float g = num / den;
    if (g >= max_luma_gain) return {max_luma_gain, 0.f, 0.f};
    return {g, y_sharp > 0 ? 1.f / den : 0.f, y_wide > 0 ? -g / den : 0.f};
}

}  // namespace

int ReconstructionDesc::support_px() const
{
    const int sharp = support_radius_px(kernel_size, scales);
    return two_reconstructions() ? std::max(sharp, support_radius_px(chroma_kernel_size, chroma_scales)) : sharp;
}

void reconstruct(const ReconstructionDesc& d, const float* head, const float* color, float* out,
                 ReconstructionState* state)
{
    SPECDEN_CHECK(d.scales >= 1 && d.kernel_size >= 1 && d.height > 0 && d.width > 0);
    SPECDEN_CHECK(!d.two_reconstructions() || (d.chroma_kernel_size >= 1 && d.channels == 3));
    ReconstructionState local;
    ReconstructionState& st = state ? *state : local;
    const PlaneShape full{d.channels, d.height, d.width};
    const size_t plane = full.plane();
    const TransferFunction tf(d.transfer);
    std::vector<float> linear;
    if (d.transfer != TransferKind::Linear) {
        linear.assign(color, color + full.size());
        tf.inverse_n(linear.data(), int(linear.size()));
        color = linear.data();
    }
    reconstruct_stack(d.kernel_size, d.scales, head, color, full, st.luma);
    if (!d.two_reconstructions()) {
        st.chroma = {};
        st.result = st.luma.combined[0];
    } else {
        const float* chroma_head = head + size_t(ReconstructionDesc::part_channels(d.kernel_size, d.scales)) * plane;
        reconstruct_stack(d.chroma_kernel_size, d.chroma_scales, chroma_head, color, full, st.chroma);
        const std::vector<float>& sharp = st.luma.combined[0];
        const std::vector<float>& wide = st.chroma.combined[0];
        st.result.resize(full.size());
        for (size_t p = 0; p < plane; ++p) {
            const float g = luma_gain(rec709_luminance(&sharp[p], plane), rec709_luminance(&wide[p], plane)).gain;
            for (int c = 0; c < 3; ++c) st.result[size_t(c) * plane + p] = wide[size_t(c) * plane + p] * g;
        }
    }
    std::copy(st.result.begin(), st.result.end(), out);
    tf.forward_n(out, int(full.size()));
}

void reconstruct_backward(const ReconstructionDesc& d, const ReconstructionState& st, const float* d_out,
                          float* d_head)
{
    const PlaneShape full{d.channels, d.height, d.width};
    const size_t plane = full.plane();
    // From the transfer space back to linear radiance.
    std::vector<float> d_result(d_out, d_out + full.size());
    if (d.transfer != TransferKind::Linear) {
        const TransferFunction tf(d.transfer);
        for (size_t i = 0; i < d_result.size(); ++i) d_result[i] *= tf.slope(st.result[i]);
    }
    if (!d.two_reconstructions()) {
        reconstruct_stack_backward(d.kernel_size, d.scales, st.luma, full, std::move(d_result), d_head);
        return;
    }
    // result = wide * g(Y(sharp), Y(wide)).
    const std::vector<float>& sharp = st.luma.combined[0];
    const std::vector<float>& wide = st.chroma.combined[0];
    std::vector<float> d_sharp(full.size()), d_wide(full.size());
    for (size_t p = 0; p < plane; ++p) {
        const LumaGain g = luma_gain(rec709_luminance(&sharp[p], plane), rec709_luminance(&wide[p], plane));
        float d_gain = 0;
        for (int c = 0; c < 3; ++c) d_gain += d_result[size_t(c) * plane + p] * wide[size_t(c) * plane + p];
        for (int c = 0; c < 3; ++c) {
            const size_t i = size_t(c) * plane + p;
            d_sharp[i] = d_gain * g.d_sharp * rec709_luma[c];
            d_wide[i] = d_result[i] * g.gain + d_gain * g.d_wide * rec709_luma[c];
        }
    }
    reconstruct_stack_backward(d.kernel_size, d.scales, st.luma, full, std::move(d_sharp), d_head);
    reconstruct_stack_backward(d.chroma_kernel_size, d.chroma_scales, st.chroma, full, std::move(d_wide),
                               d_head + size_t(ReconstructionDesc::part_channels(d.kernel_size, d.scales)) * plane);
}

}  // namespace specden::core::kernel
