// SPDX-License-Identifier: Apache-2.0
// The engine op of a kernel-predicting network's last step: the head's kernels
// (kernel_reconstruction.h) applied to the colour of the network's input tensor.
#pragma once

#include "core/networks/kernel_reconstruction.h"
#include "core/engine/op.h"

namespace specden::core {

struct KernelReconstructionDesc {
    std::string name = "kernel_reconstruction";
    TensorDesc head;   ///< the head's output: kernel logits and blend weights
    TensorDesc input;  ///< the network's input; its first 3 channels are the colour
    /// Kernels, scales and the transfer of the input's colour and of the result; its
    /// size is the head's.
    kernel::ReconstructionDesc reconstruction;
};

/// Sources: {head, input}. Destination: the reconstructed colour, 3 channels padded
/// to the channel block, in the network's (transfer-function) space; the kernels
/// average its linear radiance.
class KernelReconstruction : public Op {
public:
    explicit KernelReconstruction(const KernelReconstructionDesc& desc);

    TensorDesc dst_desc() const override { return m_dst_desc; }
    double flops() const override;
    void execute(Engine& engine) override;

private:
    KernelReconstructionDesc m_desc;
    TensorDesc m_dst_desc;
};

}  // namespace specden::core
