#pragma once
// What every qlift command shares: the execution options, progress on the terminal, and the
// command's own errors. The commands are clients of the public API (engine/api/qlift.hpp): the jobs
// run there; here they get their arguments, a progress display and a summary line.

#include <cstddef>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "base/quote.hpp"
#include "engine/api/qlift.hpp"

namespace qlift::cli {

namespace fs = std::filesystem;

/// An error of the command's own arguments, phrased for the user (one line, status 1).
struct UserError : InputError {
    using InputError::InputError;
};

/// The launch this process joined (cli/main.cpp), for every job; a cluster of one by default.
void set_cluster(const Cluster& c) noexcept;
const Cluster& cluster() noexcept;

/// What the commands ask of every job: progress to `observer`, sharded over the launch's ranks.
inline JobControl command_control(JobObserver* observer) {
    JobControl c;
    c.observer = observer;
    c.cluster = &cluster();
    return c;
}

/// $QLIFT_PROFILE set (and not "0"): the archive commands print where the job spent its time.
bool profile_requested() noexcept;
/// Prints a job's stage times to stderr, after its wall time.
void print_stage_times(const std::vector<StageTime>& stages, double wall_seconds);
/// The command line's name for an option of the library ("--shifts", "--force" for overwrite,
/// "--clip" for clips); max_bvh_bytes, which the command gives in MiB, is named by what to run:
/// "qlift import --max-bvh-mib N".
std::string flag(Option o);
/// The line an error of the library prints as, in the command's words: OptionError,
/// OutputExists and OptionHint rebuilt with flag() ("a.h5: exists (use --force to overwrite)",
/// "--shifts 9 must be ..."), any other exception its what().
std::string error_line(const std::exception& e);

/// --clip NAME (repeatable); empty selects every clip.
struct Selection {
    std::vector<std::string> clips;
};

/// --threads and --arch as given on the command line.
struct ExecOptions {
    int threads = 0;
    std::string arch;
};
/// Resolves --arch (or $QLIFT_ARCH, or the best the CPU has) by resolve_arch(); InputError if
/// unknown or unsupported.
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
