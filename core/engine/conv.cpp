// SPDX-License-Identifier: Apache-2.0
#include "core/engine/conv.h"

#include "core/util/error.h"

#include <numeric>

namespace specden::core {

namespace {
using tag = dnnl::memory::format_tag;
using dt = dnnl::memory::data_type;
}  // namespace

Conv::Conv(const ConvDesc& desc, Engine& engine) : Op(desc.name), m_desc(desc)
{
    const int block = desc.src.block;
    int padded_in = 0, logical_in = 0;
    for (int s : desc.src_segments) {
        padded_in += round_up(s, block);
        logical_in += s;
    }
    if (padded_in != desc.src.channels)
        throw std::invalid_argument("layer " + m_name + ": src has " +
                                    std::to_string(desc.src.channels) +
                                    " padded channels, segments give " + std::to_string(padded_in));
    SPECDEN_CHECK(desc.weights_oihw && desc.bias);
    SPECDEN_CHECK(desc.weights_oihw->size() == size_t(desc.dst_channels) * logical_in * 9);
    SPECDEN_CHECK(desc.bias->size() == size_t(desc.dst_channels));

    m_dst_desc = desc.src;
    m_dst_desc.channels = round_up(desc.dst_channels, block);
    const int oc = m_dst_desc.channels, ic = padded_in;

    try {
        dt wdt = desc.src.dtype == DataType::F32 ? dt::f32 : dt::bf16;
        dnnl::memory::desc weights_md({oc, ic, 3, 3}, wdt, tag::any);
        dnnl::memory::desc bias_md({oc}, dt::f32, tag::x);
        dnnl::convolution_forward::desc cd(
            desc.training ? dnnl::prop_kind::forward_training : dnnl::prop_kind::forward_inference,
            dnnl::algorithm::convolution_direct,
            desc.src.md(), weights_md, bias_md, m_dst_desc.md(), {1, 1}, {1, 1}, {1, 1});
        dnnl::primitive_attr attr;
        attr.set_scratchpad_mode(dnnl::scratchpad_mode::user);
        if (desc.activation != Activation::None) {
            dnnl::post_ops po;
            // oneDNN's eltwise_relu with alpha is the leaky ReLU: x < 0 ? alpha * x : x.
            float alpha = desc.activation == Activation::LeakyReLU ? desc.slope : 0.f;
            po.append_eltwise(1.f, dnnl::algorithm::eltwise_relu, alpha, 0.f);
            attr.set_post_ops(po);
        }
        m_pd = dnnl::convolution_forward::primitive_desc(cd, attr, engine.dnnl_engine());
    } catch (const dnnl::error& e) {
        rethrow_dnnl(m_name, e);
    }
}

size_t Conv::scratch_byte_size() const { return m_pd.scratchpad_desc().get_size(); }

double Conv::flops() const
{
    int logical_in = std::accumulate(m_desc.src_segments.begin(), m_desc.src_segments.end(), 0);
    return 2.0 * 9 * logical_in * m_desc.dst_channels * double(m_dst_desc.height) *
           m_dst_desc.width * m_dst_desc.batch;
}

double Conv::executed_flops() const
{
    return 2.0 * 9 * m_desc.src.channels * m_dst_desc.channels * double(m_dst_desc.height) *
           m_dst_desc.width * m_dst_desc.batch;
}

std::vector<int> Conv::logical_of_padded_input() const
{
    std::vector<int> map;
    int logical = 0;
    for (int seg : m_desc.src_segments) {
        for (int i = 0; i < round_up(seg, m_desc.src.block); ++i)
            map.push_back(i < seg ? logical + i : -1);
        logical += seg;
    }
    return map;
}

void Conv::set_weights(const std::vector<float>& weights_oihw, const std::vector<float>& bias,
                       Engine& engine)
{
    const int oc = m_dst_desc.channels, ic = m_desc.src.channels;
    const int logical_in = std::accumulate(m_desc.src_segments.begin(), m_desc.src_segments.end(), 0);
    SPECDEN_CHECK(weights_oihw.size() == size_t(m_desc.dst_channels) * logical_in * 9);
    SPECDEN_CHECK(bias.size() == size_t(m_desc.dst_channels));
    // Zero weights for padded channels keep padded outputs at act(0) = 0 and make
    // padded inputs irrelevant, so a concatenation needs no copy.
    std::vector<float> padded(size_t(oc) * ic * 9, 0.f);
    const std::vector<int> logical_of = logical_of_padded_input();
    for (int o = 0; o < m_desc.dst_channels; ++o)
        for (int i = 0; i < ic; ++i)
            if (logical_of[i] >= 0)
                std::copy_n(&weights_oihw[(size_t(o) * logical_in + logical_of[i]) * 9], 9,
                            &padded[(size_t(o) * ic + i) * 9]);
    try {
        const auto& eng = engine.dnnl_engine();
        dnnl::memory user_weights({{oc, ic, 3, 3}, dt::f32, tag::oihw}, eng, padded.data());
        if (!m_weights)
            m_weights = dnnl::memory(m_pd.weights_desc(), eng);
        dnnl::reorder(user_weights, m_weights).execute(engine.stream(), user_weights, m_weights);
        if (!m_bias)
            m_bias = dnnl::memory(m_pd.bias_desc(), eng);
        float* b = static_cast<float*>(m_bias.get_data_handle());
        std::fill(b, b + oc, 0.f);
        std::copy(bias.begin(), bias.end(), b);
        engine.stream().wait();
    } catch (const dnnl::error& e) {
        rethrow_dnnl(m_name, e);
    }
}

void Conv::finalize(Engine& engine)
{
    set_weights(*m_desc.weights_oihw, *m_desc.bias, engine);
    try {
        m_prim = dnnl::convolution_forward(m_pd);
    } catch (const dnnl::error& e) {
        rethrow_dnnl(m_name, e);
    }
}

void Conv::execute(Engine& engine)
{
    const auto& eng = engine.dnnl_engine();
    std::unordered_map<int, dnnl::memory> args = {
        {DNNL_ARG_SRC, m_srcs.at(0).memory(eng)},
        {DNNL_ARG_WEIGHTS, m_weights},
        {DNNL_ARG_BIAS, m_bias},
        {DNNL_ARG_DST, m_dst.memory(eng)},
    };
    if (scratch_byte_size() > 0)
        args.emplace(DNNL_ARG_SCRATCHPAD, dnnl::memory(m_pd.scratchpad_desc(), eng, m_scratch));
    m_prim.execute(engine.stream(), args);
}

}  // namespace specden::core
