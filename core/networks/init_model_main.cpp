// SPDX-License-Identifier: Apache-2.0
// specden-init-model: writes a He-initialised, explicitly untrained weights file, so
// the engine and the command can run before specden-train has produced real weights.
#include "core/util/error.h"
#include "core/networks/model.h"

#include <cstdio>
#include <cstring>
#include <string>

using namespace specden::core;

int main(int argc, char** argv)
{
    std::string net = "srd", features = "color,albedo,normal,depth", transfer = "pu", out;
    unsigned seed = 1;
    auto usage = [] {
        std::fprintf(stderr, "usage: specden-init-model [--net srd|balanced] [--features LIST] "
                             "[--transfer pu|log|linear] [--seed N] -o FILE\n");
        return 2;
    };
    for (int i = 1; i < argc; ++i) {
        std::string a = argv[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= argc)
                throw specden::Error("option " + a + " needs a value");
            return argv[++i];
        };
        try {
            if (a == "--net") net = value();
            else if (a == "--features") features = value();
            else if (a == "--transfer") transfer = value();
            else if (a == "--seed") seed = unsigned(std::stoul(value()));
            else if (a == "-o") out = value();
            else if (a == "-h" || a == "--help") return usage(), 0;
            else {
                std::fprintf(stderr, "specden-init-model: error: unknown option \"%s\"\n", a.c_str());
                return usage();
            }
        } catch (const std::exception& e) {
            std::fprintf(stderr, "specden-init-model: error: %s\n", e.what());
            return 2;
        }
    }
    if (out.empty())
        return usage();
    try {
        Model m = Model::untrained(UNetDesc::by_name(net), Features::parse(features),
                                   parse_transfer(transfer), seed);
        m.weights().save(out);
        std::printf("%s: untrained %s network on %s\n", out.c_str(), net.c_str(), features.c_str());
    } catch (const std::exception& e) {
        std::fprintf(stderr, "specden-init-model: error: %s\n", e.what());
        return 1;
    }
    return 0;
}
