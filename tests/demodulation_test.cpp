// SPDX-License-Identifier: Apache-2.0
// Albedo demodulation: the factor, its inverse, the filter's wiring, the training
// data, and models that demodulate.
#include "core/image/demodulation.h"
#include "core/util/error.h"
#include "core/networks/unet_filter.h"
#include "plugin/train/dataset.h"
#include "specden/denoise.h"
#include "test_util.h"

#include <doctest/doctest.h>

#include <OpenImageIO/imagebufalgo.h>

#include <cmath>
#include <filesystem>

using namespace specden;
namespace fs = std::filesystem;

namespace {

core::Model demodulating(core::Model m)
{
    core::Weights w = m.weights();
    w.metadata["albedo_demodulation"] = "true";
    return core::Model::from_weights(std::move(w));
}

}  // namespace

TEST_CASE("demodulation: remodulate inverts demodulated, with the factor held at the floor")
{
    // Albedos above, at and below the floor, a black texel, and a NaN albedo.
    std::vector<float> color = {0.5f, 2.f, -0.1f, 1.f, 1.f, 1.f, 3.f, 0.25f, 8.f};
    std::vector<float> albedo = {0.5f, 0.8f, 0.25f, 0.05f, 0.01f, 0.f, 1.f, NAN, 0.02f};
    const auto c = core::ImageView::packed(color.data(), 3, 1, 3);
    const auto a = core::ImageView::packed(albedo.data(), 3, 1, 3);
    std::vector<float> d = core::demodulated(c, a);
    CHECK(d[0] == doctest::Approx(1.f));
    CHECK(d[1] == doctest::Approx(2.5f));
    CHECK(d[4] == doctest::Approx(1.f / core::demodulation_floor));  // 0.01 is held at the floor
    CHECK(d[5] == doctest::Approx(1.f / core::demodulation_floor));  // so is black
    CHECK(d[7] == doctest::Approx(0.25f / core::demodulation_floor));  // and NaN
    core::remodulate(core::ImageView::packed(d.data(), 3, 1, 3), a);
    for (size_t i = 0; i < color.size(); ++i)
        CHECK(d[i] == doctest::Approx(color[i]).epsilon(1e-6));

    std::vector<float> small(6);
    CHECK_THROWS_WITH_AS(core::demodulated(c, core::ImageView::packed(small.data(), 2, 1, 3)),
                         doctest::Contains("albedo is 2x1 but colour is 3x1"), Error);
    CHECK_THROWS_WITH_AS(core::demodulated(c, {}), doctest::Contains("no albedo was given"), Error);
}

TEST_CASE("demodulation: a demodulating model denoises colour / albedo and multiplies the result back")
{
    const core::Model plain = core::Model::untrained(core::UNetDesc::srd(), core::Features::all(),
                                                     core::TransferKind::PU, 5);
    const core::Model demod = demodulating(plain);
    CHECK(demod.demodulates());
    CHECK(!plain.demodulates());
    const int w = 48, h = 40;
    test::RandomImages images(w, h, 5.f);
    const std::vector<float>& color = images.color;
    const core::InputImages in = images.views();
    core::FilterOptions fo;
    fo.precision = core::Precision::FP32;

    std::vector<float> got(color.size());
    core::UNetFilter demod_filter(demod, fo);
    const core::FilterReport r = demod_filter.execute(in, core::ImageView::packed(got.data(), w, h, 3));
    CHECK(r.demodulated);
    CHECK(r.summary().find("demodulated by the albedo") != std::string::npos);

    // By hand: the plain network on colour / albedo (exposure from that, as the
    // filter does), then times the albedo.
    std::vector<float> divided = core::demodulated(in.color, in.albedo);
    core::InputImages by_hand = in;
    by_hand.color = core::ImageView::packed(divided.data(), w, h, 3);
    std::vector<float> want(color.size());
    core::UNetFilter plain_filter(plain, fo);
    plain_filter.execute(by_hand, core::ImageView::packed(want.data(), w, h, 3));
    core::remodulate(core::ImageView::packed(want.data(), w, h, 3), in.albedo);
    double max_diff = 0;
    for (size_t i = 0; i < got.size(); ++i)
        max_diff = std::max(max_diff, double(std::abs(got[i] - want[i])));
    CHECK(max_diff < 1e-5);

    // And it is not the plain network's result.
    std::vector<float> undemodulated(color.size());
    plain_filter.execute(in, core::ImageView::packed(undemodulated.data(), w, h, 3));
    double differs = 0;
    for (size_t i = 0; i < got.size(); ++i)
        differs = std::max(differs, double(std::abs(got[i] - undemodulated[i])));
    CHECK(differs > 1e-2);

    // Without an albedo it is an error that says why.
    core::InputImages no_albedo = in;
    no_albedo.albedo = {};
    const core::Model colour_only = demodulating(core::Model::untrained(
        core::UNetDesc::srd(), core::Features{true, false, false, false}, core::TransferKind::PU, 5));
    core::UNetFilter colour_only_filter(colour_only, fo);
    CHECK(colour_only.images_needed().albedo);
    CHECK_THROWS_WITH_AS(colour_only_filter.execute(no_albedo, core::ImageView::packed(got.data(), w, h, 3)),
                         doctest::Contains("demodulates by the albedo"), Error);
}

TEST_CASE("demodulation: the flag travels in the weights file and a bad value names the file")
{
    const fs::path dir = fs::temp_directory_path() / "specden_demod_model";
    fs::remove_all(dir);
    fs::create_directories(dir);
    core::Model m = demodulating(core::Model::untrained(core::UNetDesc::fast(),
                                                        core::Features{true, false, false, false},
                                                        core::TransferKind::PU, 1));
    const std::string path = (dir / "mc_demod.safetensors").string();
    m.weights().save(path);
    CHECK(core::Model::load(path).demodulates());

    // A colour-only network that demodulates asks the host for an albedo.
    Options o;
    o.mode = "mc";
    o.mc_model = path;
    Denoiser d(o);
    REQUIRE_MESSAGE(d.ok(), d.error());
    CHECK(d.inputs() == std::vector<std::string>{"albedo"});
    // and uses the one in the image: pbrt's fixture has Albedo.*.
    OIIO::ImageBuf src(std::string(SPECDEN_TEST_DATA) + "/glass64_spp0016.exr"), dst;
    Report report;
    REQUIRE_MESSAGE(d.run(dst, src, {}, {}, 0, &report), dst.geterror());
    CHECK(report.summary.find("albedo: Albedo.R, Albedo.G, Albedo.B") != std::string::npos);
    CHECK(report.summary.find("demodulated by the albedo") != std::string::npos);

    core::Weights bad = m.weights();
    bad.metadata["albedo_demodulation"] = "yes";
    bad.source = path;
    CHECK_THROWS_WITH_AS(core::Model::from_weights(bad),
                         doctest::Contains((path + ": albedo_demodulation \"yes\"").c_str()), Error);
    fs::remove_all(dir);
}

TEST_CASE("demodulation: training crops hold colour and reference divided by the render's albedo")
{
    const fs::path root = fs::temp_directory_path() / "specden_dataset_demod";
    fs::remove_all(root);
    fs::create_directories(root / "scene_1");
    const fs::path data(SPECDEN_TEST_DATA);
    fs::copy_file(data / "glass64_ref.exr", root / "scene_1" / "ref.exr");
    fs::copy_file(data / "glass64_spp0016.exr", root / "scene_1" / "spp0016.exr");
    DatasetOptions o;
    o.dirs = {root.string()};
    o.grey_scenes = "";
    o.features = core::Features{true, false, false, false};  // albedo read for the division only
    Dataset plain(o);
    o.demodulate = true;
    Dataset demod(o);
    core::train::TrainCrop p, d;
    plain.sample(3, 1, 32, p);
    demod.sample(3, 1, 32, d);
    CHECK(d.albedo.empty());

    // The albedo of the crop, with the same draw: a dataset that takes albedo.
    o.demodulate = false;
    o.features.albedo = true;
    Dataset with_albedo(o);
    core::train::TrainCrop a;
    with_albedo.sample(3, 1, 32, a);
    REQUIRE(a.albedo.size() == p.color.size());
    REQUIRE(d.color.size() == p.color.size());
    int floored = 0;
    for (size_t i = 0; i < p.color.size(); ++i) {
        const float f = core::demodulation_factor(a.albedo[i]);
        floored += f == core::demodulation_floor;
        CHECK(d.color[i] == doctest::Approx(p.color[i] / f).epsilon(1e-5));
        CHECK(d.target[i] == doctest::Approx(p.target[i] / f).epsilon(1e-5));
    }
    CHECK(floored < int(p.color.size()));
    fs::remove_all(root);
}
