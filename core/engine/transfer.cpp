// SPDX-License-Identifier: Apache-2.0
#include "core/engine/transfer.h"

#include "core/util/error.h"
#include "core/util/vector_clones.h"

#include <algorithm>
#include <cmath>

namespace specden::core {

namespace {

// Fit of the PU curve used by Open Image Denoise (color.h): linear toe, power
// segment, log shoulder, continuous at y0/y1.
constexpr float pu_a = 1.41283765e+03f;
constexpr float pu_b = 1.64593172e+00f;
constexpr float pu_c = 4.31384981e-01f;
constexpr float pu_d = -2.94139609e-03f;
constexpr float pu_e = 1.92653254e-01f;
constexpr float pu_f = 6.26026094e-03f;
constexpr float pu_g = 9.98620152e-01f;
constexpr float pu_y0 = 1.57945760e-06f;
constexpr float pu_y1 = 3.22087631e-02f;
constexpr float pu_x0 = 2.23151711e-03f;
constexpr float pu_x1 = 3.70974749e-01f;
constexpr float hdr_max = 65504.f;  // largest half float

// Branchless forms of the three segments so that the loops below vectorise; the
// arguments of pow and log are kept positive, as fast math assumes finite results.
SPECDEN_INLINE float pu_forward(float y)
{
    const float lin = pu_a * y;
    const float mid = pu_b * std::pow(std::max(y, pu_y0), pu_c) + pu_d;
    const float top = pu_e * std::log(y + pu_f) + pu_g;
    return y <= pu_y0 ? lin : (y <= pu_y1 ? mid : top);
}

SPECDEN_INLINE float pu_inverse(float x)
{
    const float lin = x / pu_a;
    const float mid = std::pow(std::max((x - pu_d) / pu_b, 1e-30f), 1.f / pu_c);
    // exp as exp2: GCC 12 emits libmvec's AVX-512 exp2f but not its expf here.
    const float top = std::exp2((x - pu_g) * (1.4426950409f / pu_e)) - pu_f;
    return x <= pu_x0 ? lin : (x <= pu_x1 ? mid : top);
}

float raw_forward(TransferKind k, float y)
{
    switch (k) {
    case TransferKind::Linear: return y;
    case TransferKind::PU: return pu_forward(y);
    case TransferKind::Log: return std::log1p(y);
    }
    return y;
}

}  // namespace

const char* name_of(TransferKind t)
{
    switch (t) {
    case TransferKind::Linear: return "linear";
    case TransferKind::PU: return "pu";
    case TransferKind::Log: return "log";
    }
    return "?";
}

TransferKind parse_transfer(const std::string& text)
{
    if (text == "linear") return TransferKind::Linear;
    if (text == "pu") return TransferKind::PU;
    if (text == "log") return TransferKind::Log;
    SPECDEN_ERROR("unknown transfer function \"", text, "\" (expected linear, pu or log)");
}

TransferFunction::TransferFunction(TransferKind kind)
    : m_kind(kind), m_norm(kind == TransferKind::Linear ? 1.f : 1.f / raw_forward(kind, hdr_max))
{
}

// Values go through the loops in blocks of a fixed 16, padded with zeros, so that
// every value takes the same vector code: with a scalar tail, a pixel could round
// differently in two tiles (vector and scalar powf differ in the last bit), and
// tiled output would no longer equal untiled output exactly.
constexpr int block_n = 16;

namespace {

template <class F>
SPECDEN_INLINE void for_blocks(float* v, int n, F&& f)
{
    for (int start = 0; start < n; start += block_n) {
        alignas(64) float b[block_n] = {};
        const int m = std::min(block_n, n - start);
        std::copy_n(v + start, m, b);
        f(b);
        std::copy_n(b, m, v + start);
    }
}

}  // namespace

SPECDEN_VECTOR_CLONES void TransferFunction::forward_n(float* v, int n) const
{
    const float norm = m_norm;
    switch (m_kind) {
    case TransferKind::Linear: return;
    case TransferKind::PU:
        return for_blocks(v, n, [&](float* b) __attribute__((always_inline)) {
#pragma omp simd
            for (int i = 0; i < block_n; ++i) {
                const float a = std::min(std::fabs(b[i]), hdr_max);
                b[i] = std::copysign(pu_forward(a) * norm, b[i]);
            }
        });
    case TransferKind::Log:
        return for_blocks(v, n, [&](float* b) __attribute__((always_inline)) {
#pragma omp simd
            for (int i = 0; i < block_n; ++i) {
                const float a = std::min(std::fabs(b[i]), hdr_max);
                b[i] = std::copysign(std::log1p(a) * norm, b[i]);
            }
        });
    }
}

SPECDEN_VECTOR_CLONES void TransferFunction::inverse_n(float* v, int n) const
{
    const float rcp_norm = 1.f / m_norm;
    switch (m_kind) {
    case TransferKind::Linear: return;
    case TransferKind::PU:
        return for_blocks(v, n, [&](float* b) __attribute__((always_inline)) {
#pragma omp simd
            for (int i = 0; i < block_n; ++i) {
                const float a = std::min(std::fabs(b[i]), 1.f) * rcp_norm;
                b[i] = std::copysign(std::max(pu_inverse(a), 0.f), b[i]);
            }
        });
    case TransferKind::Log:
        return for_blocks(v, n, [&](float* b) __attribute__((always_inline)) {
#pragma omp simd
            for (int i = 0; i < block_n; ++i) {
                const float a = std::min(std::fabs(b[i]), 1.f) * rcp_norm;
                b[i] = std::copysign(std::max(std::expm1(a), 0.f), b[i]);
            }
        });
    }
}

float TransferFunction::slope(float linear) const
{
    // forward is sign-symmetric, so its slope is even: that of |linear|.
    const float y = std::fabs(linear);
    if (m_kind == TransferKind::Linear) return 1.f;
    if (y >= hdr_max) return 0.f;
    if (m_kind == TransferKind::Log) return m_norm / (1.f + y);
    if (y <= pu_y0) return pu_a * m_norm;
    if (y <= pu_y1) return pu_b * pu_c * std::pow(y, pu_c - 1.f) * m_norm;
    return pu_e / (y + pu_f) * m_norm;
}

float TransferFunction::forward(float linear) const
{
    forward_n(&linear, 1);
    return linear;
}

float TransferFunction::inverse(float encoded) const
{
    inverse_n(&encoded, 1);
    return encoded;
}

}  // namespace specden::core
