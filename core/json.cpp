// SPDX-License-Identifier: Apache-2.0
// Strict JSON (RFC 8259) parsing and compact writing.
#include "json.h"

#include "error.h"

#include <cmath>
#include <cstdio>

namespace specden::core {

namespace {

const char* kind_name(Json::Kind k)
{
    switch (k) {
    case Json::Kind::Null: return "null";
    case Json::Kind::Bool: return "a boolean";
    case Json::Kind::Number: return "a number";
    case Json::Kind::String: return "a string";
    case Json::Kind::Array: return "an array";
    case Json::Kind::Object: return "an object";
    }
    return "?";
}

class Parser {
public:
    Parser(const std::string& text, const std::string& what) : m_text(text), m_what(what) {}

    Json document()
    {
        Json v = value(0);
        skip_ws();
        if (m_pos != m_text.size())
            fail("unexpected trailing characters");
        return v;
    }

private:
    [[noreturn]] void fail(const std::string& why) const
    {
        SPECDEN_ERROR(m_what, ": invalid JSON at byte ", m_pos, ": ", why);
    }

    void skip_ws()
    {
        while (m_pos < m_text.size()) {
            char c = m_text[m_pos];
            if (c != ' ' && c != '\t' && c != '\n' && c != '\r')
                break;
            ++m_pos;
        }
    }

    char peek()
    {
        skip_ws();
        if (m_pos >= m_text.size())
            fail("unexpected end of text");
        return m_text[m_pos];
    }

    void expect(char c)
    {
        if (peek() != c)
            fail(std::string("expected '") + c + "'");
        ++m_pos;
    }

    bool take_literal(const char* lit)
    {
        size_t n = std::char_traits<char>::length(lit);
        if (m_text.compare(m_pos, n, lit) != 0)
            return false;
        m_pos += n;
        return true;
    }

    Json value(int depth)
    {
        // Bounds recursion so that a hostile header cannot overflow the stack.
        if (depth > 64)
            fail("nesting deeper than 64 levels");
        char c = peek();
        if (c == '{')
            return object(depth);
        if (c == '[')
            return array(depth);
        if (c == '"')
            return Json(string());
        if (take_literal("true"))
            return Json(true);
        if (take_literal("false"))
            return Json(false);
        if (take_literal("null"))
            return Json();
        return Json(number());
    }

    Json object(int depth)
    {
        expect('{');
        Json::Object obj;
        if (peek() == '}') {
            ++m_pos;
            return Json(std::move(obj));
        }
        for (;;) {
            if (peek() != '"')
                fail("expected a string key");
            std::string key = string();
            expect(':');
            if (obj.count(key))
                fail("duplicate key \"" + key + "\"");
            obj.emplace(std::move(key), value(depth + 1));
            char c = peek();
            ++m_pos;
            if (c == '}')
                return Json(std::move(obj));
            if (c != ',')
                fail("expected ',' or '}'");
        }
    }

    Json array(int depth)
    {
        expect('[');
        Json::Array arr;
        if (peek() == ']') {
            ++m_pos;
            return Json(std::move(arr));
        }
        for (;;) {
            arr.push_back(value(depth + 1));
            char c = peek();
            ++m_pos;
            if (c == ']')
                return Json(std::move(arr));
            if (c != ',')
                fail("expected ',' or ']'");
        }
    }

    void append_utf8(std::string& out, unsigned cp)
    {
        if (cp < 0x80) {
            out += char(cp);
        } else if (cp < 0x800) {
            out += char(0xC0 | (cp >> 6));
            out += char(0x80 | (cp & 0x3F));
        } else if (cp < 0x10000) {
            out += char(0xE0 | (cp >> 12));
            out += char(0x80 | ((cp >> 6) & 0x3F));
            out += char(0x80 | (cp & 0x3F));
        } else {
            out += char(0xF0 | (cp >> 18));
            out += char(0x80 | ((cp >> 12) & 0x3F));
            out += char(0x80 | ((cp >> 6) & 0x3F));
            out += char(0x80 | (cp & 0x3F));
        }
    }

    unsigned hex4()
    {
        if (m_pos + 4 > m_text.size())
            fail("truncated \\u escape");
        unsigned v = 0;
        for (int i = 0; i < 4; ++i) {
            char c = m_text[m_pos++];
            v <<= 4;
            if (c >= '0' && c <= '9') v |= unsigned(c - '0');
            else if (c >= 'a' && c <= 'f') v |= unsigned(c - 'a' + 10);
            else if (c >= 'A' && c <= 'F') v |= unsigned(c - 'A' + 10);
            else fail("bad hex digit in \\u escape");
        }
        return v;
    }

    std::string string()
    {
        ++m_pos;  // opening quote, checked by the caller
        std::string out;
        while (m_pos < m_text.size()) {
            char c = m_text[m_pos++];
            if (c == '"')
                return out;
            if (static_cast<unsigned char>(c) < 0x20)
                fail("control character in string");
            if (c != '\\') {
                out += c;
                continue;
            }
            if (m_pos >= m_text.size())
                break;
            char e = m_text[m_pos++];
            switch (e) {
            case '"': out += '"'; break;
            case '\\': out += '\\'; break;
            case '/': out += '/'; break;
            case 'b': out += '\b'; break;
            case 'f': out += '\f'; break;
            case 'n': out += '\n'; break;
            case 'r': out += '\r'; break;
            case 't': out += '\t'; break;
            case 'u': {
                unsigned cp = hex4();
                if (cp >= 0xD800 && cp < 0xDC00) {
                    if (!take_literal("\\u"))
                        fail("unpaired surrogate");
                    unsigned lo = hex4();
                    if (lo < 0xDC00 || lo >= 0xE000)
                        fail("bad low surrogate");
                    cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
                }
                append_utf8(out, cp);
                break;
            }
            default: fail(std::string("bad escape '\\") + e + "'");
            }
        }
        fail("unterminated string");
    }

    double number()
    {
        size_t start = m_pos;
        auto digits = [&] {
            size_t d = m_pos;
            while (m_pos < m_text.size() && m_text[m_pos] >= '0' && m_text[m_pos] <= '9')
                ++m_pos;
            return m_pos > d;
        };
        if (m_pos < m_text.size() && m_text[m_pos] == '-')
            ++m_pos;
        if (!digits())
            fail("expected a value");
        if (m_pos < m_text.size() && m_text[m_pos] == '.') {
            ++m_pos;
            if (!digits())
                fail("expected digits after '.'");
        }
        if (m_pos < m_text.size() && (m_text[m_pos] == 'e' || m_text[m_pos] == 'E')) {
            ++m_pos;
            if (m_pos < m_text.size() && (m_text[m_pos] == '+' || m_text[m_pos] == '-'))
                ++m_pos;
            if (!digits())
                fail("expected exponent digits");
        }
        return std::strtod(m_text.substr(start, m_pos - start).c_str(), nullptr);
    }

    const std::string& m_text;
    const std::string& m_what;
    size_t m_pos = 0;
};

void dump_string(std::string& out, const std::string& s)
{
    out += '"';
    for (char c : s) {
        switch (c) {
        case '"': out += "\\\""; break;
        case '\\': out += "\\\\"; break;
        case '\n': out += "\\n"; break;
        case '\r': out += "\\r"; break;
        case '\t': out += "\\t"; break;
        default:
            if (static_cast<unsigned char>(c) < 0x20) {
                char buf[8];
                std::snprintf(buf, sizeof buf, "\\u%04x", unsigned(c));
                out += buf;
            } else {
                out += c;
            }
        }
    }
    out += '"';
}

void dump_value(std::string& out, const Json& v);

}  // namespace

#define SPECDEN_JSON_EXPECT(k)                                                       \
    if (m_kind != Kind::k)                                                           \
    SPECDEN_ERROR(what, ": expected ", kind_name(Kind::k), ", found ", kind_name(m_kind))

const std::string& Json::as_string(const std::string& what) const
{
    SPECDEN_JSON_EXPECT(String);
    return m_string;
}

double Json::as_number(const std::string& what) const
{
    SPECDEN_JSON_EXPECT(Number);
    return m_number;
}

uint64_t Json::as_index(const std::string& what) const
{
    SPECDEN_JSON_EXPECT(Number);
    if (!(m_number >= 0) || m_number != std::floor(m_number) || m_number > 9.0e15)
        SPECDEN_ERROR(what, ": expected a non-negative integer, found ", m_number);
    return uint64_t(m_number);
}

bool Json::as_bool(const std::string& what) const
{
    SPECDEN_JSON_EXPECT(Bool);
    return m_bool;
}

const Json::Array& Json::as_array(const std::string& what) const
{
    SPECDEN_JSON_EXPECT(Array);
    return m_array;
}

const Json::Object& Json::as_object(const std::string& what) const
{
    SPECDEN_JSON_EXPECT(Object);
    return m_object;
}

#undef SPECDEN_JSON_EXPECT

const Json* Json::find(const std::string& key) const
{
    if (m_kind != Kind::Object)
        return nullptr;
    auto it = m_object.find(key);
    return it == m_object.end() ? nullptr : &it->second;
}

namespace {
void dump_value(std::string& out, const Json& v)
{
    switch (v.kind()) {
    case Json::Kind::Null: out += "null"; break;
    case Json::Kind::Bool: out += v.as_bool("") ? "true" : "false"; break;
    case Json::Kind::Number: {
        double n = v.as_number("");
        char buf[32];
        if (n == std::floor(n) && std::fabs(n) < 1e15)
            std::snprintf(buf, sizeof buf, "%lld", static_cast<long long>(n));
        else
            std::snprintf(buf, sizeof buf, "%.9g", n);
        out += buf;
        break;
    }
    case Json::Kind::String: dump_string(out, v.as_string("")); break;
    case Json::Kind::Array: {
        out += '[';
        bool first = true;
        for (const Json& e : v.as_array("")) {
            if (!first) out += ',';
            first = false;
            dump_value(out, e);
        }
        out += ']';
        break;
    }
    case Json::Kind::Object: {
        out += '{';
        bool first = true;
        for (const auto& [k, e] : v.as_object("")) {
            if (!first) out += ',';
            first = false;
            dump_string(out, k);
            out += ':';
            dump_value(out, e);
        }
        out += '}';
        break;
    }
    }
}
}  // namespace

std::string Json::dump() const
{
    std::string out;
    dump_value(out, *this);
    return out;
}

Json Json::parse(const std::string& text, const std::string& what)
{
    return Parser(text, what).document();
}

}  // namespace specden::core
