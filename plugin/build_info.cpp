// SPDX-License-Identifier: Apache-2.0
// build_info(): the version, the build, the libraries and the shipped models.
#include "specden/build_info.h"

#include "core/engine/engine.h"
#include "core/networks/weights.h"
#include "core/util/sha256.h"
#include "ocio/color_config.h"
#include "plugin/steps/shipped_models.h"
#include "specden_commit.h"  // generated at build time (cmake/specdenCommit.cmake)

#include <OpenImageIO/imageio.h>
#include <OpenImageIO/strutil.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace specden {

namespace fs = std::filesystem;

namespace {

/// "recipe/stage" for each file a recipe in `folder`/recipes ships ("aio.safetensors" ->
/// "aio/aio10"). A recipe that does not parse names nothing.
std::map<std::string, std::string> stages_shipped(const std::string& folder)
{
    std::map<std::string, std::string> out;
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(fs::path(folder) / "recipes", ec)) {
        if (entry.path().extension() != ".json") continue;
        std::ifstream in(entry.path());
        const nlohmann::json r = nlohmann::json::parse(in, nullptr, false);
        if (!r.is_object() || !r.contains("name") || !r["name"].is_string() || !r.contains("stages") ||
            !r["stages"].is_array())
            continue;
        for (const auto& s : r["stages"])
            if (s.is_object() && s.contains("ships") && s["ships"].is_string() && s.contains("name") &&
                s["name"].is_string())
                out[fs::path(s["ships"].get<std::string>()).filename().string()] =
                    r["name"].get<std::string>() + "/" + s["name"].get<std::string>();
    }
    return out;
}

ModelInfo read_model(const std::string& path, const std::map<std::string, std::string>& shipped)
{
    ModelInfo m;
    m.file = fs::path(path).filename().string();
    m.folder = fs::path(path).parent_path().string();
    m.stage = "unknown";
    if (auto it = shipped.find(m.file); it != shipped.end()) m.stage = it->second;
    try {
        std::ifstream in(path, std::ios::binary);
        if (!in) {
            m.error = "cannot open";
            return m;
        }
        std::stringstream ss;
        ss << in.rdbuf();
        const std::string bytes = ss.str();
        m.sha256 = core::sha256_hex(bytes);
        const core::Weights w = core::Weights::parse(bytes, path);
        if (auto it = w.metadata.find("recipe"); it != w.metadata.end() && !it->second.empty()) m.stage = it->second;
        if (auto it = w.metadata.find("train_steps"); it != w.metadata.end())
            m.train_steps = OIIO::Strutil::stoi(it->second);
    } catch (const std::exception& e) {
        m.error = e.what();
    }
    return m;
}

std::string version_string(int v) { return OIIO::Strutil::fmt::format("{}.{}.{}", v / 10000, v / 100 % 100, v % 100); }

}  // namespace

const char* version() { return SPECDEN_VERSION; }

BuildInfo build_info()
{
    BuildInfo b;
    b.version = SPECDEN_VERSION;
    b.commit = SPECDEN_GIT_COMMIT;
    b.compiler = SPECDEN_COMPILER;
    b.build_type = SPECDEN_BUILD_TYPE;
    b.openimageio = version_string(OIIO::openimageio_version());
    try {
        b.onednn = core::onednn_version();
        b.isa = core::Engine().isa_name();
        b.opencolorio = ocio::library_version();
    } catch (const std::exception& e) {
        b.isa = std::string("unknown (") + e.what() + ")";
    }
    // Every model name in any of the folders, read where shipped_model_path() finds it.
    b.model_folders = shipped_model_dirs();
    std::set<std::string> names;
    for (const std::string& folder : b.model_folders) {
        std::error_code ec;
        for (const auto& entry : fs::directory_iterator(folder, ec))
            if (entry.path().extension() == ".safetensors") names.insert(entry.path().stem().string());
    }
    std::map<std::string, std::map<std::string, std::string>> recipes;  // by folder
    for (const std::string& name : names) {
        const std::string path = find_shipped_model(name);
        const std::string folder = fs::path(path).parent_path().string();
        if (!recipes.count(folder)) recipes[folder] = stages_shipped(folder);
        b.models.push_back(read_model(path, recipes[folder]));
    }
    std::stable_sort(b.models.begin(), b.models.end(),
                     [](const ModelInfo& x, const ModelInfo& y) { return x.folder < y.folder; });
    return b;
}

std::string BuildInfo::text(const std::string& program) const
{
    std::string s = program + " " + version + "\n";
    s += "build: commit " + commit + ", " + compiler + ", " + build_type + "\n";
    s += "oneDNN " + onednn + " (ISA " + isa + "), OpenImageIO " + openimageio + ", OpenColorIO " + opencolorio + "\n";
    if (models.empty())
        s += "models: none found in " + OIIO::Strutil::join(model_folders, ", ") + "\n";
    std::string folder;
    for (const ModelInfo& m : models) {
        if (m.folder != folder) s += "models in " + (folder = m.folder) + ":\n";
        s += OIIO::Strutil::fmt::format("  {:<36}", m.file);
        if (!m.error.empty()) {
            s += " unreadable: " + m.error + "\n";
            continue;
        }
        s += " sha256 " + m.sha256.substr(0, 12) + "  recipe " + m.stage;
        if (m.train_steps > 0) s += OIIO::Strutil::fmt::format(", {} steps", m.train_steps);
        s += "\n";
    }
    return s;
}

}  // namespace specden
