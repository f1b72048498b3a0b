// SPDX-License-Identifier: Apache-2.0
// Frame sequences: oiiotool's patterns and ranges, models loaded once, failing
// frames reported while the others are written, and resumable runs.
#include "core/util/error.h"
#include "plugin/cli/chain.h"
#include "plugin/cli/frames.h"

#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>

namespace fs = std::filesystem;
using namespace specden;
using namespace specden::cli;

namespace {

const std::string fixture = std::string(SPECDEN_TEST_DATA) + "/glass64_spp0016.exr";
const std::string model = SPECDEN_TEST_MODEL;

/// frames/render.0001.exr ... from the fixture, in an emptied scratch folder.
fs::path make_frames(const std::string& name, std::initializer_list<int> frames)
{
    const fs::path dir = fs::temp_directory_path() / ("specden_sequence_" + name);
    fs::remove_all(dir);
    fs::create_directories(dir);
    for (int f : frames) {
        char file[32];
        std::snprintf(file, sizeof file, "render.%04d.exr", f);
        fs::copy_file(fixture, dir / file);
    }
    return dir;
}

std::string bytes(const fs::path& p)
{
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
}

}  // namespace

TEST_CASE("frames: --frames ranges and file-name patterns in oiiotool's notation")
{
    CHECK(parse_frame_list("7") == std::vector<int>{7});
    CHECK(parse_frame_list("1-4") == std::vector<int>{1, 2, 3, 4});
    CHECK(parse_frame_list("1-9x4") == std::vector<int>{1, 5, 9});
    CHECK(parse_frame_list("3-1") == std::vector<int>{3, 2, 1});
    CHECK(parse_frame_list("1-3,10") == std::vector<int>{1, 2, 3, 10});
    CHECK(parse_frame_list("1--1") == std::vector<int>{1, 0, -1});  // negative frames, as oiiotool
    for (std::string bad : {"", "x", "1-", "1-3x", "1-3x0", "0-2000000", "1,,2", "1-3z2"}) {
        CAPTURE(bad);
        CHECK_THROWS_WITH_AS(parse_frame_list(bad), doctest::Contains("--frames"), Error);
    }

    FramePattern p;
    REQUIRE(parse_frame_pattern("shot/render.#.exr", p));
    CHECK(frame_file_name(p, 12) == "shot/render.0012.exr");
    REQUIRE(parse_frame_pattern("render.@@.exr", p));
    CHECK(frame_file_name(p, 7) == "render.07.exr");
    REQUIRE(parse_frame_pattern("render.@.exr", p));
    CHECK(frame_file_name(p, 7) == "render.7.exr");
    REQUIRE(parse_frame_pattern("render.%05d.exr", p));
    CHECK(frame_file_name(p, 42) == "render.00042.exr");
    REQUIRE(parse_frame_pattern("render.1-3#.exr", p));
    CHECK(p.framespec == "1-3");
    CHECK_FALSE(parse_frame_pattern("render.exr", p));
    CHECK_FALSE(parse_frame_pattern("100%.exr", p));
    // A printf conversion or a second frame number in a name is refused, never formatted.
    CHECK_THROWS_WITH_AS(parse_frame_pattern("render.#.%s.exr", p), doctest::Contains("render.#.%s.exr"), Error);
    CHECK_THROWS_AS(parse_frame_pattern("a.#.b.#.exr", p), Error);
    CHECK_THROWS_WITH_AS(parse_frame_pattern("r.%099d.exr", p), doctest::Contains("padding"), Error);
}

TEST_CASE("frames: a sequence loads the models once, reports a bad frame by name and writes the others")
{
    const fs::path dir = make_frames("run", {1, 2, 3, 5});
    std::ofstream(dir / "render.0004.exr") << "not an image";  // a corrupt frame
    const std::string in = (dir / "render.#.exr").string(), out = (dir / "clean.#.exr").string();
    const std::vector<std::string> chain = {"--frames", "1-6", in, "--denoise:model=" + model, "-o", out};
    RunStats stats;
    CHECK(run_chain(chain, &stats) == 1);  // frames 4 (corrupt) and 6 (missing) fail
    CHECK(stats.frames_written == 4);
    CHECK(stats.frames_failed == 2);
    CHECK(stats.denoisers_loaded == 1);
    for (const char* f : {"clean.0001.exr", "clean.0002.exr", "clean.0003.exr", "clean.0005.exr"})
        CHECK(fs::exists(dir / f));
    CHECK_FALSE(fs::exists(dir / "clean.0004.exr"));
    CHECK_FALSE(fs::exists(dir / "clean.0006.exr"));
    for (const auto& e : fs::directory_iterator(dir))  // atomic writes leave no temporaries
        CHECK(e.path().filename().string().find(".tmp") == std::string::npos);

    // Every frame of the sequence equals the same image denoised on its own.
    REQUIRE(run_chain({(dir / "render.0002.exr").string(), "--denoise:model=" + model, "-o",
                       (dir / "single.exr").string()}) == 0);
    CHECK(bytes(dir / "single.exr") == bytes(dir / "clean.0002.exr"));

    // Resuming: --skip-existing leaves written frames alone and does the rest.
    fs::remove(dir / "clean.0003.exr");
    const auto before = fs::last_write_time(dir / "clean.0001.exr");
    std::vector<std::string> resume = chain;
    resume[1] = "1-3,5";
    resume.push_back("--skip-existing");
    CHECK(run_chain(resume, &stats) == 0);
    CHECK(stats.frames_skipped == 3);
    CHECK(stats.frames_written == 1);
    CHECK(fs::exists(dir / "clean.0003.exr"));
    CHECK(fs::last_write_time(dir / "clean.0001.exr") == before);
}

TEST_CASE("frames: a write that fails while the next frame runs counts against its own frame")
{
    // Writes overlap the next frame's network: frame 2's output path is a folder, so
    // its rename fails after frame 3 has started; frame 2 fails, 1 and 3 are written.
    const fs::path dir = make_frames("overlap", {1, 2, 3});
    fs::create_directories(dir / "clean.0002.exr" / "occupied");
    const std::string in = (dir / "render.#.exr").string(), out = (dir / "clean.#.exr").string();
    RunStats stats;
    CHECK(run_chain({"--frames", "1-3", in, "--denoise:model=" + model, "-o", out}, &stats) == 1);
    CHECK(stats.frames_written == 2);
    CHECK(stats.frames_failed == 1);
    CHECK(fs::exists(dir / "clean.0001.exr"));
    CHECK(fs::exists(dir / "clean.0003.exr"));
    CHECK(fs::is_directory(dir / "clean.0002.exr" / "occupied"));  // nothing already there is lost
    for (const auto& e : fs::directory_iterator(dir))
        CHECK(e.path().filename().string().find(".tmp") == std::string::npos);
    // The overlapped frames are those of separate runs, byte for byte.
    REQUIRE(run_chain({(dir / "render.0003.exr").string(), "--denoise:model=" + model, "-o",
                       (dir / "single.exr").string()}) == 0);
    CHECK(bytes(dir / "single.exr") == bytes(dir / "clean.0003.exr"));
}

TEST_CASE("frames: without --frames a sequence runs over the frames on disk - misuse is an error")
{
    const fs::path dir = make_frames("scan", {3, 9});
    const std::string in = (dir / "render.#.exr").string();
    RunStats stats;
    CHECK(run_chain({in, "--denoise:model=" + model, "-o", (dir / "out.%02d.exr").string()}, &stats) == 0);
    CHECK(stats.frames_written == 2);
    CHECK(fs::exists(dir / "out.03.exr"));
    CHECK(fs::exists(dir / "out.09.exr"));

    auto error = [](const std::vector<std::string>& args) {
        try {
            run_chain(args);
        } catch (const std::exception& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    // One output for many frames would be overwritten by each: refused before any runs.
    CHECK(error({in, "--denoise", "-o", (dir / "one.exr").string()}).find("every frame would overwrite") !=
          std::string::npos);
    CHECK_FALSE(fs::exists(dir / "one.exr"));
    CHECK(error({(dir / "none.#.exr").string(), "-o", (dir / "x.#.exr").string()}).find("no files match") !=
          std::string::npos);
    CHECK(error({"--frames", "1-2", fixture, "-o", (dir / "x.exr").string()}).find("no file name has a frame") !=
          std::string::npos);
    CHECK(error({fixture, "--skip-existing", "-o", (dir / "x.exr").string()}).find("only for sequences") !=
          std::string::npos);
}
