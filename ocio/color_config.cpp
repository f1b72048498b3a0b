// SPDX-License-Identifier: Apache-2.0
#include "color_config.h"

#include "core/error.h"

#include <OpenColorIO/OpenColorIO.h>

#include <cstdlib>
#include <fstream>

namespace OCIO = OCIO_NAMESPACE;

namespace specden::ocio {

std::string resolve_config_path(const std::string& explicit_path)
{
    if (!explicit_path.empty())
        return explicit_path;
    if (const char* env = std::getenv("OCIO"); env && *env)
        return env;
    return SPECDEN_DEFAULT_OCIO_CONFIG;
}

struct ColorConfig::Impl {
    OCIO::ConstConfigRcPtr config;
};

ColorConfig::ColorConfig(const std::string& path)
    : m_path(resolve_config_path(path)), m_impl(std::make_unique<Impl>())
{
    if (!std::ifstream(m_path))
        SPECDEN_ERROR(m_path, ": cannot open OCIO config");
    try {
        m_impl->config = OCIO::Config::CreateFromFile(m_path.c_str());
        m_impl->config->validate();
    } catch (const OCIO::Exception& e) {
        SPECDEN_ERROR(m_path, ": invalid OCIO config: ", e.what());
    }
}

ColorConfig::~ColorConfig() = default;
ColorConfig::ColorConfig(ColorConfig&&) noexcept = default;
ColorConfig& ColorConfig::operator=(ColorConfig&&) noexcept = default;

bool ColorConfig::has_color_space(const std::string& name) const
{
    return m_impl->config->getColorSpace(name.c_str()) != nullptr;
}

std::vector<std::string> ColorConfig::color_space_names() const
{
    std::vector<std::string> names;
    for (int i = 0; i < m_impl->config->getNumColorSpaces(); ++i)
        names.emplace_back(m_impl->config->getColorSpaceNameByIndex(i));
    return names;
}

void ColorConfig::convert(float* rgb, long width, long height, const std::string& dst_space,
                          const std::string& src_space) const
{
    for (const std::string* s : {&src_space, &dst_space})
        if (!has_color_space(*s)) {
            std::string known;
            for (const auto& n : color_space_names())
                known += (known.empty() ? "" : ", ") + n;
            SPECDEN_ERROR(m_path, ": unknown colour space \"", *s, "\" (config has ", known, ")");
        }
    try {
        auto processor = m_impl->config->getProcessor(src_space.c_str(), dst_space.c_str());
        auto cpu = processor->getDefaultCPUProcessor();
        OCIO::PackedImageDesc desc(rgb, width, height, 3);
        cpu->apply(desc);
    } catch (const OCIO::Exception& e) {
        SPECDEN_ERROR(m_path, ": OCIO cannot convert \"", src_space, "\" to \"", dst_space,
                      "\": ", e.what());
    }
}

}  // namespace specden::ocio
