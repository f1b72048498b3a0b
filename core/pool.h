// SPDX-License-Identifier: Apache-2.0
// 2x2 max-pool with stride 2.
#pragma once

#include "op.h"

namespace specden::core {

struct PoolDesc {
    std::string name;
    TensorDesc src;  ///< height and width must be even
};

class Pool : public Op {
public:
    Pool(const PoolDesc& desc, Engine& engine);

    TensorDesc dst_desc() const override { return m_dst_desc; }
    size_t scratch_byte_size() const override { return m_pd.scratchpad_desc().get_size(); }
    std::string impl_info() const override { return m_pd.impl_info_str(); }
    void finalize(Engine& engine) override;
    void execute(Engine& engine) override;

private:
    TensorDesc m_dst_desc;
    dnnl::pooling_forward::primitive_desc m_pd;
    dnnl::pooling_forward m_prim;
};

}  // namespace specden::core
