// SPDX-License-Identifier: Apache-2.0
// The temporal mode: accumulation with neighbourhood clamping on synthetic frames whose
// answer is known, and a pbrt-v4 sequence (3 frames of a camera path with a moving object,
// tests/data/pbrt_moving64_f*.exr) through the library and the command: the first frame
// equals a still, a restarted job equals an uninterrupted one, grey stays grey.
// The fixture: the render manifest's seq_val scenes 5120-5122, spp0016.exr, made with
//   oiiotool --nosoftwareattrib IN --resize:filter=box 64x64 --eraseattrib DateTime
//            --eraseattrib renderTimeSeconds -d half --compression zip -o OUT
// (a box resize keeps the whole field of view, so the camera matrices still hold).
#include "core/image/temporal_accumulation.h"
#include "core/util/error.h"
#include "plugin/cli/chain.h"
#include "specden/denoise.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <vector>

namespace fs = std::filesystem;
using namespace specden;
using namespace specden::core;

namespace {

const std::string data = SPECDEN_TEST_DATA;
const std::string model = SPECDEN_TEST_MODEL;

std::string frame_fixture(int k) { return data + "/pbrt_moving64_f" + std::to_string(k) + ".exr"; }

std::vector<float> rgb_of(const OIIO::ImageBuf& buf, const std::string& prefix = "")
{
    const OIIO::ImageSpec& spec = buf.spec();
    const int w = spec.width, h = spec.height;
    std::vector<float> out(size_t(w) * h * 3);
    for (int c = 0; c < 3; ++c) {
        const int ch = spec.channelindex(prefix + "RGB"[c]);
        REQUIRE(ch >= 0);
        OIIO::ROI roi = buf.roi();
        roi.chbegin = ch, roi.chend = ch + 1;
        REQUIRE(buf.get_pixels(roi, OIIO::TypeDesc::FLOAT, out.data() + c, 3 * sizeof(float)));
    }
    return out;
}

double mean_sq_diff(const std::vector<float>& a, const std::vector<float>& b)
{
    double s = 0;
    for (size_t i = 0; i < a.size(); ++i) s += double(a[i] - b[i]) * (a[i] - b[i]);
    return s / double(a.size());
}

fs::path scratch(const std::string& name)
{
    const fs::path dir = fs::temp_directory_path() / ("specden_temporal_" + name);
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

}  // namespace

TEST_CASE("temporal: accumulation blends a trusted history, keeps the frame where it is not trusted")
{
    const int w = 8, h = 6;
    std::vector<float> cur(size_t(w) * h * 3, 1.f), hist(size_t(w) * h * 3, 1.05f), trust(size_t(w) * h, 1.f),
        out(cur.size());
    trust[0] = 0;                        // a disocclusion
    hist[3 * 1] = std::nanf("");         // a history that is not finite: not used
    const TemporalStats stats = accumulate_temporal(ImageView::packed(cur.data(), w, h, 3), ImageView::packed(hist.data(), w, h, 3),
                                                    ImageView::packed(trust.data(), w, h, 1), ImageView::packed(out.data(), w, h, 3));
    CHECK(stats.pixels == w * h);
    CHECK(stats.followed == w * h - 2);
    CHECK(stats.clamped == 0);  // 5 % is inside the 10 % tolerance of a flat frame
    CHECK(out[0] == 1.f);
    CHECK(out[3] == 1.f);
    const float b = TemporalOptions{}.blend;
    CHECK(out[3 * 10] == doctest::Approx(b * 1.0 + (1 - b) * 1.05));

    // A history far from the frame (a ghost) is clamped to the neighbourhood's box.
    std::fill(hist.begin(), hist.end(), 5.f);
    const TemporalStats ghost = accumulate_temporal(ImageView::packed(cur.data(), w, h, 3), ImageView::packed(hist.data(), w, h, 3),
                                                    ImageView::packed(trust.data(), w, h, 1), ImageView::packed(out.data(), w, h, 3));
    CHECK(ghost.clamped == ghost.followed);
    CHECK(out[3 * 10] == doctest::Approx(0.5 * 1.0 + 0.5 * 1.1));  // clamped: this frame takes over faster
    std::vector<float> small(3 * 4);
    CHECK_THROWS_WITH_AS(accumulate_temporal(ImageView::packed(cur.data(), w, h, 3), ImageView::packed(small.data(), 2, 2, 3),
                                             ImageView::packed(trust.data(), w, h, 1), ImageView::packed(out.data(), w, h, 3)),
                         doctest::Contains("the history is 2x2, this frame 8x6"), Error);
}

TEST_CASE("temporal: on a still scene the frame-to-frame change of a residual falls to a quarter or less")
{
    // Each frame's result = truth + its own residual (independent from frame to frame, 3 %
    // of the signal): per frame the picture shimmers by that residual; accumulated it must
    // not, and its error against the truth must not grow.
    const int w = 32, h = 32, frames = 24;
    std::mt19937 rng(5);
    std::normal_distribution<float> residual(0.f, 0.03f);
    std::vector<float> truth(size_t(w) * h * 3);
    for (size_t i = 0; i < truth.size(); ++i) truth[i] = 0.3f + 0.2f * float((i / 3) % 7) / 7.f;
    std::vector<float> trust(size_t(w) * h, 1.f), state, prev_plain, prev_state;
    double flicker_plain = 0, flicker_temporal = 0, err_plain = 0, err_temporal = 0;
    for (int t = 0; t < frames; ++t) {
        std::vector<float> cur(truth.size()), out(truth.size());
        for (size_t i = 0; i < cur.size(); ++i) cur[i] = truth[i] * (1 + residual(rng));
        if (state.empty()) {
            out = cur;
        } else {
            accumulate_temporal(ImageView::packed(cur.data(), w, h, 3), ImageView::packed(state.data(), w, h, 3),
                                ImageView::packed(trust.data(), w, h, 1), ImageView::packed(out.data(), w, h, 3));
        }
        if (t >= 8) {  // after the history has filled
            flicker_plain += mean_sq_diff(cur, prev_plain);
            flicker_temporal += mean_sq_diff(out, prev_state);
            err_plain += mean_sq_diff(cur, truth);
            err_temporal += mean_sq_diff(out, truth);
        }
        prev_plain = cur;
        prev_state = out;
        state = out;
    }
    CAPTURE(flicker_temporal / flicker_plain);
    CHECK(flicker_temporal < 0.25 * flicker_plain);  // measured 0.21 (0.14 with 0.2 of this frame)
    CHECK(err_temporal < 0.5 * err_plain);
}

TEST_CASE("temporal: a pbrt sequence's first frame is a still's - later frames follow the camera")
{
    Options opt;
    opt.single_model = model;
    Denoiser d(opt);
    REQUIRE(d.ok());
    OIIO::ImageBuf f0(frame_fixture(0)), f1(frame_fixture(1)), still, first, second, alone;
    Report r;
    REQUIRE(d.run(still, f0));
    Aux none;
    REQUIRE(d.run(first, f0, none, {}, 0, &r));
    CHECK(r.summary.find("temporal") == std::string::npos);
    CHECK(rgb_of(first) == rgb_of(still));

    Aux aux;
    aux.previous = first;
    REQUIRE(d.run(second, f1, aux, {}, 0, &r));
    CAPTURE(r.summary);
    CHECK(r.summary.find("temporal: history from") != std::string::npos);
    CHECK(r.summary.find("motion from the camera matrices and depth") != std::string::npos);
    REQUIRE(d.run(alone, f1));
    // The history changed the frame, and only by a blend: no pixel went negative or far.
    const std::vector<float> a = rgb_of(second), b = rgb_of(alone);
    CHECK(a != b);
    for (float v : a) CHECK_MESSAGE(v >= 0.f, "negative radiance");
    CHECK(mean_sq_diff(a, b) < 0.1 * mean_sq_diff(b, std::vector<float>(b.size(), 0.f)));

    // Options::temporal = false: the previous output is ignored, and the report says so.
    Options off = opt;
    off.temporal = false;
    Denoiser d_off(off);
    OIIO::ImageBuf ignored;
    REQUIRE(d_off.run(ignored, f1, aux, {}, 0, &r));
    CHECK(rgb_of(ignored) == b);
    CHECK(r.summary.find("temporal: off") != std::string::npos);
}

TEST_CASE("temporal: a grey sequence stays grey - motion from named channels")
{
    // A grey frame and a grey previous output, with explicit zero motion: grey out.
    OIIO::ImageBuf grey(data + "/grey64_spp0016.exr");
    REQUIRE(grey.read(0, 0, true, OIIO::TypeDesc::FLOAT));
    for (OIIO::ImageBuf::Iterator<float> it(grey); !it.done(); ++it) {  // R = G = B
        const float y = 0.2126f * it[0] + 0.7152f * it[1] + 0.0722f * it[2];
        it[0] = it[1] = it[2] = y;
    }
    Options opt;
    opt.single_model = model;
    Denoiser d(opt);
    OIIO::ImageBuf first, second;
    REQUIRE(d.run(first, grey));
    const OIIO::ImageSpec& spec = grey.spec();
    OIIO::ImageBuf motion(OIIO::ImageSpec(spec.width, spec.height, 2, OIIO::TypeDesc::FLOAT));
    OIIO::ImageBufAlgo::fill(motion, {0.3f, -0.2f});
    motion.specmod().channelnames = {"channel0", "channel1"};
    Aux aux;
    aux.previous = first;
    aux.motion = motion;
    aux.motion_channels = "channel0,channel1";
    Report r;
    REQUIRE(d.run(second, grey, aux, {}, 0, &r));
    CAPTURE(r.summary);
    CHECK(r.summary.find("motion from motion channels channel0,channel1") != std::string::npos);
    const std::vector<float> v = rgb_of(second);
    for (size_t i = 0; i < v.size(); i += 3) {
        CHECK(v[i] == v[i + 1]);
        CHECK(v[i] == v[i + 2]);
    }
    // A previous output without the result's channels, and motion of another size, are errors.
    OIIO::ImageBuf no_rgb(OIIO::ImageSpec(spec.width, spec.height, 1, OIIO::TypeDesc::FLOAT));
    aux.previous = no_rgb;
    OIIO::ImageBuf out;
    CHECK_FALSE(d.run(out, grey, aux));
    CHECK(out.geterror().find("has no channels R,G,B") != std::string::npos);
    aux.previous = first;
    aux.motion = OIIO::ImageBuf(OIIO::ImageSpec(8, 8, 2, OIIO::TypeDesc::FLOAT));
    OIIO::ImageBuf out2;
    CHECK_FALSE(d.run(out2, grey, aux));
    CHECK(out2.geterror().find("motion image is 8x8") != std::string::npos);
    aux.motion = motion;
    aux.motion_channels = "a,b,c";
    OIIO::ImageBuf out3;
    CHECK_FALSE(d.run(out3, grey, aux));
    CHECK(out3.geterror().find("expected 2 names") != std::string::npos);
}

TEST_CASE("temporal: the command runs a sequence temporally - a restarted job equals an uninterrupted one")
{
    const fs::path dir = scratch("restart");
    for (int k = 0; k < 3; ++k) fs::copy_file(frame_fixture(k), dir / ("render." + std::to_string(k + 1) + ".exr"));
    const std::string in = (dir / "render.@.exr").string();
    auto run = [&](const std::string& frames, const std::string& out, const std::string& mods = "") {
        return cli::run_chain({"--frames", frames, in, "--denoise:model=" + model + mods, "-o", (dir / out).string()});
    };
    REQUIRE(run("1-3", "full.@.exr") == 0);
    REQUIRE(run("1-3", "still.@.exr", ":temporal=0") == 0);
    // A farm job killed after frame 2 and started again at frame 3 reads frame 2's output.
    REQUIRE(run("1-2", "restart.@.exr") == 0);
    REQUIRE(run("3", "restart.@.exr") == 0);
    auto pixels = [&](const std::string& name) {
        OIIO::ImageBuf b((dir / name).string());
        return rgb_of(b);
    };
    CHECK(pixels("full.1.exr") == pixels("still.1.exr"));  // the first frame is a still
    CHECK(pixels("full.2.exr") != pixels("still.2.exr"));
    CHECK(pixels("restart.3.exr") == pixels("full.3.exr"));
    CHECK(pixels("restart.2.exr") == pixels("full.2.exr"));
    // --skip-existing with frame 3 removed: frame 3 is made again from frame 2's file, the same.
    fs::remove(dir / "restart.3.exr");
    REQUIRE(cli::run_chain({"--frames", "1-3", in, "--denoise:model=" + model, "-o", (dir / "restart.@.exr").string(),
                            "--skip-existing"}) == 0);
    CHECK(pixels("restart.3.exr") == pixels("full.3.exr"));
    // Frames that do not follow each other run as stills, and so does a sequence run
    // backwards (frame 2 would otherwise read frame 1's output of an earlier run).
    REQUIRE(run("1-3x2", "sparse.@.exr") == 0);
    CHECK(pixels("sparse.3.exr") == pixels("still.3.exr"));
    fs::copy_file(dir / "full.1.exr", dir / "backwards.1.exr");
    REQUIRE(run("3-2", "backwards.@.exr") == 0);
    CHECK(pixels("backwards.2.exr") == pixels("still.2.exr"));
    CHECK(run("1", "bad.@.exr", ":temporal=2") == 1);  // "--denoise:temporal=2: expected 0 or 1"
    CHECK_FALSE(fs::exists(dir / "bad.1.exr"));
}
