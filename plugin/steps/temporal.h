// SPDX-License-Identifier: Apache-2.0
// The temporal step of a frame of a sequence: the previous frame's output, warped to this
// frame along the motion the render gives (Blender's Vector pass, named motion channels, or
// pbrt-v4's camera matrices with depth), blended into this frame's result with
// core/image/temporal_accumulation. One frame of state: the previous output is all it reads.
#pragma once

#include "plugin/steps/prepare.h"
#include "specden/options.h"

#include <OpenImageIO/imagebuf.h>

#include <string>
#include <vector>

namespace specden {

/// Blends `rgb` (this frame's result: 3 channels packed over p.roi) with Aux::previous
/// warped to this frame. Returns the report's line ("temporal: ..."): what the history
/// and motion were, how much of the frame followed the history, or why none did (no
/// previous output, no motion, a region of the frame, a cut). Empty without a previous
/// output. Throws specden::Error where the previous output or the motion is malformed
/// (missing channels, another size given as motion, a non-invertible camera).
std::string apply_temporal(std::vector<float>& rgb, const OIIO::ImageBuf& color, const Prepared& p, const Aux& aux,
                           const std::string& layer);

}  // namespace specden
