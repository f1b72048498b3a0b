// SPDX-License-Identifier: Apache-2.0
// Denoising a spectral image's bands through the library, the command and `specden eval
// --bands`, on a pbrt-v4 spectral render: tests/data/pbrt_spectral48_*.exr, a 48x48 crop
// (at +16+10) of the render manifest's spectral_val scene 5304 (128 px, Film "spectral",
// 16 bands): spp0016.exr (16 spp), ref.exr (512 spp) and gbuffer.exr (the gbuffer film's AOVs
// of the same view), made with scripts/render/render_missing.sh --only spectral_val.
#include "core/util/error.h"
#include "ocio/spectral_observer.h"
#include "plugin/cli/chain.h"
#include "plugin/cli/eval_command.h"
#include "plugin/steps/spectral_denoise.h"
#include "plugin/eval/spectral_eval.h"
#include "specden/denoise.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <vector>

namespace fs = std::filesystem;
using namespace specden;

namespace {

const std::string data = SPECDEN_TEST_DATA;
const std::string noisy_path = data + "/pbrt_spectral48_spp0016.exr";
const std::string ref_path = data + "/pbrt_spectral48_ref.exr";
const std::string gbuffer_path = data + "/pbrt_spectral48_gbuffer.exr";

Aux gbuffer_aux()
{
    Aux aux;
    aux.albedo = aux.normal = aux.depth = OIIO::ImageBuf(gbuffer_path);
    return aux;
}

std::vector<float> bands_of(const OIIO::ImageBuf& buf)
{
    const SpectralLayout layout = find_spectral_layout(buf.spec());
    REQUIRE(layout.bands.size() == 16);
    return band_planes(buf, layout, buf.roi());
}

double mse(const std::vector<float>& a, const std::vector<float>& b)
{
    REQUIRE(a.size() == b.size());
    double s = 0;
    for (size_t i = 0; i < a.size(); ++i) s += double(a[i] - b[i]) * (a[i] - b[i]);
    return s / double(a.size());
}

fs::path scratch(const std::string& name)
{
    const fs::path dir = fs::temp_directory_path() / ("specden_spectral_" + name);
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

}  // namespace

TEST_CASE("spectral denoise: the bands of a pbrt-v4 spectral render come out cleaner, non-negative, and tell the RGB's story")
{
    const OIIO::ImageBuf noisy(noisy_path), ref(ref_path);
    OIIO::ImageBuf out;
    Report report;
    REQUIRE_MESSAGE(denoise(out, noisy, gbuffer_aux(), {}, {}, 0, &report), out.geterror());
    CHECK(report.summary.find("spectral: 16 emissive bands (S0) from 374.7 to 815.3 nm") != std::string::npos);
    CHECK(report.summary.find("bands denoised (shared weights, 1 strip") != std::string::npos);
    CHECK(report.summary.find("held to the denoised RGB: luminance") != std::string::npos);
    CHECK(std::any_of(report.stage_seconds.begin(), report.stage_seconds.end(),
                      [](const auto& s) { return s.first == "spectral"; }));
    const std::vector<float> n = bands_of(noisy), o = bands_of(out), r = bands_of(ref);
    CHECK(*std::min_element(o.begin(), o.end()) >= 0.f);
    CHECK(mse(o, r) < 0.3 * mse(n, r));

    // The bands integrate to the output's RGB about as well as the reference's own do.
    const BandEval eval = evaluate_bands({noisy_path}, ref_path, "");
    std::vector<float> rgb(size_t(48) * 48 * 3);
    REQUIRE(out.get_pixels(OIIO::ROI(0, 48, 0, 48, 0, 1, 0, 3), OIIO::TypeDesc::FLOAT, rgb.data()));
    std::vector<float> ref_rgb(rgb.size());
    REQUIRE(ref.get_pixels(OIIO::ROI(0, 48, 0, 48, 0, 1, 0, 3), OIIO::TypeDesc::FLOAT, ref_rgb.data()));
    const SpectralLayout layout = find_spectral_layout(ref.spec());
    const BandWeights bw = band_weights(ref, layout, ref.roi(), r, ref_rgb);  // calibrated on the reference
    const core::BandScores s = core::score_bands({const_cast<float*>(o.data()), 16, 48, 48},
                                                 {const_cast<float*>(r.data()), 16, 48, 48}, nullptr, bw.weights,
                                                 rgb.data(), bw.luminance);
    CHECK(s.consistency_blocks < eval.reference_consistency_blocks + 0.02);
    CHECK(eval.rows[0].scores.consistency_blocks > 2 * s.consistency_blocks);  // the noisy input's
    CHECK(s.rel_mse < 0.1 * eval.rows[0].scores.rel_mse);
    CHECK(s.angle_deg < 0.7 * eval.rows[0].scores.angle_deg);
    // pbrt-v4's scale, found from the image itself.
    CHECK(bw.scale_vs_pbrt == doctest::Approx(1.0).epsilon(0.03));
}

TEST_CASE("spectral denoise: off passes the bands through, per-band runs, a bad method is an error")
{
    const OIIO::ImageBuf noisy(noisy_path), ref(ref_path);
    const std::vector<float> n = bands_of(noisy), r = bands_of(ref);
    Options off;
    off.spectral = "off";
    OIIO::ImageBuf out;
    Report report;
    REQUIRE_MESSAGE(denoise(out, noisy, gbuffer_aux(), off, {}, 0, &report), out.geterror());
    CHECK(bands_of(out) == n);
    CHECK(report.summary.find("passed through as they came") != std::string::npos);

    Options per_band;
    per_band.spectral = "per-band";
    REQUIRE_MESSAGE(denoise(out, noisy, gbuffer_aux(), per_band, {}, 0, &report), out.geterror());
    CHECK(report.summary.find("per-band weights") != std::string::npos);
    const std::vector<float> o = bands_of(out);
    CHECK(*std::min_element(o.begin(), o.end()) >= 0.f);
    CHECK(mse(o, r) < 0.5 * mse(n, r));

    Options bad;
    bad.spectral = "wide";
    Denoiser d(bad);
    CHECK_FALSE(d.ok());
    CHECK(d.error().find("spectral 'wide'") != std::string::npos);
}

TEST_CASE("spectral denoise: in place, in strips and over an ROI, the bands land where the RGB does")
{
    const OIIO::ImageBuf noisy(noisy_path);
    OIIO::ImageBuf whole;
    REQUIRE(denoise(whole, noisy, gbuffer_aux()));
    // A memory cap of 1 MiB: the bands in strips of 16 rows, the same bits. The fixture three
    // times over, 144 rows: a strip and its overlap (62 rows each side) do not cover the frame.
    OIIO::ImageBuf tall, tall_aux;
    {
        OIIO::ImageSpec spec = noisy.spec(), aux_spec = OIIO::ImageBuf(gbuffer_path).spec();
        spec.height = spec.full_height = aux_spec.height = aux_spec.full_height = 144;
        tall.reset(spec);
        tall_aux.reset(aux_spec);
        for (int k = 0; k < 3; ++k) {
            REQUIRE(OIIO::ImageBufAlgo::paste(tall, 0, 48 * k, 0, 0, noisy));
            REQUIRE(OIIO::ImageBufAlgo::paste(tall_aux, 0, 48 * k, 0, 0, OIIO::ImageBuf(gbuffer_path)));
        }
    }
    Aux tall_gbuffer;
    tall_gbuffer.albedo = tall_gbuffer.normal = tall_gbuffer.depth = tall_aux;
    Options tight;
    tight.max_memory_mb = 1;
    tight.tile = 48;  // the networks' tiles alike: the same RGB to guide the bands
    Options roomy = tight;
    roomy.max_memory_mb = 1024;
    OIIO::ImageBuf strips, one;
    Report report;
    REQUIRE(denoise(strips, tall, tall_gbuffer, tight, {}, 0, &report));
    CHECK(report.summary.find("9 strips") != std::string::npos);
    REQUIRE(denoise(one, tall, tall_gbuffer, roomy, {}, 0, &report));
    CHECK(report.summary.find("1 strip,") != std::string::npos);
    CHECK(bands_of(strips) == bands_of(one));
    // In place: a float copy in memory denoised into itself.
    OIIO::ImageBuf img;
    REQUIRE(OIIO::ImageBufAlgo::copy(img, noisy, OIIO::TypeDesc::FLOAT));
    REQUIRE_MESSAGE(denoise(img, img, gbuffer_aux()), img.geterror());
    CHECK(bands_of(img) == bands_of(whole));
    // An ROI: the result covers it, with its bands denoised (and not the input's).
    OIIO::ImageBuf part;
    const OIIO::ROI roi(8, 40, 4, 36);
    REQUIRE_MESSAGE(denoise(part, noisy, gbuffer_aux(), {}, roi), part.geterror());
    CHECK(part.roi().width() == 32);
    const SpectralLayout layout = find_spectral_layout(part.spec());
    const std::vector<float> p = band_planes(part, layout, roi), n = band_planes(noisy, layout, roi);
    CHECK(p != n);
    CHECK(*std::min_element(p.begin(), p.end()) >= 0.f);
}

TEST_CASE("spectral denoise: the command writes the layout back, and --info says what it found")
{
    const fs::path dir = scratch("command");
    const std::string out = (dir / "out.exr").string();
    REQUIRE(cli::run_chain({"--info", noisy_path, "--albedo", gbuffer_path, "--normal", gbuffer_path, "--depth",
                            gbuffer_path, "--denoise", "-o", out}) == 0);
    const OIIO::ImageBuf noisy(noisy_path);
    OIIO::ImageBuf written(out);
    REQUIRE(written.init_spec(out, 0, 0));
    const OIIO::ImageSpec& a = noisy.spec();
    const OIIO::ImageSpec& b = written.spec();
    CHECK(b.channelnames == a.channelnames);
    CHECK(b.format == OIIO::TypeDesc::HALF);  // the input's pixel type
    CHECK(b.get_string_attribute("spectralLayoutVersion") == "1.0");
    CHECK(b.get_string_attribute("emissiveUnits") == "W.m^-2.sr^-1");
    CHECK(bands_of(written) != bands_of(noisy));
    // The bands as written are the library's, to half precision.
    OIIO::ImageBuf lib;
    REQUIRE(denoise(lib, noisy, gbuffer_aux()));
    const std::vector<float> w = bands_of(written), l = bands_of(lib);
    for (size_t i = 0; i < w.size(); ++i) REQUIRE(w[i] == doctest::Approx(l[i]).epsilon(2e-3).scale(1e-3));
    // Bad modifiers name themselves.
    CHECK_THROWS_WITH_AS(cli::run_chain({noisy_path, "--denoise:spectral=wide", "-o", (dir / "x.exr").string()}),
                         doctest::Contains("spectral 'wide'"), Error);
    CHECK_FALSE(fs::exists(dir / "x.exr"));
}

TEST_CASE("spectral eval: scores, the reference's own agreement, and errors naming the file")
{
    const fs::path dir = scratch("eval");
    OIIO::ImageBuf out;
    REQUIRE(denoise(out, OIIO::ImageBuf(noisy_path), gbuffer_aux()));
    const std::string denoised = (dir / "denoised.exr").string();
    REQUIRE(out.write(denoised));
    // The reference against itself as the second: every truth error is the raw one's.
    const BandEval e = evaluate_bands({noisy_path, denoised}, ref_path, ref_path);
    REQUIRE(e.rows.size() == 2);
    CHECK(e.wavelengths_nm.size() == 16);
    CHECK(e.reference_angle_deg == doctest::Approx(0.0).epsilon(1e-9).scale(1e-3));
    const core::BandScores& n = e.rows[0].scores;
    const core::BandScores& d = e.rows[1].scores;
    CHECK(n.truth);
    CHECK(n.mse_truth == doctest::Approx(n.mse));
    CHECK(d.mse < 0.3 * n.mse);
    CHECK(d.negative == 0);
    CHECK(d.band_mse.size() == 16);
    for (const std::string fmt : {"md", "csv", "json"}) {
        const std::string text = format_band_eval(e, fmt);
        CHECK(text.find("denoised.exr") != std::string::npos);
    }
    CHECK(format_band_eval(e, "json").find("\"line\"") != std::string::npos);
    // Errors: an RGB image, a missing file, another size.
    const std::string rgb_only = (dir / "rgb.exr").string();
    REQUIRE(OIIO::ImageBufAlgo::channels(OIIO::ImageBuf(noisy_path), 3, {0, 1, 2}).write(rgb_only));
    CHECK_THROWS_WITH_AS(evaluate_bands({rgb_only}, ref_path, ""), doctest::Contains("rgb.exr: no emissive bands"), Error);
    CHECK_THROWS_WITH_AS(evaluate_bands({(dir / "none.exr").string()}, ref_path, ""),
                         doctest::Contains("none.exr: no such file"), Error);
    const std::string small = (dir / "small.exr").string();
    REQUIRE(OIIO::ImageBufAlgo::cut(OIIO::ImageBuf(noisy_path), OIIO::ROI(0, 40, 0, 40)).write(small));
    CHECK_THROWS_WITH_AS(evaluate_bands({small}, ref_path, ""), doctest::Contains("small.exr: 40x40"), Error);
    CHECK(cli::run_eval({"--bands", noisy_path, "--ref", ref_path, "-o", (dir / "table.md").string()}) == 0);
    CHECK(fs::file_size(dir / "table.md") > 100);
    CHECK_THROWS_WITH_AS(cli::run_eval({"--bands", noisy_path}), doctest::Contains("--ref"), Error);
}

TEST_CASE("spectral denoise: a firefly the RGB loses does not spread its spectrum over its neighbours")
{
    // A flat grey surface under a smooth illuminant, and one pixel with a bright line at band 7
    // (as a narrow-band caustic's sample leaves it): RGB and bands agree, as a renderer's do.
    const int w = 48, h = 48, n = 16;
    std::vector<double> nm;
    for (int i = 0; i < n; ++i) nm.push_back(360 + 470.0 / n * (i + 0.5));
    const std::vector<double> weights = spectral_rgb_weights(nm);
    std::vector<std::string> names{"R", "G", "B"};
    for (int i = 0; i < n; ++i) names.push_back("S0." + std::to_string(int(nm[i])) + "nm");
    OIIO::ImageSpec spec(w, h, 3 + n, OIIO::TypeDesc::FLOAT);
    spec.channelnames = names;
    OIIO::ImageBuf src(spec);
    std::vector<float> px(3 + n);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            for (int i = 0; i < n; ++i) px[3 + i] = 0.5f * (1.f + 0.02f * i);
            if (x == 24 && y == 24) px[3 + 7] += 400.f;
            for (int c = 0; c < 3; ++c) {
                double v = 0;
                for (int i = 0; i < n; ++i) v += weights[size_t(c) * n + i] * px[3 + i];
                px[c] = float(v);
            }
            src.setpixel(x, y, px.data());
        }
    OIIO::ImageBuf out;
    REQUIRE_MESSAGE(denoise(out, src), out.geterror());
    const std::vector<float> b = bands_of(out);
    // Two pixels from the firefly, the line's band keeps the surface's proportion to its
    // neighbours' (1.14 / 1.12 here), within a tenth.
    for (const auto& xy : {std::pair{26, 24}, std::pair{24, 27}, std::pair{21, 21}}) {
        // Plain ints: clang 14 (the sanitizer build) cannot capture structured bindings.
        const int x = xy.first, y = xy.second;
        const size_t q = size_t(y) * w + x;
        CAPTURE(x);
        CAPTURE(y);
        const double flat = (1 + 0.02 * 7) / (1 + 0.02 * 6);
        CHECK(b[7 * size_t(w) * h + q] / b[6 * size_t(w) * h + q] == doctest::Approx(flat).epsilon(0.1));
    }
}
