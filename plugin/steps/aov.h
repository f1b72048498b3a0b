// SPDX-License-Identifier: Apache-2.0
// Finds the colour and auxiliary (AOV) channels in an image by the names renderers write.
#pragma once

#include <OpenImageIO/imagebuf.h>

#include <string>
#include <vector>

namespace specden {

enum class AovKind { Color, Albedo, Normal, Depth, Variance };

const char* name_of(AovKind k);
int channel_count(AovKind k);

/// Channel indices for `kind` in `spec`: the explicit comma-separated `names` if
/// given, else the first complete candidate set (pbrt-v4, Cycles, Arnold, Mitsuba,
/// V-Ray names), looked for inside `layer` ("<layer>.<pass>.<channel>") first and
/// then at the top level. Empty when nothing matches; `tried` lists the candidates.
std::vector<int> find_aov_channels(const OIIO::ImageSpec& spec, AovKind kind,
                                   const std::string& names, std::string* tried = nullptr,
                                   const std::string& layer = {});

/// The render layers of a multilayer EXR that hold colour, as Blender, Nuke and
/// OpenEXR name them: the <layer> of "<layer>.Combined.R/G/B", "<layer>.rgba.*" or
/// "<layer>.beauty.*". "" stands for colour at the top level (R, G, B).
std::vector<std::string> colour_layers(const OIIO::ImageSpec& spec);

/// The layer to read colour and AOVs from: `requested` when given (an error lists
/// the layers if it holds no colour), else the only layer with colour. Several
/// without a request is an error that lists them. `image` names the file.
std::string choose_layer(const OIIO::ImageSpec& spec, const std::string& requested, const std::string& image);

/// All channel names of `spec`, comma separated, for messages.
std::string channel_list(const OIIO::ImageSpec& spec);

}  // namespace specden
