// SPDX-License-Identifier: Apache-2.0
#include "plugin/pipeline/roles.h"

#include "core/util/error.h"

namespace specden::pipeline {

namespace {

/// The preview paints more colour than the others (1.6x / 2.2x the noisy input's colour
/// shift at 16 / 64 spp on the six held-out scenes with two references), so its anchor
/// may move it further: gains bounded at 1.5 end at 0.62x / 0.87x the input's, the
/// default bounds at 0.75x / 1.06x (docs/results.md).
core::ColourAnchor preview_anchor()
{
    core::ColourAnchor a;
    a.max_gain = 1.5f;
    a.max_luminance_gain = 1.5f;
    return a;
}

}  // namespace

const std::array<RoleInfo, role_count>& roles()
{
    static const std::array<RoleInfo, role_count> table = {{
        {Role::Colour, "srd", "srd", {}, true, core::ColourAnchor{}},
        {Role::Luminance, "mc", "mc", {}, true, core::ColourAnchor{}},
        {Role::AllInOne, "single", "aio", {"aio_color_albedo_normal", "aio_color_albedo", "aio_color"}, true,
         core::ColourAnchor{}},
        {Role::Preview, "fast", "fast", {}, false, preview_anchor()},
    }};
    return table;
}

const RoleInfo& info(Role r)
{
    // The table is indexed by role: its rows are in the enum's order.
    const RoleInfo& row = roles()[size_t(r)];
    if (row.role != r) SPECDEN_ERROR("role table out of order at ", int(r));
    return row;
}

PerRole<RoleOptions> default_role_options()
{
    PerRole<RoleOptions> o;
    // Symmetry off, as FilterOptions has it: the library call turns each role's on from its
    // row (load_pipeline), and a caller that builds a pipeline itself chooses.
    for (const RoleInfo& r : roles()) o[r.role] = {false, r.anchor};
    return o;
}

}  // namespace specden::pipeline
