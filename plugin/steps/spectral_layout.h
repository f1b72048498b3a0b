// SPDX-License-Identifier: Apache-2.0
// The OpenEXR layout for spectral images of Fichet, Pacanowski and Wilkie (JCGT 2021), as
// pbrt-v4's spectral film, ART and colour-science write it: emissive bands S0.<quantity>
// (S1-S3 their polarisation), reflective bands T.<quantity>, with the attributes
// spectralLayoutVersion and emissiveUnits. A quantity is a number with a comma for the
// decimal point (a '.' would start a layer), an optional exponent, an SI prefix and m or Hz:
// "S0.550,5nm", "S0.5,505e2nm", "S0.0,5505um", "S0.544,6THz".
#pragma once

#include <OpenImageIO/imagebuf.h>

#include <string>
#include <string_view>
#include <vector>

namespace specden {

/// One emissive band: its channel in the image and its wavelength.
struct SpectralBand {
    int channel = -1;
    double wavelength_nm = 0;
};

struct SpectralLayout {
    /// The S0 bands, by increasing wavelength (an EXR stores channels by name, so the
    /// file's order carries no meaning).
    std::vector<SpectralBand> bands;
    /// Channels of the layout that are left as they are: polarisation (S1-S3) and
    /// reflective (T.*) bands.
    std::vector<std::string> passed_through;
    std::string version;         ///< spectralLayoutVersion ("" when absent)
    std::string emissive_units;  ///< emissiveUnits ("" when absent)

    bool empty() const { return bands.empty(); }
    /// "16 emissive bands (S0) from 374.7 to 815.3 nm" and what is passed through.
    std::string summary() const;
};

/// The wavelength in nm of a quantity of the layout ("550,5nm", "544,6THz"); throws
/// specden::Error naming `text` when it is not one.
double spectral_quantity_nm(std::string_view text);

/// The layout's bands in `spec`, empty when it has none. Throws specden::Error naming
/// the channel for a malformed band name, and for two bands of the same wavelength.
SpectralLayout find_spectral_layout(const OIIO::ImageSpec& spec);

}  // namespace specden
