// SPDX-License-Identifier: Apache-2.0
#include "core/util/json_fields.h"

#include "core/util/error.h"

#include <cmath>
#include <set>
#include <vector>

namespace specden::core {

namespace {

constexpr int max_depth = 64;

/// A validating pass before nlohmann builds the value: it refuses what the DOM
/// parser would accept silently (duplicate keys, the last one winning; unbounded
/// nesting) and keeps the byte offset of the first error.
class StrictChecker : public nlohmann::json_sax<Json> {
public:
    std::string error;

    bool null() override { return true; }
    bool boolean(bool) override { return true; }
    bool number_integer(number_integer_t) override { return true; }
    bool number_unsigned(number_unsigned_t) override { return true; }
    bool number_float(number_float_t, const string_t&) override { return true; }
    bool string(string_t&) override { return true; }
    bool binary(binary_t&) override { return true; }
    bool start_object(std::size_t) override { return push(true); }
    bool end_object() override { return pop(); }
    bool start_array(std::size_t) override { return push(false); }
    bool end_array() override { return pop(); }
    bool key(string_t& k) override
    {
        if (!m_keys.back().insert(k).second) {
            error = "duplicate key \"" + k + "\"";
            return false;
        }
        return true;
    }
    bool parse_error(std::size_t position, const std::string&, const nlohmann::detail::exception& e) override
    {
        // nlohmann's message already says "at line L, column C"; keep ours by byte.
        std::string why = e.what();
        const auto colon = why.rfind(": ");
        error = "at byte " + std::to_string(position > 0 ? position - 1 : 0) + ": " +
                (colon == std::string::npos ? why : why.substr(colon + 2));
        return false;
    }

private:
    bool push(bool object)
    {
        if (int(m_keys.size()) >= max_depth) {
            error = "nested deeper than " + std::to_string(max_depth) + " levels";
            return false;
        }
        m_keys.emplace_back();
        if (!object) m_keys.back().insert("\x01[array]");  // arrays have no keys
        return true;
    }
    bool pop()
    {
        m_keys.pop_back();
        return true;
    }
    std::vector<std::set<std::string>> m_keys;
};

const char* kind_name(const Json& j)
{
    switch (j.type()) {
    case Json::value_t::null: return "null";
    case Json::value_t::boolean: return "a boolean";
    case Json::value_t::number_integer:
    case Json::value_t::number_unsigned:
    case Json::value_t::number_float: return "a number";
    case Json::value_t::string: return "a string";
    case Json::value_t::array: return "an array";
    case Json::value_t::object: return "an object";
    default: return "an unsupported value";
    }
}

[[noreturn]] void wrong_kind(const Json& j, const std::string& what, const char* expected)
{
    SPECDEN_ERROR(what, ": expected ", expected, ", found ", kind_name(j));
}

}  // namespace

Json parse_json(const std::string& text, const std::string& what)
{
    StrictChecker checker;
    if (!Json::sax_parse(text, &checker)) {
        const std::string why = checker.error.empty() ? "malformed" : checker.error;
        SPECDEN_ERROR(what, ": invalid JSON ", why.rfind("at byte", 0) == 0 ? why : "(" + why + ")");
    }
    return Json::parse(text);
}

std::string dump_json(const Json& j)
{
    return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

const std::string& json_string(const Json& j, const std::string& what)
{
    if (!j.is_string()) wrong_kind(j, what, "a string");
    return j.get_ref<const std::string&>();
}

double json_number(const Json& j, const std::string& what)
{
    if (!j.is_number()) wrong_kind(j, what, "a number");
    return j.get<double>();
}

uint64_t json_index(const Json& j, const std::string& what)
{
    if (j.is_number_unsigned()) return j.get<uint64_t>();
    const double v = json_number(j, what);
    if (!(v >= 0) || v != std::floor(v) || v > 9007199254740992.0)
        SPECDEN_ERROR(what, ": expected a non-negative integer, found ", v);
    return uint64_t(v);
}

bool json_bool(const Json& j, const std::string& what)
{
    if (!j.is_boolean()) wrong_kind(j, what, "a boolean");
    return j.get<bool>();
}

const Json& json_array(const Json& j, const std::string& what)
{
    if (!j.is_array()) wrong_kind(j, what, "an array");
    return j;
}

const Json& json_object(const Json& j, const std::string& what)
{
    if (!j.is_object()) wrong_kind(j, what, "an object");
    return j;
}

const Json* json_find(const Json& j, const std::string& key)
{
    if (!j.is_object()) return nullptr;
    const auto it = j.find(key);
    return it == j.end() ? nullptr : &*it;
}

}  // namespace specden::core
