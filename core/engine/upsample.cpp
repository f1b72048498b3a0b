// SPDX-License-Identifier: Apache-2.0
#include "core/engine/upsample.h"

namespace specden::core {

Upsample::Upsample(const UpsampleDesc& desc, Engine& engine) : PrimitiveOp(desc.name)
{
    m_dst_desc = desc.src;
    m_dst_desc.height *= 2;
    m_dst_desc.width *= 2;
    try {
        dnnl::resampling_forward::desc rd(dnnl::prop_kind::forward_inference,
                                          dnnl::algorithm::resampling_nearest, desc.src.md(),
                                          m_dst_desc.md());
        dnnl::primitive_attr attr;
        attr.set_scratchpad_mode(dnnl::scratchpad_mode::user);
        m_pd = dnnl::resampling_forward::primitive_desc(rd, attr, engine.dnnl_engine());
    } catch (const dnnl::error& e) {
        rethrow_dnnl(m_name, e);
    }
}

}  // namespace specden::core
