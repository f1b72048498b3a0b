// SPDX-License-Identifier: Apache-2.0
#include "yuv.h"

#include "color_config_impl.h"
#include "core/util/error.h"

namespace specden::ocio {

struct YuvTransform::Impl {
    OCIO::ConstCPUProcessorRcPtr to_yuv, from_yuv;
};

namespace {

void apply_processor(const OCIO::ConstCPUProcessorRcPtr& cpu, const core::ImageView& v)
{
    if (v.empty() || v.channels < 3)
        SPECDEN_ERROR("YUV conversion needs a view of at least 3 channels");
    // OCIO's packed description takes byte strides, so ROIs of larger images and
    // images with more channels convert in place.
    OCIO::PackedImageDesc desc(v.data, v.width, v.height, 3, OCIO::BIT_DEPTH_F32,
                               sizeof(float), ptrdiff_t(v.pixel_stride * sizeof(float)),
                               ptrdiff_t(v.row_stride * sizeof(float)));
    cpu->apply(desc);
}

}  // namespace

YuvTransform::YuvTransform(const ColorConfig& config, const std::string& working_space,
                           const std::string& yuv_space)
    : m_working(working_space), m_yuv(yuv_space), m_impl(std::make_unique<Impl>())
{
    m_impl->to_yuv = cpu_processor(config, yuv_space, working_space);
    m_impl->from_yuv = cpu_processor(config, working_space, yuv_space);
}

YuvTransform::~YuvTransform() = default;
YuvTransform::YuvTransform(YuvTransform&&) noexcept = default;
YuvTransform& YuvTransform::operator=(YuvTransform&&) noexcept = default;

void YuvTransform::yuv_from_working(const core::ImageView& view) const
{
    apply_processor(m_impl->to_yuv, view);
}

void YuvTransform::working_from_yuv(const core::ImageView& view) const
{
    apply_processor(m_impl->from_yuv, view);
}

}  // namespace specden::ocio
