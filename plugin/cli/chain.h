// SPDX-License-Identifier: Apache-2.0
// The specden command: an oiiotool-style left-to-right chain over an image stack.
#pragma once

#include <string>
#include <vector>

namespace specden::cli {

/// Runs the chain; throws specden::Error on any user error. Returns the exit code.
int run_chain(const std::vector<std::string>& args);

/// The generated help text: every command and modifier comes from one table.
std::string help_text();

}  // namespace specden::cli
