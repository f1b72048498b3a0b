// SPDX-License-Identifier: Apache-2.0
// Helpers shared by the engine tests: blocked-layout packing and seeded random data.
#pragma once

#include "core/engine/bf16.h"
#include "core/image/input_process.h"
#include "core/engine/tensor_desc.h"
#include "reference/naive.h"

#include <doctest/doctest.h>

#include <cstdint>
#include <cstdlib>
#include <functional>
#include <memory>
#include <random>
#include <vector>

namespace specden::test {

/// A 64-byte aligned buffer for one tensor, filled with NaN so unwritten reads show.
struct TensorBuffer {
    core::TensorDesc desc;
    std::unique_ptr<char, void (*)(void*)> data{nullptr, &std::free};

    explicit TensorBuffer(const core::TensorDesc& d) : desc(d)
    {
        size_t bytes = (d.byte_size() + 63) / 64 * 64;
        data.reset(static_cast<char*>(std::aligned_alloc(64, bytes)));
        auto* p = reinterpret_cast<uint16_t*>(data.get());
        std::fill(p, p + bytes / 2, uint16_t(0x7FC0));
    }
    void* ptr() { return data.get(); }

    /// Writes logical channels [c0, c0 + src.c) from CHW; padded channels get 0.
    void pack(const reference::Chw& src, int c0 = 0)
    {
        for (int c = 0; c < desc.channels; ++c)
            for (int y = 0; y < desc.height; ++y)
                for (int x = 0; x < desc.width; ++x) {
                    int lc = c - c0;
                    float v = lc >= 0 && lc < src.c ? src.at(lc, y, x) : 0.f;
                    set(c, y, x, v);
                }
    }
    void set(int c, int y, int x, float v)
    {
        size_t o = desc.offset(c, y, x);
        if (desc.dtype == core::DataType::F32)
            reinterpret_cast<float*>(data.get())[o] = v;
        else
            reinterpret_cast<uint16_t*>(data.get())[o] = core::bf16_from_float(v);
    }
    float get(int c, int y, int x) const
    {
        size_t o = desc.offset(c, y, x);
        if (desc.dtype == core::DataType::F32)
            return reinterpret_cast<const float*>(data.get())[o];
        return core::float_from_bf16(reinterpret_cast<const uint16_t*>(data.get())[o]);
    }
    reference::Chw unpack(int channels) const
    {
        reference::Chw out(channels, desc.height, desc.width);
        for (int c = 0; c < channels; ++c)
            for (int y = 0; y < desc.height; ++y)
                for (int x = 0; x < desc.width; ++x)
                    out.at(c, y, x) = get(c, y, x);
        return out;
    }
};

inline std::vector<float> random_values(size_t n, uint32_t seed, float lo = -1.f, float hi = 1.f)
{
    std::mt19937 rng(seed);
    std::vector<float> v(n);
    for (float& x : v)
        x = lo + (hi - lo) * float(rng()) / 4294967296.f;
    return v;
}

inline reference::Chw random_chw(int c, int h, int w, uint32_t seed)
{
    reference::Chw t(c, h, w);
    t.v = random_values(t.v.size(), seed);
    return t;
}

/// Rounds every value through bf16, as the engine's bf16 path stores it.
inline std::vector<float> bf16_rounded(std::vector<float> v)
{
    for (float& x : v)
        x = core::float_from_bf16(core::bf16_from_float(x));
    return v;
}

/// Seeded random colour (0..2), albedo (0..1), normal, depth (0..depth_max) and
/// variance (0..4) of one size, with the views a filter takes.
struct RandomImages {
    int width, height;
    std::vector<float> color, albedo, normal, depth, variance;
    RandomImages(int w, int h, float depth_max)
        : width(w), height(h), color(random_values(size_t(w) * h * 3, 1, 0.f, 2.f)),
          albedo(random_values(size_t(w) * h * 3, 2, 0.f, 1.f)), normal(random_values(size_t(w) * h * 3, 3)),
          depth(random_values(size_t(w) * h, 4, 0.f, depth_max)),
          variance(random_values(size_t(w) * h * 3, 5, 0.f, 4.f))
    {
    }
    /// Colour, albedo, normal and depth; variance too when asked.
    core::InputImages views(bool with_variance = false)
    {
        core::InputImages in;
        in.color = core::ImageView::packed(color.data(), width, height, 3);
        in.albedo = core::ImageView::packed(albedo.data(), width, height, 3);
        in.normal = core::ImageView::packed(normal.data(), width, height, 3);
        in.depth = core::ImageView::packed(depth.data(), width, height, 1);
        if (with_variance) in.variance = core::ImageView::packed(variance.data(), width, height, 3);
        return in;
    }
};

/// Checks `analytic`, the gradient of `loss` with respect to `x`, against central
/// differences at every `stride`-th element of x (relative 2%, or 0.02 absolute).
inline void check_gradient(std::vector<float>& x, const std::vector<float>& analytic,
                           const std::function<double()>& loss, size_t stride = 1)
{
    const float eps = 1e-2f;
    for (size_t i = 0; i < x.size(); i += stride) {
        const float keep = x[i];
        x[i] = keep + eps;
        const double up = loss();
        x[i] = keep - eps;
        const double down = loss();
        x[i] = keep;
        CAPTURE(i);
        CHECK(analytic[i] == doctest::Approx((up - down) / (2 * eps)).epsilon(2e-2).scale(1.0));
    }
}

}  // namespace specden::test
