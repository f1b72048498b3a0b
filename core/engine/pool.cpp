// SPDX-License-Identifier: Apache-2.0
#include "core/engine/pool.h"

namespace specden::core {

Pool::Pool(const PoolDesc& desc, Engine& engine) : PrimitiveOp(desc.name), m_training(desc.training)
{
    if (desc.src.height % 2 || desc.src.width % 2)
        throw std::invalid_argument("layer " + m_name + ": 2x2 pool needs an even size, got " +
                                    desc.src.to_string());
    m_dst_desc = desc.src;
    m_dst_desc.height /= 2;
    m_dst_desc.width /= 2;
    try {
        dnnl::pooling_forward::desc pd(desc.training ? dnnl::prop_kind::forward_training
                                                     : dnnl::prop_kind::forward_inference,
                                       dnnl::algorithm::pooling_max, desc.src.md(),
                                       m_dst_desc.md(), {2, 2}, {2, 2}, {0, 0}, {0, 0});
        dnnl::primitive_attr attr;
        attr.set_scratchpad_mode(dnnl::scratchpad_mode::user);
        m_pd = dnnl::pooling_forward::primitive_desc(pd, attr, engine.dnnl_engine());
    } catch (const dnnl::error& e) {
        rethrow_dnnl(m_name, e);
    }
}

void Pool::finalize(Engine& engine)
{
    PrimitiveOp::finalize(engine);
    if (m_training)
        m_workspace = dnnl::memory(m_pd.workspace_desc(), engine.dnnl_engine());
}

void Pool::execute(Engine& engine)
{
    if (!m_training)
        return PrimitiveOp::execute(engine);
    const auto& eng = engine.dnnl_engine();
    std::unordered_map<int, dnnl::memory> args = {{DNNL_ARG_SRC, m_srcs.at(0).memory(eng)},
                                                  {DNNL_ARG_DST, m_dst.memory(eng)},
                                                  {DNNL_ARG_WORKSPACE, m_workspace}};
    if (scratch_byte_size() > 0)
        args.emplace(DNNL_ARG_SCRATCHPAD, dnnl::memory(m_pd.scratchpad_desc(), eng, m_scratch));
    m_prim.execute(engine.stream(), args);
}

}  // namespace specden::core
