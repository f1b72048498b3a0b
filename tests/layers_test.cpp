// SPDX-License-Identifier: Apache-2.0
// Layer-prefixed channel names (<layer>.<pass>.<channel>), on real Blender 3.4
// multilayer EXRs kept in tests/data (tests/blender/make_fixtures.py made them).
#include "plugin/steps/aov.h"
#include "specden/denoise.h"

#include <OpenImageIO/imagebufalgo.h>
#include <doctest/doctest.h>

#include <cmath>

using namespace specden;

namespace {

const std::string data = SPECDEN_TEST_DATA;

Options test_options(const std::string& mode = "merged")
{
    Options o;
    o.mode = mode;
    o.model = SPECDEN_TEST_MODEL;
    return o;
}

/// Mean absolute change of three channels between input and output.
double mean_change(const OIIO::ImageBuf& in, const OIIO::ImageBuf& out, const std::string& prefix)
{
    double sum = 0;
    int n = 0;
    for (const char* c : {"R", "G", "B"}) {
        const int ci = in.spec().channelindex(prefix + c), co = out.spec().channelindex(prefix + c);
        REQUIRE(ci >= 0);
        REQUIRE(co >= 0);
        for (OIIO::ImageBuf::ConstIterator<float> a(in), b(out); !a.done(); ++a, ++b) {
            REQUIRE(std::isfinite(b[co]));
            sum += std::abs(double(a[ci]) - double(b[co]));
            ++n;
        }
    }
    return sum / n;
}

}  // namespace

TEST_CASE("layers: colour layers are found by their passes, never by an AOV's name")
{
    OIIO::ImageSpec pbrt(4, 4, 10, OIIO::TypeDesc::FLOAT);
    pbrt.channelnames = {"R", "G", "B", "Albedo.R", "Albedo.G", "Albedo.B", "Ns.X", "Ns.Y", "Ns.Z", "P.Z"};
    CHECK(colour_layers(pbrt) == std::vector<std::string>{""});
    CHECK(choose_layer(pbrt, "", "pbrt.exr").empty());

    const OIIO::ImageBuf two(data + "/blender_two_layers.exr");
    CHECK(colour_layers(two.spec()) == std::vector<std::string>{"Glass", "ViewLayer"});
    CHECK(choose_layer(two.spec(), "Glass", "two.exr") == "Glass");
    CHECK_THROWS_WITH(choose_layer(two.spec(), "", "two.exr"),
                      doctest::Contains("two.exr: several layers hold colour: Glass, ViewLayer; choose one"));
    CHECK_THROWS_WITH(choose_layer(two.spec(), "Nope", "two.exr"),
                      doctest::Contains("no layer \"Nope\" with colour (layers with colour: Glass, ViewLayer)"));
    // Inside a layer, its own passes come first.
    const std::vector<int> albedo = find_aov_channels(two.spec(), AovKind::Albedo, "", nullptr, "ViewLayer");
    REQUIRE(albedo.size() == 3);
    CHECK(two.spec().channel_name(albedo[0]) == "ViewLayer.Denoising Albedo.R");
}

TEST_CASE("layers: a Blender file with one view layer denoises with no channel options")
{
    const OIIO::ImageBuf src(data + "/blender_one_layer.exr");
    OIIO::ImageBuf dst;
    Report report;
    REQUIRE_MESSAGE(denoise(dst, src, {}, test_options(), {}, 0, &report), dst.geterror());
    for (const char* used : {"ViewLayer.Combined.R", "ViewLayer.Denoising Albedo.R", "ViewLayer.Denoising Normal.X",
                             "ViewLayer.Denoising Depth.Z"})
        CHECK(report.summary.find(used) != std::string::npos);
    CHECK(dst.spec().nchannels == src.spec().nchannels);  // the passes are kept
    CHECK(mean_change(src, dst, "ViewLayer.Combined.") > 1e-3);
}

TEST_CASE("layers: with two view layers one is chosen by name, and only it changes")
{
    const OIIO::ImageBuf src(data + "/blender_two_layers.exr");
    OIIO::ImageBuf dst;
    CHECK_FALSE(denoise(dst, src, {}, test_options()));
    CHECK(dst.geterror().find("Glass, ViewLayer") != std::string::npos);

    Aux aux;
    aux.input_layer = "Glass";
    OIIO::ImageBuf glass;
    REQUIRE_MESSAGE(denoise(glass, src, aux, test_options()), glass.geterror());
    CHECK(mean_change(src, glass, "Glass.Combined.") > 1e-3);
    CHECK(mean_change(src, glass, "ViewLayer.Combined.") == 0.0);
}

TEST_CASE("layers: a Blender file without the denoising passes names what is missing and how to get it")
{
    const OIIO::ImageBuf src(data + "/blender_some_aovs.exr");
    OIIO::ImageBuf dst;
    CHECK_FALSE(denoise(dst, src, {}, test_options()));
    const std::string error = dst.geterror();  // geterror() clears it
    CHECK(error.find("no albedo channels") != std::string::npos);
    CHECK(error.find("Denoising Data") != std::string::npos);
    // The secondary denoiser needs colour only, so it still runs.
    OIIO::ImageBuf mc;
    Options o = test_options("mc");
    REQUIRE_MESSAGE(denoise(mc, src, {}, o), mc.geterror());
    CHECK(mean_change(src, mc, "ViewLayer.Combined.") > 1e-3);
}
