// SPDX-License-Identifier: Apache-2.0
// Writing a file so that a failure never leaves a partial file or damages an old one.
#pragma once

#include <string>

namespace specden::core {

/// Writes `bytes` to a temporary file beside `path`, then renames it into place.
/// Throws specden::Error naming `path` on failure; the temporary file is removed.
void write_file_atomically(const std::string& path, const std::string& bytes);

}  // namespace specden::core
