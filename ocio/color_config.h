// SPDX-License-Identifier: Apache-2.0
// An OpenColorIO config and the processors specden needs from it.
#pragma once

#include <memory>
#include <string>
#include <vector>

namespace specden::ocio {

/// Which config to use: an explicit path, else $OCIO, else the one specden ships
/// (installed, else in the source tree; OCIO 2.1 has no built-in configs).
std::string resolve_config_path(const std::string& explicit_path);

/// The OpenColorIO library's version, as the running library reports it ("2.2.1").
std::string library_version();

class ColorConfig {
public:
    /// Throws specden::Error naming the config file when it is missing or invalid.
    explicit ColorConfig(const std::string& path = {});
    ~ColorConfig();
    ColorConfig(ColorConfig&&) noexcept;
    ColorConfig& operator=(ColorConfig&&) noexcept;

    const std::string& path() const { return m_path; }
    bool has_color_space(const std::string& name) const;
    std::vector<std::string> color_space_names() const;

    /// Converts packed RGB floats in place from one colour space to another with
    /// OCIO's CPU processor. Errors name the config and both colour spaces.
    void convert(float* rgb, long width, long height, const std::string& dst_space,
                 const std::string& src_space) const;

    /// The OCIO objects, for the other ocio/ sources (color_config_impl.h).
    struct Impl;
    const Impl& impl() const { return *m_impl; }

private:
    std::string m_path;
    std::unique_ptr<Impl> m_impl;
};

}  // namespace specden::ocio
