// SPDX-License-Identifier: Apache-2.0
// 2x nearest-neighbour upsample.
#pragma once

#include "core/engine/primitive_op.h"

namespace specden::core {

struct UpsampleDesc {
    std::string name;
    TensorDesc src;
};

class Upsample : public PrimitiveOp<dnnl::resampling_forward> {
public:
    Upsample(const UpsampleDesc& desc, Engine& engine);

    const dnnl::resampling_forward::primitive_desc& pd() const { return m_pd; }
};

}  // namespace specden::core
