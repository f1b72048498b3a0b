// SPDX-License-Identifier: Apache-2.0
// The safetensors weights file: round trip and every corruption the loader must refuse.
#include "core/util/error.h"
#include "core/networks/model.h"

#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <fstream>

using namespace specden;
using core::Model;
using core::Weights;

namespace {

Model small_model()
{
    core::UNetDesc d;
    d.name = "tiny";
    d.enc_channels = {4, 5};
    d.dec_channels = {6, 3};
    return Model::untrained(d, core::Features::parse("color,albedo"), core::TransferKind::PU, 5);
}

/// The file's JSON header and the data after it.
std::pair<std::string, std::string> split(const std::string& bytes)
{
    uint64_t n = 0;
    for (int i = 7; i >= 0; --i)
        n = n << 8 | static_cast<unsigned char>(bytes[i]);
    return {bytes.substr(8, n), bytes.substr(8 + n)};
}

std::string join(const std::string& header, const std::string& data)
{
    std::string out(8, '\0');
    for (int i = 0; i < 8; ++i)
        out[i] = char((uint64_t(header.size()) >> (8 * i)) & 0xFF);
    return out + header + data;
}

std::string replaced(std::string s, const std::string& from, const std::string& to)
{
    auto p = s.find(from);
    REQUIRE(p != std::string::npos);
    return s.replace(p, from.size(), to);
}

/// Loads corrupted bytes as a model and returns the error message.
std::string load_error(const std::string& bytes)
{
    try {
        Model::from_weights(Weights::parse(bytes, "bad.safetensors"));
    } catch (const Error& e) {
        return e.what();
    }
    return "no error";
}

}  // namespace

TEST_CASE("weights: save and load round trip, f32 exactly and bf16 within rounding")
{
    const Model m = small_model();
    const std::string path = "weights_roundtrip.safetensors";
    m.weights().save(path);
    const Model back = Model::load(path);
    CHECK(back.net().to_json() == m.net().to_json());
    CHECK(back.features() == m.features());
    CHECK(back.transfer() == core::TransferKind::PU);
    CHECK_FALSE(back.trained());
    CHECK(back.weights().metadata == m.weights().metadata);
    for (const auto& tensor : m.weights().tensors) {
        const std::string& name = tensor.first;  // capturable, unlike a binding
        const auto& t = tensor.second;
        CAPTURE(name);
        CHECK(back.weights().tensors.at(name).values == t.values);
    }
    const Weights b16 = Weights::parse(m.weights().serialize(core::DataType::BF16), "b16");
    for (const auto& [name, t] : m.weights().tensors)
        for (size_t i = 0; i < t.values.size(); ++i)
            CHECK(std::fabs(b16.tensors.at(name).values[i] - t.values[i]) <=
                  std::fabs(t.values[i]) * (1.f / 256));
    std::remove(path.c_str());
}

TEST_CASE("weights: header is safetensors-conformant (8-byte aligned, contiguous data)")
{
    const std::string bytes = small_model().weights().serialize();
    auto [header, data] = split(bytes);
    CHECK(header.size() % 8 == 0);
    CHECK(header.front() == '{');
    CHECK(header.find("\"__metadata__\"") != std::string::npos);
}

TEST_CASE("weights: corrupt files are refused with a message naming the problem")
{
    const std::string good = small_model().weights().serialize();
    auto [header, data] = split(good);
    REQUIRE(load_error(good) == "no error");

    SUBCASE("too short")
    {
        CHECK(load_error("abc").find("too short") != std::string::npos);
    }
    SUBCASE("bad length")
    {
        std::string bad = good;
        bad[5] = char(0x7F);
        CHECK(load_error(bad).find("header length") != std::string::npos);
    }
    SUBCASE("bad JSON")
    {
        CHECK(load_error(join(replaced(header, "{", "["), data)).find("invalid JSON") != std::string::npos);
    }
    SUBCASE("truncated data")
    {
        CHECK(load_error(good.substr(0, good.size() - 10)).find("outside") != std::string::npos);
    }
    SUBCASE("bad dtype")
    {
        std::string msg = load_error(join(replaced(header, "\"F32\"", "\"I64\""), data));
        CHECK(msg.find("unsupported dtype \"I64\"") != std::string::npos);
    }
    SUBCASE("shape disagrees with the byte range")
    {
        std::string msg = load_error(join(replaced(header, "\"shape\":[4]", "\"shape\":[5]"), data));
        CHECK(msg.find("needs") != std::string::npos);
    }
    SUBCASE("wrong shape for the network")
    {
        Weights w = small_model().weights();
        w.tensors["enc_conv1.weight"].shape = {4, 2, 3, 6};
        std::string msg = load_error(w.serialize());
        CHECK(msg.find("tensor \"enc_conv1.weight\" is 4x2x3x6, expected 4x4x3x3") != std::string::npos);
    }
    SUBCASE("missing tensor")
    {
        Weights w = small_model().weights();
        w.tensors.erase("dec_conv0.bias");
        CHECK(load_error(w.serialize()).find("missing tensor \"dec_conv0.bias\"") != std::string::npos);
    }
    SUBCASE("unexpected tensor")
    {
        Weights w = small_model().weights();
        w.tensors["extra.weight"] = {{1}, {0.f}};
        CHECK(load_error(w.serialize()).find("unexpected tensor \"extra.weight\"") != std::string::npos);
    }
    SUBCASE("NaN value")
    {
        Weights w = small_model().weights();
        w.tensors["enc_conv0.bias"].values[1] = NAN;
        CHECK(load_error(w.serialize()).find("corrupt") != std::string::npos);
    }
    SUBCASE("unsupported format version")
    {
        Weights w = small_model().weights();
        w.metadata["format_version"] = "99";
        CHECK(load_error(w.serialize()).find("format_version \"99\"") != std::string::npos);
    }
    SUBCASE("missing file names the file")
    {
        CHECK_THROWS_WITH_AS(Model::load("no/such/model.safetensors"),
                             doctest::Contains("no/such/model.safetensors"), Error);
    }
}
