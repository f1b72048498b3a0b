// SPDX-License-Identifier: Apache-2.0
// JSON through nlohmann-json (Debian's nlohmann-json3-dev), with the checks that
// safetensors headers and network descriptions need: a strict parse that names the
// document and the byte, and typed field access whose errors name the field.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>

namespace specden::core {

using Json = nlohmann::json;

/// Parses a whole document. Throws specden::Error "what: invalid JSON at byte N: ..."
/// on malformed text, a duplicate key (RFC 8259 leaves it open; safetensors readers
/// disagree on which wins, so none is accepted) or nesting deeper than 64.
Json parse_json(const std::string& text, const std::string& what);

/// Compact text; invalid UTF-8 in strings (file names in provenance) is replaced, not thrown.
std::string dump_json(const Json& j);

/// Typed access: each throws specden::Error "what: expected ..., found ..." on the wrong kind.
const std::string& json_string(const Json& j, const std::string& what);
double json_number(const Json& j, const std::string& what);
/// A non-negative integer (shapes, byte offsets): an integral number in [0, 2^53].
uint64_t json_index(const Json& j, const std::string& what);
bool json_bool(const Json& j, const std::string& what);
const Json& json_array(const Json& j, const std::string& what);
const Json& json_object(const Json& j, const std::string& what);

/// Member lookup; nullptr when absent or when `j` is not an object.
const Json* json_find(const Json& j, const std::string& key);

}  // namespace specden::core
