// SPDX-License-Identifier: Apache-2.0
// Screen-space motion between two frames, the previous frame warped along it, and a
// mask of where that warp cannot be trusted: what a temporal denoiser reads besides
// the current frame.
//
// Conventions (docs/design.md, "Motion"):
// - A motion vector is in pixels and points from a pixel's centre in this frame to
//   where the same surface point was in the previous frame: previous = current + motion.
//   +x is right, +y is down (image rows), pixel (x, y) has its centre at (x + 0.5, y + 0.5).
// - pbrt-v4 writes the camera of each frame into the EXR header: worldToCamera and
//   worldToNDC (row-major 4x4, column vectors). Its NDC has x in [0, 1] left to right and
//   y in [0, 1] bottom to top (camera +y is up), so raster = (ndc.x * W, (1 - ndc.y) * H).
//   P.Z is the camera-space z of the first hit (0 where nothing was hit).
// - Blender's Vector pass (ViewLayer.Vector.X/Y/Z/W) holds, in pixels with +y up (Blender's
//   image origin is the bottom-left corner): X, Y = the previous frame's position minus this
//   one's; Z, W = this frame's position minus the next one's (measured on a render whose
//   motion is known: tests/blender/make_vector_fixture.py).
#pragma once

#include "core/image/image_view.h"

#include <array>

namespace specden::core {

/// A camera as pbrt-v4's EXR header gives it.
struct CameraMatrices {
    std::array<double, 16> world_to_camera{};  ///< row-major, column vectors
    std::array<double, 16> world_to_ndc{};
};

/// Motion (2 channels) of static geometry from this frame's depth (P.Z) and the two
/// frames' cameras. Pixels where nothing was hit (depth 0 or not finite), or whose point
/// lies behind the previous camera, get NaN: no motion is known there. Throws
/// specden::Error when a camera's matrices are not invertible or sizes differ. With
/// `previous_depth` (1 channel) also depth_in_previous's result, in the same pass.
void motion_from_cameras(const ImageView& depth, const CameraMatrices& current, const CameraMatrices& previous,
                         const ImageView& motion, const ImageView& previous_depth = {});

/// Motion to the previous frame (2 channels) from Blender's Vector pass (4 channels): X and
/// -Y (image rows grow downwards). Throws specden::Error naming the sizes when they differ.
void motion_from_blender_vector(const ImageView& vector, const ImageView& motion);

/// The camera-space depth each pixel's point had in the previous frame (static geometry),
/// for the disocclusion test; NaN where motion_from_cameras gives NaN.
void depth_in_previous(const ImageView& depth, const CameraMatrices& current, const CameraMatrices& previous,
                       const ImageView& previous_depth);

enum class WarpFilter {
    Bilinear,
    /// Catmull-Rom (4x4 taps): a history resampled every frame stays sharp, where bilinear
    /// blurs it a little more each frame. Its lobes may overshoot: the result is clamped
    /// to the four nearest pixels' range.
    CatmullRom,
};

struct WarpOptions {
    WarpFilter filter = WarpFilter::Bilinear;
    /// A warped pixel is untrusted where the previous frame's depth at its source differs
    /// from the depth its point should have there by more than this fraction: something
    /// else was in front (disocclusion) or the geometry moved.
    float depth_tolerance = 0.05f;
};

/// `out` (the channels of `previous`) = the previous frame sampled (options.filter) at
/// each pixel's source (current + motion); `trust` (1 channel) = 1 where the warp can be
/// trusted, 0 where it cannot: off screen, unknown motion (NaN), or, when
/// `previous_depth` and `expected_depth` are given, a depth mismatch at any of the four
/// source pixels. An untrusted pixel's `out` is 0.
void warp_previous(const ImageView& previous, const ImageView& motion, const ImageView& out, const ImageView& trust,
                   const ImageView& previous_depth = {}, const ImageView& expected_depth = {},
                   const WarpOptions& options = {});

}  // namespace specden::core
