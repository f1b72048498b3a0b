// SPDX-License-Identifier: Apache-2.0
#include "core/engine/network.h"

#include "core/util/error.h"
#include "core/engine/history_blend_op.h"
#include "core/engine/kernel_reconstruction_op.h"
#include "core/engine/pool.h"
#include "core/engine/upsample.h"

#include <algorithm>
#include <cstring>
#include <numeric>

namespace specden::core {

namespace {
constexpr size_t guard_byte_size = 4096;
// 0x7FC0 is a quiet NaN as bf16, and 0x7FC07FC0 is one as f32.
constexpr uint16_t nan_pattern = 0x7FC0;
}  // namespace

Network::Network(Engine& engine, DataType dtype, const Weights& weights)
    : m_engine(engine), m_dtype(dtype), m_weights(weights)
{
}

TensorId Network::add_op(std::unique_ptr<Op> op, std::vector<TensorId> srcs, TensorInfo dst)
{
    SPECDEN_CHECK(!m_planned);
    const int index = int(m_ops.size());
    for (TensorId s : srcs)
        use(s, index);
    TensorId id = -1;
    if (op->has_dst()) {
        dst.desc = op->dst_desc();
        dst.producer = index;
        dst.last_use = index;
        id = TensorId(m_tensors.size());
        m_tensors.push_back(dst);
    }
    m_ops.push_back(std::move(op));
    m_records.push_back({std::move(srcs), id});
    return id;
}

void Network::use(TensorId id, int op_index)
{
    TensorInfo& t = m_tensors.at(id);
    t.last_use = std::max(t.last_use, op_index);
    for (TensorId p : t.parts)
        if (p >= 0)
            use(p, op_index);
}

TensorId Network::add_input(int height, int width, const Features& features,
                            TransferKind transfer)
{
    SPECDEN_CHECK(m_input == nullptr);
    InputProcessDesc d;
    d.dst = {round_up(features.channels(), m_engine.channel_block()), height, width, m_dtype,
             m_engine.channel_block()};
    d.features = features;
    d.transfer = transfer;
    auto op = std::make_unique<InputProcess>(d);
    m_input = op.get();
    TensorInfo info;
    info.segments = {features.channels()};
    return add_op(std::move(op), {}, info);
}

TensorId Network::add_conv(const std::string& name, TensorId src, int dst_channels,
                           Activation activation, float slope)
{
    const TensorInfo& s = m_tensors.at(src);
    const int64_t in = std::accumulate(s.segments.begin(), s.segments.end(), 0);
    ConvDesc d;
    d.name = name;
    d.src = s.desc;
    d.src_segments = s.segments;
    d.dst_channels = dst_channels;
    d.activation = activation;
    d.slope = slope;
    d.weights_oihw = &m_weights.require(name + ".weight", {dst_channels, in, 3, 3}).values;
    d.bias = &m_weights.require(name + ".bias", {dst_channels}).values;
    TensorInfo info;
    info.segments = {dst_channels};
    // Neighbours i-1 and i+1 reach one tensor pixel, `scale` input pixels, further.
    info.scale = s.scale;
    info.reach_left_px = s.reach_left_px + s.scale;
    info.reach_right_px = s.reach_right_px + s.scale;
    return add_op(std::make_unique<Conv>(d, m_engine), {src}, info);
}

TensorId Network::add_pool(const std::string& name, TensorId src)
{
    const TensorInfo& s = m_tensors.at(src);
    TensorInfo info;
    info.segments = s.segments;
    // Output j reads source pixels 2j and 2j+1: one source pixel more to the right.
    info.scale = s.scale * 2;
    info.reach_left_px = s.reach_left_px;
    info.reach_right_px = s.reach_right_px + s.scale;
    return add_op(std::make_unique<Pool>(PoolDesc{name, s.desc}, m_engine), {src}, info);
}

TensorId Network::add_upsample(const std::string& name, TensorId src)
{
    const TensorInfo& s = m_tensors.at(src);
    SPECDEN_CHECK(s.scale >= 2);
    TensorInfo info;
    info.segments = s.segments;
    // Output j reads source pixel floor(j/2), which starts up to one output pixel
    // to the left of 2j's position.
    info.scale = s.scale / 2;
    info.reach_left_px = s.reach_left_px + info.scale;
    info.reach_right_px = s.reach_right_px;
    return add_op(std::make_unique<Upsample>(UpsampleDesc{name, s.desc}, m_engine), {src}, info);
}

TensorId Network::add_colour_head(std::unique_ptr<Op> op, TensorId head, TensorId input, int support_px)
{
    const TensorInfo& h = m_tensors.at(head);
    TensorInfo info;
    info.segments = {3};
    // A pixel reads the head and the input up to the head's support away.
    info.reach_left_px = h.reach_left_px + support_px;
    info.reach_right_px = h.reach_right_px + support_px;
    return add_op(std::move(op), {head, input}, info);
}

TensorId Network::add_kernel_reconstruction(TensorId head, TensorId input,
                                            const kernel::ReconstructionDesc& reconstruction)
{
    SPECDEN_CHECK(m_tensors.at(head).scale == 1);
    KernelReconstructionDesc d;
    d.head = m_tensors.at(head).desc;
    d.input = m_tensors.at(input).desc;
    d.reconstruction = reconstruction;
    return add_colour_head(std::make_unique<KernelReconstruction>(d), head, input, reconstruction.support_px());
}

TensorId Network::add_history_blend(TensorId head, TensorId input, int input_channels,
                                    const history::BlendDesc& blend)
{
    SPECDEN_CHECK(m_tensors.at(head).scale == 1);
    HistoryBlendOpDesc d;
    d.head = m_tensors.at(head).desc;
    d.input = m_tensors.at(input).desc;
    d.input_channels = input_channels;
    d.blend = blend;
    return add_colour_head(std::make_unique<HistoryBlendOp>(d), head, input, blend.support_px());
}

TensorId Network::add_concat(TensorId a, TensorId b)
{
    SPECDEN_CHECK(!m_planned);
    TensorInfo& ta = m_tensors.at(a);
    TensorInfo& tb = m_tensors.at(b);
    SPECDEN_CHECK(ta.parent < 0 && tb.parent < 0 && ta.parts[0] < 0 && tb.parts[0] < 0);
    if (ta.desc.height != tb.desc.height || ta.desc.width != tb.desc.width)
        throw std::invalid_argument("concat of " + ta.desc.to_string() + " and " +
                                    tb.desc.to_string() + ": spatial sizes differ");
    TensorInfo v;
    v.desc = ta.desc;
    v.desc.channels = ta.desc.channels + tb.desc.channels;
    v.segments = ta.segments;
    v.segments.insert(v.segments.end(), tb.segments.begin(), tb.segments.end());
    v.scale = ta.scale;
    v.reach_left_px = std::max(ta.reach_left_px, tb.reach_left_px);
    v.reach_right_px = std::max(ta.reach_right_px, tb.reach_right_px);
    v.parts[0] = a;
    v.parts[1] = b;
    v.last_use = std::max(ta.last_use, tb.last_use);
    TensorId id = TensorId(m_tensors.size());
    ta.parent = tb.parent = id;
    m_tensors.push_back(v);
    return id;
}

void Network::add_output(TensorId src, TransferKind transfer)
{
    SPECDEN_CHECK(m_output == nullptr);
    auto op = std::make_unique<OutputProcess>(OutputProcessDesc{m_tensors.at(src).desc, transfer});
    m_output = op.get();
    add_op(std::move(op), {src}, {});
}

size_t Network::plan()
{
    SPECDEN_CHECK(m_input && m_output && !m_planned);
    const size_t guard = m_debug_guards ? guard_byte_size : 0;
    for (TensorId id = 0; id < TensorId(m_tensors.size()); ++id) {
        TensorInfo& t = m_tensors[id];
        if (t.parent >= 0)
            continue;  // placed inside its concat view
        int first = t.producer, last = t.last_use;
        if (t.parts[0] >= 0) {
            const TensorInfo &a = m_tensors[t.parts[0]], &b = m_tensors[t.parts[1]];
            first = std::min(a.producer, b.producer);
            last = std::max({last, a.last_use, b.last_use});
        }
        t.block = m_planner.add(t.desc.byte_size() + guard, first, last);
    }
    size_t scratch = 0;
    for (const auto& op : m_ops)
        scratch = std::max(scratch, op->scratch_byte_size());
    m_scratch_offset = m_planner.plan();
    m_arena_bytes = m_scratch_offset + round_up(int(scratch), int(m_planner.alignment()));
    m_planned = true;
    return m_arena_bytes;
}

size_t Network::tensor_offset(TensorId id) const
{
    const TensorInfo& t = m_tensors[id];
    if (t.parent < 0)
        return m_planner.byte_offset(t.block);
    const TensorInfo& v = m_tensors[t.parent];
    size_t offset = m_planner.byte_offset(v.block);
    if (v.parts[1] == id)
        offset += m_tensors[v.parts[0]].desc.byte_size();
    return offset;
}

void Network::finalize()
{
    if (!m_planned)
        plan();
    const size_t bytes = std::max<size_t>(m_arena_bytes, m_planner.alignment());
    m_arena.reset(static_cast<char*>(std::aligned_alloc(m_planner.alignment(), bytes)));
    if (!m_arena)
        throw std::bad_alloc();
    if (m_debug_guards) {
        auto* p = reinterpret_cast<uint16_t*>(m_arena.get());
        std::fill(p, p + bytes / 2, nan_pattern);
    }
    auto tensor = [&](TensorId id) {
        return Tensor{m_tensors[id].desc, m_arena.get() + tensor_offset(id)};
    };
    for (size_t i = 0; i < m_ops.size(); ++i) {
        std::vector<Tensor> srcs;
        for (TensorId s : m_records[i].srcs)
            srcs.push_back(tensor(s));
        Tensor dst = m_records[i].dst >= 0 ? tensor(m_records[i].dst) : Tensor{};
        m_ops[i]->bind(std::move(srcs), dst, m_arena.get() + m_scratch_offset);
        m_ops[i]->finalize(m_engine);
    }
}

void Network::execute()
{
    SPECDEN_CHECK(m_arena != nullptr);
    for (size_t i = 0; i < m_ops.size(); ++i) {
        if (m_debug_guards)
            lay_guards(int(i));
        try {
            m_ops[i]->execute(m_engine);
        } catch (const dnnl::error& e) {
            rethrow_dnnl(m_ops[i]->name(), e);
        }
        if (m_debug_guards) {
            m_engine.stream().wait();
            check_guards(int(i));
        }
    }
    m_engine.stream().wait();
}

namespace {
uint16_t* guard_of(char* arena, size_t block_end) 
{
    return reinterpret_cast<uint16_t*>(arena + block_end - guard_byte_size);
}
}  // namespace

void Network::lay_guards(int op_index)
{
    for (const TensorInfo& t : m_tensors) {
        if (t.block < 0 || m_planner.first_op(t.block) != op_index)
            continue;
        uint16_t* g = guard_of(m_arena.get(), m_planner.byte_offset(t.block) + m_planner.byte_size(t.block));
        std::fill(g, g + guard_byte_size / 2, nan_pattern);
    }
}

void Network::check_guards(int op_index) const
{
    for (const TensorInfo& t : m_tensors) {
        if (t.block < 0 || m_planner.first_op(t.block) > op_index || m_planner.last_op(t.block) < op_index)
            continue;
        const uint16_t* g = guard_of(m_arena.get(), m_planner.byte_offset(t.block) + m_planner.byte_size(t.block));
        for (size_t i = 0; i < guard_byte_size / 2; ++i)
            if (g[i] != nan_pattern)
                throw std::logic_error("layer " + m_ops[op_index]->name() +
                                       " wrote past the end of tensor " + t.desc.to_string());
    }
}

double Network::flops() const
{
    double f = 0;
    for (const auto& op : m_ops)
        f += op->flops();
    return f;
}

double Network::executed_flops() const
{
    double f = 0;
    for (const auto& op : m_ops)
        f += op->executed_flops();
    return f;
}

}  // namespace specden::core
