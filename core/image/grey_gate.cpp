// SPDX-License-Identifier: Apache-2.0
#include "core/image/grey_gate.h"

#include "core/util/error.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace specden::core {

PixelColour classify_pixel(const float* rgb)
{
    const float hi = std::max({rgb[0], rgb[1], rgb[2]}), lo = std::min({rgb[0], rgb[1], rgb[2]});
    const float magnitude = std::max({std::fabs(rgb[0]), std::fabs(rgb[1]), std::fabs(rgb[2])});
    if (magnitude == 0.f) return PixelColour::Black;
    // 1e-5 relative: far above float rounding through a 3x3 matrix, far below any
    // colour noise a render has. (NaN compares false: grey, never a source of colour.)
    return hi - lo > 1e-5f * magnitude ? PixelColour::Chromatic : PixelColour::Grey;
}

namespace {

/// Window sums of a 0/1 plane, separable running sums clamped at the borders.
std::vector<int> window_counts(const std::vector<int>& flags, int width, int height, int r)
{
    std::vector<int> rows(flags.size()), out(flags.size());
    for (int y = 0; y < height; ++y) {
        const int* f = flags.data() + size_t(y) * width;
        int sum = 0;
        for (int x = 0; x < std::min(r, width); ++x) sum += f[x];
        for (int x = 0; x < width; ++x) {
            if (x + r < width) sum += f[x + r];
            if (x - r - 1 >= 0) sum -= f[x - r - 1];
            rows[size_t(y) * width + x] = sum;
        }
    }
    for (int x = 0; x < width; ++x) {
        int sum = 0;
        for (int y = 0; y < std::min(r, height); ++y) sum += rows[size_t(y) * width + x];
        for (int y = 0; y < height; ++y) {
            if (y + r < height) sum += rows[size_t(y + r) * width + x];
            if (y - r - 1 >= 0) sum -= rows[size_t(y - r - 1) * width + x];
            out[size_t(y) * width + x] = sum;
        }
    }
    return out;
}

}  // namespace

int64_t apply_grey_gate(const ImageView& input, const ImageView& output, const GreyGate& gate)
{
    if (input.width != output.width || input.height != output.height || input.channels < 3 ||
        output.channels < 3)
        SPECDEN_ERROR("grey gate: input ", input.width, "x", input.height, "x", input.channels,
                      " and output ", output.width, "x", output.height, "x", output.channels, " do not match");
    const int w = input.width, h = input.height;
    // A spectral render is chromatic everywhere: find that with one scan and no
    // allocation, and build the window planes only when there is something to gate.
    bool all_chromatic = true;
    for (int y = 0; y < h && all_chromatic; ++y)
        for (int x = 0; x < w && all_chromatic; ++x)
            all_chromatic = classify_pixel(input.at(x, y)) == PixelColour::Chromatic;
    if (all_chromatic) return 0;
    std::vector<int> chromatic(size_t(w) * h), grey(size_t(w) * h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const PixelColour c = classify_pixel(input.at(x, y));
            chromatic[size_t(y) * w + x] = c == PixelColour::Chromatic;
            grey[size_t(y) * w + x] = c == PixelColour::Grey;
        }
    const std::vector<int> c_count = window_counts(chromatic, w, h, gate.radius_px);
    const std::vector<int> g_count = window_counts(grey, w, h, gate.radius_px);
    const float share = std::max(1e-3f, gate.full_colour_share);
    int64_t changed = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const size_t i = size_t(y) * w + x;
            const float c = float(c_count[i]), n = float(c_count[i] + g_count[i]);
            const float g = c == 0.f ? 0.f : std::min(1.f, c / (share * n));
            if (g >= 1.f) continue;
            ++changed;
            float* p = output.at(x, y);
            const float mean = (p[0] + p[1] + p[2]) / 3.f;
            for (int k = 0; k < 3; ++k) p[k] = mean + g * (p[k] - mean);
        }
    return changed;
}

}  // namespace specden::core
