// SPDX-License-Identifier: Apache-2.0
#include "core/networks/filter_set.h"

#include "core/util/error.h"

#include <algorithm>

namespace specden::core {

namespace {

bool subset(const Features& a, const Features& b) { return both(a, b) == a; }

Features minus(const Features& a, const Features& b)
{
    return {a.color && !b.color,   a.albedo && !b.albedo,     a.normal && !b.normal,
            a.depth && !b.depth,   a.variance && !b.variance, a.history && !b.history};
}

}  // namespace

Features features_present(const InputImages& in)
{
    return {!in.color.empty(), !in.albedo.empty(),   !in.normal.empty(),
            !in.depth.empty(), !in.variance.empty(), !in.history.empty() && !in.history_trust.empty()};
}

std::string aov_list(const Features& f)
{
    std::string s;
    for (const auto& [on, name] : {std::pair{f.albedo, "albedo"}, std::pair{f.normal, "normal"},
                                   std::pair{f.depth, "depth"}, std::pair{f.variance, "variance"},
                                   std::pair{f.history, "history"}})
        if (on) s += (s.empty() ? "" : ", ") + std::string(name);
    return s;
}

FilterSet::FilterSet(std::vector<Model> models, const FilterOptions& options)
{
    // Richest first, so that the first model that fits is the one to run.
    std::stable_sort(models.begin(), models.end(), [](const Model& a, const Model& b) {
        return a.images_needed().channels() > b.images_needed().channels();
    });
    for (size_t i = 0; i < models.size(); ++i)
        for (size_t j = 0; j < i; ++j)
            if (models[i].images_needed() == models[j].images_needed())
                SPECDEN_ERROR(models[i].source(), " and ", models[j].source(), " both take ",
                              models[i].images_needed().to_string(), ": one network per set of inputs");
    for (Model& m : models) m_filters.push_back(std::make_unique<UNetFilter>(std::move(m), options));
}

std::string FilterSet::richest_still() const
{
    for (const auto& f : m_filters)
        if (!f->model().features().history) return f->model().source();
    return m_filters.front()->model().source();
}

FilterSet::Choice FilterSet::choose(const Features& present) const
{
    if (m_filters.empty()) SPECDEN_ERROR("no model loaded");
    const Features richest = m_filters.front()->model().images_needed();
    for (const auto& f : m_filters) {
        const Features needed = f->model().images_needed();
        if (!subset(needed, present)) continue;
        Choice c{f.get(), f->model().source(), minus(richest, present)};
        // The history is no pass of the render: a still frame lacks nothing by lacking it.
        c.missing.history = false;
        if (m_filters.size() > 1) {
            c.why += " (takes colour" + std::string(needed.channels() > 3 ? ", " : "") + aov_list(needed);
            c.why += c.missing.channels() == 0
                         ? ": the richest of " + std::to_string(m_filters.size()) + " models" +
                               (needed == richest ? ")" : " for a frame without a history)")
                         : "; the render has no " + aov_list(c.missing) + ", which " + richest_still() + " would take)";
        }
        return c;
    }
    const UNetFilter& leanest = *m_filters.back();
    SPECDEN_ERROR(leanest.model().source(), " needs ", aov_list(minus(leanest.model().images_needed(), present)),
                  ", which the input lacks");
}

Features FilterSet::required() const
{
    if (m_filters.empty()) return Features{true, false, false, false, false};
    Features f = m_filters.back()->model().images_needed();
    for (const auto& x : m_filters) f = both(f, x->model().images_needed());
    return f;
}

Features FilterSet::wanted() const
{
    Features f{true, false, false, false, false};
    for (const auto& x : m_filters) f = either(f, x->model().images_needed());
    return f;
}

void FilterSet::set_rotate_channels(bool on)
{
    for (auto& f : m_filters) f->set_rotate_channels(on);
}

}  // namespace specden::core
