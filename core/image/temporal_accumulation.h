// SPDX-License-Identifier: Apache-2.0
// Temporal accumulation of a denoised sequence: this frame's own result blended with the
// previous frame's output warped to it, the history first clamped to what this frame's
// neighbourhood allows. A denoiser's residual error changes from frame to frame (the
// picture shimmers); an exponential average over frames removes most of that change, and
// the clamp keeps a history that shows something else (a disocclusion the warp missed, a
// moving object, a light switched on) from trailing into the frame.
#pragma once

#include "core/image/image_view.h"

namespace specden::core {

struct TemporalOptions {
    /// Weight of this frame's own result where the history is trusted: 0.4 averages about
    /// four frames. On the validation sequence with a moving object 0.4 took the error from
    /// 16.73 (0.2) to 15.23, below the per-frame result's 16.11, and flicker from 19.61 to
    /// 17.52; on the camera path 0.2-0.5 measure alike (19.5-19.7, flicker 18.7-19.5). A
    /// history followed by the camera's motion alone misses what moves by itself, and more
    /// of it only carries that along.
    float blend = 0.4f;
    /// The same where the box had to move the history (any channel): a history outside it
    /// is a sign the warp missed something (a moving object), so this frame takes over
    /// faster there. On the validation sequence with a moving object this brought the error
    /// where the picture changes below the per-frame result's (24.0 -> 21.7, per frame 24.3).
    float clamped_blend = 0.5f;
    /// Half-width of the clamp box, per channel: `spread` times the standard deviation of
    /// this frame's 3x3 neighbourhood, plus `tolerance` times its mean. The tolerance is
    /// what lets a smooth region average at all: a denoised wall has almost no spread, and
    /// a box of its spread alone would hold the history to this frame's error. Half the
    /// spread keeps a moving shiny object (wide spread) from dragging its old look along.
    float spread = 0.5f;
    float tolerance = 0.1f;
};

struct TemporalStats {
    long long pixels = 0;
    long long followed = 0;  ///< pixels whose history was trusted and used
    long long clamped = 0;   ///< of those, pixels whose history the box moved
};

/// out = current where `trust` is 0 or the history is not finite, else
/// b * current + (1 - b) * clamp(history, box of current's 3x3 neighbourhood), with
/// b = blend, or clamped_blend where the clamp moved the history.
/// `current`, `history` and `out` have the same channels; `trust` has one. `out` must not
/// alias `current` (its neighbourhood is read). Per channel alike, so a grey frame and a
/// grey history stay grey. Throws specden::Error naming the sizes when they differ.
TemporalStats accumulate_temporal(const ImageView& current, const ImageView& history, const ImageView& trust,
                                  const ImageView& out, const TemporalOptions& options = {});

}  // namespace specden::core
