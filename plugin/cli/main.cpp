// SPDX-License-Identifier: Apache-2.0
// specden command entry point: the one place the CLI turns errors into an exit status.
#include "plugin/cli/chain.h"
#include "plugin/cli/eval_command.h"

#include <cstdio>
#include <exception>

int main(int argc, char** argv)
{
    try {
        std::vector<std::string> args(argv + 1, argv + argc);
        if (!args.empty() && args[0] == "eval")
            return specden::cli::run_eval({args.begin() + 1, args.end()});
        return specden::cli::run_chain(args);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "specden: error: %s\n", e.what());
        return 1;
    }
}
