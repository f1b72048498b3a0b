// SPDX-License-Identifier: Apache-2.0
#include "core/engine/op.h"

#include "core/util/error.h"

namespace specden::core {

void rethrow_dnnl(const std::string& layer, const dnnl::error& e)
{
    SPECDEN_ERROR("layer ", layer, ": oneDNN: ", e.what());
}

void Op::execute_unary(Engine& engine, const dnnl::primitive& prim,
                       const dnnl::memory::desc& scratch_md)
{
    const auto& eng = engine.dnnl_engine();
    std::unordered_map<int, dnnl::memory> args = {{DNNL_ARG_SRC, m_srcs.at(0).memory(eng)},
                                                  {DNNL_ARG_DST, m_dst.memory(eng)}};
    if (scratch_md.get_size() > 0)
        args.emplace(DNNL_ARG_SCRATCHPAD, dnnl::memory(scratch_md, eng, m_scratch));
    prim.execute(engine.stream(), args);
}

}  // namespace specden::core
