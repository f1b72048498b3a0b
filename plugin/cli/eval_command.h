// SPDX-License-Identifier: Apache-2.0
// `specden eval`: the paper's Table 1 for noisy renders against references.
#pragma once

#include <string>
#include <vector>

namespace specden::cli {

/// Runs `specden eval ARGS`; throws specden::Error on user errors. Returns the exit code.
int run_eval(const std::vector<std::string>& args);

}  // namespace specden::cli
