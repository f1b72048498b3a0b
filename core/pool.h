// SPDX-License-Identifier: Apache-2.0
// 2x2 max-pool with stride 2.
#pragma once

#include "primitive_op.h"

namespace specden::core {

struct PoolDesc {
    std::string name;
    TensorDesc src;  ///< height and width must be even
};

class Pool : public PrimitiveOp<dnnl::pooling_forward> {
public:
    Pool(const PoolDesc& desc, Engine& engine);
};

}  // namespace specden::core
