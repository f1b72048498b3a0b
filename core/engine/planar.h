// SPDX-License-Identifier: Apache-2.0
// Planar [batch][channels][height][width] floats to and from the engine's blocked
// tensor layout (f32 or bf16): for code that works outside oneDNN's primitives
// (training's loss, the kernel-predicting reconstruction).
#pragma once

#include "core/engine/tensor_desc.h"

#include <vector>

namespace specden::core {

/// Element `i` of a tensor of `t`'s dtype, as float.
float load(const TensorDesc& t, const void* p, size_t i);
/// Stores `v` as element `i` (rounded to bf16 where the tensor is bf16).
void store(const TensorDesc& t, void* p, size_t i, float v);

/// Writes the first `channels` channels of every image of `t` from `planar`; the
/// padded channels are set to 0.
void pack_planar(const TensorDesc& t, int channels, const std::vector<float>& planar, void* blocked);
/// The first `channels` channels of every image of `t`, planar.
std::vector<float> unpack_planar(const TensorDesc& t, int channels, const void* blocked);
/// Channels `first` to `first + channels - 1` of every image of `t`, planar.
std::vector<float> unpack_planar(const TensorDesc& t, int first, int channels, const void* blocked);

}  // namespace specden::core
