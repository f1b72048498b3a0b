// SPDX-License-Identifier: Apache-2.0
#include "plugin/steps/shipped_models.h"

#include <cstdlib>
#include <fstream>

namespace specden {

std::vector<std::string> shipped_model_dirs()
{
    std::vector<std::string> dirs;
    if (const char* env = std::getenv("SPECDEN_MODELS"); env && *env)
        dirs.emplace_back(env);
    dirs.emplace_back(SPECDEN_INSTALL_MODELS_DIR);
    dirs.emplace_back(SPECDEN_SOURCE_MODELS_DIR);
    return dirs;
}

std::string find_shipped_model(const std::string& name)
{
    const std::string file = name + ".safetensors";
    for (const auto& d : shipped_model_dirs())
        if (std::ifstream(d + "/" + file))
            return d + "/" + file;
    return std::string(SPECDEN_INSTALL_MODELS_DIR) + "/" + file;
}

}  // namespace specden
