// SPDX-License-Identifier: Apache-2.0
// The shape, data type and layout of an activation tensor.
#pragma once

#include <oneapi/dnnl/dnnl.hpp>

#include <cstddef>
#include <string>

namespace specden::core {

enum class DataType { F32, BF16 };

inline size_t byte_size_of(DataType t) { return t == DataType::F32 ? 4 : 2; }
inline const char* name_of(DataType t) { return t == DataType::F32 ? "f32" : "bf16"; }

/// An NCHW activation in oneDNN's blocked nChw{block}c layout (batch outermost, so
/// image n of a batch is itself a batch-1 tensor at offset n * image_size()).
/// `channels` is always a multiple of `block`: logical channels are padded with
/// zeros so that a channel concatenation is two tensors placed back to back.
struct TensorDesc {
    int channels = 0;  ///< padded channel count
    int height = 0;
    int width = 0;
    DataType dtype = DataType::F32;
    int block = 16;  ///< channel block of the layout (16 for AVX-512, 8 for AVX2)
    int batch = 1;   ///< images; inference always runs 1, training more

    /// Elements of one image of the batch.
    size_t image_size() const { return size_t(channels) * size_t(height) * size_t(width); }
    size_t byte_size() const { return image_size() * size_t(batch) * byte_size_of(dtype); }

    dnnl::memory::desc md() const
    {
        auto dt = dtype == DataType::F32 ? dnnl::memory::data_type::f32
                                         : dnnl::memory::data_type::bf16;
        auto tag = block == 16 ? dnnl::memory::format_tag::nChw16c
                               : dnnl::memory::format_tag::nChw8c;
        return dnnl::memory::desc({batch, channels, height, width}, dt, tag);
    }

    /// Offset in elements of (c, y, x) of image `n` in the blocked layout.
    size_t offset(int c, int y, int x, int n = 0) const
    {
        return n * image_size() + ((size_t(c / block) * height + y) * width + x) * block + (c % block);
    }

    std::string to_string() const
    {
        return (batch > 1 ? std::to_string(batch) + "x" : std::string()) + std::to_string(channels) +
               "x" + std::to_string(height) + "x" + std::to_string(width) + " " + name_of(dtype);
    }
};

inline int round_up(int v, int multiple) { return (v + multiple - 1) / multiple * multiple; }

}  // namespace specden::core
