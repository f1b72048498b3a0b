// SPDX-License-Identifier: Apache-2.0
// OCIO types behind ColorConfig, shared by the ocio/ sources only (never installed).
#pragma once

#include "color_config.h"

#include <OpenColorIO/OpenColorIO.h>

namespace OCIO = OCIO_NAMESPACE;

namespace specden::ocio {

struct ColorConfig::Impl {
    OCIO::ConstConfigRcPtr config;
};

/// OCIO's CPU processor from `src_space` to `dst_space`; throws specden::Error
/// naming the config and the unknown space, listing the known ones.
OCIO::ConstCPUProcessorRcPtr cpu_processor(const ColorConfig& config, const std::string& dst_space,
                                           const std::string& src_space);

}  // namespace specden::ocio
