// SPDX-License-Identifier: Apache-2.0
#include "frames.h"

#include "core/util/error.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/strutil.h>

#include <algorithm>
#include <cctype>
#include <regex>

namespace specden::cli {

namespace {

constexpr size_t max_frames = 1000000;

}  // namespace

bool parse_frame_pattern(const std::string& name, FramePattern& pattern)
{
    std::string normalized, framespec;
    if (!OIIO::Filesystem::parse_pattern(name.c_str(), 0, normalized, framespec))
        return false;
    // OIIO normalises the first pattern only and later formats the name with the
    // result, so exactly one integer conversion may be left in it: anything else
    // would be a second frame number or a printf conversion taken from a file name.
    static const std::regex one("[^%]*%0?([0-9]*)d[^%]*");
    std::smatch m;
    if (!std::regex_match(normalized, m, one))
        SPECDEN_ERROR(name, ": a file name may hold one frame number (#, @ or %0Nd) and no other '%'");
    if (m[1].length() > 2 || (m[1].length() > 0 && std::stoi(m[1]) > 10))
        SPECDEN_ERROR(name, ": frame padding of ", m[1].str(), " digits (at most 10)");
    if (normalized.find_first_of("#@") != std::string::npos)
        SPECDEN_ERROR(name, ": a file name may hold one frame number (#, @ or %0Nd)");
    pattern.normalized = normalized;
    pattern.framespec = framespec;
    return true;
}

std::vector<int> parse_frame_list(const std::string& spec)
{
    // Checked here before OIIO expands it: OIIO accepts any text and would
    // allocate whatever range it is given.
    static const std::regex range("(-?[0-9]{1,9})(?:-(-?[0-9]{1,9})(?:([xy])(-?[0-9]{1,9}))?)?");
    size_t count = 0;
    for (auto part : OIIO::Strutil::splits(spec, ",")) {
        std::smatch m;
        const std::string p(part);
        if (!std::regex_match(p, m, range))
            SPECDEN_ERROR("--frames \"", spec, "\": \"", p, "\" is not a frame, a range A-B or a stepped range A-BxN");
        long span = 1;
        if (m[2].matched) span = std::labs(std::stol(m[2]) - std::stol(m[1])) + 1;
        if (m[4].matched && std::stol(m[4]) == 0)
            SPECDEN_ERROR("--frames \"", spec, "\": step 0 in \"", p, "\"");
        count += size_t(span);
        if (count > max_frames)
            SPECDEN_ERROR("--frames \"", spec, "\": more than ", max_frames, " frames");
    }
    std::vector<int> frames;
    if (spec.empty() || !OIIO::Filesystem::enumerate_sequence(spec, frames) || frames.empty())
        SPECDEN_ERROR("--frames \"", spec, "\": no frames");
    return frames;
}

std::string frame_file_name(const FramePattern& pattern, int frame)
{
    std::vector<std::string> names;
    OIIO::Filesystem::enumerate_file_sequence(pattern.normalized, {frame}, names);
    return names.at(0);
}

std::vector<int> existing_frames(const FramePattern& pattern)
{
    std::vector<int> frames;
    std::vector<std::string> names;
    OIIO::Filesystem::scan_for_matching_filenames(pattern.normalized, frames, names);
    std::sort(frames.begin(), frames.end());
    return frames;
}

}  // namespace specden::cli
