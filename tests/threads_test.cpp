// SPDX-License-Identifier: Apache-2.0
// Threads and cancellation: Denoisers on several threads give the sequential
// results; a shared Denoiser serialises its runs; progress can stop a run.
#include "specden/denoise.h"

#include <doctest/doctest.h>

#include <OpenImageIO/imagebufalgo.h>

#include <atomic>
#include <thread>

using namespace specden;

namespace {

const std::string fixture = std::string(SPECDEN_TEST_DATA) + "/glass64_spp0016.exr";

Options options(const std::string& mode)
{
    Options o;
    o.mode = mode;
    o.model = SPECDEN_TEST_MODEL;
    o.precision = "fp32";
    o.tile = 32;  // several tiles, so that progress is called more than once
    return o;
}

/// Exact equality of two images' pixels.
bool same_pixels(const OIIO::ImageBuf& a, const OIIO::ImageBuf& b)
{
    const auto cmp = OIIO::ImageBufAlgo::compare(a, b, 0.f, 0.f);
    return !cmp.error && cmp.maxerror == 0.0 && a.spec().width == b.spec().width;
}

}  // namespace

TEST_CASE("threads: two Denoisers on two threads give the results of the same runs in sequence")
{
    const OIIO::ImageBuf src(fixture);
    Denoiser a(options("srd")), b(options("merged"));
    REQUIRE(a.ok());
    REQUIRE(b.ok());
    OIIO::ImageBuf seq_a, seq_b, par_a, par_b;
    REQUIRE(a.run(seq_a, src, {}, {}, 1));
    REQUIRE(b.run(seq_b, src, {}, {}, 1));
    bool ok_a = false, ok_b = false;
    std::thread ta([&] { ok_a = a.run(par_a, src, {}, {}, 1); });
    std::thread tb([&] { ok_b = b.run(par_b, src, {}, {}, 1); });
    ta.join();
    tb.join();
    REQUIRE(ok_a);
    REQUIRE(ok_b);
    CHECK(same_pixels(seq_a, par_a));
    CHECK(same_pixels(seq_b, par_b));
    CHECK_FALSE(same_pixels(par_a, par_b));  // the two modes differ: nothing was mixed up
}

TEST_CASE("threads: one Denoiser shared by two threads serialises its runs")
{
    const OIIO::ImageBuf src(fixture);
    Denoiser shared(options("merged"));
    OIIO::ImageBuf expected;
    REQUIRE(shared.run(expected, src, {}, {}, 1));

    // Count how many runs are inside the tile loop at once, through progress.
    std::atomic<int> inside{0}, most{0};
    const Progress watch = [&](const char*, int done, int total) {
        if (done == 1) {
            const int now = ++inside;
            int seen = most.load();
            while (now > seen && !most.compare_exchange_weak(seen, now)) {}
            std::this_thread::sleep_for(std::chrono::milliseconds(20));  // widen the window
        }
        if (done == total) --inside;
        return true;
    };
    OIIO::ImageBuf r1, r2;
    bool ok1 = false, ok2 = false;
    std::thread t1([&] { ok1 = shared.run(r1, src, {}, {}, 1, nullptr, watch); });
    std::thread t2([&] { ok2 = shared.run(r2, src, {}, {}, 1, nullptr, watch); });
    t1.join();
    t2.join();
    REQUIRE(ok1);
    REQUIRE(ok2);
    CHECK(most.load() == 1);
    CHECK(same_pixels(r1, expected));
    CHECK(same_pixels(r2, expected));
}

TEST_CASE("cancel: a progress callback that returns false stops the run and leaves dst as it was")
{
    const OIIO::ImageBuf src(fixture);
    Denoiser d(options("merged"));
    OIIO::ImageBuf dst(OIIO::ImageSpec(8, 8, 3, OIIO::TypeDesc::FLOAT));
    OIIO::ImageBufAlgo::fill(dst, {0.25f, 0.5f, 0.75f});
    int calls = 0;
    const Progress stop_after_two = [&](const char*, int, int) { return ++calls < 2; };
    CHECK_FALSE(d.run(dst, src, {}, {}, 1, nullptr, stop_after_two));
    CHECK(calls == 2);  // stopped at the second tile, not at the end
    CHECK(dst.geterror() == "cancelled");
    CHECK(dst.spec().width == 8);
    float px[3];
    dst.getpixel(3, 3, px);
    CHECK(px[0] == 0.25f);
    CHECK(px[2] == 0.75f);

    // The Denoiser is still usable, and Options::progress cancels as well.
    OIIO::ImageBuf ok;
    CHECK(d.run(ok, src));
    Options o = options("srd");
    o.progress = [](const char* net, int, int) { return std::string(net) != "srd"; };
    OIIO::ImageBuf cancelled;
    CHECK_FALSE(denoise(cancelled, src, {}, o));
    CHECK(cancelled.geterror() == "cancelled");
}
