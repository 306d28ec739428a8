#pragma once
// What every archive job shares: clip selection, the room check, thread counts and precision
// dispatch. No printing and no command-line vocabulary: errors are base/errors.hpp's, and the
// CLI and the Python module phrase options their own way.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <new>
#include <stdexcept>
#include <string>
#include <vector>

#include "base/errors.hpp"
#include "base/text.hpp"
#include "engine/jobs/pipeline.hpp"
#include "io/archive.hpp"

namespace qlift::jobs {

namespace fs = std::filesystem;

/// "<file>: clip '<clip>'"
std::string where(const fs::path& file, const std::string& clip);

/// The named clips of `in` in the order given (every clip, sorted, when `names` is empty);
/// FileError for an unknown or repeated name, or an empty archive.
std::vector<std::string> selected_clips(const io::ArchiveReader& in, const std::vector<std::string>& names);

/// Refuses (FileError) to start an output that would not fit: when the free space in OUT's
/// folder is below `factor` times the size of `inputs` (an estimate of the output's size).
/// Failing early beats failing late: a write that fails midway can crash Debian's HDF5.
void check_room(const fs::path& out, const std::vector<fs::path>& inputs, double factor);

/// A byte count as a message shows it: three significant digits and a unit from B to EB
/// ("512 B", "1.5 GB", "2.00e+06 EB"), whatever its size.
std::string size_text(double bytes);

/// Worker threads that a requested count stands for (0: all cores).
int thread_count(int requested);

/// Which translation components each of a clip's `joints` joints has position channels for (bit 0
/// x, 1 y, 2 z), from its `channels` dataset; a clip without channel lists: every component.
/// FileError for a channels dataset of another length.
std::vector<std::uint8_t> position_axes(const io::ArchiveReader& in, const std::string& clip, std::size_t joints);

/// Runs f, part of one clip's work; memory running out (std::bad_alloc) becomes OutOfMemory
/// "out of memory while <doing> <where(file, clip)> (<frames> frames x <joints> joints)", whose
/// fewer_threads_help says whether other clips' work may have been in flight (`parallel`).
template <class F>
void in_clip_memory(const char* doing, const fs::path& file, const std::string& clip, std::size_t frames,
                    std::size_t joints, bool parallel, F&& f) {
    try {
        f();
    } catch (const qlift::OutOfMemory&) {
        throw;
    } catch (const std::bad_alloc&) {
        // qlift::OutOfMemory (base/errors.hpp) by name: where jobs::OutOfMemory (archive_transform.hpp)
        // is declared before this template, clang would bind the unqualified name to it.
        qlift::OutOfMemory e(std::string("out of memory while ") + doing + " " + where(file, clip) + " (" +
                      std::to_string(frames) + " frames x " + std::to_string(joints) + " joints)");
        e.fewer_threads_help = parallel;
        throw e;
    }
}

/// `read` (a clip's read, returning its Task) and the Task's compute and write, each run by
/// in_clip_memory.
template <class Read>
Task memory_guarded(const char* doing, const fs::path& file, const std::string& clip, std::size_t frames,
                    std::size_t joints, bool parallel, Read&& read) {
    Task t;
    in_clip_memory(doing, file, clip, frames, joints, parallel, [&] { t = read(); });
    const auto guard = [=](std::function<void()> f) -> std::function<void()> {
        return [=, f = std::move(f)] { in_clip_memory(doing, file, clip, frames, joints, parallel, f); };
    };
    return {guard(std::move(t.compute)), guard(std::move(t.write))};
}

// Runs f.template operator()<T>() with T the stored precision.
template <class F>
void with_precision(io::Precision p, F&& f) {
    if (p == io::Precision::f32) f.template operator()<float>();
    else f.template operator()<double>();
}

}  // namespace qlift::jobs
