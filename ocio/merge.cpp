// SPDX-License-Identifier: Apache-2.0
#include "merge.h"

#include "core/util/error.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace specden::ocio {

namespace {

float max_magnitude(const float* p)
{
    return std::max({std::fabs(p[0]), std::fabs(p[1]), std::fabs(p[2])});
}

// A merged pixel more than this many times brighter than both inputs is a blow-up
// of the merge, not a colour: denoised neighbours never differ that much.
constexpr float max_gain = 16.f;

}  // namespace

size_t merge_luma(const YuvTransform& yuv, const core::ImageView& chroma_in_dst,
                  const core::ImageView& luma_src)
{
    const core::ImageView& d = chroma_in_dst;
    if (d.width != luma_src.width || d.height != luma_src.height)
        SPECDEN_ERROR("merge: luminance image is ", luma_src.width, "x", luma_src.height,
                      ", chrominance image is ", d.width, "x", d.height);
    // Only Y of the luminance source is needed: convert a copy. The chrominance
    // image's own magnitudes are kept for the blow-up check.
    const size_t n = size_t(d.width) * d.height;
    std::vector<float> luma(n * 3), chroma_magnitude(n);
    for (int y = 0; y < d.height; ++y)
        for (int x = 0; x < d.width; ++x) {
            std::copy_n(luma_src.at(x, y), 3, &luma[(size_t(y) * d.width + x) * 3]);
            chroma_magnitude[size_t(y) * d.width + x] = max_magnitude(d.at(x, y));
        }
    const core::ImageView luma_view = core::ImageView::packed(luma.data(), d.width, d.height, 3);
    yuv.yuv_from_working(luma_view);
    yuv.yuv_from_working(d);
    for (int y = 0; y < d.height; ++y)
        for (int x = 0; x < d.width; ++x)
            d.at(x, y)[0] = luma_view.at(x, y)[0];
    yuv.working_from_yuv(d);
    size_t replaced = 0;
    for (int y = 0; y < d.height; ++y)
        for (int x = 0; x < d.width; ++x) {
            float* p = d.at(x, y);
            const float* l = luma_src.at(x, y);
            const float bound = max_gain * std::max(max_magnitude(l), chroma_magnitude[size_t(y) * d.width + x]);
            const float m = max_magnitude(p);
            if (!(m <= bound) && m > 0) {  // also catches NaN
                std::copy_n(l, 3, p);
                ++replaced;
            }
        }
    return replaced;
}

}  // namespace specden::ocio
