// SPDX-License-Identifier: Apache-2.0
// SHA-256 (FIPS 180-4), for the checksums of shipped models that --version prints.
#pragma once

#include <string>
#include <string_view>

namespace specden::core {

/// The SHA-256 digest of `bytes` as 64 lower-case hex digits, as `sha256sum` prints it.
std::string sha256_hex(std::string_view bytes);

}  // namespace specden::core
