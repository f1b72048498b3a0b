// SPDX-License-Identifier: Apache-2.0
/// @file build_info.h
/// Which build of specden this is and which models it runs, for bug reports: what
/// `specden --version`, `specden-train --version` and Python's `specden.build_info()` give.
#pragma once

#include <string>
#include <vector>

namespace specden {

/// A shipped model file, as build_info() found it.
struct ModelInfo {
    std::string file;    ///< "aio.safetensors"
    std::string folder;  ///< where shipped_model_path() finds it
    std::string sha256;  ///< the file's SHA-256, 64 hex digits (empty when unreadable)
    /// The recipe stage that made it, "recipe/stage" ("aio/aio10"): the weights' "recipe"
    /// metadata (scripts/train/reproduce.py writes it), else the stage of the recipes beside
    /// the models (recipes/*.json) that ships this file; "unknown" without either.
    std::string stage;
    long long train_steps = 0;  ///< the metadata's "train_steps" (0: none recorded)
    std::string error;          ///< why the file could not be read; empty when it was
};

struct BuildInfo {
    std::string version;     ///< the project's version (CMake's project(VERSION)): "0.1.0"
    /// The git commit of the source tree it was built from, 12 hex digits with "-dirty" for
    /// uncommitted changes; "unknown" outside a git checkout (a tarball).
    std::string commit;
    std::string compiler;    ///< "GNU 12.2.0"
    std::string build_type;  ///< "Release"
    std::string onednn;      ///< the oneDNN library's version: "2.6.3"
    std::string isa;         ///< the instruction set oneDNN runs on this CPU: "avx512_core_bf16"
    std::string openimageio, opencolorio;  ///< the libraries' versions
    std::vector<ModelInfo> models;         ///< by folder, then by file name
    /// The folders looked in for models, in shipped_model_path()'s order.
    std::vector<std::string> model_folders;

    /// The text of --version: "<program> <version>", the build, the libraries, the models.
    std::string text(const std::string& program = "specden") const;
};

/// The project's version: "0.1.0".
const char* version();

/// The build, and the shipped models read and hashed (every "*.safetensors" in the folders
/// shipped_model_path() looks in, each name where it finds it): a fraction of a second.
/// Never throws; a model that cannot be read keeps its error.
BuildInfo build_info();

}  // namespace specden
