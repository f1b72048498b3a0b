// SPDX-License-Identifier: Apache-2.0
#include "core/networks/weights.h"

#include "core/util/atomic_file.h"
#include "core/engine/bf16.h"
#include "core/util/error.h"
#include "core/util/json_fields.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace specden::core {

namespace {

// A header larger than this is corrupt, not a big model: ours are a few KB.
constexpr uint64_t max_header_bytes = 100u << 20;

float float_from_half(uint16_t h)
{
    const uint32_t sign = uint32_t(h >> 15) << 31;
    int exp = (h >> 10) & 0x1F;
    uint32_t mant = h & 0x3FF;
    uint32_t bits;
    if (exp == 0x1F) {
        bits = sign | 0x7F800000u | (mant << 13);
    } else if (exp == 0) {
        if (mant == 0) {
            bits = sign;
        } else {  // subnormal: normalise
            exp = 1;
            while (!(mant & 0x400)) {
                mant <<= 1;
                --exp;
            }
            mant &= 0x3FF;
            bits = sign | uint32_t(exp + 112) << 23 | (mant << 13);
        }
    } else {
        bits = sign | uint32_t(exp + 112) << 23 | (mant << 13);
    }
    float f;
    std::memcpy(&f, &bits, 4);
    return f;
}

size_t dtype_byte_size(const std::string& dtype)
{
    if (dtype == "F32") return 4;
    if (dtype == "F16" || dtype == "BF16") return 2;
    return 0;
}

}  // namespace

std::string shape_string(const std::vector<int64_t>& shape)
{
    std::string s;
    for (size_t i = 0; i < shape.size(); ++i)
        s += (i ? "x" : "") + std::to_string(shape[i]);
    return shape.empty() ? "scalar" : s;
}

std::string WeightTensor::shape_string() const { return core::shape_string(shape); }

const WeightTensor& Weights::require(const std::string& name,
                                     const std::vector<int64_t>& shape) const
{
    auto it = tensors.find(name);
    if (it == tensors.end())
        SPECDEN_ERROR(source, ": missing tensor \"", name, "\" (expected ", shape_string(shape), ")");
    if (it->second.shape != shape)
        SPECDEN_ERROR(source, ": tensor \"", name, "\" is ", it->second.shape_string(),
                      ", expected ", core::shape_string(shape));
    return it->second;
}

const std::string& Weights::meta(const std::string& key) const
{
    auto it = metadata.find(key);
    if (it == metadata.end())
        SPECDEN_ERROR(source, ": metadata has no \"", key, "\"");
    return it->second;
}

Weights Weights::load(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    if (!in)
        SPECDEN_ERROR(path, ": cannot open weights file");
    std::ostringstream ss;
    ss << in.rdbuf();
    if (in.bad())
        SPECDEN_ERROR(path, ": read error");
    return parse(ss.str(), path);
}

Weights Weights::parse(const std::string& bytes, const std::string& source)
{
    Weights w;
    w.source = source;
    if (bytes.size() < 8)
        SPECDEN_ERROR(source, ": file is ", bytes.size(),
                      " bytes, too short for the 8-byte safetensors header length");
    uint64_t header_len = 0;
    for (int i = 7; i >= 0; --i)
        header_len = header_len << 8 | static_cast<unsigned char>(bytes[i]);
    if (header_len > max_header_bytes || header_len > bytes.size() - 8)
        SPECDEN_ERROR(source, ": header length ", header_len, " exceeds the file's ",
                      bytes.size() - 8, " remaining bytes (truncated or not safetensors)");
    const Json header = parse_json(bytes.substr(8, header_len), source + ": header");
    const size_t data_begin = 8 + header_len;
    const uint64_t data_size = bytes.size() - data_begin;

    struct Range { uint64_t begin, end; std::string name; };
    std::vector<Range> ranges;
    for (const auto& [name, entry] : json_object(header, source + ": header").items()) {
        if (name == "__metadata__") {
            for (const auto& [k, v] : json_object(entry, source + ": __metadata__").items())
                w.metadata[k] = json_string(v, source + ": __metadata__ \"" + k + "\"");
            continue;
        }
        const std::string what = source + ": tensor \"" + name + "\"";
        const Json* dtype = json_find(json_object(entry, what), "dtype");
        const Json* shape = json_find(entry, "shape");
        const Json* offsets = json_find(entry, "data_offsets");
        if (!dtype || !shape || !offsets)
            SPECDEN_ERROR(what, " needs dtype, shape and data_offsets");
        const std::string& dt = json_string(*dtype, what + " dtype");
        const size_t elem = dtype_byte_size(dt);
        if (elem == 0)
            SPECDEN_ERROR(what, " has unsupported dtype \"", dt, "\" (expected F32, F16 or BF16)");
        WeightTensor t;
        uint64_t count = 1;
        for (const Json& d : json_array(*shape, what + " shape")) {
            t.shape.push_back(int64_t(json_index(d, what + " shape")));
            count *= uint64_t(t.shape.back());
        }
        const Json& off = json_array(*offsets, what + " data_offsets");
        if (off.size() != 2)
            SPECDEN_ERROR(what, ": data_offsets must be [begin, end]");
        const uint64_t begin = json_index(off[0], what), end = json_index(off[1], what);
        if (begin > end || end > data_size)
            SPECDEN_ERROR(what, ": bytes [", begin, ", ", end, ") lie outside the ", data_size,
                          " data bytes (truncated file?)");
        if (end - begin != count * elem)
            SPECDEN_ERROR(what, ": shape ", t.shape_string(), " of ", dt, " needs ", count * elem,
                          " bytes, data_offsets give ", end - begin);
        const unsigned char* p =
            reinterpret_cast<const unsigned char*>(bytes.data()) + data_begin + begin;
        t.values.resize(count);
        for (uint64_t i = 0; i < count; ++i) {
            float v;
            if (elem == 4) {
                uint32_t u = uint32_t(p[4 * i]) | uint32_t(p[4 * i + 1]) << 8 |
                             uint32_t(p[4 * i + 2]) << 16 | uint32_t(p[4 * i + 3]) << 24;
                std::memcpy(&v, &u, 4);
            } else {
                uint16_t h = uint16_t(p[2 * i] | p[2 * i + 1] << 8);
                v = dt == "BF16" ? float_from_bf16(h) : float_from_half(h);
            }
            if (!std::isfinite(v))
                SPECDEN_ERROR(what, ": value ", i, " is ", v, " (corrupt weights)");
            t.values[i] = v;
        }
        ranges.push_back({begin, end, name});
        w.tensors.emplace(name, std::move(t));
    }
    // safetensors requires the ranges to tile the data exactly.
    std::sort(ranges.begin(), ranges.end(),
              [](const Range& a, const Range& b) { return a.begin < b.begin; });
    uint64_t cursor = 0;
    for (const Range& r : ranges) {
        if (r.begin != cursor)
            SPECDEN_ERROR(source, ": tensor \"", r.name, "\" starts at byte ", r.begin,
                          ", expected ", cursor, " (overlapping or gapped data)");
        cursor = r.end;
    }
    if (cursor != data_size)
        SPECDEN_ERROR(source, ": ", data_size - cursor, " trailing bytes after the last tensor");
    return w;
}

std::string Weights::serialize(DataType dtype) const
{
    Json header = Json::object();
    header["__metadata__"] = Json(metadata);
    std::string data;
    for (const auto& [name, t] : tensors) {
        const int64_t begin = int64_t(data.size());
        for (float v : t.values) {
            if (dtype == DataType::F32) {
                uint32_t u;
                std::memcpy(&u, &v, 4);
                for (int b = 0; b < 4; ++b)
                    data += char((u >> (8 * b)) & 0xFF);
            } else {
                uint16_t h = bf16_from_float(v);
                data += char(h & 0xFF);
                data += char(h >> 8);
            }
        }
        header[name] = {{"dtype", dtype == DataType::F32 ? "F32" : "BF16"},
                        {"shape", t.shape},
                        {"data_offsets", {begin, int64_t(data.size())}}};
    }
    std::string json = dump_json(header);
    // Pad with spaces to 8 bytes so the data is aligned, as safetensors' writer does.
    json.append((8 - json.size() % 8) % 8, ' ');
    std::string out(8, '\0');
    uint64_t n = json.size();
    for (int i = 0; i < 8; ++i)
        out[i] = char((n >> (8 * i)) & 0xFF);
    return out + json + data;
}

void Weights::save(const std::string& path, DataType dtype) const
{
    write_file_atomically(path, serialize(dtype));
}

}  // namespace specden::core
