// SPDX-License-Identifier: Apache-2.0
// 2x nearest-neighbour upsample.
#pragma once

#include "op.h"

namespace specden::core {

struct UpsampleDesc {
    std::string name;
    TensorDesc src;
};

class Upsample : public Op {
public:
    Upsample(const UpsampleDesc& desc, Engine& engine);

    TensorDesc dst_desc() const override { return m_dst_desc; }
    size_t scratch_byte_size() const override { return m_pd.scratchpad_desc().get_size(); }
    std::string impl_info() const override { return m_pd.impl_info_str(); }
    void finalize(Engine& engine) override;
    void execute(Engine& engine) override;

private:
    TensorDesc m_dst_desc;
    dnnl::resampling_forward::primitive_desc m_pd;
    dnnl::resampling_forward m_prim;
};

}  // namespace specden::core
