#pragma once
// What every qlift command shares: user-facing errors, clip selection, the execution
// options, progress reporting and the clip pipeline.

#include <cstddef>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/exec.hpp"
#include "base/scheme.hpp"
#include "io/archive.hpp"

namespace qlift::cli {

namespace fs = std::filesystem;

/// An error already phrased for the user: printed as "qlift: error: <what>", exit status 1.
struct UserError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

/// "<file>: clip '<clip>'"
std::string where(const fs::path& file, const std::string& clip);

/// --clip NAME (repeatable); empty selects every clip.
struct Selection {
    std::vector<std::string> clips;
};
/// The selected clips of `in`, in order; UserError for an unknown name or an empty archive.
std::vector<std::string> selected_clips(const io::ArchiveReader& in, const Selection& sel);

/// --threads and --arch as given on the command line.
struct ExecOptions {
    int threads = 0;
    std::string arch;
};
/// Resolves --arch (or $QLIFT_ARCH, or the best the CPU has); UserError if unknown or unsupported.
Exec resolve(const ExecOptions& o);
/// Worker threads that --threads N stands for (0: all cores).
int thread_count(int requested);

/// Refuses (UserError) to start an output that would not fit: when the free space in OUT's
/// folder is below `factor` times the size of `inputs` (an estimate of the output's size).
/// Failing early beats failing late: a write that fails midway can crash Debian's HDF5.
void check_room(const fs::path& out, const std::vector<fs::path>& inputs, double factor);

Scheme scheme_or_throw(const std::string& name);
std::string degrees(double radians);

/// Progress over `total` items on stderr: a bar redrawn in place on a terminal; elsewhere one
/// line per item while there are few (<= 20), nothing per item when there are many.
class Progress {
public:
    Progress(std::size_t total, std::string unit);
    /// One item done; `line` describes it.
    void step(const std::string& line);
    /// A message that must be seen (a skipped file): printed on its own line in any mode.
    void note(const std::string& line);
    /// Clears the bar.
    void finish();

private:
    void draw();
    std::size_t total_, done_ = 0;
    std::string unit_;
    bool tty_;
    bool drawn_ = false;
};

/// One clip's (or one frame block's) work: compute() may run on any thread, concurrently with
/// other tasks' compute(); write() runs on one thread at a time, in order (HDF5 is built
/// thread-safe on Debian, but only by one global lock: calls gain nothing from more threads).
struct ClipTask {
    std::function<void()> compute;
    std::function<void()> write;
};
/// Runs read(i) for i = 0 .. count-1 in order on one thread, the tasks' compute() in parallel on
/// up to `threads` threads, their write() in order: memory stays bounded to a few tasks in flight.
void run_in_order(std::size_t count, int threads, const std::function<ClipTask(std::size_t i)>& read);
/// run_in_order over clips.
void run_clips(const std::vector<std::string>& clips, int threads,
               const std::function<ClipTask(const std::string& clip)>& read);

// Runs f.template operator()<T>() with T the stored precision.
template <class F>
void with_precision(io::Precision p, F&& f) {
    if (p == io::Precision::f32) f.template operator()<float>();
    else f.template operator()<double>();
}

}  // namespace qlift::cli
