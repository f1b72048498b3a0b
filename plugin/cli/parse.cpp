// SPDX-License-Identifier: Apache-2.0
// The specden command's argument parsing: the values of arguments and modifiers, the
// command line into a Chain, and --help, all from the command table.
#include "plugin/cli/chain.h"

#include "core/util/error.h"
#include "plugin/cli/frames.h"
#include "plugin/cli/session.h"

#include <OpenImageIO/strutil.h>

#include <algorithm>
#include <cstdlib>

namespace specden::cli {

int to_int(const std::string& cmd, const std::string& what, const std::string& v)
{
    if (!OIIO::Strutil::string_is_int(v))
        SPECDEN_ERROR(cmd, ": ", what, " \"", v, "\" is not an integer");
    return OIIO::Strutil::stoi(v);
}

/// An integer of at least `min`, the error naming the value otherwise.
int to_count(const std::string& cmd, const std::string& what, const std::string& v, int min,
             const char* meaning)
{
    const int n = to_int(cmd, what, v);
    if (n < min)
        SPECDEN_ERROR(cmd, ": ", what, " \"", v, "\" is out of range: expected ", meaning);
    return n;
}

/// A 0|1 switch such as `--denoise:symmetric=1`, the error naming the value otherwise.
int to_switch(const std::string& cmd, const std::string& what, const std::string& v)
{
    if (v != "0" && v != "1") SPECDEN_ERROR(cmd, ":", what, "=", v, ": expected 0 or 1");
    return v == "1" ? 1 : 0;
}

float to_float(const std::string& cmd, const std::string& what, const std::string& v)
{
    char* end = nullptr;
    float f = std::strtof(v.c_str(), &end);
    if (v.empty() || *end != '\0')
        SPECDEN_ERROR(cmd, ": ", what, " \"", v, "\" is not a number");
    return f;
}

const Command* find_command(const std::string& name)
{
    for (const auto& c : commands())
        if (c.name == name) return &c;
    return nullptr;
}

namespace {

Modifiers parse_modifiers(const Command& cmd, const std::string& text)
{
    Modifiers m;
    if (text.empty())
        return m;
    for (auto part : OIIO::Strutil::splits(text, ":")) {
        auto eq = part.find('=');
        if (eq == std::string::npos)
            SPECDEN_ERROR(cmd.name, ": modifier \"", part, "\" needs the form name=value");
        std::string key(part.substr(0, eq)), value(part.substr(eq + 1));
        bool known = false;
        std::string valid;
        for (const auto& mod : cmd.modifiers) {
            known |= mod.name == key;
            valid += (valid.empty() ? "" : ", ") + mod.name;
        }
        if (!known)
            SPECDEN_ERROR(cmd.name, ": unknown modifier \"", key, "\" (valid: ",
                          valid.empty() ? "none" : valid, ")");
        m[key] = value;
    }
    return m;
}

}  // namespace

std::string help_text()
{
    std::string s =
        "specden -- removes the colour noise of spectral Monte Carlo renders\n\n"
        "Usage: specden [INPUT | COMMAND[:mod=val...] ARGS]...\n"
        "Reads left to right like oiiotool: an input file pushes an image, commands act\n"
        "on the top image. Example: specden render.exr --denoise -o clean.exr\n"
        "Evaluation: specden eval --help\n"
        "Version, build and shipped models: specden --version\n\n";
    for (const auto& c : commands()) {
        s += "  " + c.name + (c.args_help.empty() ? "" : " " + c.args_help);
        s += std::string(std::max<size_t>(2, 22 - std::min<size_t>(20, s.size() - s.rfind('\n') - 1)), ' ');
        s += c.help + "\n";
        for (const auto& m : c.modifiers)
            s += "      :" + m.name + "=" + m.type + "  " + m.help + " (default " + m.default_value + ")\n";
    }
    return s;
}

Chain parse_chain(const std::vector<std::string>& args)
{
    Chain chain;
    for (size_t i = 0; i < args.size(); ++i) {
        const std::string& a = args[i];
        if (a == "-h" || a == "--help") {
            chain.help = true;
            return chain;
        }
        if (a == "--version") {
            chain.version = true;
            return chain;
        }
        if (a.size() < 2 || a[0] != '-') {
            chain.steps.push_back({"", {a}, {}});
            continue;
        }
        const auto colon = a.find(':');
        const std::string name = a.substr(0, colon);
        const Command* cmd = find_command(name);
        if (!cmd)
            SPECDEN_ERROR("unknown command \"", name, "\" (see specden --help)");
        Step step{cmd->name, {}, parse_modifiers(*cmd, colon == std::string::npos ? "" : a.substr(colon + 1))};
        if (cmd->nargs > 0 && i + size_t(cmd->nargs) >= args.size())
            SPECDEN_ERROR(cmd->name, ": needs ", cmd->nargs, " argument(s): ", cmd->args_help);
        step.args.assign(args.begin() + long(i) + 1, args.begin() + long(i) + 1 + cmd->nargs);
        i += size_t(cmd->nargs);
        if (cmd->name == "--frames") {
            chain.frames = parse_frame_list(step.args[0]);
            chain.frames_spec = step.args[0];
        } else if (cmd->name == "--skip-existing") {
            chain.skip_existing = true;
        } else {
            chain.steps.push_back(std::move(step));
        }
    }
    // Each file name with a frame pattern, checked now so that a bad one fails
    // before any frame runs.
    for (const Step& step : chain.steps) {
        const Command* cmd = find_command(step.command);
        if (cmd && !cmd->file_args) continue;
        for (const std::string& name : step.args) {
            FramePattern pattern;
            if (parse_frame_pattern(name, pattern)) {
                chain.sequence = true;
                if (chain.frames.empty() && !pattern.framespec.empty()) {
                    chain.frames = parse_frame_list(pattern.framespec);
                    chain.frames_spec = pattern.framespec;
                }
            }
        }
    }
    if (!chain.sequence && !chain.frames.empty())
        SPECDEN_ERROR("--frames ", chain.frames_spec, ": no file name has a frame number (#, @ or %0Nd)");
    if (!chain.sequence && chain.skip_existing)
        SPECDEN_ERROR("--skip-existing: only for sequences (a file name with #, @ or %0Nd)");
    return chain;
}

}  // namespace specden::cli
