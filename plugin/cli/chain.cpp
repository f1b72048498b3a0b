// SPDX-License-Identifier: Apache-2.0
// The specden command's image stack and sequence loop: a chain's steps run left to right
// over a stack of images, once, or once per frame with the models loaded once.
#include "plugin/cli/chain.h"

#include "core/util/error.h"
#include "plugin/cli/frames.h"
#include "plugin/cli/session.h"
#include "specden/build_info.h"

#include <OpenImageIO/imagebuf.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <future>
#include <unistd.h>

namespace specden::cli {

namespace fs = std::filesystem;

OIIO::ImageBuf pop(State& s, const std::string& cmd)
{
    if (s.stack.empty())
        SPECDEN_ERROR(cmd, ": needs an image, but none has been read (give an input file first)");
    OIIO::ImageBuf top = std::move(s.stack.back());
    s.stack.pop_back();
    return top;
}

OIIO::ImageBuf read_image(State& s, const std::string& path)
{
    if (!fs::exists(path))
        SPECDEN_ERROR(path, ": no such file");
    // OIIO reports an unreadable file as "not an OpenEXR file"; say what it is.
    if (std::FILE* f = std::fopen(path.c_str(), "rb"))
        std::fclose(f);
    else
        SPECDEN_ERROR(path, ": cannot open: ", std::strerror(errno));
    const auto start = std::chrono::steady_clock::now();
    OIIO::ImageBuf buf;
    // Read ahead while the frame before ran: the time counted is the wait for it.
    if (auto it = s.session->prefetched.find(path); it != s.session->prefetched.end()) {
        Prefetched p = it->second.get();
        s.session->prefetched.erase(it);
        if (!p.error.empty()) SPECDEN_ERROR(path, ": cannot read: ", p.error);
        buf = std::move(p.image);
    } else {
        buf.reset(path);
        if (!buf.read(0, 0, true, OIIO::TypeDesc::FLOAT))
            SPECDEN_ERROR(path, ": cannot read: ", buf.geterror());
    }
    s.read_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::error_code ec;
    s.inputs.push_back(fs::weakly_canonical(path, ec).string());
    return buf;
}

/// The chain's steps with every frame pattern replaced by `frame`.
std::vector<Step> steps_for_frame(const Chain& chain, int frame)
{
    std::vector<Step> steps = chain.steps;
    for (Step& step : steps) {
        const Command* cmd = find_command(step.command);
        if (cmd && !cmd->file_args) continue;
        for (std::string& name : step.args) {
            FramePattern pattern;
            if (parse_frame_pattern(name, pattern))
                name = frame_file_name(pattern, frame);
        }
    }
    return steps;
}

namespace {

void run_steps(Session& session, const std::vector<Step>& steps)
{
    State s;
    s.session = &session;
    for (const Step& step : steps) {
        s.last_step = &step == &steps.back();
        s.step_index = size_t(&step - steps.data());
        if (step.command.empty())
            s.stack.push_back(read_image(s, step.args[0]));
        else
            find_command(step.command)->run(s, step.args, step.modifiers);
    }
}

std::vector<std::string> outputs_of(const std::vector<Step>& steps)
{
    std::vector<std::string> out;
    for (const Step& step : steps)
        if (step.command == "-o") out.push_back(step.args[0]);
    return out;
}

/// A warning when a --denoise result is computed and then neither written by an
/// -o nor measured by an --eval: the work would be thrown away without a word.
std::string unused_result_warning(const std::vector<Step>& steps)
{
    bool pending = false;
    for (const Step& step : steps) {
        if (step.command == "--denoise") pending = true;
        else if (step.command == "-o" || step.command == "--eval") pending = false;
    }
    return pending ? "warning: the result of the last --denoise is not written: add -o FILE after it" : "";
}

std::string clock_time(double seconds)
{
    const long t = long(seconds + 0.5);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
    return buf;
}

/// Every frame in turn with one Session, so models load once. A failing frame is
/// reported with its name and the others still run; the status says if any failed.
int run_sequence(const Chain& chain, Session& session)
{
    std::vector<int> frames = chain.frames;
    if (frames.empty()) {
        // No --frames: the frames of the first input pattern that exist on disk.
        for (const Step& step : chain.steps) {
            FramePattern pattern;
            if (step.command.empty() && parse_frame_pattern(step.args[0], pattern)) {
                frames = existing_frames(pattern);
                if (frames.empty())
                    SPECDEN_ERROR(step.args[0], ": no files match (give --frames to name the frames)");
                break;
            }
        }
        if (frames.empty())
            SPECDEN_ERROR("a frame pattern names only outputs: give --frames");
    }
    if (frames.size() > 1)
        for (const std::string& out : outputs_of(chain.steps)) {
            FramePattern pattern;
            if (!parse_frame_pattern(out, pattern))
                SPECDEN_ERROR("-o ", out, ": every frame would overwrite it; give the output a frame number (#, @ or %0Nd)");
        }
    const bool terminal = isatty(2);
    const auto start = std::chrono::steady_clock::now();
    std::vector<int> failed;
    int done = 0, skipped = 0;
    auto will_skip = [&](const std::vector<Step>& steps) {
        const std::vector<std::string> outputs = outputs_of(steps);
        return chain.skip_existing && !outputs.empty() &&
               std::all_of(outputs.begin(), outputs.end(), [](const std::string& o) { return fs::exists(o); });
    };
    // A write that failed after its frame was counted done: the frame failed.
    auto count_failed_writes = [&] {
        for (const auto& [frame, error] : session.failed_writes) {
            std::fprintf(stderr, "specden: error: frame %d: %s\n", frame, error.c_str());
            failed.push_back(frame);
            --done;
        }
        session.failed_writes.clear();
    };
    session.overlap_io = frames.size() > 1;
    session.chain = &chain;
    for (size_t i = 0; i < frames.size(); ++i) {
        const int frame = frames[i];
        if (i > 0) session.frame_before = frames[i - 1];
        const std::vector<Step> steps = steps_for_frame(chain, frame);
        if (will_skip(steps)) {
            ++skipped;
            std::printf("specden: frame %d: skipped, %s exists\n", frame, outputs_of(steps).back().c_str());
            continue;
        }
        // Read the next frame's input files while this one runs.
        for (size_t j = i + 1; j < frames.size() && session.overlap_io; ++j) {
            const std::vector<Step> next = steps_for_frame(chain, frames[j]);
            if (will_skip(next)) continue;
            for (const Step& step : next)
                if (step.command.empty() && fs::exists(step.args[0]) && !session.prefetched.count(step.args[0]))
                    session.prefetched[step.args[0]] = std::async(std::launch::async, [path = step.args[0]] {
                        Prefetched p;
                        p.image.reset(path);
                        if (!p.image.read(0, 0, true, OIIO::TypeDesc::FLOAT)) p.error = p.image.geterror();
                        return p;
                    });
            break;
        }
        char label[64];
        std::snprintf(label, sizeof label, "frame %d (%zu/%zu) ", frame, i + 1, frames.size());
        session.frame_label = terminal ? label : "";
        session.frame = frame;
        try {
            run_steps(session, steps);
            ++done;
        } catch (const std::exception& e) {
            if (session.progress_shown) std::fprintf(stderr, "\n");
            session.progress_shown = false;
            std::fprintf(stderr, "specden: error: frame %d: %s\n", frame, e.what());
            failed.push_back(frame);
        }
        count_failed_writes();
        if (terminal) {
            // Frames done so far set the ETA; skipped frames cost nothing.
            const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            const size_t ran = size_t(done) + failed.size();
            const double eta = ran ? elapsed / double(ran) * double(frames.size() - i - 1) : 0.0;
            std::fprintf(stderr, "\rspecden: %zu/%zu frames, %s elapsed, ETA %s                    \n", i + 1,
                         frames.size(), clock_time(elapsed).c_str(), clock_time(eta).c_str());
            session.progress_shown = false;
        }
    }
    session.finish_write();
    count_failed_writes();
    session.prefetched.clear();  // reads for frames that never ran (none, unless one failed)
    std::sort(failed.begin(), failed.end());
    session.frame_label.clear();
    session.stats.frames_written = done;
    session.stats.frames_skipped = skipped;
    session.stats.frames_failed = int(failed.size());
    std::printf("specden: %d frames written, %d skipped, %zu failed\n", done, skipped, failed.size());
    if (failed.empty())
        return 0;
    std::string list;
    for (int f : failed) list += (list.empty() ? "" : ", ") + std::to_string(f);
    std::fprintf(stderr, "specden: error: %zu of %zu frames failed: %s\n", failed.size(), frames.size(), list.c_str());
    return 1;
}

}  // namespace

int run_chain(const std::vector<std::string>& args, RunStats* stats)
{
    if (args.empty()) {
        std::fputs(help_text().c_str(), stderr);
        return 2;
    }
    const Chain chain = parse_chain(args);
    if (chain.version) {
        std::fputs(build_info().text("specden").c_str(), stdout);
        return 0;
    }
    if (chain.help) {
        std::fputs(help_text().c_str(), stdout);
        return 0;
    }
    Session session;
    if (const std::string w = unused_result_warning(chain.steps); !w.empty()) {
        std::fprintf(stderr, "specden: %s\n", w.c_str());
        session.stats.warnings.push_back(w);
    }
    int status = 0;
    if (chain.sequence) {
        status = run_sequence(chain, session);
    } else {
        run_steps(session, chain.steps);
        session.stats.frames_written = 1;
    }
    if (stats) *stats = session.stats;
    return status;
}

}  // namespace specden::cli
