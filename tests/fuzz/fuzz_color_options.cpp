// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: OCIO configs and the colour options. An input that starts
// with "ocio_profile_version" is a whole config file; any other is newline-
// separated option values (working space, merge space, mode, precision,
// transfer) as the command line passes them, against specden's shipped config.
#include "core/engine/engine.h"
#include "core/util/error.h"
#include "core/engine/transfer.h"
#include "ocio/color_config.h"
#include "plugin/pipeline/pipeline.h"
#include "ocio/yuv.h"

#include <OpenImageIO/strutil.h>

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>
#include <unistd.h>

namespace {

void try_spaces(const specden::ocio::ColorConfig& config, const std::string& working, const std::string& yuv)
{
    specden::ocio::YuvTransform t(config, working, yuv);
    float px[6] = {0.2f, 0.5f, 0.1f, -0.01f, 3.f, 0.f};
    t.yuv_from_working(specden::core::ImageView::packed(px, 2, 1, 3));
    t.working_from_yuv(specden::core::ImageView::packed(px, 2, 1, 3));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
    const std::string text(reinterpret_cast<const char*>(data), size);
    try {
        if (text.rfind("ocio_profile_version", 0) == 0) {
            static const std::string path = "/tmp/specden_fuzz_" + std::to_string(::getpid()) + ".ocio";
            std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
            specden::ocio::ColorConfig config(path);
            const auto names = config.color_space_names();
            if (names.size() >= 2) try_spaces(config, names[0], names[1]);
            return 0;
        }
        std::vector<std::string> f;
        for (auto v : OIIO::Strutil::splits(text, "\n", 6)) f.emplace_back(v);
        f.resize(5);
        static const specden::ocio::ColorConfig shipped(SPECDEN_SHIPPED_OCIO);
        try {
            try_spaces(shipped, f[0].empty() ? "lin_rec709" : f[0], f[1].empty() ? "yxy_bt709" : f[1]);
        } catch (const specden::Error&) {
        }
        try {
            specden::pipeline::parse_mode(f[2]);
        } catch (const specden::Error&) {
        }
        try {
            specden::core::parse_precision(f[3]);
        } catch (const specden::Error&) {
        }
        specden::core::parse_transfer(f[4]);
    } catch (const specden::Error&) {
    }
    return 0;
}
