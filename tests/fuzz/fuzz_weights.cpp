// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: a weights file (safetensors header and data) as the loader
// sees it, then as a model. specden::Error is the expected refusal; anything
// else escaping, or a sanitizer report, is a bug.
#include "core/util/error.h"
#include "core/networks/model.h"
#include "core/networks/weights.h"

#include <cstddef>
#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
    const std::string bytes(reinterpret_cast<const char*>(data), size);
    try {
        specden::core::Weights w = specden::core::Weights::parse(bytes, "fuzz.safetensors");
        specden::core::Model::from_weights(std::move(w));
    } catch (const specden::Error&) {
    }
    return 0;
}
