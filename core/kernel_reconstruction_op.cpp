// SPDX-License-Identifier: Apache-2.0
#include "kernel_reconstruction_op.h"

#include "error.h"
#include "planar.h"

namespace specden::core {

KernelReconstruction::KernelReconstruction(const KernelReconstructionDesc& desc)
    : Op(desc.name), m_desc(desc)
{
    const kernel::ReconstructionDesc rd{desc.kernel_size, desc.scales, desc.head.height, desc.head.width, 3};
    if (desc.head.channels < rd.head_channels())
        SPECDEN_ERROR(name(), ": head ", desc.head.to_string(), " has fewer than the ", rd.head_channels(),
                      " channels of ", desc.scales, " scales of ", desc.kernel_size, "x", desc.kernel_size,
                      " kernels");
    if (desc.input.height != desc.head.height || desc.input.width != desc.head.width || desc.input.channels < 3)
        SPECDEN_ERROR(name(), ": input ", desc.input.to_string(), " does not match head ", desc.head.to_string());
    m_dst_desc = desc.head;
    m_dst_desc.channels = round_up(3, desc.head.block);
}

double KernelReconstruction::flops() const
{
    // Per scale and pixel: the softmax (about 3 per tap) and 2 per tap and channel.
    const double taps = double(m_desc.kernel_size) * m_desc.kernel_size;
    double pixels = 0, scale_pixels = double(m_desc.head.height) * m_desc.head.width;
    for (int s = 0; s < m_desc.scales; ++s, scale_pixels /= 4) pixels += scale_pixels;
    return pixels * taps * (3 + 2 * 3);
}

void KernelReconstruction::execute(Engine&)
{
    // The reconstruction works on planar floats: unpack, filter, pack. These copies of
    // the 77-channel head are a large part of a kernel network's cost (2.4x the
    // default's time per 720p frame); a reconstruction reading the blocked head in
    // place would remove them.
    const kernel::ReconstructionDesc rd{m_desc.kernel_size, m_desc.scales, m_desc.head.height,
                                        m_desc.head.width, 3, m_desc.transfer};
    const std::vector<float> head = unpack_planar(m_srcs.at(0).desc, rd.head_channels(), m_srcs.at(0).data);
    const std::vector<float> color = unpack_planar(m_srcs.at(1).desc, 3, m_srcs.at(1).data);
    std::vector<float> out(color.size());
    kernel::reconstruct(rd, head.data(), color.data(), out.data());
    pack_planar(m_dst.desc, 3, out, m_dst.data);
}

}  // namespace specden::core
