// SPDX-License-Identifier: Apache-2.0
// A small JSON value, parser and writer: enough for safetensors headers.
//
// None of specden's allowed dependencies (OIIO, OCIO, OpenEXR, oneDNN) exposes a JSON
// parser, and the safetensors header is plain JSON, so specden carries this one.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace specden::core {

class Json {
public:
    enum class Kind { Null, Bool, Number, String, Array, Object };
    using Array = std::vector<Json>;
    using Object = std::map<std::string, Json>;

    Json() = default;
    Json(bool b) : m_kind(Kind::Bool), m_bool(b) {}
    Json(double n) : m_kind(Kind::Number), m_number(n) {}
    Json(int n) : m_kind(Kind::Number), m_number(n) {}
    Json(int64_t n) : m_kind(Kind::Number), m_number(double(n)) {}
    Json(std::string s) : m_kind(Kind::String), m_string(std::move(s)) {}
    Json(const char* s) : m_kind(Kind::String), m_string(s) {}
    Json(Array a) : m_kind(Kind::Array), m_array(std::move(a)) {}
    Json(Object o) : m_kind(Kind::Object), m_object(std::move(o)) {}

    Kind kind() const { return m_kind; }
    bool is_object() const { return m_kind == Kind::Object; }
    bool is_array() const { return m_kind == Kind::Array; }
    bool is_string() const { return m_kind == Kind::String; }
    bool is_number() const { return m_kind == Kind::Number; }

    /// Accessors throw specden::Error naming `what` when the kind is wrong.
    const std::string& as_string(const std::string& what) const;
    double as_number(const std::string& what) const;
    /// A number that must be a non-negative integer (shapes, offsets).
    uint64_t as_index(const std::string& what) const;
    bool as_bool(const std::string& what) const;
    const Array& as_array(const std::string& what) const;
    const Object& as_object(const std::string& what) const;

    /// Member lookup; nullptr when absent or when this is not an object.
    const Json* find(const std::string& key) const;

    /// Compact serialisation; numbers that are integers print without a fraction.
    std::string dump() const;

    /// Parses a whole document; throws specden::Error "what: ..." with the byte offset.
    static Json parse(const std::string& text, const std::string& what);

private:
    Kind m_kind = Kind::Null;
    bool m_bool = false;
    double m_number = 0;
    std::string m_string;
    Array m_array;
    Object m_object;
};

}  // namespace specden::core
