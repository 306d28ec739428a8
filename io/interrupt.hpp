#pragma once
// What must not outlive a run, and what must not end it silently.
//
// Temporaries: the library (io/atomic_file) registers every temporary it creates here, a
// registry of what to remove if the process ends early. The library installs no signal handler
// (inside Python, say, SIGINT must stay the interpreter's KeyboardInterrupt): an executable that
// wants the cleanup calls install_interrupt_handlers() once (the qlift CLI does, in
// cli/main.cpp), and then a path registered here is unlinked if the process receives SIGINT,
// SIGTERM, SIGHUP or SIGXFSZ (a write over the file-size limit) before it is unregistered; the
// signal then takes its default action (the process ends with that signal). A program with
// handlers of its own calls remove_live_temporaries() from them instead.
//
// Faults (for the qlift executable; see install_fault_guard): Debian's HDF5 1.10 is not hardened
// against damaged files, and some crash it or make it loop forever
// (tests/fuzz/hdf5-known/README.md). With the guard installed, such a run ends with one line
// naming the archives being read and removes its temporaries, instead of a bare segfault or a hang.

#include <filesystem>

namespace qlift::io {

/// Adds a temporary to the registry (no signal handler is installed). Silently does nothing for
/// paths beyond the registry's capacity (64 live temporaries) or length (4095 bytes).
/// `dest` is the file the temporary becomes, named in the fault line.
void register_temporary(const std::filesystem::path& p, const std::filesystem::path& dest = {}) noexcept;
/// The same for a flat folder of files (a staging folder): cleanup removes its files, then it.
void register_temporary_folder(const std::filesystem::path& p, const std::filesystem::path& dest = {}) noexcept;
void unregister_temporary(const std::filesystem::path& p) noexcept;
/// Unlinks every registered temporary. Async-signal-safe (no allocation, no lock): for a
/// program's own signal handlers.
void remove_live_temporaries() noexcept;

/// For executables (the qlift CLI), once, before any HDF5 call: skips HDF5's library cleanup at
/// exit, which after some damaged files prints "HDF5: infinite loop closing library" and a page of
/// object codes. Harmless because every archive is closed explicitly (ArchiveWriter::commit,
/// destructors); a process-wide choice, so never made by the library.
void skip_hdf5_cleanup_at_exit() noexcept;

/// For executables (the qlift CLI), once, before work: on SIGINT, SIGTERM, SIGHUP and SIGXFSZ
/// (each unless the parent ignores it), remove_live_temporaries() and re-raise the signal with
/// its default action. Never called by the library.
void install_interrupt_handlers() noexcept;

/// For the qlift executable only (fuzzers and sanitizer builds handle faults themselves); also
/// installs the interrupt handlers (install_interrupt_handlers). On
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
