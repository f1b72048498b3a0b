// SPDX-License-Identifier: Apache-2.0
#include "core/util/error.h"
#include "core/image/image_stats.h"
#include "core/image/input_process.h"
#include "core/util/json_fields.h"
#include "core/engine/transfer.h"
#include "test_util.h"

#include <doctest/doctest.h>

#include <cmath>
#include <limits>

using namespace specden;

TEST_CASE("transfer: PU and log invert, are monotone, symmetric and bounded")
{
    for (auto kind : {core::TransferKind::PU, core::TransferKind::Log}) {
        core::TransferFunction tf(kind);
        CAPTURE(core::name_of(kind));
        float prev = -2.f;
        for (float y : {-100.f, -1.f, -1e-3f, 0.f, 1e-6f, 1e-3f, 0.03f, 0.5f, 1.f, 10.f, 1000.f, 65504.f}) {
            float x = tf.forward(y);
            CHECK(x > prev);
            prev = x;
            CHECK(std::fabs(x) <= 1.f + 1e-6f);
            CHECK(tf.forward(-y) == doctest::Approx(-x));
            CHECK(tf.inverse(x) == doctest::Approx(y).epsilon(1e-4).scale(1e-6));
        }
        CHECK(tf.forward(65504.f) == doctest::Approx(1.f));
        CHECK(std::isfinite(tf.inverse(5.f)));  // outside the domain: clamped, not Inf
    }
}

TEST_CASE("transfer: the slope is the derivative of forward, in every segment of PU")
{
    for (auto kind : {core::TransferKind::Linear, core::TransferKind::PU, core::TransferKind::Log}) {
        const core::TransferFunction tf(kind);
        CAPTURE(core::name_of(kind));
        // PU's linear toe, power segment and log shoulder, and negative values (mirrored).
        for (float y : {1e-6f, -1e-6f, 1e-4f, 0.01f, -0.02f, 0.1f, 1.f, 30.f, -500.f, 20000.f}) {
            CAPTURE(y);
            const double h = std::max(1e-9, std::fabs(double(y)) * 1e-3);
            // In double through the float forward: a central difference of the curve.
            const double numeric = (double(tf.forward(float(y + h))) - double(tf.forward(float(y - h)))) /
                                   (double(float(y + h)) - double(float(y - h)));
            CHECK(tf.slope(y) == doctest::Approx(numeric).epsilon(2e-3));
            CHECK(tf.slope(y) > 0.f);
        }
    }
    CHECK(core::TransferFunction(core::TransferKind::PU).slope(70000.f) == 0.f);  // clamped there
}

TEST_CASE("input statistics: auto exposure, depth range and non-finite counts")
{
    std::vector<float> rgb(32 * 32 * 3, 0.5f);
    auto v = core::ImageView::packed(rgb.data(), 32, 32, 3);
    CHECK(core::auto_exposure(v) == doctest::Approx(0.18f / 0.5f));
    rgb[0] = NAN;
    rgb[4] = std::numeric_limits<float>::infinity();
    rgb[7] = -std::numeric_limits<float>::infinity();
    core::NonFiniteCount n = core::count_non_finite(v);
    CHECK(n.nan == 1);
    CHECK(n.inf == 2);
    std::vector<float> black(16 * 16 * 3, 0.f);
    CHECK(core::auto_exposure(core::ImageView::packed(black.data(), 16, 16, 3)) == 1.f);
    std::vector<float> depth = {0.f, 3.f, NAN, 7.5f};
    CHECK(core::max_depth(core::ImageView::packed(depth.data(), 2, 2, 1)) == 7.5f);
}

TEST_CASE("input process: maps each feature to the network's range and zero-pads")
{
    core::Engine engine;
    const int block = engine.channel_block();
    core::InputProcessDesc d;
    d.features = core::Features::all();
    d.transfer = core::TransferKind::Linear;
    d.dst = {core::round_up(10, block), 4, 4, core::DataType::F32, block};
    core::InputProcess op(d);
    std::vector<float> color = {2.f, NAN, -1.f}, albedo = {1.5f, -0.5f, 0.25f},
                       normal = {-1.f, 0.f, 1.f}, depth = {5.f};
    core::InputImages in;
    in.color = core::ImageView::packed(color.data(), 1, 1, 3);
    in.albedo = core::ImageView::packed(albedo.data(), 1, 1, 3);
    in.normal = core::ImageView::packed(normal.data(), 1, 1, 3);
    in.depth = core::ImageView::packed(depth.data(), 1, 1, 1);
    test::TensorBuffer buf(d.dst);
    op.bind({}, {d.dst, buf.ptr()}, nullptr);
    op.set_images(in, {2.f, 1.f / 10.f});
    op.set_tile(0, 0);
    op.execute(engine);
    const float want[10] = {4.f, 0.f, -2.f, 1.f, 0.f, 0.25f, 0.f, 0.5f, 1.f, 0.5f};
    for (int c = 0; c < 10; ++c) {
        CAPTURE(c);
        CHECK(buf.get(c, 0, 0) == doctest::Approx(want[c]));
    }
    for (int c = 0; c < d.dst.channels; ++c) {
        CHECK(buf.get(c, 3, 3) == 0.f);  // outside the 1x1 image
        if (c >= 10) CHECK(buf.get(c, 0, 0) == 0.f);  // padded channels
    }
}

TEST_CASE("json: strict parsing through nlohmann-json, with errors naming the document and the byte")
{
    auto j = core::parse_json(R"({"a":[1,2.5,-3e2],"b":{"c":"x\"y\u00e9"},"d":true,"e":null})", "t");
    CHECK(core::json_number(core::json_array(*core::json_find(j, "a"), "a")[2], "") == -300.0);
    CHECK(core::json_string(j["b"]["c"], "") == "x\"y\xc3\xa9");
    CHECK(core::parse_json(core::dump_json(j), "again") == j);
    for (const char* bad : {"{", "{\"a\":}", "[1,]", "{\"a\":1}x", "\"\\q\"", "{\"a\":1,\"a\":2}", ""}) {
        CAPTURE(bad);
        CHECK_THROWS_WITH_AS(core::parse_json(bad, "t"), doctest::Contains("t: invalid JSON"), Error);
    }
    CHECK_THROWS_WITH(core::parse_json("{\"a\":1,\"a\":2}", "hdr"), doctest::Contains("duplicate key \"a\""));
    CHECK_THROWS_WITH(core::parse_json("[1,]", "hdr"), doctest::Contains("at byte 3"));
    // Nesting is bounded, so a hostile header cannot exhaust the stack.
    CHECK_THROWS_WITH(core::parse_json(std::string(100, '[') + std::string(100, ']'), "hdr"),
                      doctest::Contains("nested deeper than 64"));
    CHECK_NOTHROW(core::parse_json(std::string(64, '[') + std::string(64, ']'), "hdr"));
    // The same key in two different objects is fine.
    CHECK_NOTHROW(core::parse_json(R"({"a":{"k":1},"b":{"k":2}})", "hdr"));
    CHECK_THROWS_WITH(core::json_object(core::parse_json("[1]", "hdr"), "hdr"),
                      doctest::Contains("hdr: expected an object, found an array"));
    CHECK_THROWS_WITH(core::json_index(core::parse_json("[-1]", "h")[0], "shape"),
                      doctest::Contains("shape: expected a non-negative integer"));
    CHECK_THROWS_WITH(core::json_index(core::parse_json("[2.5]", "h")[0], "shape"),
                      doctest::Contains("shape: expected a non-negative integer"));
    CHECK(core::json_index(core::parse_json("[3e2]", "h")[0], "shape") == 300);
    CHECK(core::json_find(core::parse_json("[1]", "h"), "a") == nullptr);
    // Invalid UTF-8 in a string is replaced on output instead of throwing.
    CHECK_NOTHROW(core::dump_json(core::Json(std::string("bad \xff byte"))));
}
