// SPDX-License-Identifier: Apache-2.0
// Metrics against values worked out by hand, and the evaluation around them.
#include "core/util/error.h"
#include "core/util/json_fields.h"
#include "core/image/metrics.h"
#include "plugin/cli/eval_command.h"
#include "plugin/eval/eval.h"
#include "plugin/steps/prepare.h"
#include "test_util.h"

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

TEST_CASE("eval: --help is an answer, not an error")
{
    // It printed the help, then failed for want of --ref or --dataset.
    int status = -1;
    CHECK_NOTHROW(status = cli::run_eval({"--help"}));
    CHECK(status == 0);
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
    CHECK(val[0].ref_b_path.empty());
    // A second reference beside ref.exr is found by its documented name, or another.
    std::ofstream(root / "train" / "scene_1012" / "ref_b.exr") << "x";
    std::ofstream(root / "train" / "scene_1013" / "ref_seed2.exr") << "x";
    val = find_eval_cases(root.string(), "1012-1013");
    CHECK(val[0].ref_b_path == (root / "train" / "scene_1012" / "ref_b.exr").string());
    CHECK(val[1].ref_b_path.empty());
    val = find_eval_cases(root.string(), "1012-1013", "ref_seed2.exr");
    CHECK(val[0].ref_b_path.empty());
    CHECK(val[1].ref_b_path == (root / "train" / "scene_1013" / "ref_seed2.exr").string());
    CHECK(find_eval_cases(root.string(), "1012", "").front().ref_b_path.empty());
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

TEST_CASE("metrics: colour shift sees blotches and hue shifts, not speckle")
{
    const int w = 40, h = 32;
    std::vector<float> ref(size_t(w) * h * 3, 0.f);
    for (size_t p = 0; p < ref.size(); p += 3) ref[p] = 120.f;  // grey: Y only
    // A hue shift: U off by 6 everywhere. The blur keeps it: (36 + 0) / 2.
    std::vector<float> shifted = ref;
    for (size_t p = 0; p < shifted.size(); p += 3) shifted[p + 1] = 6.f;
    CHECK(core::colour_shift(shifted, ref, w, h) == doctest::Approx(18.0).epsilon(1e-4));
    // Speckle of the same size, alternating pixel by pixel, averages out: its chroma
    // MSE is the same 18, its colour shift far below.
    std::vector<float> speckle = ref;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) speckle[(size_t(y) * w + x) * 3 + 1] = (x + y) % 2 ? 6.f : -6.f;
    CHECK(0.5 * (core::channel_mse(speckle, ref, 3, 1) + core::channel_mse(speckle, ref, 3, 2)) ==
          doctest::Approx(18.0));
    CHECK(core::colour_shift(speckle, ref, w, h) < 0.05);  // what is left is at the clamped edges
    // Luminance changes are no colour shift.
    std::vector<float> brighter = ref;
    for (size_t p = 0; p < brighter.size(); p += 3) brighter[p] += 30.f;
    CHECK(core::colour_shift(brighter, ref, w, h) == 0.0);
}

TEST_CASE("metrics: detail scores against two noisy references recover the truth's")
{
    const int w = 64, h = 64;
    std::vector<float> truth(size_t(w) * h * 3, 0.f);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) truth[(size_t(y) * w + x) * 3] = ((x / 3 + y / 3) % 2) ? 130.f : 90.f;
    const std::vector<float> na = test::random_values(truth.size(), 11, -40.f, 40.f);
    const std::vector<float> nb = test::random_values(truth.size(), 12, -40.f, 40.f);
    std::vector<float> a = truth, b = truth;
    for (size_t i = 0; i < truth.size(); ++i) a[i] += na[i], b[i] += nb[i];
    // The output is the truth itself: against one noisy reference it looks as if it
    // lost texture and put it in the wrong place; against the truth it keeps all of it.
    const core::DetailScores raw = core::detail_scores(truth, a, w, h, 3, 0);
    const core::DetailScores corrected = core::detail_scores_two_refs(truth, a, b, w, h, 3, 0);
    CHECK(raw.energy_ratio < 0.8);
    CHECK(raw.correlation < 0.9);
    CHECK(corrected.energy_ratio == doctest::Approx(1.0).epsilon(0.08));
    CHECK(corrected.correlation == doctest::Approx(1.0).epsilon(0.05));
    // A blurred output stays below 1 against the truth too.
    const std::vector<float> blurred = core::gaussian_blur(truth, w, h, 3, 1.5);
    CHECK(core::detail_scores_two_refs(blurred, a, b, w, h, 3, 0).energy_ratio < 0.5);
}

namespace {

/// A 3-channel float image of packed linear RGB, with a samplesPerPixel attribute.
OIIO::ImageBuf rgb_image(const std::vector<float>& rgb, int w, int h, int spp)
{
    OIIO::ImageSpec spec(w, h, 3, OIIO::TypeDesc::FLOAT);
    spec.attribute("samplesPerPixel", spp);
    OIIO::ImageBuf buf(spec);
    buf.set_pixels(OIIO::ROI(0, w, 0, h, 0, 1, 0, 3), OIIO::TypeDesc::FLOAT, rgb.data());
    return buf;
}

}  // namespace

TEST_CASE("eval: two independent references estimate the error against the truth")
{
    Options opt;
    opt.model = SPECDEN_TEST_MODEL;
    opt.precision = "fp32";
    auto pipeline = load_pipeline(opt, {true, true, false});
    const std::string dir = SPECDEN_TEST_DATA;
    // The truth: the fixture's reference. Two references with independent,
    // multiplicative noise of equal spread (as two renders of equal spp have).
    std::vector<float> truth(64 * 64 * 3);
    OIIO::ImageBuf ref_file(dir + "/glass64_ref.exr");
    ref_file.get_pixels(OIIO::ROI(0, 64, 0, 64, 0, 1, 0, 3), OIIO::TypeDesc::FLOAT, truth.data());
    auto perturbed = [&](uint32_t seed, float spread) {
        const std::vector<float> n = test::random_values(truth.size(), seed, -spread, spread);
        std::vector<float> v = truth;
        for (size_t i = 0; i < v.size(); ++i) v[i] *= 1.f + n[i];
        return v;
    };
    const OIIO::ImageBuf a = rgb_image(perturbed(21, 0.2f), 64, 64, 512);
    const OIIO::ImageBuf b = rgb_image(perturbed(22, 0.2f), 64, 64, 512);
    const OIIO::ImageBuf exact = rgb_image(truth, 64, 64, 512);
    // A "noisy input" much closer to the truth than either reference (the fixture's
    // AOVs, colour of its own), so that the reference's noise dominates its raw score.
    OIIO::ImageBuf noisy;
    noisy.copy(OIIO::ImageBuf(dir + "/glass64_spp0016.exr"), OIIO::TypeDesc::FLOAT);
    const std::vector<float> close = perturbed(23, 0.06f);
    noisy.set_pixels(OIIO::ROI(0, 64, 0, 64, 0, 1, 0, 3), OIIO::TypeDesc::FLOAT, close.data());

    const std::vector<MetricRow> raw = evaluate(*pipeline, noisy, a);
    CHECK(raw[0].truth.images == 0);
    const std::vector<MetricRow> rows = evaluate(*pipeline, noisy, a, {}, 0, &b);
    const std::vector<MetricRow> against_truth = evaluate(*pipeline, noisy, exact);
    // The raw figures are those against a alone, as without b.
    CHECK(rows[0].mse == raw[0].mse);
    // Mostly the reference's noise in the raw score; the corrected one is the score
    // against the truth (up to a's exposure and the display curve's bend).
    CHECK(rows[0].mse > 3 * against_truth[0].mse);
    CHECK(rows[0].truth.mse == doctest::Approx(against_truth[0].mse).epsilon(0.15));
    CHECK(rows[0].chroma_mse > 3 * against_truth[0].chroma_mse);
    CHECK(rows[0].truth.chroma_mse == doctest::Approx(against_truth[0].chroma_mse).epsilon(0.15));
    for (size_t r : {size_t(0), size_t(1), size_t(2)}) {
        CAPTURE(rows[r].name);
        const MetricRow::Truth& t = rows[r].truth;
        REQUIRE(t.images == 1);
        CHECK(t.mse == doctest::Approx(against_truth[r].mse).epsilon(0.15));
        CHECK(t.luma_mse == doctest::Approx(against_truth[r].luma_mse).epsilon(0.15));
        CHECK(t.raw_mse == rows[r].mse);
        CHECK(t.psnr == doctest::Approx(core::psnr_from_mse(t.mse)));
    }
    for (const MetricRow& r : rows)
        if (r.section == "b") CHECK(r.truth.images == 0);  // built from reference a itself
    // Averaging keeps the truth over the images that have it, and the formats print it.
    const std::vector<MetricRow> mean = average_rows({raw, rows});
    CHECK(mean[0].truth.images == 1);
    CHECK(mean[0].truth.mse == rows[0].truth.mse);
    CHECK(mean[0].colour_shift == doctest::Approx((raw[0].colour_shift + rows[0].colour_shift) / 2));
    const std::vector<EvalGroup> groups{{"16 spp", 2, mean}};
    const std::string md = format_eval(groups, "md");
    CHECK(md.find("against the truth (noise-corrected with a second reference, 1 images)") != std::string::npos);
    CHECK(md.find("| colour shift | shift / input's |") != std::string::npos);
    const core::Json json = core::parse_json(format_eval(groups, "json"), "eval json");
    const double share = json.at(0).at("rows").at(0).at("truth").at("ref_noise_share").at("mse");
    CHECK(share == doctest::Approx(1.0 - rows[0].truth.mse / rows[0].mse).epsilon(1e-3));
    const std::string csv = format_eval(groups, "csv");
    CHECK(csv.find(",truth_mse,") != std::string::npos);
    // A per-scene label has a comma in it: quoted, it stays one field.
    const std::string per_scene = format_eval({{"scene_1012, 16 spp", 1, mean}}, "csv");
    CHECK(per_scene.find("\n\"scene_1012, 16 spp\",1,") != std::string::npos);

    // References of unequal spp (or size) cannot be corrected this way: an error names both.
    std::vector<float> half(32 * 32 * 3, 0.1f);
    const OIIO::ImageBuf b_1024 = rgb_image(truth, 64, 64, 1024), small = rgb_image(half, 32, 32, 512);
    CHECK_THROWS_WITH_AS(evaluate(*pipeline, noisy, a, {}, 0, &b_1024),
                         doctest::Contains("needs two references of equal spp"), Error);
    CHECK_THROWS_WITH_AS(evaluate(*pipeline, noisy, a, {}, 0, &small),
                         doctest::Contains("second reference is 32x32"), Error);
}
