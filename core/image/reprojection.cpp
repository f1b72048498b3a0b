// SPDX-License-Identifier: Apache-2.0
#include "core/image/reprojection.h"

#include "core/util/error.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace specden::core {

namespace {

using Mat4 = std::array<double, 16>;

struct Vec4 {
    double x, y, z, w;
};

Vec4 mul(const Mat4& m, const Vec4& v)
{
    return {m[0] * v.x + m[1] * v.y + m[2] * v.z + m[3] * v.w, m[4] * v.x + m[5] * v.y + m[6] * v.z + m[7] * v.w,
            m[8] * v.x + m[9] * v.y + m[10] * v.z + m[11] * v.w,
            m[12] * v.x + m[13] * v.y + m[14] * v.z + m[15] * v.w};
}

Mat4 mul(const Mat4& a, const Mat4& b)
{
    Mat4 c{};
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            for (int k = 0; k < 4; ++k) c[i * 4 + j] += a[i * 4 + k] * b[k * 4 + j];
    return c;
}

/// Gauss-Jordan with partial pivoting; `what` names the matrix in the error.
Mat4 inverse(const Mat4& m, const char* what)
{
    double a[4][8];
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
            a[i][j] = m[i * 4 + j];
            a[i][j + 4] = i == j ? 1 : 0;
        }
    for (int c = 0; c < 4; ++c) {
        int p = c;
        for (int r = c + 1; r < 4; ++r)
            if (std::fabs(a[r][c]) > std::fabs(a[p][c])) p = r;
        if (!(std::fabs(a[p][c]) > 1e-12)) SPECDEN_ERROR(what, " is not invertible");
        for (int j = 0; j < 8; ++j) std::swap(a[c][j], a[p][j]);
        const double d = a[c][c];
        for (int j = 0; j < 8; ++j) a[c][j] /= d;
        for (int r = 0; r < 4; ++r)
            if (r != c) {
                const double f = a[r][c];
                for (int j = 0; j < 8; ++j) a[r][j] -= f * a[c][j];
            }
    }
    Mat4 inv;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) inv[i * 4 + j] = a[i][j + 4];
    return inv;
}

/// pbrt-v4's default screen window for a W x H image: [-aspect, aspect] x [-1, 1] when
/// wider than tall, [-1, 1] x [-1/aspect, 1/aspect] otherwise. Its NDC is 0.5 + 0.5 *
/// screen (cameras.cpp), so only a square image has NDC in [0, 1] on both axes.
struct Screen {
    double xmin, xmax, ymin, ymax;
    explicit Screen(int w, int h)
    {
        const double aspect = double(w) / h;
        if (aspect > 1) {
            xmin = -aspect, xmax = aspect, ymin = -1, ymax = 1;
        } else {
            xmin = -1, xmax = 1, ymin = -1 / aspect, ymax = 1 / aspect;
        }
    }
};

/// Per pixel: this frame's camera-space point, its previous-frame raster position and
/// previous camera-space depth; `visit` gets them (NaN where unknown).
template <class Visit>
void reproject(const ImageView& depth, const CameraMatrices& current, const CameraMatrices& previous, Visit visit)
{
    const int w = depth.width, h = depth.height;
    const Screen screen(w, h);
    const Mat4 camera_from_world = current.world_to_camera;
    const Mat4 world_from_camera = inverse(camera_from_world, "the current frame's worldToCamera");
    const Mat4 ndc_from_camera = mul(current.world_to_ndc, world_from_camera);
    const Mat4 camera_from_ndc = inverse(ndc_from_camera, "the current frame's worldToNDC");
    const Mat4 prev_ndc_from_camera = mul(previous.world_to_ndc, world_from_camera);
    const Mat4 prev_camera_from_camera = mul(previous.world_to_camera, world_from_camera);
    (void)inverse(previous.world_to_ndc, "the previous frame's worldToNDC");
#pragma omp parallel for schedule(static)
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double nan = std::numeric_limits<double>::quiet_NaN();
            const double z = *depth.at(x, y);
            if (!(z > 0) || !std::isfinite(z)) {
                visit(x, y, nan, nan, nan);
                continue;
            }
            // The pixel centre's ray: two points on it (NDC z 0.25 and 0.75), so that the
            // same code serves perspective and orthographic cameras.
            const double sx = screen.xmin + (x + 0.5) / w * (screen.xmax - screen.xmin);
            const double sy = screen.ymax - (y + 0.5) / h * (screen.ymax - screen.ymin);
            const double nx = 0.5 + 0.5 * sx, ny = 0.5 + 0.5 * sy;
            Vec4 a = mul(camera_from_ndc, Vec4{nx, ny, 0.25, 1}), b = mul(camera_from_ndc, Vec4{nx, ny, 0.75, 1});
            a = {a.x / a.w, a.y / a.w, a.z / a.w, 1};
            b = {b.x / b.w, b.y / b.w, b.z / b.w, 1};
            if (!(std::fabs(b.z - a.z) > 1e-12)) {
                visit(x, y, nan, nan, nan);
                continue;
            }
            const double t = (z - a.z) / (b.z - a.z);
            const Vec4 p{a.x + t * (b.x - a.x), a.y + t * (b.y - a.y), z, 1};
            const Vec4 prev_cam = mul(prev_camera_from_camera, p);
            const Vec4 ndc = mul(prev_ndc_from_camera, p);
            if (!(prev_cam.z > 0) || !(std::fabs(ndc.w) > 1e-12)) {
                visit(x, y, nan, nan, nan);
                continue;
            }
            const double psx = 2 * ndc.x / ndc.w - 1, psy = 2 * ndc.y / ndc.w - 1;
            const double rx = (psx - screen.xmin) / (screen.xmax - screen.xmin) * w;
            const double ry = (screen.ymax - psy) / (screen.ymax - screen.ymin) * h;
            visit(x, y, rx, ry, prev_cam.z);
        }
}

void check_sizes(const ImageView& a, const ImageView& b, const char* what)
{
    if (a.width != b.width || a.height != b.height)
        SPECDEN_ERROR(what, " is ", b.width, "x", b.height, ", the frame ", a.width, "x", a.height);
}

}  // namespace

void motion_from_cameras(const ImageView& depth, const CameraMatrices& current, const CameraMatrices& previous,
                         const ImageView& motion, const ImageView& previous_depth)
{
    check_sizes(depth, motion, "the motion image");
    if (motion.channels < 2) SPECDEN_ERROR("the motion image needs 2 channels, not ", motion.channels);
    if (!previous_depth.empty()) check_sizes(depth, previous_depth, "the previous depth image");
    reproject(depth, current, previous, [&](int x, int y, double rx, double ry, double z) {
        float* m = motion.at(x, y);
        m[0] = float(rx - (x + 0.5));
        m[1] = float(ry - (y + 0.5));
        if (!previous_depth.empty()) *previous_depth.at(x, y) = float(z);
    });
}

void motion_from_blender_vector(const ImageView& vector, const ImageView& motion)
{
    check_sizes(vector, motion, "the motion image");
    if (vector.channels < 4 || motion.channels < 2)
        SPECDEN_ERROR("Blender's Vector pass has 4 channels and a motion image 2, not ", vector.channels, " and ",
                      motion.channels);
    for (int y = 0; y < vector.height; ++y)
        for (int x = 0; x < vector.width; ++x) {
            const float* v = vector.at(x, y);
            float* m = motion.at(x, y);
            m[0] = v[0];
            m[1] = -v[1];
        }
}

void depth_in_previous(const ImageView& depth, const CameraMatrices& current, const CameraMatrices& previous,
                       const ImageView& previous_depth)
{
    check_sizes(depth, previous_depth, "the previous depth image");
    reproject(depth, current, previous,
              [&](int x, int y, double, double, double z) { *previous_depth.at(x, y) = float(z); });
}

namespace {

/// Catmull-Rom weights of the taps at -1, 0, 1, 2 for a sample at fraction t of [0, 1].
void catmull_rom_weights(float t, float w[4])
{
    const float t2 = t * t, t3 = t2 * t;
    w[0] = 0.5f * (-t3 + 2 * t2 - t);
    w[1] = 0.5f * (3 * t3 - 5 * t2 + 2);
    w[2] = 0.5f * (-3 * t3 + 4 * t2 + t);
    w[3] = 0.5f * (t3 - t2);
}

}  // namespace

void warp_previous(const ImageView& previous, const ImageView& motion, const ImageView& out, const ImageView& trust,
                   const ImageView& previous_depth, const ImageView& expected_depth, const WarpOptions& options)
{
    check_sizes(motion, out, "the warped image");
    check_sizes(motion, trust, "the trust mask");
    if (out.channels != previous.channels)
        SPECDEN_ERROR("the warped image has ", out.channels, " channels, the previous frame ", previous.channels);
    const bool depth_test = !previous_depth.empty() && !expected_depth.empty();
    if (depth_test) {
        check_sizes(previous, previous_depth, "the previous frame's depth");
        check_sizes(motion, expected_depth, "the expected depth");
    }
    const int pw = previous.width, ph = previous.height, nc = previous.channels;
#pragma omp parallel for schedule(static)
    for (int y = 0; y < motion.height; ++y)
        for (int x = 0; x < motion.width; ++x) {
            const float* m = motion.at(x, y);
            float* o = out.at(x, y);
            // The source point in the previous frame's pixel-centre grid.
            const float sx = x + m[0], sy = y + m[1];
            bool ok = std::isfinite(sx) && std::isfinite(sy) && sx >= -0.5f && sy >= -0.5f && sx <= pw - 0.5f &&
                      sy <= ph - 0.5f;
            int x0 = 0, y0 = 0;
            float fx = 0, fy = 0;
            if (ok) {
                // Edge pixels extend half a pixel: clamp the taps, keep the weights.
                x0 = int(std::floor(sx)), y0 = int(std::floor(sy));
                fx = sx - x0, fy = sy - y0;
            }
            auto tap = [&](int tx, int ty) {
                return previous.at(std::min(std::max(tx, 0), pw - 1), std::min(std::max(ty, 0), ph - 1));
            };
            if (ok && depth_test) {
                const float want = *expected_depth.at(x, y);
                ok = std::isfinite(want) && want > 0;
                for (int dy = 0; dy < 2 && ok; ++dy)
                    for (int dx = 0; dx < 2 && ok; ++dx) {
                        const float weight = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy);
                        if (weight <= 0) continue;
                        const int tx = std::min(std::max(x0 + dx, 0), pw - 1), ty = std::min(std::max(y0 + dy, 0), ph - 1);
                        const float had = *previous_depth.at(tx, ty);
                        ok = std::fabs(had - want) <= options.depth_tolerance * want;
                    }
            }
            *trust.at(x, y) = ok ? 1.f : 0.f;
            float wx[4], wy[4];
            if (options.filter == WarpFilter::CatmullRom) {
                catmull_rom_weights(fx, wx);
                catmull_rom_weights(fy, wy);
            }
            for (int c = 0; c < nc; ++c) {
                if (!ok) {
                    o[c] = 0;
                    continue;
                }
                const float v00 = tap(x0, y0)[c], v10 = tap(x0 + 1, y0)[c];
                const float v01 = tap(x0, y0 + 1)[c], v11 = tap(x0 + 1, y0 + 1)[c];
                if (options.filter == WarpFilter::Bilinear) {
                    o[c] = (v00 * (1 - fx) + v10 * fx) * (1 - fy) + (v01 * (1 - fx) + v11 * fx) * fy;
                    continue;
                }
                float v = 0;
                for (int j = 0; j < 4; ++j) {
                    float row = 0;
                    for (int i = 0; i < 4; ++i) row += wx[i] * tap(x0 - 1 + i, y0 - 1 + j)[c];
                    v += wy[j] * row;
                }
                const float lo = std::min(std::min(v00, v10), std::min(v01, v11));
                const float hi = std::max(std::max(v00, v10), std::max(v01, v11));
                o[c] = std::min(std::max(v, lo), hi);
            }
        }
}

}  // namespace specden::core
