// SPDX-License-Identifier: Apache-2.0
#include "color_config_impl.h"

#include "core/util/error.h"

#include <cstdlib>
#include <fstream>

namespace specden::ocio {

std::string library_version() { return OCIO::GetVersion(); }

std::string resolve_config_path(const std::string& explicit_path)
{
    if (!explicit_path.empty())
        return explicit_path;
    if (const char* env = std::getenv("OCIO"); env && *env)
        return env;
    if (std::ifstream(SPECDEN_INSTALL_OCIO_CONFIG))
        return SPECDEN_INSTALL_OCIO_CONFIG;
    return SPECDEN_SOURCE_OCIO_CONFIG;
}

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

OCIO::ConstCPUProcessorRcPtr cpu_processor(const ColorConfig& config, const std::string& dst_space,
                                           const std::string& src_space)
{
    for (const std::string* s : {&src_space, &dst_space})
        if (!config.has_color_space(*s)) {
            std::string known;
            for (const auto& n : config.color_space_names())
                known += (known.empty() ? "" : ", ") + n;
            SPECDEN_ERROR(config.path(), ": unknown colour space \"", *s, "\" (config has ", known, ")");
        }
    try {
        return config.impl()
            .config->getProcessor(src_space.c_str(), dst_space.c_str())
            ->getDefaultCPUProcessor();
    } catch (const OCIO::Exception& e) {
        SPECDEN_ERROR(config.path(), ": OCIO cannot convert \"", src_space, "\" to \"", dst_space,
                      "\": ", e.what());
    }
}

void ColorConfig::convert(float* rgb, long width, long height, const std::string& dst_space,
                          const std::string& src_space) const
{
    auto cpu = cpu_processor(*this, dst_space, src_space);
    OCIO::PackedImageDesc desc(rgb, width, height, 3);
    cpu->apply(desc);
}

}  // namespace specden::ocio
