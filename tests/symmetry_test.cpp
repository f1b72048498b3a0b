// SPDX-License-Identifier: Apache-2.0
// FilterOptions::rotate_channels: the averaged filter commutes with the cyclic
// rotations of R, G, B, which is what keeps a grey input grey.
#include "core/networks/unet_filter.h"
#include "test_util.h"

#include <doctest/doctest.h>

using namespace specden;

namespace {

std::vector<float> rotate(const std::vector<float>& v, int r)
{
    std::vector<float> out(v.size());
    for (size_t p = 0; p < v.size(); p += 3)
        for (int c = 0; c < 3; ++c) out[p + size_t(c)] = v[p + size_t((c + r) % 3)];
    return out;
}

}  // namespace

TEST_CASE("symmetry: with rotate_channels, rotating the input's R, G, B rotates the output the same way")
{
    const core::Model m = core::Model::untrained(core::UNetDesc::fast(), core::Features::all(), core::TransferKind::PU, 2);
    const int w = 40, h = 36;
    auto color = test::random_values(size_t(w) * h * 3, 1, 0.f, 3.f);
    auto albedo = test::random_values(size_t(w) * h * 3, 2, 0.f, 1.f);
    auto normal = test::random_values(size_t(w) * h * 3, 3);
    auto depth = test::random_values(size_t(w) * h, 4, 0.f, 3.f);
    auto run = [&](const core::FilterOptions& fo, const std::vector<float>& c, const std::vector<float>& a,
                   int* tiles_reported = nullptr) {
        core::InputImages in;
        in.color = core::ImageView::packed(const_cast<float*>(c.data()), w, h, 3);
        in.albedo = core::ImageView::packed(const_cast<float*>(a.data()), w, h, 3);
        in.normal = core::ImageView::packed(normal.data(), w, h, 3);
        in.depth = core::ImageView::packed(depth.data(), w, h, 1);
        std::vector<float> out(c.size());
        core::UNetFilter f(m, fo);
        const core::FilterReport r = f.execute(in, core::ImageView::packed(out.data(), w, h, 3), 0,
                                               [&](int, int total) {
                                                   if (tiles_reported) *tiles_reported = total;
                                                   return true;
                                               });
        CHECK(r.passes == (fo.rotate_channels ? 3 : 1));
        return out;
    };
    core::FilterOptions fo;
    fo.precision = core::Precision::FP32;
    fo.exposure = 1.f;  // auto exposure weighs G most, so it is not rotation-invariant
    const std::vector<float> plain = run(fo, color, albedo);
    fo.rotate_channels = true;
    int total = 0;
    const std::vector<float> sym = run(fo, color, albedo, &total);
    const std::vector<float> sym_turned = run(fo, rotate(color, 1), rotate(albedo, 1));
    const std::vector<float> want = rotate(sym, 1);
    double max_diff = 0, changed = 0;
    for (size_t i = 0; i < sym.size(); ++i) {
        max_diff = std::max(max_diff, double(std::abs(sym_turned[i] - want[i])));
        changed = std::max(changed, double(std::abs(sym[i] - plain[i])));
    }
    // Up to float rounding of the sums: an untrained network's output reaches
    // tens of thousands after the inverse transfer.
    double largest = 0;
    for (float v : want) largest = std::max(largest, double(std::abs(v)));
    CHECK(max_diff < 1e-6 * largest);
    CHECK(changed > 1e-3);  // one pass of this network is not symmetric by itself
    core::FilterOptions one = fo;
    one.rotate_channels = false;
    int one_total = 0;
    run(one, color, albedo, &one_total);
    CHECK(total == 3 * one_total);  // progress counts the tiles of all three passes
}
