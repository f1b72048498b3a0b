// SPDX-License-Identifier: Apache-2.0
// A tensor: a description plus a non-owning pointer into the arena.
#pragma once

#include "core/engine/tensor_desc.h"

namespace specden::core {

struct Tensor {
    TensorDesc desc;
    void* data = nullptr;  ///< points into the network's arena; not owned

    dnnl::memory memory(const dnnl::engine& engine) const
    {
        return dnnl::memory(desc.md(), engine, data);
    }
};

}  // namespace specden::core
