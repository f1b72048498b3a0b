// SPDX-License-Identifier: Apache-2.0
#include "merge.h"

#include "core/error.h"

#include <algorithm>
#include <vector>

namespace specden::ocio {

void merge_luma(const YuvTransform& yuv, const core::ImageView& chroma_in_dst,
                const core::ImageView& luma_src)
{
    const core::ImageView& d = chroma_in_dst;
    if (d.width != luma_src.width || d.height != luma_src.height)
        SPECDEN_ERROR("merge: luminance image is ", luma_src.width, "x", luma_src.height,
                      ", chrominance image is ", d.width, "x", d.height);
    // Only Y of the luminance source is needed: convert a copy.
    std::vector<float> luma(size_t(d.width) * d.height * 3);
    for (int y = 0; y < d.height; ++y)
        for (int x = 0; x < d.width; ++x)
            std::copy_n(luma_src.at(x, y), 3, &luma[(size_t(y) * d.width + x) * 3]);
    const core::ImageView luma_view = core::ImageView::packed(luma.data(), d.width, d.height, 3);
    yuv.yuv_from_working(luma_view);
    yuv.yuv_from_working(d);
    for (int y = 0; y < d.height; ++y)
        for (int x = 0; x < d.width; ++x)
            d.at(x, y)[0] = luma_view.at(x, y)[0];
    yuv.working_from_yuv(d);
}

}  // namespace specden::ocio
