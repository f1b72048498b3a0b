// SPDX-License-Identifier: Apache-2.0
#include "plugin/steps/spectral_layout.h"

#include "core/util/error.h"

#include <OpenImageIO/strutil.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <utility>

namespace specden {

namespace {

constexpr double speed_of_light = 299792458.0;  // m/s

/// The SI prefix at the start of `s` and its factor; "da" before "d".
std::pair<size_t, double> prefix(std::string_view s)
{
    static const std::pair<const char*, double> prefixes[] = {
        {"da", 1e1}, {"Y", 1e24}, {"Z", 1e21}, {"E", 1e18}, {"P", 1e15}, {"T", 1e12}, {"G", 1e9},
        {"M", 1e6},  {"k", 1e3},  {"h", 1e2},  {"d", 1e-1}, {"c", 1e-2}, {"m", 1e-3}, {"u", 1e-6},
        {"n", 1e-9}, {"p", 1e-12}, {"f", 1e-15}, {"a", 1e-18}, {"z", 1e-21}, {"y", 1e-24}};
    for (const auto& [name, factor] : prefixes)
        if (OIIO::Strutil::starts_with(s, name)) return {std::string_view(name).size(), factor};
    return {0, 1};
}

}  // namespace

double spectral_quantity_nm(std::string_view text)
{
    auto bad = [&](const char* why) -> double {
        SPECDEN_ERROR("\"", text, "\" is not a wavelength of the spectral layout (", why,
                      "; e.g. 550,5nm or 544,6THz)");
    };
    // The number: digits with at most one comma, then an optional exponent.
    size_t i = 0;
    std::string number;
    bool digits = false, comma = false;
    for (; i < text.size(); ++i) {
        const char c = text[i];
        if (std::isdigit(static_cast<unsigned char>(c))) {
            number += c;
            digits = true;
        } else if (c == ',' && !comma) {
            number += '.';
            comma = true;
        } else {
            break;
        }
    }
    if (!digits) return bad("no number");
    if (i < text.size() && (text[i] == 'e' || text[i] == 'E') && i + 1 < text.size() &&
        (std::isdigit(static_cast<unsigned char>(text[i + 1])) || text[i + 1] == '-' || text[i + 1] == '+')) {
        number += 'e';
        ++i;
        if (text[i] == '-' || text[i] == '+') number += text[i++];
        bool exp_digits = false;
        while (i < text.size() && std::isdigit(static_cast<unsigned char>(text[i]))) {
            number += text[i++];
            exp_digits = true;
        }
        if (!exp_digits) return bad("an exponent without digits");
    }
    const double value = std::strtod(number.c_str(), nullptr);
    const std::string_view rest = text.substr(i);
    // A bare "m" is metres, not the milli prefix: try the unit alone first.
    double factor = 1;
    std::string_view unit = rest;
    if (unit != "m" && unit != "Hz") {
        const auto [n, f] = prefix(rest);
        factor = f;
        unit = rest.substr(n);
    }
    if (unit == "m") {
        const double nm = value * factor * 1e9;
        if (!(nm > 0) || !std::isfinite(nm)) return bad("not a positive wavelength");
        return nm;
    }
    if (unit == "Hz") {
        const double hz = value * factor;
        if (!(hz > 0) || !std::isfinite(hz)) return bad("not a positive frequency");
        return speed_of_light / hz * 1e9;
    }
    return bad(rest.empty() ? "no unit" : "the unit is neither m nor Hz, with an SI prefix");
}

SpectralLayout find_spectral_layout(const OIIO::ImageSpec& spec)
{
    SpectralLayout layout;
    for (int c = 0; c < spec.nchannels; ++c) {
        const std::string& name = spec.channel_name(c);
        if (OIIO::Strutil::starts_with(name, "S0.")) {
            try {
                layout.bands.push_back({c, spectral_quantity_nm(std::string_view(name).substr(3))});
            } catch (const Error& e) {
                SPECDEN_ERROR("channel ", name, ": ", e.what());
            }
        } else if (OIIO::Strutil::starts_with(name, "S1.") || OIIO::Strutil::starts_with(name, "S2.") ||
                   OIIO::Strutil::starts_with(name, "S3.") || OIIO::Strutil::starts_with(name, "T.")) {
            layout.passed_through.push_back(name);
        }
    }
    std::stable_sort(layout.bands.begin(), layout.bands.end(),
                     [](const SpectralBand& a, const SpectralBand& b) { return a.wavelength_nm < b.wavelength_nm; });
    for (size_t i = 1; i < layout.bands.size(); ++i)
        if (std::fabs(layout.bands[i].wavelength_nm - layout.bands[i - 1].wavelength_nm) <=
            1e-9 * layout.bands[i].wavelength_nm)
            SPECDEN_ERROR("channels ", spec.channel_name(layout.bands[i - 1].channel), " and ",
                          spec.channel_name(layout.bands[i].channel), " are the same wavelength (",
                          layout.bands[i].wavelength_nm, " nm)");
    layout.version = spec.get_string_attribute("spectralLayoutVersion");
    layout.emissive_units = spec.get_string_attribute("emissiveUnits");
    return layout;
}

std::string SpectralLayout::summary() const
{
    if (bands.empty()) return {};
    std::string s = OIIO::Strutil::fmt::format("{} emissive bands (S0) from {:.1f} to {:.1f} nm", bands.size(),
                                               bands.front().wavelength_nm, bands.back().wavelength_nm);
    if (!version.empty()) s += ", layout version " + version;
    if (!emissive_units.empty()) s += ", in " + emissive_units;
    if (!passed_through.empty())
        s += OIIO::Strutil::fmt::format("; {} polarisation or reflective channels left as they are",
                                        passed_through.size());
    return s;
}

}  // namespace specden
