#pragma once
// What every qlift command shares: the execution options, progress on the terminal, and (from
// the jobs layer, engine/jobs/) user-facing errors, clip selection and the clip pipeline.

#include <cstddef>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "engine/exec.hpp"
#include "base/scheme.hpp"
#include "engine/jobs/common.hpp"
#include "engine/jobs/pipeline.hpp"
#include "io/archive.hpp"

namespace qlift::cli {

namespace fs = std::filesystem;

using jobs::UserError;
using jobs::where;
using jobs::check_room;
using jobs::thread_count;
using jobs::with_precision;
using ClipTask = jobs::Task;
using jobs::run_in_order;
using jobs::run_clips;

/// --clip NAME (repeatable); empty selects every clip.
struct Selection {
    std::vector<std::string> clips;
};
/// The selected clips of `in`, in order (jobs::selected_clips).
std::vector<std::string> selected_clips(const io::ArchiveReader& in, const Selection& sel);

/// --threads and --arch as given on the command line.
struct ExecOptions {
    int threads = 0;
    std::string arch;
};
/// Resolves --arch (or $QLIFT_ARCH, or the best the CPU has); UserError if unknown or unsupported.
Exec resolve(const ExecOptions& o);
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

}  // namespace qlift::cli
