#pragma once
// What must not outlive a run, and what must not end it silently.
//
// Temporaries: a path registered here is unlinked if the process receives SIGINT, SIGTERM,
// SIGHUP or SIGXFSZ (a write over the file-size limit) before it is unregistered; the signal then takes its default action (the process ends
// with that signal).
//
// Faults (for the qlift executable; see install_fault_guard): Debian's HDF5 1.10 is not hardened
// against damaged files, and some crash it or make it loop forever
// (tests/fuzz/hdf5-known/README.md). With the guard installed, such a run ends with one line
// naming the archives being read and removes its temporaries, instead of a bare segfault or a hang.

#include <filesystem>

namespace qlift::io {

/// Installs the signal handlers on first use. Silently does nothing for paths beyond the
/// registry's capacity (64 live temporaries) or length (4095 bytes).
/// `dest` is the file the temporary becomes, named in the fault line.
void register_temporary(const std::filesystem::path& p, const std::filesystem::path& dest = {}) noexcept;
void unregister_temporary(const std::filesystem::path& p) noexcept;

/// For the qlift executable only (fuzzers and sanitizer builds handle faults themselves): on
/// SIGSEGV, SIGBUS, SIGILL, SIGFPE, SIGABRT or SIGXFSZ (unless ignored), prints "qlift: error: <inputs>: ..." (naming the
/// outputs being written too) on stderr, removes live temporaries and exits with status 1. Also
/// starts a watchdog that does the same when one StallGuard'ed HDF5 call has used more than
/// `stall_cpu_seconds` of its thread's CPU time (CPU time, not wall time: waiting for HDF5's
/// global lock or for the disk does not count). The watchdog looks every `poll_seconds` (0: as
/// often as it can, for tests).
void install_fault_guard(double stall_cpu_seconds, double poll_seconds = 0.2) noexcept;

/// Archives being read, named in the fault line (up to 8 at a time).
void register_input(const std::filesystem::path& p) noexcept;
void unregister_input(const std::filesystem::path& p) noexcept;

/// Marks a short HDF5 call on this thread (reading a string attribute or strings: where HDF5
/// decodes global heaps) that the watchdog ends if it spins. No effect without the guard.
class StallGuard {
public:
    explicit StallGuard(const char* what) noexcept;
    ~StallGuard();
    StallGuard(const StallGuard&) = delete;
    StallGuard& operator=(const StallGuard&) = delete;

private:
    int slot_ = -1;
};

}  // namespace qlift::io
