// SPDX-License-Identifier: Apache-2.0
// The temporal step of a frame of a sequence: the previous frame's output, warped to this
// frame along the motion the render gives (Blender's Vector pass, named motion channels, or
// pbrt-v4's camera matrices with depth), blended into this frame's result with
// core/image/temporal_accumulation. One frame of state: the previous output is all it reads.
#pragma once

#include "plugin/steps/prepare.h"
#include "specden/options.h"

#include <OpenImageIO/imagebuf.h>

#include <optional>
#include <string>
#include <vector>

namespace specden {

/// The previous frame's output followed to this frame.
struct History {
    /// Warped, 3 channels packed over p.roi: illumination (÷ the previous frame's albedo
    /// factor) where `albedo` is given, else radiance.
    std::vector<float> warped;
    std::vector<float> trust;   ///< 1 channel: 1 where the warp can be trusted, else 0
    std::vector<float> albedo;  ///< this frame's albedo factor per pixel (empty: none)
    int width = 0, height = 0;
    long long trusted = 0, pixels = 0;
    /// "history from X (illumination: ...), motion from Y (...)", for the report's line.
    std::string description;

    /// The history as this frame's radiance (warped × this frame's albedo factor): what
    /// a network that takes the history reads, as it reads colour. Where the warp is not
    /// trusted, `colour` (this frame's own, packed RGB over p.roi) stands in: a history
    /// with no information there is this frame itself, not black.
    std::vector<float> radiance(const std::vector<float>& colour) const;
};

/// Follows Aux::previous to this frame along the motion. Empty (and `why` set to the
/// report's line) where it cannot be used: no previous output, a region of the frame,
/// another size, no motion, or too few pixels followed (a cut). Throws specden::Error
/// where the previous output or the motion is malformed.
std::optional<History> follow_history(const OIIO::ImageBuf& color, const Prepared& p, const Aux& aux,
                                      const std::string& layer, std::string& why);

/// Blends `rgb` (this frame's result) with a followed history (the training-free temporal
/// mode); returns the report's line.
std::string blend_history(std::vector<float>& rgb, const History& history);

/// Blends `rgb` (this frame's result: 3 channels packed over p.roi) with Aux::previous
/// warped to this frame. Returns the report's line ("temporal: ..."): what the history
/// and motion were, how much of the frame followed the history, or why none did (no
/// previous output, no motion, a region of the frame, a cut). Empty without a previous
/// output. Throws specden::Error where the previous output or the motion is malformed
/// (missing channels, another size given as motion, a non-invertible camera).
std::string apply_temporal(std::vector<float>& rgb, const OIIO::ImageBuf& color, const Prepared& p, const Aux& aux,
                           const std::string& layer);

}  // namespace specden
