// SPDX-License-Identifier: Apache-2.0
// The shipped models on a fixture from a validation scene (never trained on): a
// model change that makes things worse fails here.
#include "plugin/eval/eval.h"
#include "plugin/steps/prepare.h"

#include <doctest/doctest.h>

#include <algorithm>

using namespace specden;

TEST_CASE("models: the shipped models beat the noisy input by the stated margins")
{
    Options opt;
    opt.precision = "fp32";  // figures independent of the CPU's bf16 support
    auto pipeline = load_pipeline(opt, {true, true, true});
    REQUIRE(pipeline->richest(pipeline::Role::Colour)->model().trained());
    REQUIRE(pipeline->richest(pipeline::Role::Luminance)->model().trained());
    REQUIRE(pipeline->richest(pipeline::Role::AllInOne)->model().trained());
    const std::string dir = SPECDEN_TEST_DATA;
    const std::vector<MetricRow> rows = evaluate(*pipeline, OIIO::ImageBuf(dir + "/glass64_spp0016.exr"),
                                                 OIIO::ImageBuf(dir + "/glass64_ref.exr"));
    const MetricRow &noisy = rows[0], &srd = rows[1], &merged = rows[3], &single = rows[4];
    REQUIRE(noisy.name == "noisy input");
    REQUIRE(merged.name == "merged");
    REQUIRE(single.name == "all-in-one");
    MESSAGE("PSNR noisy " << noisy.psnr << ", SRd " << srd.psnr << ", merged " << merged.psnr << ", all-in-one "
                          << single.psnr << "; chroma MSE noisy " << noisy.chroma_mse << ", SRd " << srd.chroma_mse
                          << ", all-in-one " << single.chroma_mse);
    // Margins, measured: the shipped models gain 9.25 dB and 6.5x chroma here; the
    // retrained variants of this session's comparisons (srd stages 4 and 5, mc
    // retrained with either loss) gained 9.0-9.25 dB and 6.3-6.5x. The bounds sit
    // 0.5 dB and 0.8x below the weakest of them, so retraining noise passes and a
    // model that lost a tenth of its gain does not.
    CHECK(merged.psnr - noisy.psnr >= SPECDEN_MIN_PSNR_GAIN_DB);
    CHECK(srd.chroma_mse * SPECDEN_MIN_CHROMA_FACTOR <= noisy.chroma_mse);
    // The default network, by the same bounds.
    CHECK(single.psnr - noisy.psnr >= SPECDEN_MIN_PSNR_GAIN_DB);
    CHECK(single.chroma_mse * SPECDEN_MIN_CHROMA_FACTOR <= noisy.chroma_mse);
}

TEST_CASE("models: against the truth inside the glass sphere, the default does not shift colour more than the noise")
{
    // The glass crop of validation scene 1014 with a second, independent reference
    // (ref_b, seed 8801): the noise-corrected error and the colour shift (chroma MSE
    // after a sigma = 4 px blur) estimate the error against the truth, not against
    // the reference's own speckle. Measured (fp32): the default trained with the mix
    // had MSE 495 and a colour shift 1.13x the noisy input's, worse than the input;
    // the squared-error defaults 430 and 0.918x (stage 7), 436 and 0.930x (stage 8),
    // stage 8 with the colour anchor's colour gains 440 and 0.656x, and with its
    // luminance gain too 358 and 0.634x; stage 9 with it (shipped) 360 and 0.638x.
    // The bounds fail the first, the shift bound the default without its anchor, and
    // the MSE bound the anchor without its luminance gain.
    Options opt;
    opt.precision = "fp32";
    auto pipeline = load_pipeline(opt, {true, true, true});
    const std::string dir = SPECDEN_TEST_DATA;
    const OIIO::ImageBuf ref_b(dir + "/glass64_ref_b.exr");
    const std::vector<MetricRow> rows = evaluate(*pipeline, OIIO::ImageBuf(dir + "/glass64_spp0016.exr"),
                                                 OIIO::ImageBuf(dir + "/glass64_ref.exr"), {}, 0, &ref_b);
    const MetricRow &noisy = rows[0], &single = rows[4];
    REQUIRE(single.name == "all-in-one");
    REQUIRE(single.truth.images == 1);
    const double shift_ratio = single.truth.colour_shift / noisy.truth.colour_shift;
    MESSAGE("glass, against the truth: all-in-one MSE " << single.truth.mse << ", colour shift "
                                                        << single.truth.colour_shift << " = " << shift_ratio
                                                        << "x the noisy input's");
    CHECK(single.truth.mse <= SPECDEN_MAX_GLASS_TRUTH_MSE);
    CHECK(shift_ratio <= SPECDEN_MAX_GLASS_SHIFT_RATIO);
}

TEST_CASE("models: the default output keeps the texture the albedo shows, better than colour alone")
{
    // A grid wall from our own textured validation scene 5001 (never trained on),
    // 16 spp. The high-pass of display luminance (sigma 2 px) against the reference's:
    // energy ratio and correlation, as eval's detail columns.
    Options opt;
    opt.precision = "fp32";
    auto pipeline = load_pipeline(opt, {true, true, true});
    REQUIRE(pipeline->richest(pipeline::Role::AllInOne)->model().trained());
    const std::string dir = SPECDEN_TEST_DATA;
    const std::vector<MetricRow> rows = evaluate(*pipeline, OIIO::ImageBuf(dir + "/texture64_spp0016.exr"),
                                                 OIIO::ImageBuf(dir + "/texture64_ref.exr"));
    const MetricRow &noisy = rows[0], &mc = rows[2], &single = rows[4];
    REQUIRE(mc.name == "MC");
    REQUIRE(single.name == "all-in-one");
    MESSAGE("grid: PSNR noisy " << noisy.psnr << ", all-in-one " << single.psnr << "; detail energy "
                                << single.detail_energy << ", correlation " << single.detail_corr
                                << " (MC, colour only: " << mc.detail_energy << ", " << mc.detail_corr << ")");
    CHECK(single.psnr - noisy.psnr >= SPECDEN_MIN_TEXTURE_PSNR_GAIN_DB);
    CHECK(single.detail_corr >= SPECDEN_MIN_TEXTURE_DETAIL_CORR);
    CHECK(single.detail_energy >= SPECDEN_MIN_TEXTURE_DETAIL_ENERGY);
    // Trained on image-textured scenes, the default keeps far more of it than the
    // networks before them, which the bounds above still pass.
    CHECK(single.psnr - noisy.psnr >= SPECDEN_MIN_DEFAULT_TEXTURE_PSNR_GAIN_DB);
    CHECK(single.detail_energy >= SPECDEN_MIN_DEFAULT_TEXTURE_DETAIL_ENERGY);
    // The secondary denoiser sees colour only. Trained on image-textured scenes it keeps
    // much of the grid too, but clearly less of it than the default that sees the albedo.
    CHECK(single.psnr - mc.psnr >= SPECDEN_MIN_ALBEDO_TEXTURE_ADVANTAGE_DB);
    CHECK(mc.detail_corr + SPECDEN_MIN_ALBEDO_TEXTURE_CORR_ADVANTAGE <= single.detail_corr);
}

TEST_CASE("models: the fast preview denoises the textured grid and the glass crop by its stated margins")
{
    // The preview runs alone, one pass, with its own anchor bounds, so its own margins:
    // the texture it keeps, the chroma noise it removes, and the colour it paints (on the
    // glass crop still above the input's).
    Options opt;
    opt.precision = "fp32";
    auto pipeline = load_pipeline(opt, {true, true, false, true});  // eval runs SRd and MC too
    REQUIRE(pipeline->richest(pipeline::Role::Preview));
    REQUIRE(pipeline->richest(pipeline::Role::Preview)->model().trained());
    const std::string dir = SPECDEN_TEST_DATA;
    for (const std::string crop : {"texture64", "glass64"}) {
        CAPTURE(crop);
        const std::vector<MetricRow> rows = evaluate(*pipeline, OIIO::ImageBuf(dir + "/" + crop + "_spp0016.exr"),
                                                     OIIO::ImageBuf(dir + "/" + crop + "_ref.exr"));
        const MetricRow& noisy = rows.front();
        REQUIRE(noisy.name == "noisy input");
        const auto found =
            std::find_if(rows.begin(), rows.end(), [](const MetricRow& r) { return r.name == "fast preview"; });
        REQUIRE(found != rows.end());
        const MetricRow& fast = *found;
        MESSAGE(crop << ": PSNR noisy " << noisy.psnr << ", fast " << fast.psnr << "; chroma MSE " << noisy.chroma_mse
                     << " -> " << fast.chroma_mse << "; colour shift " << noisy.colour_shift << " -> "
                     << fast.colour_shift);
        const bool grid = crop == "texture64";
        const double min_gain = grid ? SPECDEN_MIN_FAST_TEXTURE_PSNR_GAIN_DB : SPECDEN_MIN_FAST_GLASS_PSNR_GAIN_DB;
        const double max_shift = grid ? SPECDEN_MAX_FAST_TEXTURE_SHIFT_RATIO : SPECDEN_MAX_FAST_GLASS_SHIFT_RATIO;
        CHECK(fast.psnr - noisy.psnr >= min_gain);
        CHECK(fast.chroma_mse * SPECDEN_MIN_FAST_CHROMA_FACTOR <= noisy.chroma_mse);
        CHECK(fast.colour_shift <= max_shift * noisy.colour_shift);
    }
}

TEST_CASE("models: the default's models for fewer AOVs ship, and each denoises what it is given")
{
    // Every reduced set is a row of eval; on the glass crop each must keep the
    // default's margins, and with albedo the texture of scene 5001 must survive.
    Options opt;
    opt.precision = "fp32";
    auto pipeline = load_pipeline(opt, {true, true, true});
    const auto& models = pipeline->models(pipeline::Role::AllInOne).filters();
    REQUIRE(models.size() == 4);  // aio, and colour + albedo + normal, colour + albedo, colour only
    for (const auto& m : models) REQUIRE(m->model().trained());
    const std::string dir = SPECDEN_TEST_DATA;
    const std::vector<MetricRow> glass = evaluate(*pipeline, OIIO::ImageBuf(dir + "/glass64_spp0016.exr"),
                                                  OIIO::ImageBuf(dir + "/glass64_ref.exr"));
    const std::vector<MetricRow> grid = evaluate(*pipeline, OIIO::ImageBuf(dir + "/texture64_spp0016.exr"),
                                                 OIIO::ImageBuf(dir + "/texture64_ref.exr"));
    const char* names[] = {"all-in-one, colour + albedo + normal", "all-in-one, colour + albedo",
                           "all-in-one, colour only"};
    for (int i = 0; i < 3; ++i) {
        const MetricRow &noisy = glass[0], &row = glass[size_t(5 + i)];
        const MetricRow &grid_noisy = grid[0], &grid_row = grid[size_t(5 + i)];
        REQUIRE(row.name == names[i]);
        MESSAGE(row.name << ": glass PSNR " << row.psnr << " (noisy " << noisy.psnr << "), chroma MSE "
                         << row.chroma_mse << " (noisy " << noisy.chroma_mse << "); grid PSNR " << grid_row.psnr
                         << " (noisy " << grid_noisy.psnr << "), detail energy " << grid_row.detail_energy
                         << ", correlation " << grid_row.detail_corr);
        CHECK(row.psnr - noisy.psnr >= SPECDEN_MIN_PSNR_GAIN_DB);
        CHECK(row.chroma_mse * SPECDEN_MIN_CHROMA_FACTOR <= noisy.chroma_mse);
        if (i < 2) {
            // The albedo shows the grid: these keep it, by the default's own bounds.
            CHECK(grid_row.psnr - grid_noisy.psnr >= SPECDEN_MIN_DEFAULT_TEXTURE_PSNR_GAIN_DB);
            CHECK(grid_row.detail_corr >= SPECDEN_MIN_TEXTURE_DETAIL_CORR);
            CHECK(grid_row.detail_energy >= SPECDEN_MIN_DEFAULT_TEXTURE_DETAIL_ENERGY);
        } else {
            // Colour alone cannot tell all of the grid from noise: it still gains, but
            // the model that sees the albedo keeps clearly more of it, the visible cost
            // of a missing albedo pass (and a sign that the albedo models use it).
            const MetricRow& with_albedo = grid[size_t(5 + 1)];
            CHECK(grid_row.psnr - grid_noisy.psnr >= SPECDEN_MIN_COLOUR_ONLY_TEXTURE_GAIN_DB);
            CHECK(with_albedo.psnr - grid_row.psnr >= SPECDEN_MIN_ALBEDO_TEXTURE_ADVANTAGE_DB);
            CHECK(grid_row.detail_energy * SPECDEN_MIN_ALBEDO_TEXTURE_ENERGY_FACTOR <= with_albedo.detail_energy);
        }
    }
}
