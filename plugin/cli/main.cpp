// SPDX-License-Identifier: Apache-2.0
// specden command entry point: the one place the CLI turns errors into an exit status.
#include "plugin/cli/chain.h"

#include <cstdio>
#include <exception>

int main(int argc, char** argv)
{
    try {
        return specden::cli::run_chain(std::vector<std::string>(argv + 1, argv + argc));
    } catch (const std::exception& e) {
        std::fprintf(stderr, "specden: error: %s\n", e.what());
        return 1;
    }
}
