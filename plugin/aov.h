// SPDX-License-Identifier: Apache-2.0
// Finds the colour and auxiliary (AOV) channels in an image by the names renderers write.
#pragma once

#include <OpenImageIO/imagebuf.h>

#include <string>
#include <vector>

namespace specden {

enum class AovKind { Color, Albedo, Normal, Depth };

const char* name_of(AovKind k);
int channel_count(AovKind k);

/// Channel indices for `kind` in `spec`: the explicit comma-separated `names` if
/// given, else the first complete candidate set (pbrt-v4, Cycles, Arnold, Mitsuba,
/// V-Ray names). Empty when nothing matches; `tried` lists the candidates.
std::vector<int> find_aov_channels(const OIIO::ImageSpec& spec, AovKind kind,
                                   const std::string& names, std::string* tried = nullptr);

/// All channel names of `spec`, comma separated, for messages.
std::string channel_list(const OIIO::ImageSpec& spec);

}  // namespace specden
