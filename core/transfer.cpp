// SPDX-License-Identifier: Apache-2.0
#include "transfer.h"

#include "error.h"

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

float pu_forward(float y)
{
    if (y <= pu_y0)
        return pu_a * y;
    if (y <= pu_y1)
        return pu_b * std::pow(y, pu_c) + pu_d;
    return pu_e * std::log(y + pu_f) + pu_g;
}

float pu_inverse(float x)
{
    if (x <= pu_x0)
        return x / pu_a;
    if (x <= pu_x1)
        return std::pow((x - pu_d) / pu_b, 1.f / pu_c);
    return std::exp((x - pu_g) / pu_e) - pu_f;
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

float TransferFunction::forward(float linear) const
{
    if (m_kind == TransferKind::Linear)
        return linear;
    float a = std::min(std::fabs(linear), hdr_max);
    return std::copysign(raw_forward(m_kind, a) * m_norm, linear);
}

float TransferFunction::inverse(float encoded) const
{
    if (m_kind == TransferKind::Linear)
        return encoded;
    float a = std::min(std::fabs(encoded), 1.f) / m_norm;
    float y = m_kind == TransferKind::PU ? pu_inverse(a) : std::expm1(a);
    return std::copysign(std::max(y, 0.f), encoded);
}

}  // namespace specden::core
