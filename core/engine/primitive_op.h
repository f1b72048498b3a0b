// SPDX-License-Identifier: Apache-2.0
// An op that is a single oneDNN primitive reading one tensor (pool, upsample).
#pragma once

#include "core/engine/op.h"

namespace specden::core {

/// Derived classes validate their descriptor, set m_dst_desc and create m_pd.
template <class Primitive>
class PrimitiveOp : public Op {
public:
    TensorDesc dst_desc() const override { return m_dst_desc; }
    size_t scratch_byte_size() const override { return m_pd.scratchpad_desc().get_size(); }
    std::string impl_info() const override { return m_pd.impl_info_str(); }
    void finalize(Engine&) override { m_prim = Primitive(m_pd); }
    void execute(Engine& engine) override
    {
        execute_unary(engine, m_prim, m_pd.scratchpad_desc());
    }

protected:
    using Op::Op;

    TensorDesc m_dst_desc;
    typename Primitive::primitive_desc m_pd;
    Primitive m_prim;
};

}  // namespace specden::core
