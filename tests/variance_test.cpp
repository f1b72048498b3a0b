// SPDX-License-Identifier: Apache-2.0
// The variance feature: discovery and conversion, widening a model to it, and the
// per-frame choice between the model with variance and the one without.
#include "core/util/error.h"
#include "core/networks/unet_filter.h"
#include "plugin/steps/prepare.h"
#include "specden/denoise.h"
#include "test_util.h"

#include <OpenImageIO/imagebufalgo.h>
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>

using namespace specden;
namespace fs = std::filesystem;

namespace {

const std::string fixture = std::string(SPECDEN_TEST_DATA) + "/glass64_spp0016.exr";

core::Features with_variance()
{
    core::Features f = core::Features::all();
    f.variance = true;
    return f;
}

}  // namespace

TEST_CASE("variance: the feature is stored by name, and counts three channels after depth")
{
    const core::Features f = core::Features::parse("color,albedo,normal,depth,variance");
    CHECK(f.variance);
    CHECK(f.channels() == 13);
    CHECK(f.to_string() == "color,albedo,normal,depth,variance");
    CHECK(!core::Features::all().variance);
    CHECK_THROWS_WITH_AS(core::Features::parse("color,varience"), doctest::Contains("\"varience\""), Error);
}

TEST_CASE("variance: pbrt's Variance.* is found and turned into the noise of the pixel mean")
{
    OIIO::ImageBuf src(fixture);
    core::Features f = core::Features::all();
    f.variance = true;
    Prepared p = prepare_denoise(src, {}, f, {});
    REQUIRE(p.variance.size() == 64 * 64 * 3);
    CHECK(p.samples_per_pixel == 16);
    CHECK(p.chosen.back().find("variance: Variance.R, Variance.G, Variance.B of ") != std::string::npos);
    CHECK(p.chosen.back().find("over 16 spp") != std::string::npos);
    // sqrt(V / spp), pixel by pixel, against OIIO's own read of the channel.
    float v[3];
    src.getpixel(17, 23, 0, v + 0, 1);
    const int vr = src.spec().channelindex("Variance.R");
    REQUIRE(vr > 0);
    const float raw = src.getchannel(17, 23, 0, vr);
    CHECK(p.variance[(23 * 64 + 17) * 3] == doctest::Approx(std::sqrt(std::max(raw, 0.f) / 16.f)));

    // An explicit spp overrides the attribute: four times the spp halves the noise.
    Aux aux;
    aux.samples_per_pixel = 64;
    Prepared q = prepare_denoise(src, aux, f, {});
    CHECK(q.samples_per_pixel == 64);
    CHECK(q.variance[(23 * 64 + 17) * 3] == doctest::Approx(p.variance[(23 * 64 + 17) * 3] / 2));

    // Optional: absent and not required is no error, required is one naming what was tried.
    OIIO::ImageBuf no_var = OIIO::ImageBufAlgo::channels(src, 10, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9});
    no_var.specmod().channelnames = {"R", "G", "B", "Albedo.R", "Albedo.G", "Albedo.B", "Ns.X", "Ns.Y", "Ns.Z", "P.Z"};
    CHECK(prepare_denoise(no_var, {}, core::Features::all(), {}, false, with_variance()).variance.empty());
    CHECK_THROWS_WITH_AS(prepare_denoise(no_var, {}, f, {}), doctest::Contains("no variance channels (tried \"Variance.R"),
                         Error);

    // Without samplesPerPixel the conversion cannot be made: say so, and how to fix it.
    const std::string no_spp_path = (fs::temp_directory_path() / "specden_no_spp.exr").string();
    {
        OIIO::ImageBuf copy;
        OIIO::ImageBufAlgo::copy(copy, src);
        copy.specmod().erase_attribute("samplesPerPixel");
        REQUIRE(copy.write(no_spp_path));
    }
    OIIO::ImageBuf no_spp(no_spp_path);
    CHECK_THROWS_WITH_AS(prepare_denoise(no_spp, {}, f, {}),
                         doctest::Contains((no_spp_path + ": no samplesPerPixel").c_str()), Error);
    fs::remove(no_spp_path);
}

TEST_CASE("variance: a model widened to the feature computes what the model did, whatever the variance")
{
    const core::Model plain = core::Model::untrained(core::UNetDesc::fast(), core::Features::all(),
                                                     core::TransferKind::PU, 9);
    const core::Model wide = plain.with_features(with_variance());
    CHECK(wide.features().variance);
    CHECK(wide.weights().meta("provenance").find("variance new, weighted 0") != std::string::npos);
    const int w = 32, h = 32;
    test::RandomImages images(w, h, 3.f);
    const std::vector<float>& color = images.color;
    const core::InputImages in = images.views(true);
    core::FilterOptions fo;
    fo.precision = core::Precision::FP32;
    std::vector<float> a(color.size()), b(color.size());
    core::UNetFilter(plain, fo).execute(in, core::ImageView::packed(a.data(), w, h, 3));
    core::UNetFilter(wide, fo).execute(in, core::ImageView::packed(b.data(), w, h, 3));
    for (size_t i = 0; i < a.size(); ++i) REQUIRE(b[i] == doctest::Approx(a[i]).epsilon(1e-5));

    // Widening a colour-only model to albedo puts the old weights on colour.
    const core::Model colour_only = core::Model::untrained(core::UNetDesc::fast(), core::Features{},
                                                           core::TransferKind::PU, 9);
    const core::Model with_albedo = colour_only.with_features(core::Features{true, true, false, false});
    std::vector<float> c(color.size()), d(color.size());
    core::UNetFilter(colour_only, fo).execute(in, core::ImageView::packed(c.data(), w, h, 3));
    core::UNetFilter(with_albedo, fo).execute(in, core::ImageView::packed(d.data(), w, h, 3));
    for (size_t i = 0; i < c.size(); ++i) REQUIRE(d[i] == doctest::Approx(c[i]).epsilon(1e-5));

    // Dropping a feature takes its weights away and keeps the others where they were:
    // narrowed back, both widened models are the models they came from.
    for (const auto& [narrowed, original] :
         {std::pair{wide.with_features(core::Features::all()), &plain},
          std::pair{with_albedo.with_features(core::Features{}), &colour_only}}) {
        CHECK(narrowed.features() == original->features());
        CHECK(narrowed.weights().meta("provenance").find("dropped") != std::string::npos);
        for (const auto& entry : original->weights().tensors) {
            // Not a structured binding: clang refuses one captured by CAPTURE's lambda.
            const std::string& key = entry.first;
            CAPTURE(key);
            REQUIRE(narrowed.weights().tensors.at(key).shape == entry.second.shape);
            CHECK(narrowed.weights().tensors.at(key).values == entry.second.values);
        }
    }
    CHECK_THROWS_WITH_AS(wide.with_features(core::Features{false, true, false, false}),
                         doctest::Contains("lack colour"), Error);

    // The variance input is read: after a change of its weights it changes the output.
    core::Weights changed = wide.weights();
    auto& k = changed.tensors.at("enc_conv0.weight");
    for (int o = 0; o < k.shape[0]; ++o) k.values[(size_t(o) * k.shape[1] + 12) * 9 + 4] = 0.5f;
    std::vector<float> e(color.size());
    core::UNetFilter(core::Model::from_weights(changed), fo).execute(in, core::ImageView::packed(e.data(), w, h, 3));
    double diff = 0;
    for (size_t i = 0; i < a.size(); ++i) diff = std::max(diff, double(std::abs(e[i] - a[i])));
    CHECK(diff > 1e-3);
}

TEST_CASE("variance: the model with variance runs where the render has it, the plain one elsewhere")
{
    const fs::path dir = fs::temp_directory_path() / "specden_variance_models";
    fs::remove_all(dir);
    fs::create_directories(dir);
    const std::string plain_path = (dir / "srd.safetensors").string(), var_path = (dir / "srd_var.safetensors").string();
    const core::Model plain = core::Model::untrained(core::UNetDesc::fast(), core::Features::all(), core::TransferKind::PU, 3);
    plain.weights().save(plain_path);
    // Not the widened plain model, so that the two give different results.
    core::Model::untrained(core::UNetDesc::fast(), with_variance(), core::TransferKind::PU, 4).weights().save(var_path);

    Options o;
    o.mode = "srd";
    o.model = plain_path;
    o.variance_model = var_path;
    OIIO::ImageBuf src(fixture);
    OIIO::ImageBuf no_var = OIIO::ImageBufAlgo::channels(src, 10, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9});
    Denoiser d(o);
    REQUIRE_MESSAGE(d.ok(), d.error());
    OIIO::ImageBuf a, b;
    Report ra, rb;
    REQUIRE_MESSAGE(d.run(a, src, {}, {}, 0, &ra), a.geterror());
    REQUIRE_MESSAGE(d.run(b, no_var, {}, {}, 0, &rb), b.geterror());
    CHECK(ra.summary.find("srd weights: " + var_path + " (takes colour, albedo, normal, depth, variance: the richest") !=
          std::string::npos);
    CHECK(rb.summary.find("srd weights: " + plain_path + " (takes colour, albedo, normal, depth; the render has no "
                          "variance, which " + var_path + " would take)") != std::string::npos);
    CHECK(ra.missing_inputs.empty());
    CHECK(rb.missing_inputs == std::vector<std::string>{"variance"});

    // Each equals its model run alone.
    Options only_var = o, only_plain = o;
    only_var.model = var_path;
    only_var.variance_model = "none";
    only_plain.variance_model = "none";
    OIIO::ImageBuf a1 = denoise(src, {}, only_var), b1 = denoise(no_var, {}, only_plain);
    const OIIO::ROI rgb(0, 64, 0, 64, 0, 1, 0, 3);
    CHECK(OIIO::ImageBufAlgo::compare(a, a1, 0, 0, rgb).maxerror == 0.0);
    CHECK(OIIO::ImageBufAlgo::compare(b, b1, 0, 0, rgb).maxerror == 0.0);
    CHECK(OIIO::ImageBufAlgo::compare(a, b, 0, 0, rgb).maxerror > 0.0);

    // A "variance model" that does not take variance is refused, naming the file.
    o.variance_model = plain_path;
    Denoiser bad(o);
    CHECK(!bad.ok());
    CHECK(bad.error().find(plain_path + ": the variance model does not take variance") != std::string::npos);
    fs::remove_all(dir);
}
