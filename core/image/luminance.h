// SPDX-License-Identifier: Apache-2.0
// Rec. 709 luminance of linear RGB (the renders' primaries), defined once for every
// place that needs Y: the colour anchor, exposure statistics, achromatic training
// targets and the kernel networks' Yxy merge.
#pragma once

#include <cstddef>

namespace specden::core {

constexpr float rec709_luma[3] = {0.2126f, 0.7152f, 0.0722f};

/// Y of one pixel whose R, G, B lie `stride` floats apart (1 packed, the plane size planar).
inline float rec709_luminance(const float* rgb, size_t stride = 1)
{
    return rec709_luma[0] * rgb[0] + rec709_luma[1] * rgb[stride] + rec709_luma[2] * rgb[2 * stride];
}

}  // namespace specden::core
