// SPDX-License-Identifier: Apache-2.0
// bfloat16 conversion for the input and output stages (oneDNN does the rest).
#pragma once

#include <cstdint>
#include <cstring>

namespace specden::core {

/// Round to nearest even, as oneDNN's own reorders do; inputs are finite here.
inline uint16_t bf16_from_float(float f)
{
    uint32_t u;
    std::memcpy(&u, &f, 4);
    u += 0x7FFFu + ((u >> 16) & 1u);
    return uint16_t(u >> 16);
}

inline float float_from_bf16(uint16_t b)
{
    uint32_t u = uint32_t(b) << 16;
    float f;
    std::memcpy(&f, &u, 4);
    return f;
}

}  // namespace specden::core
