// SPDX-License-Identifier: Apache-2.0
// A grey input stays grey, on the shipped models: users of other denoisers report
// colour invented where the scene has none. Each bound was measured on the shipped
// models and each test also runs an untrained network, which invents colour, to show
// that the bound can fail.
#include "ocio/color_config.h"
#include "plugin/eval/eval.h"
#include "specden/denoise.h"

#include <doctest/doctest.h>

#include <OpenImageIO/imagebufalgo.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

using namespace specden;

namespace {

const std::string data = SPECDEN_TEST_DATA;

/// An untrained srd, whose output colour is arbitrary.
std::string untrained_model()
{
    const std::string path = (std::filesystem::temp_directory_path() / "specden_grey_untrained.safetensors").string();
    core::UNetDesc net = core::UNetDesc::by_name("srd");
    core::Model::untrained(net, core::Features::all(), core::TransferKind::PU, 3).weights().save(path);
    return path;
}

/// `src` with R = G = B = Y in `channels` (RGB names) of every pixel.
void make_grey(OIIO::ImageBuf& buf, const std::string& r, const std::string& g, const std::string& b)
{
    const int cr = buf.spec().channelindex(r), cg = buf.spec().channelindex(g), cb = buf.spec().channelindex(b);
    REQUIRE(cr >= 0);
    for (OIIO::ImageBuf::Iterator<float> it(buf); !it.done(); ++it) {
        const float y = 0.2126f * it[cr] + 0.7152f * it[cg] + 0.0722f * it[cb];
        it[cr] = it[cg] = it[cb] = y;
    }
}

struct Spread {
    double mean = 0, p99 = 0;
};

/// (max - min) / Y of the RGB pixels, over pixels brighter than 1/1000 of the brightest.
Spread channel_spread(const OIIO::ImageBuf& img)
{
    std::vector<double> s;
    double brightest = 0;
    for (OIIO::ImageBuf::ConstIterator<float> it(img); !it.done(); ++it)
        brightest = std::max(brightest, 0.2126 * it[0] + 0.7152 * it[1] + 0.0722 * it[2]);
    for (OIIO::ImageBuf::ConstIterator<float> it(img); !it.done(); ++it) {
        const double y = 0.2126 * it[0] + 0.7152 * it[1] + 0.0722 * it[2];
        if (y > 1e-3 * brightest)
            s.push_back((std::max({it[0], it[1], it[2]}) - std::min({it[0], it[1], it[2]})) / y);
    }
    REQUIRE(!s.empty());
    Spread r;
    for (double v : s) r.mean += v;
    r.mean /= double(s.size());
    std::sort(s.begin(), s.end());
    r.p99 = s[size_t(0.99 * double(s.size() - 1))];
    return r;
}

Options fp32(const std::string& model = {}, int symmetric = -1)
{
    Options o;
    o.precision = "fp32";
    o.model = o.single_model = model;  // SRd's and the default mode's network
    o.symmetric = symmetric;
    return o;
}

}  // namespace

TEST_CASE("grey: an input with R = G = B and a grey albedo comes out with little colour")
{
    OIIO::ImageBuf src(data + "/glass64_spp0016.exr");
    REQUIRE(src.read(0, 0, true, OIIO::TypeDesc::FLOAT));
    make_grey(src, "R", "G", "B");
    make_grey(src, "Albedo.R", "Albedo.G", "Albedo.B");
    REQUIRE(channel_spread(src).mean < 1e-3);  // grey in

    // The default keeps a grey input grey up to float rounding, whatever the
    // weights, and so does the merge: the issue's target is mean 0.01, 99th
    // percentile 0.05.
    OIIO::ImageBuf out;
    REQUIRE_MESSAGE(denoise(out, src, {}, fp32()), out.geterror());
    const Spread shipped = channel_spread(out);
    MESSAGE("R = G = B input: output spread mean ", shipped.mean, ", p99 ", shipped.p99);
    CHECK(shipped.mean < 1e-4);
    CHECK(shipped.p99 < 1e-3);
    Options merged = fp32();
    merged.mode = "merged";
    OIIO::ImageBuf merged_out;
    REQUIRE_MESSAGE(denoise(merged_out, src, {}, merged), merged_out.geterror());
    CHECK(channel_spread(merged_out).mean < 1e-4);
    CHECK(channel_spread(merged_out).p99 < 1e-3);

    // One pass is grey too: the grey gate (core/grey_gate.h) takes the chroma out
    // wherever the input window has none. Without it one pass of the shipped network
    // invented some colour on this dark, glassy crop (mean 0.146, p99 0.50) and an
    // untrained network far more (mean 6.0); grey_gate_test.cpp shows that still.
    OIIO::ImageBuf one_pass;
    REQUIRE(denoise(one_pass, src, {}, fp32({}, 0)));
    MESSAGE("one pass: spread mean ", channel_spread(one_pass).mean, ", p99 ", channel_spread(one_pass).p99);
    CHECK(channel_spread(one_pass).mean < 1e-4);
    CHECK(channel_spread(one_pass).p99 < 1e-3);
    OIIO::ImageBuf invented;
    REQUIRE(denoise(invented, src, {}, fp32(untrained_model(), 0)));
    MESSAGE("untrained, one pass: spread mean ", channel_spread(invented).mean);
    CHECK(channel_spread(invented).mean < 1e-4);
    // (Mode srd: in a merge, pixels where an untrained SRd's luminance is near 0
    // fall back to mc's colour.)
    Options symmetric = fp32(untrained_model(), 1);
    symmetric.mode = "srd";
    OIIO::ImageBuf symmetric_untrained;
    REQUIRE(denoise(symmetric_untrained, src, {}, symmetric));
    CHECK(channel_spread(symmetric_untrained).mean < 1e-4);
}

TEST_CASE("grey: on a crop of a grey scene the output's chroma error is at most 0.1x the noisy input's")
{
    // Scene 2001's exact answer is achromatic: R = G = B = Y of its reference.
    OIIO::ImageBuf noisy(data + "/grey64_spp0016.exr"), ref(data + "/grey64_ref.exr");
    REQUIRE(ref.read(0, 0, true, OIIO::TypeDesc::FLOAT));
    make_grey(ref, "R", "G", "B");
    const ocio::ColorConfig config;
    const double noisy_chroma = measure_image("noisy", noisy, ref, config).chroma_mse;

    auto chroma_ratio = [&](const Options& o) {
        OIIO::ImageBuf out;
        REQUIRE_MESSAGE(denoise(out, noisy, {}, o), out.geterror());
        return measure_image("output", out, ref, config).chroma_mse / noisy_chroma;
    };
    const double shipped = chroma_ratio(fp32());
    Options merged = fp32();
    merged.mode = "merged";
    const double shipped_merged = chroma_ratio(merged);
    MESSAGE("grey crop: output chroma MSE / noisy = ", shipped, " (merged: ", shipped_merged, ")");
    CHECK(shipped <= 0.1);
    CHECK(shipped_merged <= 0.1);
    // The input here is not R = G = B (colour noise), so symmetry alone does not
    // make an untrained network pass.
    CHECK_FALSE(chroma_ratio(fp32(untrained_model())) <= 0.1);
}
