// SPDX-License-Identifier: Apache-2.0
// Kernel-predicting reconstruction (Bako et al. 2017; Vogels et al. 2018).
//
// A network predicts, per pixel, the logits of a k x k kernel; the output pixel is
// the softmax-weighted mean of the input's neighbourhood. Because the weights are
// positive and sum to one, the filter only averages the input's own values: it keeps
// their expected colour where it averages, and one kernel shared by every channel
// keeps a grey pixel (R = G = B) grey in one pass. oneDNN has no such primitive, so
// forward and backward passes are written here, on planar (CHW) float images.
//
// Multi-scale: the same filter on 2x, 4x, ... box-downsampled inputs gives wide
// support at little cost; combine_scales() blends a coarse result into a finer one
// with a predicted per-pixel weight (Vogels et al. 2018, "scale compositor").
//
// Taps outside the image read the nearest edge pixel. A pixel's output depends on
// input pixels within radius() of it, at each scale, so tiled inference is seam-free
// when the overlap covers the widest kernel at the coarsest scale (support_radius_px)
// and tiles start at multiples of 2^(scales - 1), so that their box grids are the
// whole image's.
#pragma once

#include <cstddef>

namespace specden::core::kernel {

/// Planar image sizes: `channels` planes of height x width floats, row-major.
struct PlaneShape {
    int channels = 0, height = 0, width = 0;
    size_t plane() const { return size_t(height) * size_t(width); }
    size_t size() const { return plane() * size_t(channels); }
};

/// Kernel size k (odd) -> radius (k - 1) / 2.
inline int radius(int k) { return (k - 1) / 2; }

/// How far, in full-resolution pixels, the reconstruction of `scales` scales (1 = full
/// resolution only) with k x k kernels reads around a pixel: the tiling overlap it needs.
int support_radius_px(int k, int scales);

/// Forward. `logits`: k*k planes of height x width, tap (dy, dx) in plane
/// (dy + r) * k + (dx + r); `image`, `out`: `shape`. `weights` (k*k planes, may be
/// null) receives the softmax weights, which the backward pass needs.
void apply(const float* logits, int k, const float* image, const PlaneShape& shape, float* out,
           float* weights = nullptr);

/// Backward of apply(): from the forward's `weights` and `image` and the gradient of
/// `out`, writes the gradient of the logits (k*k planes) and adds that of the image
/// to `d_image` (may be null: the image then is a constant, as the noisy input is).
void apply_backward(const float* weights, int k, const float* image, const PlaneShape& shape,
                    const float* d_out, float* d_logits, float* d_image);

/// Half-resolution size of a dimension: odd sizes round up (the last row/column is
/// averaged with itself).
inline int half_size(int n) { return (n + 1) / 2; }

/// 2x2 box downsampling of `src` (`shape`) into `dst` (half_size of each dimension).
void downsample(const float* src, const PlaneShape& shape, float* dst);
/// Adds the gradient of downsample()'s input, given that of its output, to `d_src`.
void downsample_backward(const float* d_dst, const PlaneShape& shape, float* d_src);

/// Bilinear 2x upsampling of `src` (half_size of `shape`) to `shape`, the coarse
/// pixels' centres in the middle of their 2x2 blocks and edges clamped: nearest
/// upsampling would leave the coarse scales' 2x2 and 4x4 blocks in the output.
void upsample(const float* src, const PlaneShape& shape, float* dst);
/// Adds the gradient of upsample()'s input, given that of its output (`shape`).
void upsample_backward(const float* d_dst, const PlaneShape& shape, float* d_src);

/// out = fine + alpha * (U(coarse) - U(D(fine))): the coarse scale replaces the
/// fine one's low frequencies where alpha (one plane, in [0, 1]) is 1, and the fine
/// scale is kept as it is where alpha is 0. `fine`, `out`: `shape`; `coarse`: half size.
void combine_scales(const float* fine, const float* coarse, const float* alpha, const PlaneShape& shape,
                    float* out);
/// Backward of combine_scales(): adds the gradients of fine, coarse and alpha (any
/// may be null) given that of out.
void combine_scales_backward(const float* fine, const float* coarse, const float* alpha,
                             const PlaneShape& shape, const float* d_out, float* d_fine, float* d_coarse,
                             float* d_alpha);

}  // namespace specden::core::kernel
