// SPDX-License-Identifier: Apache-2.0
// Which auxiliary features a network takes, and the channel order of its input.
#pragma once

#include <string>

namespace specden::core {

/// Input channel order: colour (3), albedo (3), normal (3), depth (1), variance (3),
/// history (4).
struct Features {
    bool color = true;
    bool albedo = false;
    bool normal = false;
    bool depth = false;
    /// The noise of the pixel mean, sqrt(per-sample variance / spp), per channel of
    /// the renderer's variance AOV (pbrt-v4 writes it in CIE XYZ). Last, so that a
    /// network without it is a network with it whose extra inputs weigh 0.
    bool variance = false;
    /// A frame of a sequence: the previous frame's output warped to this one (3, as
    /// colour) and how far the warp is trusted there (1, in [0, 1]; 0 where nothing
    /// could be followed). Not an AOV of the render: the temporal step makes it. Last,
    /// so that the temporal network is the still network with 4 more inputs.
    bool history = false;

    int channels() const { return 3 * color + 3 * albedo + 3 * normal + depth + 3 * variance + 4 * history; }
    /// "color,albedo,normal,depth" style, the form stored in weights metadata.
    std::string to_string() const;
    /// Throws specden::Error naming an unknown feature.
    static Features parse(const std::string& text);
    /// Colour, albedo, normal and depth: the AOVs that renderers write (not variance).
    static Features all() { return {true, true, true, true, false}; }

    bool operator==(const Features& o) const
    {
        return color == o.color && albedo == o.albedo && normal == o.normal && depth == o.depth &&
               variance == o.variance && history == o.history;
    }
};

/// The features in either set, and those in both.
inline Features either(const Features& a, const Features& b)
{
    return {a.color || b.color, a.albedo || b.albedo, a.normal || b.normal, a.depth || b.depth,
            a.variance || b.variance, a.history || b.history};
}
inline Features both(const Features& a, const Features& b)
{
    return {a.color && b.color, a.albedo && b.albedo, a.normal && b.normal, a.depth && b.depth,
            a.variance && b.variance, a.history && b.history};
}

}  // namespace specden::core
