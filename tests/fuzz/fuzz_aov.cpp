// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: AOV, layer and spectral band discovery on arbitrary channel names. The input
// is newline-separated channel names; the last line is also tried as an explicit
// channel override (":albedoch=..."), as a user would type it.
#include "core/util/error.h"
#include "plugin/steps/aov.h"
#include "plugin/steps/spectral_layout.h"

#include <OpenImageIO/strutil.h>

#include <cstddef>
#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
    const std::string text(reinterpret_cast<const char*>(data), size);
    std::vector<std::string> names;
    for (auto n : OIIO::Strutil::splits(text, "\n", 256))
        names.emplace_back(n);
    if (names.empty()) return 0;
    OIIO::ImageSpec spec(4, 4, int(names.size()), OIIO::TypeDesc::FLOAT);
    spec.channelnames = names;
    const std::string override_names = names.back();
    for (auto kind : {specden::AovKind::Color, specden::AovKind::Albedo, specden::AovKind::Normal,
                      specden::AovKind::Depth}) {
        try {
            std::string tried;
            const std::vector<int> found = specden::find_aov_channels(spec, kind, "", &tried);
            for (int c : found)
                if (c < 0 || c >= spec.nchannels) __builtin_trap();  // an index outside the image
            for (int c : specden::find_aov_channels(spec, kind, override_names))
                if (c < 0 || c >= spec.nchannels) __builtin_trap();
        } catch (const specden::Error&) {
        }
    }
    (void)specden::channel_list(spec);
    // Layer discovery, and choosing one by a name from the input.
    for (const std::string& layer : specden::colour_layers(spec))
        if (specden::find_aov_channels(spec, specden::AovKind::Color, "", nullptr, layer).size() != 3)
            __builtin_trap();  // a layer that was reported must hold colour
    try {
        specden::choose_layer(spec, override_names, "fuzz.exr");
    } catch (const specden::Error&) {
    }
    // The spectral layout's bands: a malformed name is an Error, never a crash, and every
    // band found is a channel of the image with a positive wavelength, in order.
    try {
        const specden::SpectralLayout layout = specden::find_spectral_layout(spec);
        double last = 0;
        for (const specden::SpectralBand& b : layout.bands) {
            if (b.channel < 0 || b.channel >= spec.nchannels || !(b.wavelength_nm > last)) __builtin_trap();
            last = b.wavelength_nm;
        }
    } catch (const specden::Error&) {
    }
    return 0;
}
