// SPDX-License-Identifier: Apache-2.0
// Builds a network of ops on paper, plans its arena, then binds and runs it.
#pragma once

#include "core/engine/arena_planner.h"
#include "core/engine/conv.h"
#include "core/image/input_process.h"
#include "core/networks/history_blend.h"
#include "core/networks/kernel_reconstruction.h"
#include "core/image/output_process.h"
#include "core/networks/weights.h"

#include <algorithm>
#include <memory>
#include <vector>

namespace specden::core {

using TensorId = int;

/// Building allocates nothing: `plan()` reports the bytes a tile size costs, which is
/// how the tile size is chosen; `finalize()` allocates one arena and binds every op.
class Network {
public:
    /// `weights` must outlive finalize(), which reorders them into the convs.
    Network(Engine& engine, DataType dtype, const Weights& weights);

    DataType dtype() const { return m_dtype; }

    TensorId add_input(int height, int width, const Features& features, TransferKind transfer);
    /// A 3x3 conv whose weights are "<name>.weight" (OIHW) and "<name>.bias".
    TensorId add_conv(const std::string& name, TensorId src, int dst_channels,
                      Activation activation, float slope = 0.f);
    TensorId add_pool(const std::string& name, TensorId src);
    TensorId add_upsample(const std::string& name, TensorId src);
    /// Channels of `a` then `b`. No copy: the planner places a and b back to back and
    /// the result is a view spanning both.
    TensorId add_concat(TensorId a, TensorId b);
    /// The colour reconstructed by a kernel-predicting head (`head`'s kernel logits
    /// and blend weights applied to the radiance of `input`'s colour: the network's
    /// input). `reconstruction` gives the kernels and the colour's transfer; its size
    /// is taken from the head.
    TensorId add_kernel_reconstruction(TensorId head, TensorId input,
                                       const kernel::ReconstructionDesc& reconstruction);
    /// The temporal head's colour (history_blend.h): `head`'s estimate blended with the
    /// history that `input` (the network's input, `input_channels` feature channels,
    /// the history and its trust last) carries; `blend`'s size is taken from the head.
    TensorId add_history_blend(TensorId head, TensorId input, int input_channels, const history::BlendDesc& blend);
    void add_output(TensorId src, TransferKind transfer);

    const TensorDesc& desc(TensorId id) const { return m_tensors.at(id).desc; }
    /// How far, in input pixels, the inputs that influence a pixel of `id` reach
    /// beyond that pixel on either side (the larger side): half the receptive field.
    int receptive_radius_px(TensorId id) const
    {
        const TensorInfo& t = m_tensors.at(id);
        return std::max(t.reach_left_px, t.reach_right_px - (t.scale - 1));
    }

    /// Plans the arena; returns the bytes of arena plus the shared oneDNN scratchpad.
    size_t plan();
    /// Debug mode for tests: the arena starts filled with NaN, and guard bytes follow
    /// every block. execute() then throws std::logic_error naming the op that wrote
    /// past the end of a live block.
    void set_debug_guards(bool on) { m_debug_guards = on; }
    void finalize();
    void execute();

    InputProcess& input() { return *m_input; }
    OutputProcess& output() { return *m_output; }
    const std::vector<std::unique_ptr<Op>>& ops() const { return m_ops; }
    double flops() const;
    double executed_flops() const;
    size_t arena_byte_size() const { return m_arena_bytes; }

private:
    struct TensorInfo {
        TensorDesc desc;
        std::vector<int> segments;  // logical channels of each padded segment
        int producer = -1;          // op index; -1 for a concat view
        int last_use = -1;
        // Pixel i of the tensor depends on input pixels
        // [scale*i - reach_left_px, scale*i + reach_right_px].
        int scale = 1;              // input pixels per tensor pixel
        int reach_left_px = 0, reach_right_px = 0;
        TensorId parent = -1;       // concat view this tensor is part of
        TensorId parts[2] = {-1, -1};
        int block = -1;             // planner block
    };
    struct OpRecord {
        std::vector<TensorId> srcs;
        TensorId dst = -1;
    };

    TensorId add_op(std::unique_ptr<Op> op, std::vector<TensorId> srcs, TensorInfo dst);
    /// A head op (sources {head, input}, 3 colour channels at full resolution) whose pixel
    /// reads `support_px` around it.
    TensorId add_colour_head(std::unique_ptr<Op> op, TensorId head, TensorId input, int support_px);
    void use(TensorId id, int op_index);
    size_t tensor_offset(TensorId id) const;
    // A block's guard belongs to it only while it is live: later blocks may reuse
    // the bytes, so guards are laid when a block's lifetime starts and checked after
    // every op that runs while it is live.
    void lay_guards(int op_index);
    void check_guards(int op_index) const;

    Engine& m_engine;
    DataType m_dtype;
    const Weights& m_weights;
    std::vector<std::unique_ptr<Op>> m_ops;
    std::vector<OpRecord> m_records;
    std::vector<TensorInfo> m_tensors;
    InputProcess* m_input = nullptr;
    OutputProcess* m_output = nullptr;

    ArenaPlanner m_planner{4096};
    bool m_planned = false, m_debug_guards = false;
    size_t m_arena_bytes = 0, m_scratch_offset = 0;
    std::unique_ptr<char, void (*)(void*)> m_arena{nullptr, &std::free};
};

}  // namespace specden::core
