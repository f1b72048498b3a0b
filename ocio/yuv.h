// SPDX-License-Identifier: Apache-2.0
// Conversions between a working colour space and a YUV space, by OCIO processors.
#pragma once

#include "core/image/image_view.h"
#include "ocio/color_config.h"

#include <memory>
#include <string>

namespace specden::ocio {

/// Y, U, V in channels 0, 1, 2 of a view. The YUV space is defined in the config
/// (specden's: "yuv_bt709", "yuv_bt2020"), so a user's config can bring its own.
class YuvTransform {
public:
    /// Throws specden::Error naming the config and the colour space when either
    /// space is unknown.
    YuvTransform(const ColorConfig& config, const std::string& working_space = "lin_rec709",
                 const std::string& yuv_space = "yuv_bt709");
    ~YuvTransform();
    YuvTransform(YuvTransform&&) noexcept;
    YuvTransform& operator=(YuvTransform&&) noexcept;

    const std::string& working_space() const { return m_working; }
    const std::string& yuv_space() const { return m_yuv; }

    /// In place on the first 3 channels of `view` (strides honoured, so an ROI of a
    /// larger image works).
    void yuv_from_working(const core::ImageView& view) const;
    void working_from_yuv(const core::ImageView& view) const;

private:
    struct Impl;
    std::string m_working, m_yuv;
    std::unique_ptr<Impl> m_impl;
};

}  // namespace specden::ocio
