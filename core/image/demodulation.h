// SPDX-License-Identifier: Apache-2.0
// Albedo demodulation: a network that demodulates denoises colour ÷ albedo and its
// result is multiplied back by the same factor.
#pragma once

#include "core/image/image_view.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace specden::core {

/// The first-hit albedo is noise-free, so texture divided out before denoising and
/// multiplied back after it comes back exactly, where a network blurs it away.
/// Below this albedo the factor is held: black texels and pixels where nothing
/// was hit (albedo 0) would otherwise divide the colour's noise by almost nothing.
constexpr float demodulation_floor = 0.05f;

inline float demodulation_factor(float albedo)
{
    return std::isfinite(albedo) ? std::max(albedo, demodulation_floor) : demodulation_floor;
}

/// colour ÷ factor(albedo), packed RGB, for every pixel of `color`.
std::vector<float> demodulated(const ImageView& color, const ImageView& albedo);

/// image × factor(albedo), in place: the inverse of demodulated().
void remodulate(const ImageView& image, const ImageView& albedo);

}  // namespace specden::core
