// SPDX-License-Identifier: Apache-2.0
// The networks a pipeline may hold, by what they do: one row each. A mode is a recipe
// over roles (pipeline.cpp), so a new network is a row here, not fields and branches.
#pragma once

#include "core/image/colour_anchor.h"

#include <array>
#include <cstddef>
#include <string>

namespace specden::pipeline {

enum class Role { Colour, Luminance, AllInOne, Preview };
inline constexpr size_t role_count = 4;

/// One row of the role table.
struct RoleInfo {
    Role role;
    /// Its name in reports, progress and errors ("srd", "mc", "single", "fast").
    const char* name;
    /// Its shipped weights' base name in models/, and those for renders with fewer AOVs,
    /// loaded beside them when the user names no weights of their own (richest first).
    const char* shipped;
    std::array<const char*, 3> shipped_feature_sets;
    /// Averaged over the rotations of R, G, B unless told otherwise: true for every role
    /// whose colour reaches the output, false for the preview, whose point is speed.
    bool symmetric_by_default;
    /// The colour anchor's bounds on this role's output.
    core::ColourAnchor anchor;
};

/// Every role, in the order reports list them.
const std::array<RoleInfo, role_count>& roles();
const RoleInfo& info(Role r);

/// A value for each role, indexed by role.
template <class T>
struct PerRole {
    std::array<T, role_count> values{};
    T& operator[](Role r) { return values[size_t(r)]; }
    const T& operator[](Role r) const { return values[size_t(r)]; }
};

/// A role's options in a pipeline.
struct RoleOptions {
    bool symmetric = false;
    core::ColourAnchor anchor;
};
/// Each role's anchor bounds from its row, symmetry off (the library call sets it from
/// the row's symmetric_by_default and the user's choice).
PerRole<RoleOptions> default_role_options();

}  // namespace specden::pipeline
