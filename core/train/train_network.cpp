// SPDX-License-Identifier: Apache-2.0
#include "core/train/train_network.h"

#include "core/engine/bf16.h"
#include "core/util/error.h"
#include "core/engine/planar.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>

namespace specden::core::train {

struct TrainNetwork::TensorInfo {
    TensorDesc desc;
    std::vector<int> segments;
    void* value = nullptr;  // desc.dtype elements: f32, or bf16 for mixed precision
    void* diff = nullptr;
    bool diff_written = false;   // within one backward pass
};

// With batch outermost, [N][Ca+Cb][H][W] is not a and b back to back (each image's
// blocks interleave), so training concatenates by copying and splits the gradient.
struct TrainNetwork::Node {
    enum class Kind { Conv, Pool, Upsample, Concat } kind;
    int src = -1, src2 = -1, dst = -1, param = -1;
    std::unique_ptr<Op> fwd;
    std::unique_ptr<ConvBackward> conv_bwd;
    std::unique_ptr<PoolBackward> pool_bwd;
    std::unique_ptr<UpsampleBackward> up_bwd;
};

TrainNetwork::TrainNetwork(Engine& engine, const Model& model, int batch, int height, int width,
                           DataType dtype)
    : m_engine(engine), m_model(model), m_batch(batch), m_height(height), m_width(width)
{
    const int align = model.net().alignment_px();
    if (height % align || width % align || batch < 1)
        SPECDEN_ERROR("training crops must be a multiple of ", align, " px, got ", width, "x", height);
    const int block = engine.channel_block();
    TensorInfo in;
    in.desc = {round_up(model.features().channels(), block), height, width, dtype, block, batch};
    in.segments = {model.features().channels()};
    m_tensors.push_back(in);
    m_input_id = 0;
    InputProcessDesc ipd;
    ipd.dst = in.desc;
    ipd.dst.batch = 1;
    ipd.features = model.features();
    ipd.transfer = model.transfer();
    m_input = std::make_unique<InputProcess>(ipd);
    for (const auto& layer : model.net().conv_layers(model.features().channels())) {
        Param p;
        p.name = layer.name;
        p.in_channels = layer.in_channels;
        p.out_channels = layer.out_channels;
        p.weights = model.weights().require(layer.name + ".weight", {layer.out_channels, layer.in_channels, 3, 3}).values;
        p.bias = model.weights().require(layer.name + ".bias", {layer.out_channels}).values;
        p.grad_weights.assign(p.weights.size(), 0.f);
        p.grad_bias.assign(p.bias.size(), 0.f);
        m_params.push_back(std::move(p));
    }
    m_output_id = build_unet(*this, model.net(), m_input_id);
    allocate();
}

TrainNetwork::~TrainNetwork() = default;

int TrainNetwork::push_node(Node n, std::unique_ptr<Op> fwd, std::vector<int> segments)
{
    TensorInfo t;
    t.desc = fwd->dst_desc();
    t.segments = std::move(segments);
    n.fwd = std::move(fwd);
    n.dst = int(m_tensors.size());
    m_tensors.push_back(t);
    m_nodes.push_back(std::move(n));
    return m_nodes.back().dst;
}

int TrainNetwork::add_conv(const std::string& name, int src, int channels, Activation act, float slope)
{
    auto it = std::find_if(m_params.begin(), m_params.end(), [&](const Param& p) { return p.name == name; });
    SPECDEN_CHECK(it != m_params.end());
    ConvDesc d;
    d.name = name;
    d.src = m_tensors[src].desc;
    d.src_segments = m_tensors[src].segments;
    d.dst_channels = channels;
    d.activation = act;
    d.slope = slope;
    d.weights_oihw = &it->weights;
    d.bias = &it->bias;
    d.training = true;
    Node n{Node::Kind::Conv};
    n.src = src;
    n.param = int(it - m_params.begin());
    auto conv = std::make_unique<Conv>(d, m_engine);
    // The input's gradient is never needed: skip backward data for the first layer.
    n.conv_bwd = std::make_unique<ConvBackward>(*conv, m_engine, src != m_input_id);
    return push_node(std::move(n), std::move(conv), {channels});
}

int TrainNetwork::add_pool(const std::string& name, int src)
{
    Node n{Node::Kind::Pool};
    n.src = src;
    auto pool = std::make_unique<Pool>(PoolDesc{name, m_tensors[src].desc, true}, m_engine);
    n.pool_bwd = std::make_unique<PoolBackward>(*pool, m_tensors[src].desc, m_engine);
    return push_node(std::move(n), std::move(pool), m_tensors[src].segments);
}

int TrainNetwork::add_upsample(const std::string& name, int src)
{
    Node n{Node::Kind::Upsample};
    n.src = src;
    auto up = std::make_unique<Upsample>(UpsampleDesc{name, m_tensors[src].desc}, m_engine);
    n.up_bwd = std::make_unique<UpsampleBackward>(*up, m_tensors[src].desc, m_engine);
    return push_node(std::move(n), std::move(up), m_tensors[src].segments);
}

int TrainNetwork::add_concat(int a, int b)
{
    TensorInfo v;
    v.desc = m_tensors[a].desc;
    v.desc.channels += m_tensors[b].desc.channels;
    v.segments = m_tensors[a].segments;
    v.segments.insert(v.segments.end(), m_tensors[b].segments.begin(), m_tensors[b].segments.end());
    Node n{Node::Kind::Concat};
    n.src = a;
    n.src2 = b;
    n.dst = int(m_tensors.size());
    m_tensors.push_back(v);
    m_nodes.push_back(std::move(n));
    return m_nodes.back().dst;
}

void TrainNetwork::allocate()
{
    size_t max_bytes = 0, scratch = 0;
    for (TensorInfo& t : m_tensors) {
        max_bytes = std::max(max_bytes, t.desc.byte_size());
        for (void** p : {&t.value, &t.diff}) {
            const size_t bytes = (t.desc.byte_size() + 63) / 64 * 64;
            m_blocks.emplace_back(static_cast<char*>(std::aligned_alloc(64, bytes)), &std::free);
            std::memset(m_blocks.back().get(), 0, bytes);
            *p = m_blocks.back().get();
        }
    }
    for (const Node& n : m_nodes) {
        if (n.fwd) scratch = std::max(scratch, n.fwd->scratch_byte_size());
        if (n.conv_bwd) scratch = std::max(scratch, n.conv_bwd->scratch_byte_size());
        if (n.pool_bwd) scratch = std::max(scratch, n.pool_bwd->scratch_byte_size());
        if (n.up_bwd) scratch = std::max(scratch, n.up_bwd->scratch_byte_size());
    }
    m_scratch.assign(scratch / 4 + 16, 0.f);
    m_accumulate.assign(max_bytes + 64, 0);
    for (Node& n : m_nodes)
        if (n.fwd) {
            n.fwd->bind({value(n.src)}, value(n.dst), m_scratch.data());
            n.fwd->finalize(m_engine);
        }
}

Tensor TrainNetwork::value(int id) const { return {m_tensors[id].desc, m_tensors[id].value}; }
Tensor TrainNetwork::diff(int id) const { return {m_tensors[id].desc, m_tensors[id].diff}; }

namespace {

/// Copies image by image: per image, `a` then `b` (channels are blocked, so the
/// channel blocks of one image are contiguous).
void concat_copy(const Tensor& a, const Tensor& b, const Tensor& dst)
{
    const size_t e = byte_size_of(dst.desc.dtype);
    const size_t na = a.desc.image_size() * e, nb = b.desc.image_size() * e;
    const char* pa = static_cast<const char*>(a.data);
    const char* pb = static_cast<const char*>(b.data);
    char* pd = static_cast<char*>(dst.data);
#pragma omp parallel for schedule(static)
    for (int n = 0; n < dst.desc.batch; ++n) {
        std::memcpy(pd + n * (na + nb), pa + n * na, na);
        std::memcpy(pd + n * (na + nb) + na, pb + n * nb, nb);
    }
}

void add_into(const TensorDesc& t, void* dst, const void* src)
{
    const long count = long(t.image_size() * t.batch);
#pragma omp parallel for schedule(static)
    for (long i = 0; i < count; ++i)
        store(t, dst, size_t(i), load(t, dst, size_t(i)) + load(t, src, size_t(i)));
}

}  // namespace

void TrainNetwork::set_input(int n, const InputImages& crop, const InputScale& scale)
{
    SPECDEN_CHECK(n >= 0 && n < m_batch);
    const TensorInfo& t = m_tensors[m_input_id];
    TensorDesc one = t.desc;
    one.batch = 1;
    m_input->bind({}, {one, static_cast<char*>(t.value) + n * one.byte_size()}, nullptr);
    m_input->set_images(crop, scale);
    m_input->set_tile(0, 0);
    m_input->execute(m_engine);
}

void TrainNetwork::set_input_planar(const std::vector<float>& values)
{
    const TensorInfo& t = m_tensors[m_input_id];
    pack_planar(t.desc, t.segments[0], values, t.value);
}

void TrainNetwork::forward()
{
    for (Node& n : m_nodes) {
        if (n.kind == Node::Kind::Concat)
            concat_copy(value(n.src), value(n.src2), value(n.dst));
        else
            n.fwd->execute(m_engine);
    }
    m_engine.stream().wait();
}

std::vector<float> TrainNetwork::output() const
{
    const TensorInfo& t = m_tensors[m_output_id];
    return unpack_planar(t.desc, t.segments[0], t.value);
}

std::vector<float> TrainNetwork::input_values(int channels) const
{
    const TensorInfo& t = m_tensors[m_input_id];
    SPECDEN_CHECK(channels <= t.segments[0]);
    return unpack_planar(t.desc, channels, t.value);
}

std::vector<float> TrainNetwork::input_gradient() const
{
    const TensorInfo& t = m_tensors[m_input_id];
    if (!t.diff_written)
        return std::vector<float>(size_t(m_batch) * t.segments[0] * m_height * m_width, 0.f);
    return unpack_planar(t.desc, t.segments[0], t.diff);
}

void TrainNetwork::backward(const std::vector<float>& diff_output)
{
    for (TensorInfo& t : m_tensors)
        t.diff_written = false;
    TensorInfo& out = m_tensors[m_output_id];
    pack_planar(out.desc, out.segments[0], diff_output, out.diff);
    out.diff_written = true;

    // A tensor read by two ops (a skip) gets two gradients: the first is written in
    // place, later ones go through a buffer and are added.
    auto target = [&](int id) {
        TensorInfo& t = m_tensors[id];
        return t.diff_written ? Tensor{t.desc, m_accumulate.data()} : diff(id);
    };
    auto commit = [&](int id) {
        TensorInfo& t = m_tensors[id];
        if (t.diff_written)
            add_into(t.desc, t.diff, m_accumulate.data());
        t.diff_written = true;
    };
    for (auto it = m_nodes.rbegin(); it != m_nodes.rend(); ++it) {
        Node& n = *it;
        SPECDEN_CHECK(m_tensors[n.dst].diff_written);
        switch (n.kind) {
        case Node::Kind::Conv: {
            Param& p = m_params[n.param];
            const bool need_src = n.src != m_input_id;
            Tensor ds = need_src ? target(n.src) : Tensor{};
            n.conv_bwd->execute(m_engine, value(n.src), value(n.dst), diff(n.dst),
                                need_src ? &ds : nullptr, m_scratch.data(), p.grad_weights, p.grad_bias);
            m_engine.stream().wait();
            if (need_src) commit(n.src);
            break;
        }
        case Node::Kind::Pool: {
            Tensor ds = target(n.src);
            n.pool_bwd->execute(m_engine, diff(n.dst), ds, m_scratch.data());
            m_engine.stream().wait();
            commit(n.src);
            break;
        }
        case Node::Kind::Upsample: {
            Tensor ds = target(n.src);
            n.up_bwd->execute(m_engine, diff(n.dst), ds, m_scratch.data());
            m_engine.stream().wait();
            commit(n.src);
            break;
        }
        case Node::Kind::Concat: {
            const TensorInfo& v = m_tensors[n.dst];
            const size_t e = byte_size_of(v.desc.dtype);
            const size_t na = m_tensors[n.src].desc.image_size() * e, nb = m_tensors[n.src2].desc.image_size() * e;
            const char* vd = static_cast<const char*>(v.diff);
            for (int part = 0; part < 2; ++part) {
                const int id = part == 0 ? n.src : n.src2;
                const size_t len = part == 0 ? na : nb, offset = part == 0 ? 0 : na;
                Tensor ds = target(id);
                char* d = static_cast<char*>(ds.data);
                for (int b = 0; b < m_batch; ++b)
                    std::memcpy(d + b * len, vd + b * (na + nb) + offset, len);
                commit(id);
            }
            break;
        }
        }
    }
}

void TrainNetwork::upload_weights()
{
    for (Node& n : m_nodes)
        if (n.kind == Node::Kind::Conv)
            static_cast<Conv&>(*n.fwd).set_weights(m_params[n.param].weights, m_params[n.param].bias,
                                                   m_engine);
}

Weights TrainNetwork::weights() const
{
    Weights w;
    w.metadata = m_model.weights().metadata;
    for (const Param& p : m_params) {
        w.tensors[p.name + ".weight"] = {{p.out_channels, p.in_channels, 3, 3}, p.weights};
        w.tensors[p.name + ".bias"] = {{p.out_channels}, p.bias};
    }
    return w;
}

double TrainNetwork::forward_flops() const
{
    double f = 0;
    for (const Node& n : m_nodes)
        if (n.fwd) f += n.fwd->flops();
    return f;
}

}  // namespace specden::core::train
