// SPDX-License-Identifier: Apache-2.0
#include "core/engine/planar.h"

#include "core/engine/bf16.h"
#include "core/util/error.h"

#include <cstring>

namespace specden::core {

float load(const TensorDesc& t, const void* p, size_t i)
{
    return t.dtype == DataType::F32 ? static_cast<const float*>(p)[i]
                                    : float_from_bf16(static_cast<const uint16_t*>(p)[i]);
}

void store(const TensorDesc& t, void* p, size_t i, float v)
{
    if (t.dtype == DataType::F32)
        static_cast<float*>(p)[i] = v;
    else
        static_cast<uint16_t*>(p)[i] = bf16_from_float(v);
}

void pack_planar(const TensorDesc& t, int channels, const std::vector<float>& planar, void* blocked)
{
    SPECDEN_CHECK(planar.size() == size_t(t.batch) * channels * t.height * t.width);
    std::memset(blocked, 0, t.byte_size());
#pragma omp parallel for collapse(2) schedule(static)
    for (int n = 0; n < t.batch; ++n)
        for (int c = 0; c < channels; ++c)
            for (int y = 0; y < t.height; ++y)
                for (int x = 0; x < t.width; ++x)
                    store(t, blocked, t.offset(c, y, x, n),
                          planar[((size_t(n) * channels + c) * t.height + y) * t.width + x]);
}

std::vector<float> unpack_planar(const TensorDesc& t, int channels, const void* blocked)
{
    return unpack_planar(t, 0, channels, blocked);
}

std::vector<float> unpack_planar(const TensorDesc& t, int first, int channels, const void* blocked)
{
    SPECDEN_CHECK(first >= 0 && first + channels <= t.channels);
    std::vector<float> planar(size_t(t.batch) * channels * t.height * t.width);
#pragma omp parallel for collapse(2) schedule(static)
    for (int n = 0; n < t.batch; ++n)
        for (int c = 0; c < channels; ++c)
            for (int y = 0; y < t.height; ++y)
                for (int x = 0; x < t.width; ++x)
                    planar[((size_t(n) * channels + c) * t.height + y) * t.width + x] =
                        load(t, blocked, t.offset(first + c, y, x, n));
    return planar;
}

}  // namespace specden::core
