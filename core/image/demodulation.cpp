// SPDX-License-Identifier: Apache-2.0
#include "core/image/demodulation.h"

#include "core/util/error.h"

namespace specden::core {

namespace {
void check_sizes(const ImageView& image, const ImageView& albedo)
{
    if (albedo.empty())
        SPECDEN_ERROR("the network demodulates by the albedo, but no albedo was given");
    if (albedo.width != image.width || albedo.height != image.height)
        SPECDEN_ERROR("albedo is ", albedo.width, "x", albedo.height, " but colour is ", image.width, "x",
                      image.height);
}
}  // namespace

std::vector<float> demodulated(const ImageView& color, const ImageView& albedo)
{
    check_sizes(color, albedo);
    std::vector<float> out(size_t(color.width) * color.height * 3);
#pragma omp parallel for schedule(static)
    for (int y = 0; y < color.height; ++y)
        for (int x = 0; x < color.width; ++x) {
            const float* c = color.at(x, y);
            const float* a = albedo.at(x, y);
            float* o = &out[(size_t(y) * color.width + x) * 3];
            for (int i = 0; i < 3; ++i)
                o[i] = c[i] / demodulation_factor(a[i]);
        }
    return out;
}

void remodulate(const ImageView& image, const ImageView& albedo)
{
    check_sizes(image, albedo);
#pragma omp parallel for schedule(static)
    for (int y = 0; y < image.height; ++y)
        for (int x = 0; x < image.width; ++x) {
            float* p = image.at(x, y);
            const float* a = albedo.at(x, y);
            for (int i = 0; i < 3; ++i)
                p[i] *= demodulation_factor(a[i]);
        }
}

}  // namespace specden::core
