// SPDX-License-Identifier: Apache-2.0
// The engine op of the temporal network's head (history_blend.h): the head's estimate
// blended with the history the network's input tensor carries.
#pragma once

#include "core/engine/op.h"
#include "core/networks/history_blend.h"

namespace specden::core {

struct HistoryBlendOpDesc {
    std::string name = "history_blend";
    TensorDesc head;   ///< the head's output: estimate, kernel logits, blend logit
    TensorDesc input;  ///< the network's input
    int input_channels = 0;  ///< its feature channels; the last 4 are the history and its trust
    history::BlendDesc blend;  ///< its size is the head's
};

/// Sources: {head, input}. Destination: the blended colour, 3 channels padded to the
/// channel block, in the network's space.
class HistoryBlendOp : public Op {
public:
    explicit HistoryBlendOp(const HistoryBlendOpDesc& desc);

    TensorDesc dst_desc() const override { return m_dst_desc; }
    double flops() const override;
    void execute(Engine& engine) override;

private:
    HistoryBlendOpDesc m_desc;
    TensorDesc m_dst_desc;
};

}  // namespace specden::core
