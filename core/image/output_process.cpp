// SPDX-License-Identifier: Apache-2.0
#include "core/image/output_process.h"

#include "core/engine/bf16.h"
#include "core/util/error.h"

#include <vector>

namespace specden::core {

OutputProcess::OutputProcess(const OutputProcessDesc& desc)
    : Op("output"), m_desc(desc), m_transfer(desc.transfer)
{
}

void OutputProcess::set_image(const ImageView& dst, float exposure)
{
    if (dst.empty() || dst.channels < 3)
        SPECDEN_ERROR("output image needs 3 channels, has ", dst.channels);
    m_image = dst;
    m_inv_exposure = 1.f / exposure;
}

void OutputProcess::set_tile(int src_x, int src_y, const PixelRect& core)
{
    const TensorDesc& s = m_desc.src;
    SPECDEN_CHECK(core.x0 >= src_x && core.y0 >= src_y && core.x1 <= src_x + s.width &&
                  core.y1 <= src_y + s.height);
    SPECDEN_CHECK(core.x1 <= m_image.width && core.y1 <= m_image.height);
    m_src_x = src_x;
    m_src_y = src_y;
    m_core = core;
}

void OutputProcess::execute(Engine&)
{
    const TensorDesc& s = m_desc.src;
    const bool bf16 = s.dtype == DataType::BF16;
    const int n = m_core.width();
#pragma omp parallel
    {
        std::vector<float> row(size_t(n) * 3);
#pragma omp for schedule(static)
        for (int y = m_core.y0; y < m_core.y1; ++y) {
            for (int i = 0; i < n; ++i)
                for (int c = 0; c < 3; ++c) {
                    const size_t o = s.offset(c, y - m_src_y, m_core.x0 + i - m_src_x);
                    row[size_t(i) * 3 + c] =
                        bf16 ? float_from_bf16(static_cast<const uint16_t*>(m_srcs[0].data)[o])
                             : static_cast<const float*>(m_srcs[0].data)[o];
                }
            m_transfer.inverse_n(row.data(), n * 3);
            for (int i = 0; i < n; ++i) {
                float* p = m_image.at(m_core.x0 + i, y);
                for (int c = 0; c < 3; ++c)
                    p[c] = row[size_t(i) * 3 + c] * m_inv_exposure;
            }
        }
    }
}

}  // namespace specden::core
