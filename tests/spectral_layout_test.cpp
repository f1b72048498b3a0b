// SPDX-License-Identifier: Apache-2.0
// Reading the spectral layout of Fichet et al. 2021 (pbrt-v4's spectral film): band names
// and their wavelengths, and the errors of a malformed layout, on hand-made images.
#include "core/util/error.h"
#include "plugin/steps/spectral_layout.h"
#include "specden/denoise.h"

#include <OpenImageIO/imagebufalgo.h>
#include <doctest/doctest.h>

#include <cmath>
#include <string>
#include <vector>

using namespace specden;

namespace {

/// A w x h float image with R, G, B first, then `extra` channels; every value 0.2.
OIIO::ImageBuf image_with(const std::vector<std::string>& extra, int w = 16, int h = 16)
{
    std::vector<std::string> names{"R", "G", "B"};
    names.insert(names.end(), extra.begin(), extra.end());
    OIIO::ImageSpec spec(w, h, int(names.size()), OIIO::TypeDesc::FLOAT);
    spec.channelnames = names;
    OIIO::ImageBuf buf(spec);
    std::vector<float> fill(names.size(), 0.2f);
    OIIO::ImageBufAlgo::fill(buf, fill);
    return buf;
}

}  // namespace

TEST_CASE("spectral: a band's quantity is read in nm, whatever its prefix, exponent or unit")
{
    CHECK(spectral_quantity_nm("550,5nm") == doctest::Approx(550.5));
    CHECK(spectral_quantity_nm("550nm") == doctest::Approx(550));
    CHECK(spectral_quantity_nm("374,688nm") == doctest::Approx(374.688));  // pbrt-v4's "%.3fnm"
    CHECK(spectral_quantity_nm("5,505e2nm") == doctest::Approx(550.5));
    CHECK(spectral_quantity_nm("0,5505um") == doctest::Approx(550.5));
    CHECK(spectral_quantity_nm("5,505e-7m") == doctest::Approx(550.5));
    CHECK(spectral_quantity_nm("544,6THz") == doctest::Approx(299792458.0 / 544.6e12 * 1e9));
    for (const char* bad : {"green", "550", "550xm", "550,5,5nm", "-550nm", "0nm", "5e+nm", "nm"}) {
        CAPTURE(bad);
        const std::string quoted = std::string("\"") + bad + "\"";
        CHECK_THROWS_WITH_AS(spectral_quantity_nm(bad), doctest::Contains(quoted.c_str()), Error);
    }
}

TEST_CASE("spectral: S0 bands are found and ordered by wavelength - S1-S3 and T are left as they are")
{
    // EXR keeps channels by name, so "S0.1000..." comes before "S0.400...": order by wavelength.
    const OIIO::ImageBuf buf = image_with({"S0.1000,000nm", "S0.400,000nm", "S0.550nm", "S1.550nm", "T.550nm", "Albedo.R"});
    OIIO::ImageSpec spec = buf.spec();
    spec.attribute("spectralLayoutVersion", "1.0");
    spec.attribute("emissiveUnits", "W.m^-2.sr^-1");
    const SpectralLayout layout = find_spectral_layout(spec);
    REQUIRE(layout.bands.size() == 3);
    CHECK(layout.bands[0].wavelength_nm == doctest::Approx(400));
    CHECK(layout.bands[0].channel == 4);
    CHECK(layout.bands[1].channel == 5);
    CHECK(layout.bands[2].channel == 3);
    CHECK(layout.passed_through == std::vector<std::string>{"S1.550nm", "T.550nm"});
    CHECK(layout.summary().find("3 emissive bands (S0) from 400.0 to 1000.0 nm, layout version 1.0, in W.m^-2.sr^-1") !=
          std::string::npos);
    CHECK(find_spectral_layout(image_with({"Albedo.R"}).spec()).empty());
}

TEST_CASE("spectral: pbrt-v4's spectral film: 16 buckets over 360-830 nm, bucket centres")
{
    // tests/data/pbrt_spectral_48x32.exr: Film "spectral" with its defaults, 16 spp.
    const OIIO::ImageBuf buf(std::string(SPECDEN_TEST_DATA) + "/pbrt_spectral_48x32.exr");
    const SpectralLayout layout = find_spectral_layout(buf.spec());
    REQUIRE(layout.bands.size() == 16);
    for (size_t i = 0; i < 16; ++i) {
        CAPTURE(i);
        CHECK(layout.bands[i].wavelength_nm == doctest::Approx(360 + (i + 0.5) * (830.0 - 360) / 16).epsilon(1e-5));
        CHECK(layout.bands[i].channel == int(3 + i));
    }
    CHECK(layout.version == "1.0");
    CHECK(layout.emissive_units == "W.m^-2.sr^-1");
}

TEST_CASE("spectral: a malformed band name or two bands of one wavelength are errors naming the channels")
{
    CHECK_THROWS_WITH_AS(find_spectral_layout(image_with({"S0.400nm", "S0.green"}).spec()),
                         doctest::Contains("channel S0.green"), Error);
    CHECK_THROWS_WITH_AS(find_spectral_layout(image_with({"S0.550nm", "S0.550,0nm"}).spec()),
                         doctest::Contains("channels S0.550nm and S0.550,0nm are the same wavelength"), Error);
}

TEST_CASE("spectral: a spectral image says how many bands it found, and with spectral off keeps them as they came")
{
    OIIO::ImageBuf src = image_with({"S0.450,000nm", "S0.550,000nm", "S0.650,000nm"});
    Options o;  // the shipped default, which runs on colour alone: pbrt's spectral film writes no AOVs
    o.spectral = "off";
    Report report;
    OIIO::ImageBuf dst;
    REQUIRE_MESSAGE(denoise(dst, src, {}, o, {}, 0, &report), dst.geterror());
    CHECK(report.summary.find("spectral: 3 emissive bands (S0) from 450.0 to 650.0 nm") != std::string::npos);
    CHECK(report.summary.find("passed through as they came") != std::string::npos);
    REQUIRE(dst.spec().nchannels == 6);
    const auto cmp = OIIO::ImageBufAlgo::compare(OIIO::ImageBufAlgo::channels(dst, 3, {3, 4, 5}),
                                                 OIIO::ImageBufAlgo::channels(src, 3, {3, 4, 5}), 0, 0);
    CHECK(cmp.maxerror == 0.0);
    // A malformed layout fails before any work, with the channel named on dst.
    OIIO::ImageBuf bad = image_with({"S0.450nm", "S0.4x0nm"});
    OIIO::ImageBuf out;
    CHECK_FALSE(denoise(out, bad, {}, o));
    CHECK(out.geterror().find("channel S0.4x0nm") != std::string::npos);
}
