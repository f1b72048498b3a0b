// SPDX-License-Identifier: Apache-2.0
// What the specden command's parts share: the session of a run (the loaded networks, the
// sequence's reads and writes in flight), the image stack of one frame, and the entry of
// the command table (name, arguments, modifiers, body) that drives parsing and --help.
#pragma once

#include "plugin/cli/chain.h"
#include "specden/denoise.h"

#include <OpenImageIO/imagebuf.h>

#include <functional>
#include <future>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace specden::cli {

struct Modifier {
    std::string name, type, default_value, help;
};

/// A file read ahead on another thread, while the frame before it is denoised.
struct Prefetched {
    OIIO::ImageBuf image;
    std::string error;  // empty: read
};

/// A frame's write still running on another thread while the next frame is denoised.
struct PendingWrite {
    std::future<void> done;
    int frame = 0;
};

/// What lives for a whole run, across the frames of a sequence: the loaded
/// networks (one Denoiser per distinct --denoise setting) and the progress line.
struct Session {
    std::map<std::string, std::unique_ptr<Denoiser>> denoisers;
    std::set<std::string> notes_given;  // each note once per run, not once per frame
    // In a sequence, reads and writes overlap the networks: the next frame's inputs
    // are read ahead, and a frame's last -o is written while the next frame runs.
    // Each failure still counts against its own frame.
    bool overlap_io = false;
    int frame = 0;
    std::map<std::string, std::future<Prefetched>> prefetched;
    std::optional<PendingWrite> pending_write;
    std::vector<std::pair<int, std::string>> failed_writes;

    /// Waits for the write in flight, if any; its failure is recorded for its frame.
    void finish_write()
    {
        if (!pending_write) return;
        try {
            pending_write->done.get();
        } catch (const std::exception& e) {
            failed_writes.emplace_back(pending_write->frame, e.what());
        }
        pending_write.reset();
    }
    bool progress_shown = false;
    std::string frame_label;  // "frame 12 (3/10)" while a sequence runs
    // A sequence's temporal mode: frame N reads frame N-1's output from disk, as written,
    // so that a job restarted at frame N gives the frames an uninterrupted run gives.
    const Chain* chain = nullptr;
    /// The frame before this one in the run's list (run, skipped or failed); none for the first.
    std::optional<int> frame_before;
    /// The last frame's result as its -o writes it (its pixel type, a lossless EXR), so
    /// that the next frame reads the values a read of that file would give, without
    /// reading the file just written.
    struct Kept {
        int frame = 0;
        std::string path;
        OIIO::ImageBuf image;
    };
    std::optional<Kept> kept;
    RunStats stats;
};

struct State {
    Session* session = nullptr;
    std::vector<OIIO::ImageBuf> stack;
    std::vector<std::string> inputs;  // canonical paths of files read
    Aux aux;
    int threads = 0;
    double read_seconds = 0;  // reading images since the last --denoise, for --info
    int max_memory_mb = 1024;
    int tile = 0;
    bool info = false, inplace = false;
    bool last_step = false;  // the step running is the frame's last
    size_t step_index = 0;   // of the step running, in the chain
};

struct Command {
    std::string name;
    int nargs;
    std::string args_help, help;
    /// Its arguments are file names, so frame patterns in them are expanded.
    bool file_args;
    std::vector<Modifier> modifiers;
    std::function<void(State&, const std::vector<std::string>&, const Modifiers&)> run;
};

/// The command table (commands.cpp): every command of the chain, in --help's order.
const std::vector<Command>& commands();

/// The command named `name` ("--denoise"), or null (parse.cpp).
const Command* find_command(const std::string& name);

/// A command's argument or modifier value as a number, the error naming the command, the
/// value and what was expected (parse.cpp). to_count: an integer of at least `min`;
/// to_switch: 0 or 1.
int to_int(const std::string& cmd, const std::string& what, const std::string& v);
int to_count(const std::string& cmd, const std::string& what, const std::string& v, int min, const char* meaning);
int to_switch(const std::string& cmd, const std::string& what, const std::string& v);
float to_float(const std::string& cmd, const std::string& what, const std::string& v);

/// The top image of the stack, taken off it; an error naming `cmd` when there is none (chain.cpp).
OIIO::ImageBuf pop(State& s, const std::string& cmd);

/// Reads `path` as float (or takes its read ahead), counting the time and the input (chain.cpp).
OIIO::ImageBuf read_image(State& s, const std::string& path);

/// The chain's steps with every frame pattern replaced by `frame` (chain.cpp).
std::vector<Step> steps_for_frame(const Chain& chain, int frame);

}  // namespace specden::cli
