// SPDX-License-Identifier: Apache-2.0
// The specden command: an oiiotool-style left-to-right chain over an image stack.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace specden::cli {

using Modifiers = std::map<std::string, std::string>;

/// One step of a chain: an input file (empty command) or a command with its
/// arguments and :name=value modifiers.
struct Step {
    std::string command;
    std::vector<std::string> args;
    Modifiers modifiers;
};

/// A parsed command line. Nothing is read or written while parsing.
struct Chain {
    std::vector<Step> steps;
    bool help = false;
    bool version = false;  ///< --version: print build_info() and stop
    /// A file name holds a frame pattern (#, @, %0Nd): the steps run once per frame.
    bool sequence = false;
    std::vector<int> frames;  ///< --frames, or the range in a pattern; empty = what exists
    std::string frames_spec;
    bool skip_existing = false;
};

/// Parses and checks the whole command line: commands, modifiers, argument
/// counts, frame patterns and --frames. Throws specden::Error naming the problem.
Chain parse_chain(const std::vector<std::string>& args);

/// What a run did, for callers that check it (the tests).
struct RunStats {
    int frames_written = 0, frames_skipped = 0, frames_failed = 0;
    int denoisers_loaded = 0;  ///< model sets read: once per --denoise setting, not per frame
    std::vector<std::string> warnings;  ///< also printed on stderr
};

/// Parses and runs the chain; throws specden::Error on any user error. Returns the
/// exit code. A sequence runs every frame with the models loaded once; a failing
/// frame is reported with its number and the rest still run, then the status is 1.
int run_chain(const std::vector<std::string>& args, RunStats* stats = nullptr);

/// The generated help text: every command and modifier comes from one table.
std::string help_text();

}  // namespace specden::cli
