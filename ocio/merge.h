// SPDX-License-Identifier: Apache-2.0
// The paper's step 3: luminance from one image, chrominance from another, in YUV.
#pragma once

#include "ocio/yuv.h"

namespace specden::ocio {

/// Replaces the Y of `chroma_in_dst` with the Y of `luma_src` in `yuv`'s YUV space,
/// keeping its own U and V, and returns it to the working space, in place. Both are
/// RGB views of the same size (ROIs of larger images are fine); `luma_src` is not
/// modified. Returns how many pixels took `luma_src`'s colour instead: those whose
/// merge was not finite or came out far brighter than both inputs, as a ratio space
/// (yxy_bt709) gives where the chrominance image's own Y is near 0.
size_t merge_luma(const YuvTransform& yuv, const core::ImageView& chroma_in_dst,
                const core::ImageView& luma_src);

}  // namespace specden::ocio
