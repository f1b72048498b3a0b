// SPDX-License-Identifier: Apache-2.0
// A strided view of float pixels that the caller owns; core never sees OIIO.
#pragma once

#include <cstddef>

namespace specden::core {

/// `channels` consecutive floats per pixel (channel stride 1); strides in floats.
struct ImageView {
    float* data = nullptr;
    int width = 0;
    int height = 0;
    int channels = 0;
    ptrdiff_t pixel_stride = 0;
    ptrdiff_t row_stride = 0;

    bool empty() const { return data == nullptr; }
    float* at(int x, int y) const { return data + y * row_stride + x * pixel_stride; }

    /// A view of a tightly packed buffer of width*height*channels floats.
    static ImageView packed(float* data, int width, int height, int channels)
    {
        return {data, width, height, channels, channels, ptrdiff_t(width) * channels};
    }
};

}  // namespace specden::core
