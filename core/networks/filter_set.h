// SPDX-License-Identifier: Apache-2.0
// One network role (the default network, SRd, ...) with weights for several sets of
// inputs, as Open Image Denoise ships weights per set of AOVs: a render with colour
// only, or with albedo but no normal, still gets a network trained for what it has.
#pragma once

#include "core/networks/unet_filter.h"

#include <memory>
#include <string>
#include <vector>

namespace specden::core {

/// The features an input carries: colour, and each AOV whose view is set.
Features features_present(const InputImages& in);

/// "albedo, normal" style list of the features in `f` (colour left out).
std::string aov_list(const Features& f);

class FilterSet {
public:
    /// What a frame runs and why, in words for --info.
    struct Choice {
        UNetFilter* filter = nullptr;
        std::string why;
        /// Features the richest model takes that the frame lacks (empty: nothing to add).
        Features missing{false, false, false, false, false};
    };

    FilterSet() = default;
    /// Throws specden::Error when two models need the same images: the choice would
    /// be arbitrary.
    FilterSet(std::vector<Model> models, const FilterOptions& options);

    bool empty() const { return m_filters.empty(); }
    /// The model that takes the most inputs: the one a full render runs.
    UNetFilter* richest() const { return m_filters.empty() ? nullptr : m_filters.front().get(); }
    /// Every filter, richest first.
    const std::vector<std::unique_ptr<UNetFilter>>& filters() const { return m_filters; }

    /// The model that takes the most of what `present` has, and needs nothing more.
    /// Throws specden::Error naming what the leanest model needs that is missing.
    Choice choose(const Features& present) const;

    /// What every model needs (a frame without it cannot run), and what some model
    /// reads (worth finding when the render has it).
    Features required() const;
    Features wanted() const;

    void set_rotate_channels(bool on);

private:
    /// The source of the richest model that takes no history (a still frame's best).
    std::string richest_still() const;

    std::vector<std::unique_ptr<UNetFilter>> m_filters;
};

}  // namespace specden::core
