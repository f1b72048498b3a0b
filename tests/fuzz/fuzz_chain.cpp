// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: the command-chain parser (commands, :name=value modifiers,
// argument counts, frame patterns, --frames). The input is NUL- or newline-
// separated arguments. Parsing reads and writes no file.
#include "core/util/error.h"
#include "plugin/cli/chain.h"
#include "plugin/cli/frames.h"

#include <cstddef>
#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
    std::vector<std::string> args(1);
    for (size_t i = 0; i < size && args.size() < 64; ++i) {
        const char c = char(data[i]);
        if (c == '\0' || c == '\n') args.emplace_back();
        else args.back() += c;
    }
    try {
        const specden::cli::Chain chain = specden::cli::parse_chain(args);
        // Expanding a frame pattern is what a sequence does next with it.
        for (const auto& step : chain.steps)
            for (const auto& a : step.args) {
                specden::cli::FramePattern p;
                if (specden::cli::parse_frame_pattern(a, p))
                    for (int f : {0, 1, -7, 99999})
                        (void)specden::cli::frame_file_name(p, f);
            }
    } catch (const specden::Error&) {
    }
    return 0;
}
