// SPDX-License-Identifier: Apache-2.0
#include "core/networks/features.h"

#include "core/util/error.h"

#include <sstream>

namespace specden::core {

std::string Features::to_string() const
{
    std::string s;
    auto add = [&](bool on, const char* name) {
        if (!on) return;
        if (!s.empty()) s += ',';
        s += name;
    };
    add(color, "color");
    add(albedo, "albedo");
    add(normal, "normal");
    add(depth, "depth");
    add(variance, "variance");
    add(history, "history");
    return s;
}

Features Features::parse(const std::string& text)
{
    Features f{false, false, false, false, false};
    std::stringstream ss(text);
    std::string item;
    while (std::getline(ss, item, ',')) {
        if (item == "color") f.color = true;
        else if (item == "albedo") f.albedo = true;
        else if (item == "normal") f.normal = true;
        else if (item == "depth") f.depth = true;
        else if (item == "variance") f.variance = true;
        else if (item == "history") f.history = true;
        else SPECDEN_ERROR("unknown input feature \"", item,
                           "\" (expected color, albedo, normal, depth, variance, history)");
    }
    if (!f.color)
        SPECDEN_ERROR("input features \"", text, "\" lack \"color\", which every network needs");
    return f;
}

}  // namespace specden::core
