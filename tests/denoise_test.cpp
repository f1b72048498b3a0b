// SPDX-License-Identifier: Apache-2.0
// The library call and the command on real fixtures: results, and bad input.
#include "plugin/cli/chain.h"
#include "core/util/error.h"
#include "core/networks/features.h"
#include "core/networks/unet.h"
#include "specden/denoise.h"

#include <OpenImageIO/imagebufalgo.h>
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

namespace fs = std::filesystem;
using namespace specden;

namespace {

const std::string fixture = std::string(SPECDEN_TEST_DATA) + "/glass64_spp0016.exr";
const std::string model = SPECDEN_TEST_MODEL;

Options test_options()
{
    Options o;
    o.model = o.single_model = model;
    return o;
}

std::string file_bytes(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
}

/// A scratch folder per test, emptied first.
std::string scratch(const std::string& name)
{
    fs::path p = fs::temp_directory_path() / ("specden_test_" + name);
    fs::remove_all(p);
    fs::create_directories(p);
    return p.string();
}

std::string run_error(const std::vector<std::string>& args)
{
    try {
        cli::run_chain(args);
    } catch (const std::exception& e) {
        return e.what();
    }
    return "no error";
}

}  // namespace

TEST_CASE("denoise: keeps size, AOV channels and metadata - writes finite RGB")
{
    OIIO::ImageBuf src(fixture);
    Report report;
    OIIO::ImageBuf dst;
    REQUIRE_MESSAGE(denoise(dst, src, {}, test_options(), {}, 0, &report), dst.geterror());
    CHECK(dst.spec().width == 64);
    CHECK(dst.spec().nchannels == src.spec().nchannels);
    CHECK(dst.spec().get_int_attribute("samplesPerPixel") == 16);
    OIIO::ImageBufAlgo::CompareResults aov =
        OIIO::ImageBufAlgo::compare(OIIO::ImageBufAlgo::channels(dst, 3, {3, 4, 5}),
                                    OIIO::ImageBufAlgo::channels(src, 3, {3, 4, 5}), 0, 0);
    CHECK(aov.maxerror == 0.0);
    auto stats = OIIO::ImageBufAlgo::computePixelStats(dst);
    for (int c = 0; c < 3; ++c)
        CHECK(stats.nancount[c] + stats.infcount[c] == 0);
    CHECK(report.summary.find("srd") != std::string::npos);
    // --info says which channels were taken for what.
    CHECK(report.summary.find("albedo: Albedo.R, Albedo.G, Albedo.B of ") != std::string::npos);
    CHECK(report.summary.find("depth: P.Z of ") != std::string::npos);
    CHECK(report.non_finite == 0);
}

TEST_CASE("denoise: dst may be the colour image: a float buffer changes in place, as the copy would")
{
    OIIO::ImageBuf src(fixture);
    OIIO::ImageBuf copy;
    REQUIRE_MESSAGE(denoise(copy, src, {}, test_options()), copy.geterror());
    // In place: the same pixels, no new buffer (the chain relies on it to spare a copy).
    OIIO::ImageBuf frame(fixture);
    REQUIRE(frame.read(0, 0, true, OIIO::TypeDesc::FLOAT));
    const void* pixels = frame.localpixels();
    REQUIRE(pixels != nullptr);
    Report report;
    REQUIRE_MESSAGE(denoise(frame, frame, {}, test_options(), {}, 0, &report), frame.geterror());
    CHECK(frame.localpixels() == pixels);
    CHECK(OIIO::ImageBufAlgo::compare(frame, copy, 0, 0).maxerror == 0.0);
    CHECK(frame.spec().nchannels == src.spec().nchannels);
    // A half buffer cannot hold the result as it is: it is replaced by the float copy.
    OIIO::ImageBuf half(fixture);
    REQUIRE(half.read(0, 0, true, OIIO::TypeDesc::HALF));
    REQUIRE_MESSAGE(denoise(half, half, {}, test_options()), half.geterror());
    CHECK(half.spec().format == OIIO::TypeDesc::FLOAT);
    CHECK(OIIO::ImageBufAlgo::compare(half, copy, 0, 0).maxerror == 0.0);
}

TEST_CASE("denoise: a dst of the frame's shape is written in place, as a fresh result would be")
{
    // A caller denoising frame after frame into one ImageBuf: the second frame goes into
    // the first's pixels, and comes out as it would into an empty dst, metadata included.
    OIIO::ImageBuf first(fixture);
    REQUIRE(first.read(0, 0, true, OIIO::TypeDesc::FLOAT));
    OIIO::ImageBuf second = OIIO::ImageBufAlgo::mul(first, 0.5f);
    second.specmod().attribute("specden:test", "second frame");
    second.specmod().erase_attribute("samplesPerPixel");
    Denoiser d(test_options());
    REQUIRE(d.ok());
    OIIO::ImageBuf fresh;
    REQUIRE_MESSAGE(d.run(fresh, second), fresh.geterror());
    OIIO::ImageBuf reused;
    REQUIRE_MESSAGE(d.run(reused, first), reused.geterror());
    const void* pixels = reused.localpixels();
    REQUIRE(pixels != nullptr);
    REQUIRE_MESSAGE(d.run(reused, second), reused.geterror());
    CHECK(reused.localpixels() == pixels);
    CHECK(OIIO::ImageBufAlgo::compare(reused, fresh, 0, 0).maxerror == 0.0);
    CHECK(reused.spec().serialize(OIIO::ImageSpec::SerialText) == fresh.spec().serialize(OIIO::ImageSpec::SerialText));
    CHECK(reused.spec().get_string_attribute("specden:test") == "second frame");
    CHECK(reused.spec().get_int_attribute("samplesPerPixel", -1) == -1);
    // A dst of another shape is replaced, as before.
    OIIO::ImageBuf small(OIIO::ImageSpec(8, 8, 3, OIIO::TypeDesc::FLOAT));
    REQUIRE_MESSAGE(d.run(small, second), small.geterror());
    CHECK(small.spec().width == second.spec().width);
    CHECK(OIIO::ImageBufAlgo::compare(small, fresh, 0, 0).maxerror == 0.0);
}

TEST_CASE("denoise: NaN and Inf inputs are processed, counted and reported")
{
    OIIO::ImageBuf src(fixture);
    src.read(0, 0, true, OIIO::TypeDesc::FLOAT);
    float bad[3] = {NAN, INFINITY, 1.f};
    src.setpixel(3, 4, bad, 3);
    src.setpixel(10, 11, bad, 3);
    Report report;
    OIIO::ImageBuf dst = denoise(src, {}, test_options(), {}, 0, &report);
    REQUIRE_FALSE(dst.has_error());
    CHECK(report.non_finite == 4);
    CHECK(report.summary.find("2 NaN and 2 Inf") != std::string::npos);
    auto stats = OIIO::ImageBufAlgo::computePixelStats(dst);
    CHECK(stats.nancount[0] + stats.infcount[1] == 0);
}

TEST_CASE("denoise: a 1x1 image and an ROI work - a Denoiser runs many frames")
{
    OIIO::ImageBuf src(fixture);
    OIIO::ImageBuf one = denoise(src, {}, test_options(), OIIO::ROI(5, 6, 7, 8));
    REQUIRE_MESSAGE(!one.has_error(), one.geterror());
    CHECK(one.roi().width() == 1);
    Denoiser d(test_options());
    REQUIRE(d.ok());
    OIIO::ImageBuf a, b;
    CHECK(d.run(a, src));
    CHECK(d.run(b, src));
    CHECK(OIIO::ImageBufAlgo::compare(a, b, 0, 0).maxerror == 0.0);
}

TEST_CASE("denoise: mode single runs the all-in-one network alone")
{
    OIIO::ImageBuf src(fixture);
    Options single;
    single.mode = "single";
    single.single_model = model;
    single.model = single.mc_model = "not-loaded.safetensors";  // single needs neither
    OIIO::ImageBuf a = denoise(src, {}, single);
    REQUIRE_MESSAGE(!a.has_error(), a.geterror());
    Options srd = test_options();
    srd.mode = "srd";
    OIIO::ImageBuf b = denoise(src, {}, srd);
    REQUIRE_MESSAGE(!b.has_error(), b.geterror());
    CHECK(OIIO::ImageBufAlgo::compare(a, b, 0, 0).maxerror == 0.0);  // same weights

    // The report times every stage, in order; a second frame of the same size
    // reuses the network, so its build costs nothing.
    Denoiser denoiser(single);
    Report report;
    OIIO::ImageBuf out;
    REQUIRE(denoiser.run(out, src, {}, {}, 0, &report));
    std::vector<std::string> stages;
    for (const auto& [stage, seconds] : report.stage_seconds) {
        stages.push_back(stage);
        CHECK(seconds >= 0);
    }
    CHECK(stages == std::vector<std::string>{"input", "single", "single build", "output"});
    CHECK(report.stage_seconds[1].second > 0);
    CHECK(report.stage_seconds[2].second > 0);
    CHECK(report.stage_seconds[1].second >= report.stage_seconds[2].second);  // the run includes its build
    REQUIRE(denoiser.run(out, src, {}, {}, 0, &report));
    CHECK(report.stage_seconds[2].second == 0);

    single.single_model = "missing-aio.safetensors";
    OIIO::ImageBuf dst;
    CHECK_FALSE(denoise(dst, src, {}, single));
    CHECK(dst.geterror().find("missing-aio.safetensors") != std::string::npos);
}

TEST_CASE("denoise: mode fast runs the shipped preview network alone, at a quarter of srd's FLOPs")
{
    OIIO::ImageBuf src(fixture);
    Options fast;
    fast.mode = "fast";
    fast.model = fast.mc_model = "not-loaded.safetensors";  // fast needs neither
    Report report;
    OIIO::ImageBuf a;
    REQUIRE_MESSAGE(denoise(a, src, {}, fast, {}, 0, &report), a.geterror());
    CHECK(report.summary.find("network fast") != std::string::npos);
    CHECK(report.model_trained);
    // It denoises: closer to the reference than the 16-spp input is.
    OIIO::ImageBuf ref(std::string(SPECDEN_TEST_DATA) + "/glass64_ref.exr");
    const OIIO::ROI rgb(0, 64, 0, 64, 0, 1, 0, 3);
    const double noisy_rms = OIIO::ImageBufAlgo::compare(src, ref, 0, 0, rgb).rms_error;
    const double fast_rms = OIIO::ImageBufAlgo::compare(a, ref, 0, 0, rgb).rms_error;
    CHECK(fast_rms < 0.7 * noisy_rms);

    const core::UNetDesc f = core::UNetDesc::fast(), s = core::UNetDesc::srd();
    auto flops_per_pixel = [](const core::UNetDesc& d) {
        double sum = 0;
        const auto layers = d.conv_layers(core::Features::all().channels());
        // Each conv runs at the resolution of its level: full for the first two and
        // the last three, then a quarter per pooling (read off the layer names).
        for (const auto& l : layers) {
            int level = 0;
            if (l.name.rfind("enc_conv", 0) == 0) level = std::max(0, std::atoi(l.name.c_str() + 8) - 1);
            if (l.name.rfind("dec_conv", 0) == 0) level = std::max(0, std::atoi(l.name.c_str() + 8) - 1);
            sum += 2.0 * 9 * l.in_channels * l.out_channels / std::pow(4.0, level);
        }
        return sum;
    };
    CHECK(flops_per_pixel(f) <= 0.25 * flops_per_pixel(s));

    fast.fast_model = "missing-fast.safetensors";
    OIIO::ImageBuf dst;
    CHECK_FALSE(denoise(dst, src, {}, fast));
    CHECK(dst.geterror().find("missing-fast.safetensors") != std::string::npos);
}

TEST_CASE("denoise: missing channels, mismatched AOVs and bad models are errors on dst")
{
    OIIO::ImageBuf src(fixture);
    OIIO::ImageBuf rgb_only = OIIO::ImageBufAlgo::channels(src, 3, {0, 1, 2});
    OIIO::ImageBuf dst;
    CHECK_FALSE(denoise(dst, rgb_only, {}, test_options()));
    const std::string err = dst.geterror();  // geterror() clears the error
    CAPTURE(err);
    CHECK(err.find("no albedo channels (tried \"Albedo.R,Albedo.G,Albedo.B\"") != std::string::npos);
    CHECK(err.find("found R, G, B") != std::string::npos);

    Aux aux;
    aux.albedo = OIIO::ImageBufAlgo::resize(OIIO::ImageBufAlgo::channels(src, 3, {3, 4, 5}), "",
                                            0, OIIO::ROI(0, 32, 0, 32));
    OIIO::ImageBuf dst2;
    CHECK_FALSE(denoise(dst2, src, aux, test_options()));
    CHECK(dst2.geterror().find("does not cover") != std::string::npos);

    Options bad = test_options();
    bad.single_model = "missing.safetensors";  // the default mode's network
    OIIO::ImageBuf dst3;
    CHECK_FALSE(denoise(dst3, src, {}, bad));
    CHECK(dst3.geterror().find("missing.safetensors") != std::string::npos);

    bad = test_options();
    bad.precision = "fp64";
    OIIO::ImageBuf dst4;
    CHECK_FALSE(denoise(dst4, src, {}, bad));
    CHECK(dst4.geterror().find("\"fp64\"") != std::string::npos);
}

TEST_CASE("command: a chain denoises and writes - bad input fails and loses nothing")
{
    const std::string dir = scratch("cli");
    const std::string out = dir + "/out.exr";
    const std::string m = ":model=" + model;
    CHECK(cli::run_chain({fixture, "--denoise" + m, "-o", out}) == 0);
    OIIO::ImageBuf written(out);
    CHECK(written.spec().nchannels == 13);
    CHECK(written.spec().format == OIIO::TypeDesc::HALF);  // the input's pixel type

    // Channel names given explicitly override discovery, and a wrong one is named.
    CHECK(cli::run_chain({fixture, "--denoise:albedoch=Albedo.R,Albedo.G,Albedo.B:depthch=P.Z" + m, "-o", out}) == 0);
    CHECK(run_error({fixture, "--denoise:depthch=Depth.V" + m}).find("tried \"Depth.V\"") != std::string::npos);
    // The all-in-one network through the chain's modifiers.
    CHECK(cli::run_chain({fixture, "--denoise:mode=single:singlemodel=" + model, "-o", out}) == 0);
    CHECK(run_error({fixture, "--denoise:mode=single:singlemodel=" + dir + "/aio-missing.safetensors"})
              .find("aio-missing.safetensors") != std::string::npos);

    // --eval after the chain: the reference against itself is exact.
    const std::string ref = std::string(SPECDEN_TEST_DATA) + "/glass64_ref.exr";
    CHECK(cli::run_chain({ref, "--eval", ref}) == 0);
    CHECK(run_error({fixture, "--denoise" + m, "--eval", dir + "/nothing.exr"}).find("nothing.exr: no such file") !=
          std::string::npos);

    CHECK(run_error({dir + "/none.exr", "--denoise" + m, "-o", out}).find("none.exr: no such file") !=
          std::string::npos);
    CHECK(run_error({fixture, "--denoise:colour=1", "-o", out}).find("unknown modifier \"colour\"") !=
          std::string::npos);
    CHECK(run_error({fixture, "--frobnicate"}).find("unknown command \"--frobnicate\"") !=
          std::string::npos);
    CHECK(run_error({fixture, "--denoise:tile=abc" + m}).find("\"abc\" is not an integer") !=
          std::string::npos);
    // Counts below their range are refused with the value named, before any work.
    CHECK(run_error({"--threads", "-3", fixture, "--denoise" + m, "-o", out})
              .find("--threads: N \"-3\" is out of range: expected 0 (all cores) or more") != std::string::npos);
    CHECK(run_error({"--maxmem", "0", fixture}).find("\"0\" is out of range") != std::string::npos);
    CHECK(run_error({fixture, "--denoise:tile=-8" + m}).find("tile \"-8\" is out of range") != std::string::npos);
    // A result that no -o writes is computed with a warning, not silently thrown away.
    cli::RunStats stats;
    CHECK(cli::run_chain({fixture, "--denoise" + m}, &stats) == 0);
    REQUIRE(stats.warnings.size() == 1);
    CHECK(stats.warnings[0].find("not written: add -o FILE") != std::string::npos);
    CHECK(cli::run_chain({fixture, "--denoise" + m, "-o", out}, &stats) == 0);
    CHECK(stats.warnings.empty());

    // Refuses to overwrite an input; the file is unchanged.
    fs::copy_file(fixture, dir + "/in.exr");
    const std::string before = file_bytes(dir + "/in.exr");
    CHECK(run_error({dir + "/in.exr", "--denoise" + m, "-o", dir + "/in.exr"}).find("--inplace") !=
          std::string::npos);
    CHECK(file_bytes(dir + "/in.exr") == before);

    // A corrupt model leaves the existing output untouched.
    const std::string previous = file_bytes(out);
    std::ofstream(dir + "/bad.safetensors") << "not a model";
    CHECK(run_error({fixture, "--denoise:model=" + dir + "/bad.safetensors", "-o", out})
              .find("bad.safetensors") != std::string::npos);
    CHECK(file_bytes(out) == previous);

    // An unwritable path fails and leaves no temporary file behind.
    CHECK(run_error({fixture, "--denoise" + m, "-o", dir + "/no/such/dir/out.exr"}).find("cannot write") !=
          std::string::npos);
    size_t files = 0;
    for (auto& e : fs::recursive_directory_iterator(dir)) files += e.is_regular_file();
    CHECK(files == 3);  // out.exr, in.exr, bad.safetensors
}

TEST_CASE("denoise: a truncated EXR is an error naming the file, and nothing is written")
{
    const std::string dir = scratch("truncated");
    const std::string bad = dir + "/cut.exr";
    fs::copy_file(fixture, bad);
    fs::resize_file(bad, fs::file_size(bad) / 2);
    const std::string err = run_error({bad, "--denoise:model=" + model, "-o", dir + "/out.exr"});
    CAPTURE(err);
    CHECK(err.find("cut.exr") != std::string::npos);
    CHECK_FALSE(fs::exists(dir + "/out.exr"));
}

TEST_CASE("denoise: the result can go to a named layer, keeping the input's RGB")
{
    OIIO::ImageBuf src(fixture);
    Options opt = test_options();
    opt.layer = "denoised";
    OIIO::ImageBuf dst = denoise(src, {}, opt);
    REQUIRE_MESSAGE(!dst.has_error(), dst.geterror());
    CHECK(dst.spec().nchannels == src.spec().nchannels + 3);
    CHECK(dst.spec().channelindex("denoised.G") >= 0);
    CHECK(dst.spec().get_int_attribute("samplesPerPixel") == 16);
    OIIO::ImageBufAlgo::CompareResults rgb = OIIO::ImageBufAlgo::compare(
        OIIO::ImageBufAlgo::channels(dst, 3, {0, 1, 2}), OIIO::ImageBufAlgo::channels(src, 3, {0, 1, 2}), 0, 0);
    CHECK(rgb.maxerror == 0.0);
    opt.layer = "Albedo";  // would collide with Albedo.R/G/B
    OIIO::ImageBuf clash;
    CHECK_FALSE(denoise(clash, src, {}, opt));
    CHECK(clash.geterror().find("already has a channel \"Albedo.R\"") != std::string::npos);
}

TEST_CASE("denoise: empty images and regions, too little memory and unreadable formats are clear errors")
{
    OIIO::ImageBuf src(fixture);
    OIIO::ImageBuf none, dst1;
    CHECK_FALSE(denoise(dst1, none, {}, test_options()));
    CHECK(dst1.geterror().find("not initialised") != std::string::npos);

    OIIO::ImageBuf dst2;
    CHECK_FALSE(denoise(dst2, src, {}, test_options(), OIIO::ROI(100, 110, 100, 110)));
    CHECK(dst2.geterror().find("region to denoise is empty") != std::string::npos);

    Options tight = test_options();
    tight.mode = "merged";  // the balanced network's smallest tile needs 2 MiB
    tight.max_memory_mb = 1;
    OIIO::ImageBuf dst3;
    CHECK_FALSE(denoise(dst3, src, {}, tight));
    CHECK(dst3.geterror().find("memory limit of 1 MiB is too small") != std::string::npos);

    const std::string dir = scratch("formats");
    std::ofstream(dir + "/notes.exr") << "this is not an image";
    const std::string err = run_error({dir + "/notes.exr", "--denoise:model=" + model, "-o", dir + "/out.exr"});
    CAPTURE(err);
    CHECK(err.find("notes.exr") != std::string::npos);
    CHECK_FALSE(fs::exists(dir + "/out.exr"));
}

TEST_CASE("denoise: AOVs are found in the other parts of a multi-part EXR")
{
    const std::string dir = scratch("multipart");
    const std::string multi = dir + "/multi.exr";
    // Colour in part 0; albedo, normal and depth in parts named like their AOV.
    const std::string cmd = "oiiotool " + fixture + " --ch R,G,B --attrib oiio:subimagename beauty " + fixture +
                            " --ch R=Albedo.R,G=Albedo.G,B=Albedo.B --attrib oiio:subimagename albedo --siappend " +
                            fixture + " --ch X=Ns.X,Y=Ns.Y,Z=Ns.Z --attrib oiio:subimagename N --siappend " + fixture +
                            " --ch Z=P.Z --attrib oiio:subimagename depth --siappend -o " + multi;
    REQUIRE(std::system(cmd.c_str()) == 0);
    Options opt = test_options();
    opt.mode = "srd";
    opt.precision = "fp32";
    Report report;
    OIIO::ImageBuf from_parts = denoise(OIIO::ImageBuf(multi), {}, opt, {}, 0, &report);
    REQUIRE_MESSAGE(!from_parts.has_error(), from_parts.geterror());
    CAPTURE(report.summary);
    CHECK(report.summary.find("albedo: R, G, B of " + multi + " (part 1)") != std::string::npos);
    CHECK(report.summary.find("depth: Z of " + multi + " (part 3)") != std::string::npos);
    // The same pixels as the single-part file give the same result.
    OIIO::ImageBuf single = denoise(OIIO::ImageBuf(fixture), {}, opt);
    OIIO::ImageBufAlgo::CompareResults d = OIIO::ImageBufAlgo::compare(
        from_parts, OIIO::ImageBufAlgo::channels(single, 3, {0, 1, 2}), 0, 0);
    CHECK(d.maxerror == 0.0);
}
