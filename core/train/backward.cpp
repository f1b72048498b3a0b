// SPDX-License-Identifier: Apache-2.0
#include "core/train/backward.h"

#include "core/util/error.h"

namespace specden::core::train {

namespace {
using tag = dnnl::memory::format_tag;
using dt = dnnl::memory::data_type;

dnnl::primitive_attr user_scratchpad()
{
    dnnl::primitive_attr attr;
    attr.set_scratchpad_mode(dnnl::scratchpad_mode::user);
    return attr;
}

void add_scratch(std::unordered_map<int, dnnl::memory>& args, const dnnl::memory::desc& md,
                 const dnnl::engine& eng, void* scratch)
{
    if (md.get_size() > 0)
        args.emplace(DNNL_ARG_SCRATCHPAD, dnnl::memory(md, eng, scratch));
}
}  // namespace

ConvBackward::ConvBackward(const Conv& fwd, Engine& engine, bool need_diff_src)
    : m_fwd(fwd), m_has_activation(fwd.desc().activation != Activation::None),
      m_need_diff_src(need_diff_src)
{
    const auto& eng = engine.dnnl_engine();
    const ConvDesc& d = fwd.desc();
    const TensorDesc dst = fwd.dst_desc();
    const int oc = dst.channels, ic = d.src.channels;
    try {
        if (m_has_activation) {
            const float alpha = d.activation == Activation::LeakyReLU ? d.slope : 0.f;
            dnnl::eltwise_forward::desc fd(dnnl::prop_kind::forward_training,
                                           dnnl::algorithm::eltwise_relu_use_dst_for_bwd,
                                           dst.md(), alpha);
            dnnl::eltwise_forward::primitive_desc fpd(fd, eng);
            dnnl::eltwise_backward::desc bd(dnnl::algorithm::eltwise_relu_use_dst_for_bwd, dst.md(),
                                            dst.md(), alpha);
            m_act_pd = dnnl::eltwise_backward::primitive_desc(bd, user_scratchpad(), eng, fpd);
        }
        // bf16 training: bf16 weights for backward data, fp32 weight gradients.
        const dt wdt = d.src.dtype == DataType::F32 ? dt::f32 : dt::bf16;
        if (need_diff_src) {
            dnnl::convolution_backward_data::desc bd(
                dnnl::algorithm::convolution_direct, d.src.md(),
                dnnl::memory::desc({oc, ic, 3, 3}, wdt, tag::any), dst.md(), {1, 1}, {1, 1},
                {1, 1});
            m_data_pd = dnnl::convolution_backward_data::primitive_desc(bd, user_scratchpad(), eng,
                                                                        fwd.pd());
            m_data_weights = dnnl::memory(m_data_pd.weights_desc(), eng);
        }
        dnnl::convolution_backward_weights::desc wd(
            dnnl::algorithm::convolution_direct, d.src.md(),
            dnnl::memory::desc({oc, ic, 3, 3}, dt::f32, tag::any),
            dnnl::memory::desc({oc}, dt::f32, tag::x), dst.md(), {1, 1}, {1, 1}, {1, 1});
        m_weights_pd = dnnl::convolution_backward_weights::primitive_desc(wd, user_scratchpad(), eng,
                                                                          fwd.pd());
        m_diff_weights = dnnl::memory(m_weights_pd.diff_weights_desc(), eng);
        m_diff_bias = dnnl::memory(m_weights_pd.diff_bias_desc(), eng);
    } catch (const dnnl::error& e) {
        rethrow_dnnl(fwd.name() + " (backward)", e);
    }
}

size_t ConvBackward::scratch_byte_size() const
{
    size_t s = m_weights_pd.scratchpad_desc().get_size();
    if (m_has_activation) s = std::max(s, m_act_pd.scratchpad_desc().get_size());
    if (m_need_diff_src) s = std::max(s, m_data_pd.scratchpad_desc().get_size());
    return s;
}

void ConvBackward::execute(Engine& engine, const Tensor& src, const Tensor& dst,
                           const Tensor& diff_dst, const Tensor* diff_src, void* scratch,
                           std::vector<float>& grad_weights, std::vector<float>& grad_bias)
{
    const auto& eng = engine.dnnl_engine();
    auto& stream = engine.stream();
    const ConvDesc& d = m_fwd.desc();
    try {
        dnnl::memory diff_dst_mem = diff_dst.memory(eng);
        if (m_has_activation) {
            std::unordered_map<int, dnnl::memory> args = {{DNNL_ARG_DST, dst.memory(eng)},
                                                          {DNNL_ARG_DIFF_DST, diff_dst_mem},
                                                          {DNNL_ARG_DIFF_SRC, diff_dst_mem}};
            add_scratch(args, m_act_pd.scratchpad_desc(), eng, scratch);
            dnnl::eltwise_backward(m_act_pd).execute(stream, args);
        }
        if (diff_src) {
            SPECDEN_CHECK(m_need_diff_src);
            // The weights change every step; bring them into this primitive's format.
            dnnl::memory weights = m_fwd.weights_memory();  // a handle, not a copy
            dnnl::reorder(weights, m_data_weights).execute(stream, weights, m_data_weights);
            std::unordered_map<int, dnnl::memory> args = {{DNNL_ARG_DIFF_DST, diff_dst_mem},
                                                          {DNNL_ARG_WEIGHTS, m_data_weights},
                                                          {DNNL_ARG_DIFF_SRC, diff_src->memory(eng)}};
            add_scratch(args, m_data_pd.scratchpad_desc(), eng, scratch);
            dnnl::convolution_backward_data(m_data_pd).execute(stream, args);
        }
        std::unordered_map<int, dnnl::memory> args = {{DNNL_ARG_SRC, src.memory(eng)},
                                                      {DNNL_ARG_DIFF_DST, diff_dst_mem},
                                                      {DNNL_ARG_DIFF_WEIGHTS, m_diff_weights},
                                                      {DNNL_ARG_DIFF_BIAS, m_diff_bias}};
        add_scratch(args, m_weights_pd.scratchpad_desc(), eng, scratch);
        dnnl::convolution_backward_weights(m_weights_pd).execute(stream, args);

        const int oc = m_fwd.dst_desc().channels, ic = d.src.channels;
        std::vector<float> plain(size_t(oc) * ic * 9);
        dnnl::memory plain_mem({{oc, ic, 3, 3}, dt::f32, tag::oihw}, eng, plain.data());
        dnnl::reorder(m_diff_weights, plain_mem).execute(stream, m_diff_weights, plain_mem);
        stream.wait();
        const int logical_in = int(grad_weights.size() / (size_t(d.dst_channels) * 9));
        const std::vector<int> logical_of = m_fwd.logical_of_padded_input();
        for (int o = 0; o < d.dst_channels; ++o)
            for (int i = 0; i < ic; ++i)
                if (logical_of[i] >= 0)
                    std::copy_n(&plain[(size_t(o) * ic + i) * 9], 9,
                                &grad_weights[(size_t(o) * logical_in + logical_of[i]) * 9]);
        const float* db = static_cast<const float*>(m_diff_bias.get_data_handle());
        std::copy_n(db, d.dst_channels, grad_bias.begin());
    } catch (const dnnl::error& e) {
        rethrow_dnnl(m_fwd.name() + " (backward)", e);
    }
}

PoolBackward::PoolBackward(const Pool& fwd, const TensorDesc& src, Engine& engine) : m_fwd(fwd)
{
    try {
        dnnl::pooling_backward::desc bd(dnnl::algorithm::pooling_max, src.md(), fwd.dst_desc().md(),
                                        {2, 2}, {2, 2}, {0, 0}, {0, 0});
        m_pd = dnnl::pooling_backward::primitive_desc(bd, user_scratchpad(), engine.dnnl_engine(),
                                                      fwd.pd());
    } catch (const dnnl::error& e) {
        rethrow_dnnl(fwd.name() + " (backward)", e);
    }
}

void PoolBackward::execute(Engine& engine, const Tensor& diff_dst, const Tensor& diff_src,
                           void* scratch)
{
    const auto& eng = engine.dnnl_engine();
    std::unordered_map<int, dnnl::memory> args = {{DNNL_ARG_DIFF_DST, diff_dst.memory(eng)},
                                                  {DNNL_ARG_DIFF_SRC, diff_src.memory(eng)},
                                                  {DNNL_ARG_WORKSPACE, m_fwd.workspace()}};
    add_scratch(args, m_pd.scratchpad_desc(), eng, scratch);
    dnnl::pooling_backward(m_pd).execute(engine.stream(), args);
}

UpsampleBackward::UpsampleBackward(const Upsample& fwd, const TensorDesc& src, Engine& engine)
{
    try {
        dnnl::resampling_backward::desc bd(dnnl::algorithm::resampling_nearest, src.md(),
                                           fwd.dst_desc().md());
        m_pd = dnnl::resampling_backward::primitive_desc(bd, user_scratchpad(), engine.dnnl_engine(),
                                                         fwd.pd());
    } catch (const dnnl::error& e) {
        rethrow_dnnl(fwd.name() + " (backward)", e);
    }
}

void UpsampleBackward::execute(Engine& engine, const Tensor& diff_dst, const Tensor& diff_src,
                               void* scratch)
{
    const auto& eng = engine.dnnl_engine();
    std::unordered_map<int, dnnl::memory> args = {{DNNL_ARG_DIFF_DST, diff_dst.memory(eng)},
                                                  {DNNL_ARG_DIFF_SRC, diff_src.memory(eng)}};
    add_scratch(args, m_pd.scratchpad_desc(), eng, scratch);
    dnnl::resampling_backward(m_pd).execute(engine.stream(), args);
}

}  // namespace specden::core::train
