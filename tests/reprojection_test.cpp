// SPDX-License-Identifier: Apache-2.0
// Motion from pbrt-v4's camera matrices and depth, the warp of the previous frame along
// it and its trust mask, on synthetic moves whose answers are known.
#include "core/image/reprojection.h"
#include "core/util/error.h"

#include <OpenImageIO/imagebuf.h>
#include <doctest/doctest.h>

#include <cmath>
#include <vector>

using namespace specden;
using namespace specden::core;

namespace {

using Mat4 = std::array<double, 16>;

Mat4 mul(const Mat4& a, const Mat4& b)
{
    Mat4 c{};
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            for (int k = 0; k < 4; ++k) c[i * 4 + j] += a[i * 4 + k] * b[k * 4 + j];
    return c;
}

/// A camera as pbrt-v4 writes it: at `eye` looking down world +z (camera space = world
/// translated), perspective with `fov` degrees on the shorter axis, NDC = 0.5 + 0.5 *
/// screen (cameras.cpp).
CameraMatrices pbrt_camera(double ex, double ey, double ez, double fov)
{
    const Mat4 camera_from_world{1, 0, 0, -ex, 0, 1, 0, -ey, 0, 0, 1, -ez, 0, 0, 0, 1};
    const double n = 1e-2, f = 1000, s = 1 / std::tan(fov / 2 * M_PI / 180);
    const Mat4 screen_from_camera{s, 0, 0, 0, 0, s, 0, 0, 0, 0, f / (f - n), -f * n / (f - n), 0, 0, 1, 0};
    const Mat4 ndc_from_screen{0.5, 0, 0, 0.5, 0, 0.5, 0, 0.5, 0, 0, 0.5, 0.5, 0, 0, 0, 1};
    return {camera_from_world, mul(mul(ndc_from_screen, screen_from_camera), camera_from_world)};
}

}  // namespace

TEST_CASE("motion: the same camera gives no motion - nothing hit gives none known")
{
    const int w = 32, h = 24;
    std::vector<float> depth(size_t(w) * h, 3.f), motion(size_t(w) * h * 2);
    depth[5] = 0;  // nothing hit
    const CameraMatrices cam = pbrt_camera(0.3, -0.2, 1, 40);
    motion_from_cameras(ImageView::packed(depth.data(), w, h, 1), cam, cam, ImageView::packed(motion.data(), w, h, 2));
    int bad = 0;
    for (size_t p = 0; p < depth.size(); ++p)
        if (p == 5)
            CHECK((std::isnan(motion[p * 2]) && std::isnan(motion[p * 2 + 1])));
        else
            bad += std::fabs(motion[p * 2]) > 1e-4f || std::fabs(motion[p * 2 + 1]) > 1e-4f;
    CHECK(bad == 0);
}

TEST_CASE("motion: a camera moved right and up moves a plane left and down on screen, by the projection's amount")
{
    // A fronto-parallel plane at depth z; the previous camera stood d to the right and e
    // higher. A point at camera x, y was at x - d, y - e in the previous camera: on screen
    // s * d / z further left and s * e / z further down (image rows grow downwards), with
    // s = 1 / tan(fov / 2) over the shorter axis, in raster units H / 2 per screen unit.
    for (const auto& size : {std::pair{32, 24}, std::pair{24, 32}, std::pair{16, 16}}) {
        // Plain locals, not structured bindings: CAPTURE's lambda cannot capture those (C++17).
        const int w = size.first, h = size.second;
        CAPTURE(w);
        CAPTURE(h);
        const double z = 4, d = 0.1, e = 0.05, fov = 50;
        std::vector<float> depth(size_t(w) * h, float(z)), motion(size_t(w) * h * 2), prev_z(depth.size());
        const CameraMatrices now = pbrt_camera(0, 0, 0, fov), before = pbrt_camera(d, e, 0, fov);
        motion_from_cameras(ImageView::packed(depth.data(), w, h, 1), now, before,
                            ImageView::packed(motion.data(), w, h, 2));
        depth_in_previous(ImageView::packed(depth.data(), w, h, 1), now, before,
                          ImageView::packed(prev_z.data(), w, h, 1));
        const double s = 1 / std::tan(fov / 2 * M_PI / 180), half = std::min(w, h) / 2.0;
        const double want_x = -s * d / z * half, want_y = s * e / z * half;
        for (size_t p = 0; p < depth.size(); ++p) {
            REQUIRE(motion[p * 2] == doctest::Approx(want_x).epsilon(1e-4));
            REQUIRE(motion[p * 2 + 1] == doctest::Approx(want_y).epsilon(1e-4));
            REQUIRE(prev_z[p] == doctest::Approx(z).epsilon(1e-6));
        }
    }
}

TEST_CASE("motion: a camera that moved forward sees the point deeper before, and the image zooms out from the centre")
{
    const int w = 16, h = 16;
    std::vector<float> depth(size_t(w) * h, 2.f), motion(size_t(w) * h * 2), prev_z(depth.size());
    const CameraMatrices now = pbrt_camera(0, 0, 0.5, 60), before = pbrt_camera(0, 0, 0, 60);
    motion_from_cameras(ImageView::packed(depth.data(), w, h, 1), now, before, ImageView::packed(motion.data(), w, h, 2));
    depth_in_previous(ImageView::packed(depth.data(), w, h, 1), now, before, ImageView::packed(prev_z.data(), w, h, 1));
    CHECK(prev_z[0] == doctest::Approx(2.5));
    // Both in one pass: the same motion and depths.
    std::vector<float> motion2(motion.size()), prev_z2(depth.size());
    motion_from_cameras(ImageView::packed(depth.data(), w, h, 1), now, before, ImageView::packed(motion2.data(), w, h, 2),
                        ImageView::packed(prev_z2.data(), w, h, 1));
    CHECK(motion2 == motion);
    CHECK(prev_z2 == prev_z);
    // Left of centre moved right (towards the centre) in the previous frame, right moved left.
    CHECK(motion[(8 * w + 0) * 2] > 0);
    CHECK(motion[(8 * w + 15) * 2] < 0);
    // Point-symmetric about the image centre.
    CHECK(motion[(8 * w + 0) * 2] == doctest::Approx(-motion[(7 * w + 15) * 2]).epsilon(1e-5));
    // Behind the previous camera: unknown.
    const CameraMatrices far_ahead = pbrt_camera(0, 0, 5, 60);
    motion_from_cameras(ImageView::packed(depth.data(), w, h, 1), before, far_ahead,
                        ImageView::packed(motion.data(), w, h, 2));
    CHECK(std::isnan(motion[0]));
}

TEST_CASE("motion: a camera that cannot be inverted is an error naming it")
{
    std::vector<float> depth(4, 1.f), motion(8);
    CameraMatrices bad = pbrt_camera(0, 0, 0, 40);
    bad.world_to_camera = {};
    CHECK_THROWS_WITH_AS(motion_from_cameras(ImageView::packed(depth.data(), 2, 2, 1), bad, bad,
                                             ImageView::packed(motion.data(), 2, 2, 2)),
                         doctest::Contains("worldToCamera is not invertible"), Error);
}

TEST_CASE("warp: an integer move copies pixels, a half-pixel one averages two, off screen and unknown are untrusted")
{
    const int w = 8, h = 6, c = 3;
    std::vector<float> prev(size_t(w) * h * c), out(prev.size()), trust(size_t(w) * h), motion(size_t(w) * h * 2);
    for (size_t i = 0; i < prev.size(); ++i) prev[i] = float(i % 97) * 0.25f;
    const ImageView pv = ImageView::packed(prev.data(), w, h, c), ov = ImageView::packed(out.data(), w, h, c),
                    tv = ImageView::packed(trust.data(), w, h, 1), mv = ImageView::packed(motion.data(), w, h, 2);
    for (size_t p = 0; p < trust.size(); ++p) motion[p * 2] = 2, motion[p * 2 + 1] = -1;
    warp_previous(pv, mv, ov, tv);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            CAPTURE(x);
            CAPTURE(y);
            const bool inside = x + 2 < w && y - 1 >= 0;
            REQUIRE(*tv.at(x, y) == (inside ? 1.f : 0.f));
            for (int k = 0; k < c; ++k) REQUIRE(ov.at(x, y)[k] == (inside ? pv.at(x + 2, y - 1)[k] : 0.f));
        }
    for (size_t p = 0; p < trust.size(); ++p) motion[p * 2] = 0.5f, motion[p * 2 + 1] = 0;
    motion[0] = NAN;
    warp_previous(pv, mv, ov, tv);
    CHECK(*tv.at(0, 0) == 0.f);
    CHECK(ov.at(0, 0)[0] == 0.f);
    CHECK(ov.at(3, 2)[1] == doctest::Approx(0.5f * (pv.at(3, 2)[1] + pv.at(4, 2)[1])));
    // The last column's source is half a pixel past the last centre: still on screen.
    CHECK(*tv.at(w - 1, 2) == 1.f);
    CHECK(ov.at(w - 1, 2)[0] == pv.at(w - 1, 2)[0]);
}

TEST_CASE("warp: Catmull-Rom copies an integer move, keeps a ramp exact at any fraction, never overshoots an edge")
{
    const int w = 12, h = 4;
    std::vector<float> prev(size_t(w) * h), out(prev.size()), trust(prev.size()), motion(prev.size() * 2);
    WarpOptions cr;
    cr.filter = WarpFilter::CatmullRom;
    const ImageView pv = ImageView::packed(prev.data(), w, h, 1), ov = ImageView::packed(out.data(), w, h, 1),
                    tv = ImageView::packed(trust.data(), w, h, 1), mv = ImageView::packed(motion.data(), w, h, 2);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) *pv.at(x, y) = 0.5f + 0.25f * float(x);  // a ramp
    for (size_t p = 0; p < trust.size(); ++p) motion[p * 2] = 1, motion[p * 2 + 1] = 0;
    warp_previous(pv, mv, ov, tv, {}, {}, cr);
    CHECK(*ov.at(4, 1) == *pv.at(5, 1));
    for (size_t p = 0; p < trust.size(); ++p) motion[p * 2] = 0.3f;
    warp_previous(pv, mv, ov, tv, {}, {}, cr);
    CHECK(*ov.at(5, 2) == doctest::Approx(0.5f + 0.25f * 5.3f));  // bilinear gives the same on a ramp...
    // ...but on a step, Catmull-Rom's lobes would overshoot: the result stays in the range
    // of the four nearest pixels, and is sharper than bilinear next to the edge.
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) *pv.at(x, y) = x < 6 ? 0.f : 1.f;
    warp_previous(pv, mv, ov, tv, {}, {}, cr);
    for (int x = 0; x < w - 1; ++x) {
        CAPTURE(x);
        CHECK(*ov.at(x, 1) >= 0.f);
        CHECK(*ov.at(x, 1) <= 1.f);
    }
    CHECK(*ov.at(5, 1) == doctest::Approx(0.3f).epsilon(0.2));
}

TEST_CASE("warp: a depth mismatch at the source (disocclusion) is untrusted, a match within the tolerance is kept")
{
    const int w = 4, h = 4;
    std::vector<float> prev(size_t(w) * h, 1.f), out(prev.size()), trust(prev.size()), motion(prev.size() * 2, 0.f);
    std::vector<float> prev_depth(prev.size(), 2.f), expected(prev.size(), 2.04f);  // 2% off: kept
    prev_depth[size_t(1) * w + 2] = 1.5f;  // something nearer stood there
    warp_previous(ImageView::packed(prev.data(), w, h, 1), ImageView::packed(motion.data(), w, h, 2),
                  ImageView::packed(out.data(), w, h, 1), ImageView::packed(trust.data(), w, h, 1),
                  ImageView::packed(prev_depth.data(), w, h, 1), ImageView::packed(expected.data(), w, h, 1));
    for (int p = 0; p < w * h; ++p) {
        CAPTURE(p);
        CHECK(trust[p] == (p == 1 * w + 2 ? 0.f : 1.f));
    }
}

TEST_CASE("motion: Blender's Vector pass, on a render whose motion is known, reads as motion to the previous frame")
{
    // tests/blender/make_vector_fixture.py: a static plane under a camera that moved from
    // (0, 0.3) to (0.5, 0) and moves on to (2.0, 1.0), 11.11 px a unit. Every point stood
    // 5.56 px right and 3.33 px lower (image rows down) in the previous frame, and stands
    // 16.67 px left and 11.11 px lower in the next.
    OIIO::ImageBuf buf(std::string(SPECDEN_TEST_DATA) + "/blender_vector_40x30.exr");
    REQUIRE(buf.read(0, 0, true, OIIO::TypeDesc::FLOAT));
    const OIIO::ImageSpec& spec = buf.spec();
    const int first = spec.channelindex("ViewLayer.Vector.X");
    REQUIRE(first >= 0);
    REQUIRE(spec.channelindex("ViewLayer.Vector.W") == first + 3);
    const int w = spec.width, h = spec.height;
    std::vector<float> vec(size_t(w) * h * 4), motion(size_t(w) * h * 2);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 4; ++c) vec[(size_t(y) * w + x) * 4 + c] = buf.getchannel(x, y, 0, first + c);
    motion_from_blender_vector(ImageView::packed(vec.data(), w, h, 4), ImageView::packed(motion.data(), w, h, 2));
    for (size_t p = 0; p < size_t(w) * h; ++p) {
        REQUIRE(motion[p * 2] == doctest::Approx(5.5556).epsilon(1e-3));
        REQUIRE(motion[p * 2 + 1] == doctest::Approx(3.3333).epsilon(1e-3));
        // The next frame's pair, as this frame's position minus the next one's, y up.
        REQUIRE(vec[p * 4 + 2] == doctest::Approx(16.6667).epsilon(1e-3));
        REQUIRE(vec[p * 4 + 3] == doctest::Approx(11.1111).epsilon(1e-3));
    }
}
