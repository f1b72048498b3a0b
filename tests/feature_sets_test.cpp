// SPDX-License-Identifier: Apache-2.0
// Models per feature set: a render with colour only, or with some AOVs, runs the
// default network's model for what it has, chosen per frame, and says so.
#include "core/util/error.h"
#include "core/networks/filter_set.h"
#include "plugin/cli/chain.h"
#include "plugin/eval/eval.h"
#include "plugin/steps/prepare.h"
#include "specden/denoise.h"

#include <OpenImageIO/imagebufalgo.h>
#include <doctest/doctest.h>

#include <cstdlib>
#include <unistd.h>
#include <filesystem>

using namespace specden;
namespace fs = std::filesystem;

namespace {

const std::string fixture = std::string(SPECDEN_TEST_DATA) + "/glass64_spp0016.exr";

/// A models folder with an untrained default network for each of the shipped sets
/// (found first through $SPECDEN_MODELS while it lives; there is no colour + albedo
/// + depth model, so that input must fall back to colour + albedo).
struct ModelsFolder {
    // One folder per process: ctest runs the cases in parallel.
    fs::path dir = fs::temp_directory_path() / ("specden_feature_sets_" + std::to_string(::getpid()));
    std::string full, normal, albedo, colour;

    ModelsFolder()
    {
        fs::remove_all(dir);
        fs::create_directories(dir);
        full = save("aio", core::Features::all(), 1);
        normal = save("aio_color_albedo_normal", core::Features{true, true, true, false}, 4);
        albedo = save("aio_color_albedo", core::Features{true, true, false, false}, 2);
        colour = save("aio_color", core::Features{}, 3);
        setenv("SPECDEN_MODELS", dir.c_str(), 1);
    }
    ~ModelsFolder()
    {
        unsetenv("SPECDEN_MODELS");
        fs::remove_all(dir);
    }
    std::string save(const std::string& name, const core::Features& f, uint32_t seed) const
    {
        const std::string path = (dir / (name + ".safetensors")).string();
        core::Model::untrained(core::UNetDesc::fast(), f, core::TransferKind::PU, seed).weights().save(path);
        return path;
    }
};

Options fp32()
{
    Options o;
    o.precision = "fp32";
    return o;
}

/// The fixture's channels `order`: 0-2 colour, 3-5 albedo, 6-8 normal, 9 depth.
OIIO::ImageBuf some_channels(const std::vector<int>& order)
{
    const OIIO::ImageBuf src(fixture);
    return OIIO::ImageBufAlgo::channels(src, int(order.size()), order);
}

/// The fixture's first `n` channels: 3 colour, 6 + albedo, 9 + normal, 10 + depth.
OIIO::ImageBuf first_channels(int n)
{
    std::vector<int> order(static_cast<size_t>(n));
    for (int c = 0; c < n; ++c) order[size_t(c)] = c;
    return some_channels(order);
}

double max_difference(const OIIO::ImageBuf& a, const OIIO::ImageBuf& b)
{
    return OIIO::ImageBufAlgo::compare(a, b, 0, 0, OIIO::ROI(0, 64, 0, 64, 0, 1, 0, 3)).maxerror;
}

}  // namespace

TEST_CASE("feature sets: each render runs the richest model it has the AOVs for, and says which")
{
    const ModelsFolder models;
    Denoiser d(fp32());
    REQUIRE_MESSAGE(d.ok(), d.error());
    // A host asks for every AOV some model reads.
    CHECK(d.inputs() == std::vector<std::string>{"albedo", "normal", "depth"});

    struct Case {
        std::vector<int> channels;
        std::string model;
        std::vector<std::string> missing;
    };
    for (const Case& c : {Case{{0, 1, 2, 3, 4, 5, 6, 7, 8, 9}, models.full, {}},
                          Case{{0, 1, 2, 3, 4, 5, 6, 7, 8}, models.normal, {"depth"}},
                          Case{{0, 1, 2, 3, 4, 5, 9}, models.albedo, {"normal"}},
                          Case{{0, 1, 2, 3, 4, 5}, models.albedo, {"normal", "depth"}},
                          Case{{0, 1, 2, 6, 7, 8, 9}, models.colour, {"albedo"}},
                          Case{{0, 1, 2}, models.colour, {"albedo", "normal", "depth"}}}) {
        CAPTURE(c.channels.size());
        CAPTURE(c.model);
        const OIIO::ImageBuf src = some_channels(c.channels);
        OIIO::ImageBuf out;
        Report report;
        REQUIRE_MESSAGE(d.run(out, src, {}, {}, 0, &report), out.geterror());
        CAPTURE(report.summary);
        CHECK(report.summary.find("single weights: " + c.model + " (takes colour") != std::string::npos);
        CHECK(report.missing_inputs == c.missing);
        if (!c.missing.empty())
            CHECK(report.summary.find("which " + models.full + " would take") != std::string::npos);
        // The same as that model named alone.
        Options alone = fp32();
        alone.single_model = c.model;
        const OIIO::ImageBuf expected = denoise(src, {}, alone);
        REQUIRE_MESSAGE(!expected.has_error(), expected.geterror());
        CHECK(max_difference(out, expected) == 0.0);
    }
}

TEST_CASE("feature sets: the colour-only model keeps a grey render grey, by the rotation average")
{
    const ModelsFolder models;
    // Weights scaled down, so that the untrained outputs stay in a range where the
    // average's float rounding is small against the pixel.
    core::Weights small = core::Model::load(models.colour).weights();
    for (auto& [key, t] : small.tensors)
        for (float& v : t.values) v *= 0.25f;
    small.save(models.colour);
    // Green in all three channels: a grey render with the fixture's noise.
    const OIIO::ImageBuf src =
        OIIO::ImageBufAlgo::channels(OIIO::ImageBuf(fixture), 3, {1, 1, 1}, {}, {"R", "G", "B"});
    OIIO::ImageBuf out;
    Report report;
    REQUIRE_MESSAGE(denoise(out, src, {}, fp32(), {}, 0, &report), out.geterror());
    CHECK(report.summary.find("single weights: " + models.colour) != std::string::npos);
    CHECK(report.summary.find("averaged over 3 rotations") != std::string::npos);
    double spread = 0, largest = 0;
    for (OIIO::ImageBuf::ConstIterator<float> it(out); !it.done(); ++it) {
        const double hi = std::max({it[0], it[1], it[2]}), lo = std::min({it[0], it[1], it[2]});
        spread = std::max(spread, hi - lo);
        largest = std::max({largest, std::abs(hi), std::abs(lo)});
    }
    REQUIRE(largest > 0);
    CHECK(spread <= 1e-6 * largest);
}

TEST_CASE("feature sets: an AOV the caller names must be there, and a named model runs alone")
{
    const ModelsFolder models;
    // Named channels that the render lacks are an error, not a quiet fallback.
    Aux aux;
    aux.albedo_channels = "Albedo.R,Albedo.G,Albedo.B";
    OIIO::ImageBuf dst;
    CHECK_FALSE(denoise(dst, first_channels(3), aux, fp32()));
    CHECK(dst.geterror().find("Albedo.R") != std::string::npos);
    // A model named by the caller is the only one: colour alone is then refused.
    Options named = fp32();
    named.single_model = models.full;
    CHECK_FALSE(denoise(dst, first_channels(3), {}, named));
    CHECK(dst.geterror().find("no albedo channels") != std::string::npos);
    // Two models for the same inputs would make the choice arbitrary.
    core::FilterOptions fo;
    std::vector<core::Model> twins{core::Model::load(models.colour), core::Model::load(models.colour)};
    CHECK_THROWS_WITH_AS(core::FilterSet(std::move(twins), fo), doctest::Contains("both take color"), Error);
}

TEST_CASE("feature sets: eval gives each model its row, on the input cut to what it takes")
{
    const ModelsFolder models;
    Options o = fp32();
    auto pipeline = load_pipeline(o, {true, true, true});
    const std::vector<MetricRow> rows =
        evaluate(*pipeline, OIIO::ImageBuf(fixture), OIIO::ImageBuf(std::string(SPECDEN_TEST_DATA) + "/glass64_ref.exr"));
    REQUIRE(rows.size() > 7);
    CHECK(rows[4].name == "all-in-one");
    CHECK(rows[5].name == "all-in-one, colour + albedo + normal");
    CHECK(rows[6].name == "all-in-one, colour + albedo");
    CHECK(rows[7].name == "all-in-one, colour only");
    // Different weights, different results.
    CHECK(rows[5].mse != rows[4].mse);
    CHECK(rows[6].mse != rows[5].mse);
    CHECK(rows[7].mse != rows[6].mse);

    // The colour-only row is the colour-only model on the colour alone.
    Options alone = fp32();
    alone.single_model = models.colour;
    const OIIO::ImageBuf out = denoise(first_channels(3), {}, alone);
    const MetricRow direct =
        measure_image("colour only", out, OIIO::ImageBuf(std::string(SPECDEN_TEST_DATA) + "/glass64_ref.exr"),
                      pipeline->config());
    CHECK(direct.mse == doctest::Approx(rows[7].mse).epsilon(1e-6));
}

TEST_CASE("feature sets: the command denoises a colour-only file by default, with a note on what was missing")
{
    const ModelsFolder models;
    const fs::path in = models.dir / "colour_only.exr", out = models.dir / "colour_only_out.exr";
    REQUIRE(first_channels(3).write(in.string()));
    cli::RunStats stats;
    CHECK(cli::run_chain({in.string(), "--denoise:precision=fp32", "-o", out.string()}, &stats) == 0);
    CHECK(fs::exists(out));
    REQUIRE(stats.warnings.size() == 1);
    CHECK(stats.warnings[0].find(in.string() + ": no albedo, normal, depth channels") != std::string::npos);
    // The full render: no note.
    const fs::path full = models.dir / "full.exr";
    REQUIRE(first_channels(10).write(full.string()));
    CHECK(cli::run_chain({full.string(), "--denoise:precision=fp32", "-o", out.string()}, &stats) == 0);
    CHECK(stats.warnings.empty());
}
