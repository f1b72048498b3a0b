// SPDX-License-Identifier: Apache-2.0
#include "input_process.h"

#include "bf16.h"
#include "error.h"

#include <algorithm>
#include <cmath>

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

#pragma omp parallel for schedule(static)
    for (int ty = 0; ty < d.height; ++ty) {
        float values[32];
        const int y = m_src_y + ty;
        for (int tx = 0; tx < d.width; ++tx) {
            const int x = m_src_x + tx;
            std::fill(values, values + d.channels, 0.f);
            if (x >= 0 && y >= 0 && x < image_w && y < image_h) {
                int c = 0;
                const float* p = m_images.color.at(x, y);
                for (int i = 0; i < 3; ++i)
                    values[c++] = m_transfer.forward(finite_or_zero(p[i]) * m_scale.exposure);
                if (f.albedo) {
                    p = m_images.albedo.at(x, y);
                    for (int i = 0; i < 3; ++i)
                        values[c++] = clamp01(finite_or_zero(p[i]));
                }
                if (f.normal) {
                    p = m_images.normal.at(x, y);
                    for (int i = 0; i < 3; ++i)
                        values[c++] = clamp01(finite_or_zero(p[i]) * 0.5f + 0.5f);
                }
                if (f.depth)
                    values[c++] = clamp01(finite_or_zero(*m_images.depth.at(x, y)) *
                                          m_scale.depth_scale);
            }
            for (int c = 0; c < d.channels; ++c) {
                size_t o = d.offset(c, ty, tx);
                if (bf16)
                    static_cast<uint16_t*>(m_dst.data)[o] = bf16_from_float(values[c]);
                else
                    static_cast<float*>(m_dst.data)[o] = values[c];
            }
        }
    }
}

}  // namespace specden::core
