// SPDX-License-Identifier: Apache-2.0
// Named weight tensors and their safetensors file format.
//
// Layout (https://github.com/huggingface/safetensors): an 8-byte little-endian
// header length N, N bytes of JSON mapping each tensor name to its dtype, shape and
// [begin, end) byte offsets into the data that follows, plus "__metadata__" (a map of
// strings), then the raw little-endian data. Python reads it with safetensors as is.
#pragma once

#include "core/engine/tensor_desc.h"

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace specden::core {

struct WeightTensor {
    std::vector<int64_t> shape;
    std::vector<float> values;  ///< always held as f32, whatever the file stored

    std::string shape_string() const;
};

class Weights {
public:
    /// Where the weights came from, for messages ("models/srd.safetensors").
    std::string source = "<memory>";
    std::map<std::string, std::string> metadata;
    std::map<std::string, WeightTensor> tensors;

    /// The tensor `name` with exactly `shape`; throws specden::Error naming the source,
    /// the tensor and both shapes otherwise.
    const WeightTensor& require(const std::string& name, const std::vector<int64_t>& shape) const;
    /// Metadata value; throws specden::Error naming the key if absent.
    const std::string& meta(const std::string& key) const;

    /// Reads and checks a safetensors file: header length, JSON, dtypes (F32, F16,
    /// BF16), shapes against byte ranges, ranges in bounds, contiguous and not
    /// overlapping, and every value finite. Errors name the file and the tensor.
    static Weights load(const std::string& path);
    static Weights parse(const std::string& bytes, const std::string& source);

    /// Serialises with tensors sorted by name and stored as `dtype`.
    std::string serialize(DataType dtype = DataType::F32) const;
    /// Writes to a temporary file beside `path`, then renames it, so a failure never
    /// leaves a truncated file or damages an existing one.
    void save(const std::string& path, DataType dtype = DataType::F32) const;
};

/// Shape as "64x96x3x3".
std::string shape_string(const std::vector<int64_t>& shape);

}  // namespace specden::core
