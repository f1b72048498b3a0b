// SPDX-License-Identifier: Apache-2.0
// The shipped models on a fixture from a validation scene (never trained on): a
// model change that makes things worse fails here.
#include "plugin/eval.h"
#include "plugin/prepare.h"

#include <doctest/doctest.h>

using namespace specden;

TEST_CASE("models: the shipped models beat the noisy input by the stated margins")
{
    Options opt;
    opt.precision = "fp32";  // figures independent of the CPU's bf16 support
    auto pipeline = load_pipeline(opt, {true, true, false});
    REQUIRE(pipeline->srd()->model().trained());
    REQUIRE(pipeline->mc()->model().trained());
    const std::string dir = SPECDEN_TEST_DATA;
    const std::vector<MetricRow> rows = evaluate(*pipeline, OIIO::ImageBuf(dir + "/glass64_spp0016.exr"),
                                                 OIIO::ImageBuf(dir + "/glass64_ref.exr"));
    const MetricRow &noisy = rows[0], &srd = rows[1], &merged = rows[3];
    REQUIRE(noisy.name == "noisy input");
    REQUIRE(merged.name == "merged");
    MESSAGE("PSNR noisy " << noisy.psnr << ", SRd " << srd.psnr << ", merged " << merged.psnr
                          << "; chroma MSE noisy " << noisy.chroma_mse << ", SRd " << srd.chroma_mse);
    // Margins, measured: the shipped models gain 9.25 dB and 6.5x chroma here; the
    // retrained variants of this session's comparisons (srd stages 4 and 5, mc
    // retrained with either loss) gained 9.0-9.25 dB and 6.3-6.5x. The bounds sit
    // 0.5 dB and 0.8x below the weakest of them, so retraining noise passes and a
    // model that lost a tenth of its gain does not.
    CHECK(merged.psnr - noisy.psnr >= SPECDEN_MIN_PSNR_GAIN_DB);
    CHECK(srd.chroma_mse * SPECDEN_MIN_CHROMA_FACTOR <= noisy.chroma_mse);
}
