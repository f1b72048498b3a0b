// SPDX-License-Identifier: Apache-2.0
#include "core/engine/kernel_reconstruction_op.h"

#include "core/util/error.h"
#include "core/engine/planar.h"

namespace specden::core {

KernelReconstruction::KernelReconstruction(const KernelReconstructionDesc& desc)
    : Op(desc.name), m_desc(desc)
{
    m_desc.reconstruction.height = desc.head.height;
    m_desc.reconstruction.width = desc.head.width;
    m_desc.reconstruction.channels = 3;
    const kernel::ReconstructionDesc& rd = m_desc.reconstruction;
    if (desc.head.channels < rd.head_channels())
        SPECDEN_ERROR(name(), ": head ", desc.head.to_string(), " has fewer than the ", rd.head_channels(),
                      " channels of its kernels (", rd.scales, " scales of ", rd.kernel_size, "x", rd.kernel_size,
                      rd.two_reconstructions() ? " and " + std::to_string(rd.chroma_scales) + " of " +
                                                     std::to_string(rd.chroma_kernel_size) + "x" +
                                                     std::to_string(rd.chroma_kernel_size)
                                               : std::string(),
                      ")");
    if (desc.input.height != desc.head.height || desc.input.width != desc.head.width || desc.input.channels < 3)
        SPECDEN_ERROR(name(), ": input ", desc.input.to_string(), " does not match head ", desc.head.to_string());
    m_dst_desc = desc.head;
    m_dst_desc.channels = round_up(3, desc.head.block);
}

double KernelReconstruction::flops() const
{
    // Per scale and pixel: the softmax (about 3 per tap) and 2 per tap and channel.
    const kernel::ReconstructionDesc& rd = m_desc.reconstruction;
    const auto stack = [&](int k, int scales) {
        double pixels = 0, scale_pixels = double(rd.height) * rd.width;
        for (int s = 0; s < scales; ++s, scale_pixels /= 4) pixels += scale_pixels;
        return pixels * k * k * (3 + 2 * 3);
    };
    return stack(rd.kernel_size, rd.scales) +
           (rd.two_reconstructions() ? stack(rd.chroma_kernel_size, rd.chroma_scales) : 0.0);
}

void KernelReconstruction::execute(Engine&)
{
    // The reconstruction works on planar floats: unpack, filter, pack. These copies of
    // the head (77 or 100 channels) are a large part of a kernel network's cost (2.4x
    // the default's time per 720p frame); a reconstruction reading the blocked head in
    // place would remove them.
    const kernel::ReconstructionDesc& rd = m_desc.reconstruction;
    const std::vector<float> head = unpack_planar(m_srcs.at(0).desc, rd.head_channels(), m_srcs.at(0).data);
    const std::vector<float> color = unpack_planar(m_srcs.at(1).desc, 3, m_srcs.at(1).data);
    std::vector<float> out(color.size());
    kernel::reconstruct(rd, head.data(), color.data(), out.data());
    pack_planar(m_dst.desc, 3, out, m_dst.data);
}

}  // namespace specden::core
