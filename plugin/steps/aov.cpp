// SPDX-License-Identifier: Apache-2.0
#include "plugin/steps/aov.h"

#include "core/util/error.h"

#include <OpenImageIO/strutil.h>

#include <algorithm>

namespace specden {

namespace {

// Candidate channel sets, most specific first. pbrt-v4 writes Albedo.*, Ns.*, P.Z;
// Cycles writes "Denoising Albedo.*", "Denoising Normal.*", "Denoising Depth.Z";
// Arnold and V-Ray use N, Z and their own albedo names; Mitsuba uses albedo, nn.
const std::vector<std::vector<std::string>>& candidates(AovKind k)
{
    static const std::vector<std::vector<std::string>> color = {
        {"R", "G", "B"}, {"rgba.R", "rgba.G", "rgba.B"}, {"Combined.R", "Combined.G", "Combined.B"},
        {"beauty.R", "beauty.G", "beauty.B"}};
    static const std::vector<std::vector<std::string>> albedo = {
        {"Albedo.R", "Albedo.G", "Albedo.B"},
        {"albedo.R", "albedo.G", "albedo.B"},
        {"Denoising Albedo.R", "Denoising Albedo.G", "Denoising Albedo.B"},
        {"diffuse_albedo.R", "diffuse_albedo.G", "diffuse_albedo.B"},
        {"VRayDiffuseFilter.R", "VRayDiffuseFilter.G", "VRayDiffuseFilter.B"}};
    static const std::vector<std::vector<std::string>> normal = {
        {"Ns.X", "Ns.Y", "Ns.Z"},
        {"N.X", "N.Y", "N.Z"},
        {"Normal.X", "Normal.Y", "Normal.Z"},
        {"normal.X", "normal.Y", "normal.Z"},
        {"Denoising Normal.X", "Denoising Normal.Y", "Denoising Normal.Z"},
        {"nn.X", "nn.Y", "nn.Z"},
        {"N.R", "N.G", "N.B"},
        {"VRayNormals.X", "VRayNormals.Y", "VRayNormals.Z"}};
    static const std::vector<std::vector<std::string>> depth = {
        {"P.Z"}, {"Z"}, {"depth.Z"}, {"Depth.Z"}, {"depth"}, {"Denoising Depth.Z"}, {"Depth.V"},
        {"VRayZDepth.Z"}};
    // pbrt-v4 writes its per-sample variance estimate as Variance.R/G/B, in CIE XYZ.
    static const std::vector<std::vector<std::string>> variance = {
        {"Variance.R", "Variance.G", "Variance.B"},
        {"variance.R", "variance.G", "variance.B"},
        {"Variance.X", "Variance.Y", "Variance.Z"}};
    switch (k) {
    case AovKind::Color: return color;
    case AovKind::Variance: return variance;
    case AovKind::Albedo: return albedo;
    case AovKind::Normal: return normal;
    case AovKind::Depth: return depth;
    }
    return color;
}

}  // namespace

const char* name_of(AovKind k)
{
    switch (k) {
    case AovKind::Color: return "colour";
    case AovKind::Albedo: return "albedo";
    case AovKind::Normal: return "normal";
    case AovKind::Depth: return "depth";
    case AovKind::Variance: return "variance";
    }
    return "?";
}

int channel_count(AovKind k) { return k == AovKind::Depth ? 1 : 3; }

std::string channel_list(const OIIO::ImageSpec& spec)
{
    std::string s;
    for (int c = 0; c < spec.nchannels; ++c)
        s += (c ? ", " : "") + std::string(spec.channel_name(c));
    return s;
}

std::vector<int> find_aov_channels(const OIIO::ImageSpec& spec, AovKind kind,
                                   const std::string& names, std::string* tried, const std::string& layer)
{
    std::vector<std::vector<std::string>> sets;
    if (!names.empty()) {
        std::vector<std::string> explicit_set;
        for (auto n : OIIO::Strutil::splits(names, ","))
            explicit_set.push_back(std::string(OIIO::Strutil::strip(n)));
        if (int(explicit_set.size()) != channel_count(kind))
            SPECDEN_ERROR(name_of(kind), " channels \"", names, "\": expected ",
                          channel_count(kind), " names");
        sets.push_back(explicit_set);
    } else {
        if (!layer.empty())
            for (const auto& set : candidates(kind)) {
                std::vector<std::string> in_layer;
                for (const auto& n : set) in_layer.push_back(layer + "." + n);
                sets.push_back(std::move(in_layer));
            }
        for (const auto& set : candidates(kind)) sets.push_back(set);
    }
    if (tried)
        tried->clear();
    for (const auto& set : sets) {
        std::vector<int> idx;
        for (const auto& n : set) {
            int c = spec.channelindex(n);
            if (c < 0)
                break;
            idx.push_back(c);
        }
        if (idx.size() == set.size())
            return idx;
        if (tried)
            *tried += (tried->empty() ? "\"" : ", \"") + OIIO::Strutil::join(set, ",") + "\"";
    }
    return {};
}

std::vector<std::string> colour_layers(const OIIO::ImageSpec& spec)
{
    std::vector<std::string> layers;
    if (!find_aov_channels(spec, AovKind::Color, "").empty())
        layers.emplace_back();
    // Plain "<layer>.R" is not a layer marker: pbrt's "Albedo.R" would be one.
    for (const char* suffix : {".Combined.R", ".rgba.R", ".beauty.R"})
        for (const auto& name : spec.channelnames) {
            const size_t n = std::char_traits<char>::length(suffix);
            if (name.size() <= n || name.compare(name.size() - n, n, suffix) != 0)
                continue;
            const std::string layer = name.substr(0, name.size() - n);
            if (std::find(layers.begin(), layers.end(), layer) != layers.end())
                continue;
            // The whole colour set must be inside the layer, not at the top level.
            std::vector<int> idx = find_aov_channels(spec, AovKind::Color, "", nullptr, layer);
            if (!idx.empty() && OIIO::Strutil::starts_with(spec.channel_name(idx[0]), layer + "."))
                layers.push_back(layer);
        }
    return layers;
}

std::string choose_layer(const OIIO::ImageSpec& spec, const std::string& requested, const std::string& image)
{
    const std::vector<std::string> layers = colour_layers(spec);
    std::string list;
    for (const auto& l : layers) list += (list.empty() ? "" : ", ") + (l.empty() ? std::string("(top level)") : l);
    if (!requested.empty()) {
        if (std::find(layers.begin(), layers.end(), requested) == layers.end())
            SPECDEN_ERROR(image, ": no layer \"", requested, "\" with colour (layers with colour: ",
                          list.empty() ? "none" : list, ")");
        return requested;
    }
    if (layers.size() > 1)
        SPECDEN_ERROR(image, ": several layers hold colour: ", list,
                      "; choose one with --denoise:inlayer=NAME (Aux::input_layer in C++, layer= in Python)");
    return layers.empty() ? std::string() : layers[0];
}

}  // namespace specden
