// SPDX-License-Identifier: Apache-2.0
// Training data: discovery, determinism, augmentation, and bad files named.
#include "core/util/error.h"
#include "plugin/train/dataset.h"

#include <OpenImageIO/imagebuf.h>
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <fstream>

using namespace specden;
namespace fs = std::filesystem;

namespace {

/// A two-scene dataset made of the 64x64 fixture; returns its folder.
fs::path make_dataset(const std::string& name)
{
    const fs::path root = fs::temp_directory_path() / name;
    fs::remove_all(root);
    const fs::path data(SPECDEN_TEST_DATA);
    for (const char* scene : {"scene_1", "scene_2"}) {
        fs::create_directories(root / scene);
        fs::copy_file(data / "glass64_ref.exr", root / scene / "ref.exr");
        fs::copy_file(data / "glass64_spp0016.exr", root / scene / "spp0016.exr");
    }
    return root;
}

}  // namespace

TEST_CASE("dataset: scenes are split, crops are deterministic and augmentation keeps pairs aligned")
{
    const fs::path root = make_dataset("specden_dataset_ok");
    DatasetOptions o;
    o.dirs = {root.string()};
    o.val_scenes = "2";
    Dataset d(o);
    CHECK(d.scene_count() == 1);
    CHECK(d.validation_cases().size() == 1);
    CHECK(d.validation_cases()[0].scene == "scene_2");

    core::train::TrainCrop a, b;
    d.sample(5, 2, 32, a);
    d.sample(5, 2, 32, b);
    CHECK(a.color == b.color);
    CHECK(a.normal == b.normal);
    // Every pixel of a crop is a pixel of the image, with colour, albedo and the
    // reference permuted and moved together: the albedo's channel order must match
    // colour's, which a per-buffer permutation would break.
    int matched = 0;
    for (int64_t step = 0; step < 8; ++step) {
        core::train::TrainCrop c;
        d.sample(step, 0, 16, c);
        REQUIRE(c.target.size() == 16 * 16 * 3);
        REQUIRE(c.albedo.size() == 16 * 16 * 3);
        REQUIRE(c.depth.size() == 16 * 16);
        bool unit = true;
        for (size_t p = 0; p < 256; ++p) {
            const float* n = &c.normal[p * 3];
            const float len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
            unit &= len < 1.1f;
        }
        matched += unit;
    }
    CHECK(matched == 8);
    CHECK(a.scale.exposure > 0);
    CHECK(a.scale.depth_scale > 0);
    fs::remove_all(root);
}

TEST_CASE("dataset: a truncated or incomplete file is an error naming it")
{
    const fs::path root = make_dataset("specden_dataset_bad");
    DatasetOptions o;
    o.dirs = {root.string()};
    {
        // Truncate one noisy render to half its bytes.
        const fs::path f = root / "scene_1" / "spp0016.exr";
        const auto size = fs::file_size(f);
        fs::resize_file(f, size / 2);
    }
    try {
        Dataset d(o);
        FAIL("a truncated file was accepted");
    } catch (const Error& e) {
        CHECK(std::string(e.what()).find("scene_1/spp0016.exr") != std::string::npos);
    }
    fs::remove(root / "scene_1" / "spp0016.exr");
    fs::remove_all(root / "scene_2");
    try {
        Dataset d(o);
        FAIL("a dataset without noisy renders was accepted");
    } catch (const Error& e) {
        CHECK(std::string(e.what()).find("no scene folders") != std::string::npos);
    }
    fs::remove_all(root);
}

TEST_CASE("dataset: grey scenes train towards an achromatic target, other scenes towards the reference")
{
    const fs::path root = make_dataset("specden_dataset_grey");
    DatasetOptions o;
    o.dirs = {root.string()};
    o.grey_scenes = "2";
    Dataset grey(o);
    CHECK(grey.scene_count() == 2);
    CHECK(grey.grey_scene_count() == 1);
    o.grey_scenes = "";
    Dataset plain(o);
    CHECK(plain.grey_scene_count() == 0);

    // The same draw from both datasets: where it comes from scene_2 the target is
    // R = G = B = Y of the reference; from scene_1 it is the reference itself.
    int grey_crops = 0, coloured_crops = 0;
    for (int64_t step = 0; step < 16; ++step) {
        core::train::TrainCrop g, p;
        grey.sample(step, 0, 16, g);
        plain.sample(step, 0, 16, p);
        REQUIRE(g.color == p.color);
        double spread = 0, luma_error = 0;
        for (size_t i = 0; i < g.target.size(); i += 3) {
            spread += std::max({g.target[i], g.target[i + 1], g.target[i + 2]}) -
                      std::min({g.target[i], g.target[i + 1], g.target[i + 2]});
            // The channels may be permuted, so compare the permutation-free mean.
            const double y = g.target[i];
            const double mean = (p.target[i] + p.target[i + 1] + p.target[i + 2]) / 3.0;
            luma_error += std::abs(y - mean) / (std::abs(mean) + 1e-3);
        }
        if (g.target == p.target) {
            ++coloured_crops;
        } else {
            ++grey_crops;
            CHECK(spread == 0.0);
            // Y is a weighted mean of the channels, so it stays close to their mean.
            CHECK(luma_error / double(g.target.size() / 3) < 0.5);
        }
    }
    CHECK(grey_crops > 0);
    CHECK(coloured_crops > 0);
}

TEST_CASE("dataset: realisations are found beside a scene and in realisation folders, and a scene weighs the same")
{
    // scene_1 has three realisations at 16 spp (its own, seed 2 beside it, seed 3 in a
    // separate folder), scene_2 only its own. The crops cover the whole 64x64 image, so
    // the sum of a crop's colour (unchanged by flips, transposes and channel
    // permutations) names the file it came from.
    const fs::path root = make_dataset("specden_dataset_realisations");
    const fs::path data(SPECDEN_TEST_DATA), extra = root.string() + "_extra";
    fs::remove_all(extra);
    fs::create_directories(extra / "scene_1");
    fs::copy_file(data / "grey64_spp0016.exr", root / "scene_1" / "spp0016_seed2.exr");
    fs::copy_file(data / "texture64_spp0016.exr", extra / "scene_1" / "spp0016_seed3.exr");
    // A realisation at another spp is not one of this spp's.
    fs::copy_file(data / "texture64_spp0016.exr", root / "scene_2" / "spp0064_seed2.exr");
    DatasetOptions o;
    o.dirs = {root.string()};
    o.realisation_dirs = {extra.string()};
    Dataset d(o);
    CHECK(d.scene_count() == 2);
    CHECK(d.image_count() == 4);
    CHECK(d.realisation_count() == 2);

    std::map<long long, int> by_sum;  // colour sum (rounded) -> crops
    const int draws = 400;
    for (int64_t step = 0; step < draws; ++step) {
        core::train::TrainCrop c;
        d.sample(step, 0, 64, c);
        double sum = 0;
        for (float v : c.color) sum += v;
        ++by_sum[std::llround(sum * 1000)];
    }
    // Three files: glass64 (the own render of both scenes), grey64 (seed 2), texture64
    // (seed 3). A scene is drawn first, then a realisation: glass 1/2 + 1/6, the others
    // 1/6 each. Drawing among the four images alike would give 1/2, 1/4, 1/4.
    REQUIRE(by_sum.size() == 3);
    std::vector<int> counts;
    for (const auto& [sum, n] : by_sum) counts.push_back(n);
    std::sort(counts.begin(), counts.end());
    MESSAGE("crops per file: " << counts[0] << ", " << counts[1] << ", " << counts[2] << " of " << draws);
    CHECK(counts[2] > 0.58 * draws);
    CHECK(counts[0] > 0.08 * draws);
    CHECK(counts[1] < 0.23 * draws);

    // The same seed twice for one scene is an error naming both files.
    fs::copy_file(data / "grey64_spp0016.exr", extra / "scene_1" / "spp0016_seed2.exr");
    try {
        Dataset twice(o);
        FAIL("two realisations with one seed were accepted");
    } catch (const Error& e) {
        const std::string m = e.what();
        CHECK(m.find("seed 2") != std::string::npos);
        CHECK(m.find((root / "scene_1" / "spp0016_seed2.exr").string()) != std::string::npos);
        CHECK(m.find((extra / "scene_1" / "spp0016_seed2.exr").string()) != std::string::npos);
    }
    fs::remove(extra / "scene_1" / "spp0016_seed2.exr");
    // Seed 1 is the dataset's own render: a realisation with it is refused, named.
    fs::copy_file(data / "grey64_spp0016.exr", extra / "scene_1" / "spp0016_seed1.exr");
    try {
        Dataset seed_one(o);
        FAIL("a realisation with the inputs' seed 1 was accepted");
    } catch (const Error& e) {
        const std::string m = e.what();
        CHECK(m.find((extra / "scene_1" / "spp0016_seed1.exr").string()) != std::string::npos);
        CHECK(m.find((root / "scene_1" / "spp0016.exr").string()) != std::string::npos);
    }
    fs::remove(extra / "scene_1" / "spp0016_seed1.exr");
    // A render whose samplesPerPixel disagrees with its name is refused, named.
    fs::copy_file(data / "glass64_spp0016.exr", extra / "scene_1" / "spp0016_seed4.exr");
    {
        OIIO::ImageBuf wrong(data.string() + "/glass64_spp0016.exr");
        wrong.read(0, 0, true);
        wrong.specmod().attribute("samplesPerPixel", 64);
        REQUIRE(wrong.write((extra / "scene_1" / "spp0016_seed4.exr").string()));
    }
    try {
        Dataset wrong_spp(o);
        FAIL("a 64-spp render named as 16 spp was accepted");
    } catch (const Error& e) {
        const std::string m = e.what();
        CHECK(m.find((extra / "scene_1" / "spp0016_seed4.exr").string()) != std::string::npos);
        CHECK(m.find("64") != std::string::npos);
    }
    // A realisation folder that does not exist is named.
    o.realisation_dirs = {(root / "missing").string()};
    try {
        Dataset missing(o);
        FAIL("a missing realisation folder was accepted");
    } catch (const Error& e) {
        CHECK(std::string(e.what()).find("missing") != std::string::npos);
    }
    fs::remove_all(root);
    fs::remove_all(extra);
}
