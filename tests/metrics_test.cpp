// SPDX-License-Identifier: Apache-2.0
// Metrics against values worked out by hand, and the evaluation around them.
#include "core/error.h"
#include "core/json_fields.h"
#include "core/metrics.h"
#include "plugin/eval.h"
#include "plugin/prepare.h"

#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>

using namespace specden;
namespace fs = std::filesystem;

TEST_CASE("metrics: hand-computed MSE, PSNR, SSIM, display mapping and relative MSE")
{
    const int w = 16, h = 12;
    std::vector<float> a(size_t(w) * h * 3, 100.f), b = a;
    CHECK(core::mse(a, b) == 0.0);
    CHECK(std::isinf(core::psnr_from_mse(core::mse(a, b))));
    CHECK(core::ssim(a, b, w, h, 3) == doctest::Approx(1.0));
    for (float& v : b) v = 110.f;
    CHECK(core::mse(a, b) == doctest::Approx(100.0));
    CHECK(core::psnr_from_mse(100.0) == doctest::Approx(10 * std::log10(255.0 * 255.0 / 100.0)));
    // Constant images: no variance, so SSIM = (2 ma mb + C1) / (ma^2 + mb^2 + C1),
    // C1 = (0.01 * 255)^2 = 6.5025: (22000 + 6.5025) / (22100 + 6.5025).
    CHECK(core::ssim(a, b, w, h, 3) == doctest::Approx(22006.5025 / 22106.5025));
    CHECK_THROWS_AS(core::ssim(a, b, 8, 24, 3), Error);

    // sRGB: 0.5 -> 1.055 * 0.5^(1/2.4) - 0.055 = 0.735357; above 1 clamps; below 0 is 0.
    std::vector<float> lin = {0.25f, 2.f, -1.f};
    std::vector<float> d = core::display_from_linear(core::ImageView::packed(lin.data(), 1, 1, 3), 2.f);
    CHECK(d[0] == doctest::Approx(255 * 0.735357).epsilon(1e-5));
    CHECK(d[1] == doctest::Approx(255.f));
    CHECK(d[2] == 0.f);

    std::vector<float> x = {2, 2, 2}, ref = {1, 1, 1};
    CHECK(core::relative_mse(core::ImageView::packed(x.data(), 1, 1, 3),
                             core::ImageView::packed(ref.data(), 1, 1, 3), 1.f) ==
          doctest::Approx(1.0 / 1.01));
}

TEST_CASE("eval: the reference against itself is exact - rows follow Table 1 - formats print inf")
{
    Options opt;
    opt.model = SPECDEN_TEST_MODEL;
    opt.precision = "fp32";
    auto pipeline = load_pipeline(opt, {true, true, false});
    const std::string ref = std::string(SPECDEN_TEST_DATA) + "/glass64_ref.exr";
    const std::string noisy = std::string(SPECDEN_TEST_DATA) + "/glass64_spp0016.exr";
    std::vector<MetricRow> self = evaluate(*pipeline, OIIO::ImageBuf(ref), OIIO::ImageBuf(ref));
    REQUIRE(self.size() == 9);
    CHECK(self[0].name == "noisy input");
    CHECK(self[0].mse == 0.0);
    CHECK(std::isinf(self[0].psnr));
    CHECK(self[0].ssim == doctest::Approx(1.0));

    std::vector<MetricRow> rows = evaluate(*pipeline, OIIO::ImageBuf(noisy), OIIO::ImageBuf(ref));
    CHECK(rows[0].mse > 0);
    // The pipeline's merge and the (c) swap are the same image.
    CHECK(rows[3].name == "merged");
    CHECK(rows[8].name == "SRd.color + MC.L");
    CHECK(rows[3].mse == rows[8].mse);

    // The reference against itself keeps all its detail, and averaging two images
    // gives each metric's mean (every field, those added later too).
    CHECK(self[0].detail_energy == doctest::Approx(1.0));
    CHECK(self[0].detail_corr == doctest::Approx(1.0));
    const std::vector<MetricRow> both = average_rows({self, rows});
    for (size_t r = 0; r < both.size(); ++r) {
        CAPTURE(both[r].name);
        CHECK(both[r].mse == doctest::Approx((self[r].mse + rows[r].mse) / 2));
        CHECK(both[r].chroma_mse == doctest::Approx((self[r].chroma_mse + rows[r].chroma_mse) / 2));
        CHECK(both[r].detail_energy == doctest::Approx((self[r].detail_energy + rows[r].detail_energy) / 2));
        CHECK(both[r].detail_corr == doctest::Approx((self[r].detail_corr + rows[r].detail_corr) / 2));
        CHECK(both[r].detail_corr <= 1.0);
    }

    std::vector<EvalGroup> groups{{"16 spp", 1, average_rows({self})}};
    const std::string md = format_eval(groups, "md");
    CHECK(md.find("| noisy input | 0.000 | inf | 1.000 |") != std::string::npos);
    const std::string csv = format_eval(groups, "csv");
    CHECK(csv.find("\"noisy input\",0.0000,inf,") != std::string::npos);
    const core::Json json = core::parse_json(format_eval(groups, "json"), "eval json");
    CHECK(json.at(0).at("rows").at(0).at("psnr") == "inf");
    CHECK_THROWS_WITH_AS(format_eval(groups, "xml"), doctest::Contains("unknown format \"xml\""), Error);
}

TEST_CASE("eval: an all-in-one network adds its row after the merge")
{
    Options opt;
    opt.model = opt.single_model = SPECDEN_TEST_MODEL;  // the same weights in both slots
    opt.precision = "fp32";
    auto pipeline = load_pipeline(opt, {true, true, true});
    const std::string dir = SPECDEN_TEST_DATA;
    const std::vector<MetricRow> rows = evaluate(*pipeline, OIIO::ImageBuf(dir + "/glass64_spp0016.exr"),
                                                 OIIO::ImageBuf(dir + "/glass64_ref.exr"));
    REQUIRE(rows.size() == 10);
    CHECK(rows[4].name == "all-in-one");
    CHECK(rows[4].section == "a");
    CHECK(rows[5].name == "GT.color + SRd.L");
    // Same weights, same input: the single network's output is SRd's.
    CHECK(rows[4].mse == rows[1].mse);
    CHECK(rows[4].mse != rows[3].mse);
}

TEST_CASE("eval: dataset folders are discovered, filtered by scene id and grouped by spp")
{
    const fs::path root = fs::temp_directory_path() / "specden_eval_cases";
    fs::remove_all(root);
    for (const char* scene : {"scene_1012", "scene_1013", "scene_2000"}) {
        fs::create_directories(root / "train" / scene);
        for (const char* f : {"ref.exr", "spp0016.exr", "spp0064.exr"})
            std::ofstream(root / "train" / scene / f) << "x";
    }
    fs::create_directories(root / "train" / "no_ref");
    std::ofstream(root / "train" / "no_ref" / "spp0016.exr") << "x";
    CHECK(find_eval_cases(root.string(), "").size() == 6);
    std::vector<EvalCase> val = find_eval_cases(root.string(), "1012-1013");
    REQUIRE(val.size() == 4);
    CHECK(val[0].spp == 16);
    CHECK(val[3].spp == 64);
    CHECK(val[0].scene == "scene_1012");
    CHECK_THROWS_WITH_AS(find_eval_cases(root.string(), "3000"), doctest::Contains("among scenes 3000"),
                         Error);
    CHECK_THROWS_WITH_AS(find_eval_cases(root.string(), "ab"), doctest::Contains("\"ab\""), Error);
    fs::remove_all(root);
}

TEST_CASE("eval: several dataset folders are searched together, and a scene in two of them is an error")
{
    const fs::path root = fs::temp_directory_path() / "specden_eval_folders";
    fs::remove_all(root);
    auto scene = [&](const char* folder, const char* name) {
        fs::create_directories(root / folder / name);
        for (const char* f : {"ref.exr", "spp0016.exr"})
            std::ofstream(root / folder / name / f) << "x";
    };
    scene("shared", "scene_1012");
    scene("shared", "scene_3000");
    scene("own", "scene_5000");
    const std::vector<std::string> both{(root / "shared").string(), (root / "own").string()};
    CHECK(find_eval_cases(both, "").size() == 3);
    // A folder holding none of the selected scenes is fine while another holds some.
    const std::vector<EvalCase> own = find_eval_cases(both, "5000-5999");
    REQUIRE(own.size() == 1);
    CHECK(own[0].scene == "scene_5000");
    CHECK_THROWS_WITH_AS(find_eval_cases(both, "7000"), doctest::Contains("among scenes 7000"), Error);
    CHECK_THROWS_WITH_AS(find_eval_cases({both[0], (root / "missing").string()}, ""),
                         doctest::Contains("missing: not a folder"), Error);
    scene("own", "scene_1012");
    CHECK_THROWS_WITH_AS(find_eval_cases(both, ""), doctest::Contains("scene_1012 is in two datasets"), Error);
    fs::remove_all(root);
}

TEST_CASE("metrics: the detail scores tell kept, blurred, invented and misplaced texture apart")
{
    const int w = 48, h = 40;
    // A fine grid as display luminance in channel 0 of a 3-channel image.
    std::vector<float> grid(size_t(w) * h * 3, 0.f), flat(grid.size(), 100.f);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            grid[(size_t(y) * w + x) * 3] = ((x / 2 + y / 2) % 2) ? 160.f : 40.f;
    const core::DetailScores same = core::detail_scores(grid, grid, w, h, 3, 0);
    CHECK(same.energy_ratio == doctest::Approx(1.0));
    CHECK(same.correlation == doctest::Approx(1.0));
    CHECK(core::detail_scores(flat, grid, w, h, 3, 0).energy_ratio == doctest::Approx(0.0));

    // A 3x3 box blur keeps the layout but loses most of the energy.
    std::vector<float> blurred = grid;
    for (int y = 1; y + 1 < h; ++y)
        for (int x = 1; x + 1 < w; ++x) {
            float s = 0;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) s += grid[(size_t(y + dy) * w + x + dx) * 3];
            blurred[(size_t(y) * w + x) * 3] = s / 9;
        }
    const core::DetailScores blur = core::detail_scores(blurred, grid, w, h, 3, 0);
    CHECK(blur.energy_ratio < 0.5);
    CHECK(blur.correlation > 0.5);  // 0.60: the grid is 2 px, the blur 3 px

    // The grid inverted: all the energy, in the wrong place.
    std::vector<float> inverted = grid;
    for (size_t p = 0; p < inverted.size(); p += 3) inverted[p] = 200.f - grid[p];
    const core::DetailScores inv = core::detail_scores(inverted, grid, w, h, 3, 0);
    CHECK(inv.energy_ratio == doctest::Approx(1.0));
    CHECK(inv.correlation == doctest::Approx(-1.0));

    // Noise on top adds energy the reference does not have.
    std::vector<float> noisy = grid;
    uint32_t state = 1;
    for (size_t p = 0; p < noisy.size(); p += 3) {
        state = state * 1664525u + 1013904223u;
        noisy[p] += float(int(state >> 24) - 128) * 0.5f;
    }
    const core::DetailScores noise = core::detail_scores(noisy, grid, w, h, 3, 0);
    CHECK(noise.energy_ratio > 1.1);
    CHECK(noise.correlation < 0.99);
}
