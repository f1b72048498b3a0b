// SPDX-License-Identifier: Apache-2.0
#include "core/engine/history_blend_op.h"

#include "core/engine/planar.h"
#include "core/util/error.h"

namespace specden::core {

HistoryBlendOp::HistoryBlendOp(const HistoryBlendOpDesc& desc) : Op(desc.name), m_desc(desc)
{
    m_desc.blend.height = desc.head.height;
    m_desc.blend.width = desc.head.width;
    if (desc.head.channels < m_desc.blend.head_channels())
        SPECDEN_ERROR(name(), ": head ", desc.head.to_string(), " has fewer than the ", m_desc.blend.head_channels(),
                      " channels of an estimate, a ", desc.blend.kernel_size, "x", desc.blend.kernel_size,
                      " history kernel and two blend logits");
    if (desc.input.height != desc.head.height || desc.input.width != desc.head.width || desc.input_channels < 7 ||
        desc.input.channels < desc.input_channels)
        SPECDEN_ERROR(name(), ": input ", desc.input.to_string(), " (", desc.input_channels,
                      " feature channels) does not match head ", desc.head.to_string(), " or carries no history");
    m_dst_desc = desc.head;
    m_dst_desc.channels = round_up(3, desc.head.block);
}

double HistoryBlendOp::flops() const
{
    // Per pixel: the softmax (about 3 per tap), 2 per tap and channel, and the box.
    const int taps = m_desc.blend.kernel_size * m_desc.blend.kernel_size;
    return double(m_desc.blend.height) * m_desc.blend.width * (taps * (3 + 2 * 3) + 3 * 30);
}

void HistoryBlendOp::execute(Engine&)
{
    const history::BlendDesc& d = m_desc.blend;
    const size_t plane = size_t(d.height) * d.width;
    const std::vector<float> head = unpack_planar(m_srcs.at(0).desc, d.head_channels(), m_srcs.at(0).data);
    // Only the history and its trust, the input's last 4 feature channels.
    const std::vector<float> input =
        unpack_planar(m_srcs.at(1).desc, m_desc.input_channels - 4, 4, m_srcs.at(1).data);
    const float* history = input.data();
    const float* trust = input.data() + 3 * plane;
    std::vector<float> out(3 * plane);
    history::blend(d, head.data(), history, trust, out.data());
    pack_planar(m_dst.desc, 3, out, m_dst.data);
}

}  // namespace specden::core
