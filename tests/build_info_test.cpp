// SPDX-License-Identifier: Apache-2.0
// build_info(): the version, the build, and each shipped model with its checksum and the
// recipe stage that made it (from its metadata, else from the recipes beside it).
#include "core/networks/weights.h"
#include "core/util/sha256.h"
#include "specden/build_info.h"
#include "specden/denoise.h"

#include <doctest/doctest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <unistd.h>

using namespace specden;
namespace fs = std::filesystem;

namespace {

std::string file_bytes(const fs::path& p)
{
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

const ModelInfo* find(const BuildInfo& b, const std::string& file, const fs::path& folder)
{
    for (const ModelInfo& m : b.models)
        if (m.file == file && fs::path(m.folder) == folder) return &m;
    return nullptr;
}

/// A models folder found first through $SPECDEN_MODELS while it lives: a model that names
/// its recipe stage, one that a recipe beside it ships, one neither names, one corrupt.
struct ModelsFolder {
    fs::path dir = fs::temp_directory_path() / ("specden_build_info_" + std::to_string(::getpid()));
    ModelsFolder()
    {
        fs::remove_all(dir);
        fs::create_directories(dir / "recipes");
        save("named", {{"recipe", "tiny/t2"}, {"train_steps", "7"}});
        save("shipped", {{"train_steps", "12"}});
        save("plain", {});
        std::ofstream(dir / "corrupt.safetensors") << "not a safetensors file";
        std::ofstream(dir / "recipes" / "tiny.json")
            << R"({"name": "tiny", "stages": [{"name": "t1", "loss": "l1", "steps": 12, "seed": 1},
                  {"name": "t2", "init": "t1", "loss": "l1", "steps": 3, "seed": 2, "ships": "models/shipped.safetensors"}]})";
        std::ofstream(dir / "recipes" / "broken.json") << "{ not json";
        setenv("SPECDEN_MODELS", dir.c_str(), 1);
    }
    ~ModelsFolder()
    {
        unsetenv("SPECDEN_MODELS");
        fs::remove_all(dir);
    }
    void save(const std::string& name, const std::map<std::string, std::string>& metadata) const
    {
        core::Weights w;
        w.metadata = metadata;
        w.tensors["w"] = core::WeightTensor{{2}, {1.f, 2.f}};
        w.save((dir / (name + ".safetensors")).string());
    }
};

}  // namespace

TEST_CASE("build_info: the project's version, the build and the libraries")
{
    const BuildInfo b = build_info();
    CHECK(b.version == SPECDEN_TEST_VERSION);
    CHECK(std::string(version()) == SPECDEN_TEST_VERSION);
    CAPTURE(b.commit);
    CHECK(std::regex_match(b.commit, std::regex("[0-9a-f]{12}(-dirty)?|unknown")));
    CHECK(!b.compiler.empty());
    CHECK(std::regex_match(b.onednn, std::regex("[0-9]+\\.[0-9]+\\.[0-9]+")));
    CHECK(std::regex_match(b.openimageio, std::regex("[0-9]+\\.[0-9]+\\.[0-9]+")));
    CHECK(std::regex_match(b.opencolorio, std::regex("[0-9]+\\.[0-9]+\\.[0-9]+")));
    CHECK(!b.isa.empty());
    const std::string text = b.text("specden");
    CHECK(text.rfind("specden " SPECDEN_TEST_VERSION "\n", 0) == 0);
    CHECK(text.find("commit " + b.commit) != std::string::npos);
    CHECK(text.find("oneDNN " + b.onednn + " (ISA " + b.isa + ")") != std::string::npos);
}

TEST_CASE("build_info: each shipped model with its checksum and its recipe stage")
{
    const ModelsFolder folder;
    const BuildInfo b = build_info();
    REQUIRE(!b.model_folders.empty());
    CHECK(fs::path(b.model_folders.front()) == folder.dir);

    const ModelInfo* named = find(b, "named.safetensors", folder.dir);
    REQUIRE(named);
    CHECK(named->error.empty());
    CHECK(named->sha256 == core::sha256_hex(file_bytes(folder.dir / "named.safetensors")));
    CHECK(named->stage == "tiny/t2");  // the metadata's, over any recipe
    CHECK(named->train_steps == 7);

    const ModelInfo* shipped = find(b, "shipped.safetensors", folder.dir);
    REQUIRE(shipped);
    CHECK(shipped->stage == "tiny/t2");  // the stage that ships it
    CHECK(shipped->train_steps == 12);

    const ModelInfo* plain = find(b, "plain.safetensors", folder.dir);
    REQUIRE(plain);
    CHECK(plain->stage == "unknown");
    CHECK(plain->train_steps == 0);

    const ModelInfo* corrupt = find(b, "corrupt.safetensors", folder.dir);
    REQUIRE(corrupt);
    CHECK(corrupt->error.find("corrupt.safetensors") != std::string::npos);

    const std::string text = b.text("specden");
    CAPTURE(text);
    CHECK(text.find("models in " + folder.dir.string() + ":\n") != std::string::npos);
    CHECK(text.find("named.safetensors") != std::string::npos);
    CHECK(text.find(" sha256 " + named->sha256.substr(0, 12) + "  recipe tiny/t2, 7 steps\n") != std::string::npos);
    CHECK(text.find("  plain.safetensors") != std::string::npos);
    CHECK(text.find("recipe unknown\n") != std::string::npos);
    CHECK(text.find(" unreadable: ") != std::string::npos);
    // Each name once, where shipped_model_path finds it: the folder first looked in.
    for (const ModelInfo& m : b.models)
        CHECK(fs::path(m.folder) / m.file == fs::path(shipped_model_path(fs::path(m.file).stem().string())));
}
