// SPDX-License-Identifier: Apache-2.0
// Which auxiliary features a network takes, and the channel order of its input.
#pragma once

#include <string>

namespace specden::core {

/// Input channel order: colour (3), albedo (3), normal (3), depth (1).
struct Features {
    bool color = true;
    bool albedo = false;
    bool normal = false;
    bool depth = false;

    int channels() const { return 3 * color + 3 * albedo + 3 * normal + depth; }
    /// "color,albedo,normal,depth" style, the form stored in weights metadata.
    std::string to_string() const;
    /// Throws specden::Error naming an unknown feature.
    static Features parse(const std::string& text);
    static Features all() { return {true, true, true, true}; }

    bool operator==(const Features& o) const
    {
        return color == o.color && albedo == o.albedo && normal == o.normal && depth == o.depth;
    }
};

}  // namespace specden::core
