// SPDX-License-Identifier: Apache-2.0
// Frame sequences in oiiotool's notation: "render.#.exr" (4 digits per #),
// "render.@@.exr" (1 digit per @), "render.%04d.exr", with --frames 1-100x2.
#pragma once

#include <string>
#include <vector>

namespace specden::cli {

/// A file name with one frame number in it, as a printf pattern ("render.%04d.exr").
struct FramePattern {
    std::string normalized;
    /// Frames named inside the pattern itself ("render.1-10#.exr"), else empty.
    std::string framespec;
};

/// True if `name` holds a frame pattern; fills `pattern`. Names without one
/// ("render.exr", "100%.exr") stay plain files. Throws specden::Error for a
/// pattern that cannot be a file name (two frame numbers, a padding over 10
/// digits, or a stray printf conversion).
bool parse_frame_pattern(const std::string& name, FramePattern& pattern);

/// Frame numbers of a --frames value: "7", "1-100", "1-100x2", "100-1", "1-10y3"
/// (the complement of x3) and comma-separated lists of those. Throws
/// specden::Error naming the value when it is malformed or lists more than
/// a million frames.
std::vector<int> parse_frame_list(const std::string& spec);

/// The name of one frame.
std::string frame_file_name(const FramePattern& pattern, int frame);

/// Frames for which files matching `pattern` exist, in order (a chain with a
/// pattern but no --frames runs over what is on disk, as oiiotool does).
std::vector<int> existing_frames(const FramePattern& pattern);

}  // namespace specden::cli
