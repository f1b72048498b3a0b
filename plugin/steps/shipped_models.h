// SPDX-License-Identifier: Apache-2.0
// Where the shipped models are: the folders looked in, and the file of a model by name.
#pragma once

#include <string>
#include <vector>

namespace specden {

/// The folders shipped models are looked for in, in order: $SPECDEN_MODELS (when set), the
/// install location, the source tree.
std::vector<std::string> shipped_model_dirs();

/// The shipped model `name` ("srd", "mc"): the first of shipped_model_dirs() that holds
/// "<name>.safetensors", else the install path.
std::string find_shipped_model(const std::string& name);

}  // namespace specden
