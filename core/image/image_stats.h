// SPDX-License-Identifier: Apache-2.0
// Whole-image statistics computed once before tiling: exposure, depth range and
// non-finite counts. Tiles must share them, or tiled output would differ from untiled.
#pragma once

#include "core/image/image_view.h"

#include <cstdint>

namespace specden::core {

struct NonFiniteCount {
    int64_t nan = 0;
    int64_t inf = 0;
    int64_t total() const { return nan + inf; }
};

/// Counts NaN and Inf over the first `view.channels` channels.
NonFiniteCount count_non_finite(const ImageView& view);

/// Exposure that maps the log-average luminance (Rec.709 weights) of 16x16 blocks to
/// 0.18, the key Open Image Denoise's autoexposure uses, so that scenes rendered at
/// any brightness reach the network at a similar level. Non-finite values are
/// ignored; an all-black image gets 1.
float auto_exposure(const ImageView& color);

/// Largest finite positive depth (0 where nothing was hit is ignored); 0 if none.
float max_depth(const ImageView& depth);

}  // namespace specden::core
