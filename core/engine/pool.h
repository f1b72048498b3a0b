// SPDX-License-Identifier: Apache-2.0
// 2x2 max-pool with stride 2.
#pragma once

#include "core/engine/primitive_op.h"

namespace specden::core {

struct PoolDesc {
    std::string name;
    TensorDesc src;  ///< height and width must be even
    /// forward_training: records which input won each window (the workspace),
    /// which the backward pass needs.
    bool training = false;
};

class Pool : public PrimitiveOp<dnnl::pooling_forward> {
public:
    Pool(const PoolDesc& desc, Engine& engine);

    void finalize(Engine& engine) override;
    void execute(Engine& engine) override;

    const dnnl::pooling_forward::primitive_desc& pd() const { return m_pd; }
    const dnnl::memory& workspace() const { return m_workspace; }

private:
    bool m_training;
    dnnl::memory m_workspace;
};

}  // namespace specden::core
