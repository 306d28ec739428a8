#pragma once
// Where an archive job spends its time, stage by stage: a diagnostic the caller asks for per job
// (JobControl::stage_times), off by default (one relaxed load per stage when off). Each stage's
// time is summed over every thread that ran it, so that the serial stages (reading and writing:
// one HDF5 call at a time) can be told from the parallel ones. Not a stable interface: the
// stage names follow the code.

#include <atomic>
#include <chrono>
#include <cstddef>

namespace qlift::jobs::profile {

enum Stage : std::size_t {
    reading,        ///< the reading stage in all: opening and checking a clip, prepare of a clip of one block, read
    read,           ///< reading thread: HDF5 reads (raw chunks, or rows through HDF5)
    decode,         ///< compute: inflating / copying chunks into interleaved arrays, unit checks
    transform,      ///< compute: interleaved -> planes, the transform, planes -> interleaved
    change,         ///< compute: denoise's rotation-change statistic
    encode,         ///< compute: values into chunks (shuffle, deflate)
    write_prepare,  ///< writing thread: copying the clip's other datasets, creating the new ones
    write_values,   ///< writing thread: H5Dwrite_chunk / H5Dwrite of the new values
    commit,         ///< closing the file, fsync, rename
    stages
};

/// The stage's name as reported ("read", "transform", ...).
const char* stage_name(Stage s) noexcept;

/// One job's totals: nanoseconds and calls per stage.
struct Totals {
    std::atomic<long long> ns[stages]{};
    std::atomic<long long> calls[stages]{};
};

/// While a Recording is alive, every stage timed in the process is added to its Totals (a job
/// records only when its caller asked; two recording jobs at once share one Totals: the first).
class Recording {
public:
    explicit Recording(Totals* into) noexcept;  ///< nullptr: records nothing
    ~Recording();
    Recording(const Recording&) = delete;
    Recording& operator=(const Recording&) = delete;

private:
    bool owner_ = false;
};

/// Whether a Recording is alive.
bool enabled() noexcept;
void add(Stage s, std::chrono::steady_clock::duration d) noexcept;

/// Times its scope into a stage when profiling is enabled.
class Scope {
public:
    explicit Scope(Stage s) noexcept : stage_(s), on_(enabled()) {
        if (on_) t0_ = std::chrono::steady_clock::now();
    }
    ~Scope() {
        if (on_) add(stage_, std::chrono::steady_clock::now() - t0_);
    }
    Scope(const Scope&) = delete;
    Scope& operator=(const Scope&) = delete;

    /// Ends the current stage and starts timing `next` in its place.
    void then(Stage next) noexcept {
        if (!on_) return;
        const auto now = std::chrono::steady_clock::now();
        add(stage_, now - t0_);
        stage_ = next, t0_ = now;
    }

private:
    Stage stage_;
    bool on_;
    std::chrono::steady_clock::time_point t0_{};
};

}  // namespace qlift::jobs::profile
