// SPDX-License-Identifier: Apache-2.0
#include "core/image/input_process.h"

#include "core/engine/bf16.h"
#include "core/util/error.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace specden::core {

namespace {
inline float finite_or_zero(float v) { return std::isfinite(v) ? v : 0.f; }
inline float clamp01(float v) { return std::min(std::max(v, 0.f), 1.f); }
}  // namespace

InputProcess::InputProcess(const InputProcessDesc& desc)
    : Op("input"), m_desc(desc), m_transfer(desc.transfer)
{
    if (desc.dst.channels != round_up(desc.features.channels(), desc.dst.block))
        throw std::invalid_argument("layer input: tensor has " +
                                    std::to_string(desc.dst.channels) + " channels for features " +
                                    desc.features.to_string());
}

void InputProcess::set_images(const InputImages& images, const InputScale& scale)
{
    const Features& f = m_desc.features;
    auto need = [&](const ImageView& v, bool wanted, const char* what, int channels) {
        if (!wanted) return;
        if (v.empty())
            SPECDEN_ERROR("the network takes ", what, " but none was given");
        if (v.channels < channels)
            SPECDEN_ERROR(what, " has ", v.channels, " channels, expected ", channels);
        if (v.width != images.color.width || v.height != images.color.height)
            SPECDEN_ERROR(what, " is ", v.width, "x", v.height, " but colour is ",
                          images.color.width, "x", images.color.height);
    };
    need(images.color, true, "colour", 3);
    need(images.albedo, f.albedo, "albedo", 3);
    need(images.normal, f.normal, "normal", 3);
    need(images.depth, f.depth, "depth", 1);
    need(images.variance, f.variance, "variance", 3);
    need(images.history, f.history, "history (the previous output, warped)", 3);
    need(images.history_trust, f.history, "history trust", 1);
    m_images = images;
    m_scale = scale;
}

void InputProcess::set_tile(int src_x, int src_y)
{
    m_src_x = src_x;
    m_src_y = src_y;
}

void InputProcess::execute(Engine&)
{
    const TensorDesc& d = m_desc.dst;
    const Features& f = m_desc.features;
    const int image_w = m_images.color.width, image_h = m_images.color.height;
    const bool bf16 = d.dtype == DataType::BF16;
    // The image part of this tile's row; the rest of the row stays 0.
    const int x0 = std::max(0, -m_src_x), x1 = std::min(d.width, image_w - m_src_x);

#pragma omp parallel
    {
        // One tensor row, pixel-interleaved with the padded channel count, so that
        // each channel block is 16 contiguous values to convert and store.
        const int cp = d.channels;
        std::vector<float> row(size_t(d.width) * cp);
        std::vector<float> color(size_t(d.width) * 3), noise(f.variance ? size_t(d.width) * 3 : 0),
            history(f.history ? size_t(d.width) * 3 : 0);
#pragma omp for schedule(static)
        for (int ty = 0; ty < d.height; ++ty) {
            const int y = m_src_y + ty;
            std::fill(row.begin(), row.end(), 0.f);
            if (y >= 0 && y < image_h && x0 < x1) {
                const int n = x1 - x0;
                for (int tx = x0; tx < x1; ++tx) {
                    const float* p = m_images.color.at(m_src_x + tx, y);
                    for (int i = 0; i < 3; ++i)
                        color[size_t(tx - x0) * 3 + i] = finite_or_zero(p[i]) * m_scale.exposure;
                }
                m_transfer.forward_n(color.data(), n * 3);
                if (f.variance) {
                    // The noise level in the units the network sees colour in.
                    for (int tx = x0; tx < x1; ++tx) {
                        const float* p = m_images.variance.at(m_src_x + tx, y);
                        for (int i = 0; i < 3; ++i)
                            noise[size_t(tx - x0) * 3 + i] = std::max(finite_or_zero(p[i]), 0.f) * m_scale.exposure;
                    }
                    m_transfer.forward_n(noise.data(), n * 3);
                }
                if (f.history) {
                    for (int tx = x0; tx < x1; ++tx) {
                        const float* p = m_images.history.at(m_src_x + tx, y);
                        for (int i = 0; i < 3; ++i)
                            history[size_t(tx - x0) * 3 + i] = finite_or_zero(p[i]) * m_scale.exposure;
                    }
                    m_transfer.forward_n(history.data(), n * 3);
                }
                for (int tx = x0; tx < x1; ++tx) {
                    const int x = m_src_x + tx;
                    float* v = &row[size_t(tx) * cp];
                    int c = 0;
                    for (int i = 0; i < 3; ++i)
                        v[c++] = color[size_t(tx - x0) * 3 + i];
                    if (f.albedo) {
                        const float* p = m_images.albedo.at(x, y);
                        for (int i = 0; i < 3; ++i)
                            v[c++] = clamp01(finite_or_zero(p[i]));
                    }
                    if (f.normal) {
                        const float* p = m_images.normal.at(x, y);
                        for (int i = 0; i < 3; ++i)
                            v[c++] = clamp01(finite_or_zero(p[i]) * 0.5f + 0.5f);
                    }
                    if (f.depth)
                        v[c++] = clamp01(finite_or_zero(*m_images.depth.at(x, y)) * m_scale.depth_scale);
                    if (f.variance)
                        for (int i = 0; i < 3; ++i)
                            v[c++] = noise[size_t(tx - x0) * 3 + i];
                    if (f.history) {
                        for (int i = 0; i < 3; ++i)
                            v[c++] = history[size_t(tx - x0) * 3 + i];
                        v[c++] = clamp01(finite_or_zero(*m_images.history_trust.at(x, y)));
                    }
                }
            }
            for (int cb = 0; cb < cp; cb += d.block)
                for (int tx = 0; tx < d.width; ++tx) {
                    const float* v = &row[size_t(tx) * cp + cb];
                    const size_t o = d.offset(cb, ty, tx);
                    if (bf16) {
                        uint16_t* out = static_cast<uint16_t*>(m_dst.data) + o;
                        for (int j = 0; j < d.block; ++j)
                            out[j] = bf16_from_float(v[j]);
                    } else {
                        std::copy_n(v, d.block, static_cast<float*>(m_dst.data) + o);
                    }
                }
        }
    }
}

}  // namespace specden::core
