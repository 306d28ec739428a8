#include "io/interrupt.hpp"

#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <hdf5.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <thread>

namespace qlift::io {

void skip_hdf5_cleanup_at_exit() noexcept { H5dont_atexit(); }

namespace {

// Fixed tables, so that the handlers touch no allocator and no lock: only atomics, the path
// bytes, write() and unlink(), which are async-signal-safe.
//
// A slot is a seqlock, like the watchdog's Stall below: `word` is its generation times 4 plus
// its state (0 free, 1 being written, 2 live), and releasing a slot bumps the generation. A
// reader (a signal handler, on any thread) copies the path out and uses the copy only if the
// word is unchanged afterwards, so it never acts on a path torn between an unregistered
// temporary and a new one taking its slot. The bytes are relaxed atomics, so that a copy racing
// a new owner's writes is not a data race, merely a copy the re-check discards.
constexpr std::uint64_t kFree = 0, kWriting = 1, kLive = 2, kStateMask = 3, kNextGeneration = 4;

struct Slot {
    std::atomic<std::uint64_t> word{0};
    std::atomic<bool> folder{false};     // a flat folder of files (a BVH export's staging folder)
    std::atomic<char> path[4096];
    std::atomic<char> shown[1024];       // temporaries: the destination, for messages ("" if none or too long)
};
static_assert(std::atomic<std::uint64_t>::is_always_lock_free && std::atomic<char>::is_always_lock_free);
std::array<Slot, 64> temporaries;
std::array<Slot, 8> inputs;

template <std::size_t N>
void store_text(std::atomic<char> (&to)[N], const std::string& s) noexcept {
    const std::size_t n = s.size() < N ? s.size() : 0;  // too long: stored as ""
    for (std::size_t i = 0; i < n; ++i) to[i].store(s[i], std::memory_order_relaxed);
    to[n].store('\0', std::memory_order_relaxed);
}

/// Copies the text into `out` (N bytes, always terminated); the caller validates the copy.
template <std::size_t N>
void load_text(const std::atomic<char> (&from)[N], char (&out)[N]) noexcept {
    std::size_t i = 0;
    for (; i + 1 < N; ++i)
        if ((out[i] = from[i].load(std::memory_order_relaxed)) == '\0') return;
    out[i] = '\0';
}

bool put(Slot* begin, Slot* end, const std::filesystem::path& p, const std::filesystem::path& shown = {},
         bool folder = false) noexcept {
    const std::string& s = p.native();
    if (s.size() >= sizeof(Slot::path)) return false;
    for (Slot* slot = begin; slot != end; ++slot) {
        std::uint64_t word = slot->word.load(std::memory_order_relaxed);
        if ((word & kStateMask) != kFree ||
            !slot->word.compare_exchange_strong(word, word | kWriting, std::memory_order_acquire,
                                                std::memory_order_relaxed))
            continue;
        // The seqlock's writer side: the new bytes are never seen with the old word.
        std::atomic_thread_fence(std::memory_order_release);
        store_text(slot->path, s);
        slot->folder.store(folder, std::memory_order_relaxed);
        store_text(slot->shown, shown.native());
        slot->word.store((word & ~kStateMask) | kLive, std::memory_order_release);
        return true;
    }
    return false;
}

/// A live slot's path and destination as they were at one moment, or false if the slot was not
/// live throughout the copy. Async-signal-safe.
struct SlotCopy {
    char path[sizeof(Slot::path)];
    char shown[sizeof(Slot::shown)];
    bool folder;
};
bool copy_live(const Slot& slot, SlotCopy& out) noexcept {
    const std::uint64_t word = slot.word.load(std::memory_order_acquire);
    if ((word & kStateMask) != kLive) return false;
    load_text(slot.path, out.path);
    load_text(slot.shown, out.shown);
    out.folder = slot.folder.load(std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_acquire);
    return slot.word.load(std::memory_order_relaxed) == word;
}

void take(Slot* begin, Slot* end, const std::filesystem::path& p) noexcept {
    for (Slot* slot = begin; slot != end; ++slot) {
        SlotCopy c;
        if (!copy_live(*slot, c) || p.native() != c.path) continue;
        std::uint64_t word = slot->word.load(std::memory_order_relaxed);
        if ((word & kStateMask) == kLive &&
            slot->word.compare_exchange_strong(word, (word & ~kStateMask) + kNextGeneration,
                                               std::memory_order_release, std::memory_order_relaxed))
            return;
    }
}

struct Dirent64 {  // the kernel's struct linux_dirent64
    std::uint64_t d_ino;
    std::int64_t d_off;
    unsigned short d_reclen;
    unsigned char d_type;
    char d_name[1];
};

/// Empties the folder (files only: the set is flat) and removes it, with async-signal-safe
/// calls only (open, getdents64, unlinkat, rmdir).
void remove_flat_folder(const char* folder) noexcept {
    const int fd = ::open(folder, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd >= 0) {
        alignas(8) char buf[8192];
        for (int pass = 0; pass < 64; ++pass) {  // a pass that removes nothing ends it
            bool removed = false;
            ::lseek(fd, 0, SEEK_SET);
            while (true) {
                const long n = ::syscall(SYS_getdents64, fd, buf, sizeof buf);
                if (n <= 0) break;
                for (long off = 0; off < n;) {
                    const auto* d = reinterpret_cast<const Dirent64*>(buf + off);
                    const char* name = d->d_name;
                    const bool dots = name[0] == '.' && (name[1] == '\0' || (name[1] == '.' && name[2] == '\0'));
                    if (!dots && ::unlinkat(fd, name, 0) == 0) removed = true;
                    off += d->d_reclen;
                }
            }
            if (!removed) break;
        }
        ::close(fd);
    }
    ::rmdir(folder);
}

void remove_temporaries() noexcept {
    for (const auto& s : temporaries) {
        SlotCopy c;  // on the stack: two threads may be in handlers at once
        if (!copy_live(s, c)) continue;
        if (c.folder) remove_flat_folder(c.path);
        else ::unlink(c.path);
    }
}

// SIGXFSZ: a write went over the file-size limit (ulimit -f); its default action ends the process.
constexpr int interrupts[] = {SIGINT, SIGTERM, SIGHUP, SIGXFSZ};

extern "C" void remove_temporaries_and_reraise(int sig) {
    remove_temporaries();
    ::signal(sig, SIG_DFL);
    ::raise(sig);
}

void install_interrupt_handlers_once() noexcept {
    static std::once_flag once;
    std::call_once(once, [] {
        struct sigaction sa {};
        sa.sa_handler = remove_temporaries_and_reraise;
        sigemptyset(&sa.sa_mask);
        for (int sig : interrupts) {
            // Leave a signal alone that the parent told us to ignore (nohup, a shell's background job).
            struct sigaction old {};
            if (::sigaction(sig, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
            ::sigaction(sig, &sa, nullptr);
        }
    });
}

// ---- faults -----------------------------------------------------------------------------------

void say(const char* s) noexcept {
    for (std::size_t n = std::strlen(s); n > 0;) {
        const ssize_t k = ::write(STDERR_FILENO, s, n);
        if (k <= 0) return;
        s += k, n -= std::size_t(k);
    }
}

bool stderr_is_tty = false;

// Names the live entries of a table, ", "-separated (the `shown` names where given); false if none.
bool say_names(const Slot* begin, const Slot* end, bool shown) noexcept {
    bool any = false;
    for (const Slot* s = begin; s != end; ++s) {
        SlotCopy c;
        if (!copy_live(*s, c) || (shown && c.shown[0] == '\0')) continue;
        if (any) say(", ");
        say(shown ? c.shown : c.path);
        any = true;
    }
    return any;
}

// "qlift: error: <inputs>: <what>[ while writing <outputs>]; <why>. No output was written" on its own
// line, then cleanup and _exit(1). Async-signal-safe.
[[noreturn]] void fail_fast(const char* what, const char* why) noexcept {
    say(stderr_is_tty ? "\r\033[K" : "");  // over a progress bar
    say("qlift: error: ");
    if (say_names(inputs.data(), inputs.data() + inputs.size(), false)) say(": ");
    say(what);
    bool writing = false;
    for (const auto& t : temporaries) {
        SlotCopy c;
        writing = writing || (copy_live(t, c) && c.shown[0] != '\0');
    }
    if (writing) {
        say(" while writing ");
        say_names(temporaries.data(), temporaries.data() + temporaries.size(), true);
    }
    say("; ");
    say(why);
    say(". No output was written\n");
    remove_temporaries();
    ::_exit(1);
}

extern "C" void on_fault(int sig) {
    if (sig == SIGXFSZ)
        fail_fast("a write went over the file-size limit (SIGXFSZ)",
                  "raise the limit (ulimit -f) or write the output where it may grow");
    fail_fast(sig == SIGSEGV   ? "the process crashed (SIGSEGV)"
              : sig == SIGBUS  ? "the process crashed (SIGBUS)"
              : sig == SIGILL  ? "the process crashed (SIGILL)"
              : sig == SIGFPE  ? "the process crashed (SIGFPE)"
                               : "the process aborted (SIGABRT)",
              "Debian's HDF5 1.10 does that on some damaged files and on some failed writes, such as a full disk "
              "(tests/fuzz/hdf5-known/README.md); if neither applies, please report it");
}

// A slot of a StallGuard'ed call. `word` is the slot's generation times 4 plus its state (0
// free, 1 being written, 2 live); a guard's release bumps the generation, so a word the watchdog
// reads twice unchanged means the same guard held the slot throughout: the clock and the start
// time read in between belong together (a seqlock; the fields are atomics, so that a read
// racing a new owner's writes is not a data race, merely a value the re-check discards).
struct Stall {
    std::atomic<std::uint64_t> word{0};
    std::atomic<clockid_t> clock{};
    std::atomic<double> cpu_start{0};
    std::atomic<const char*> what{nullptr};
};
static_assert(std::atomic<double>::is_always_lock_free);
std::array<Stall, 16> stalls;
std::atomic<bool> guard_installed{false};
double stall_limit = 60;
double poll_period = 0.2;  // seconds between the watchdog's looks

double cpu_seconds(clockid_t c) noexcept {
    timespec t{};
    if (::clock_gettime(c, &t) != 0) return -1;
    return double(t.tv_sec) + double(t.tv_nsec) * 1e-9;
}

void watch() noexcept {
    for (;;) {
        if (poll_period > 0) std::this_thread::sleep_for(std::chrono::duration<double>(poll_period));
        else std::this_thread::yield();
        for (auto& s : stalls) {
            const std::uint64_t word = s.word.load(std::memory_order_acquire);
            if ((word & kStateMask) != kLive) continue;
            const clockid_t clock = s.clock.load(std::memory_order_relaxed);
            const double start = s.cpu_start.load(std::memory_order_relaxed);
            const char* what_call = s.what.load(std::memory_order_relaxed);
            // The clock is read while the guard still holds the slot (checked below), so its
            // thread is alive and inside the guarded call, and the clock is that thread's.
            const double now = cpu_seconds(clock);
            std::atomic_thread_fence(std::memory_order_acquire);
            if (s.word.load(std::memory_order_relaxed) != word) continue;  // released or reused meanwhile
            if (now >= 0 && now - start > stall_limit) {
                static char what[256];
                std::snprintf(what, sizeof what, "HDF5 spent over %g s of CPU time %s, where it loops forever on some damaged files",
                              stall_limit, what_call ? what_call : "on a short read");
                fail_fast(what, "the file is probably damaged (tests/fuzz/hdf5-known/README.md)");
            }
        }
    }
}

}  // namespace

void register_temporary(const std::filesystem::path& p, const std::filesystem::path& dest) noexcept {
    put(temporaries.data(), temporaries.data() + temporaries.size(), p, dest);
}

void register_temporary_folder(const std::filesystem::path& p, const std::filesystem::path& dest) noexcept {
    put(temporaries.data(), temporaries.data() + temporaries.size(), p, dest, true);
}

void unregister_temporary(const std::filesystem::path& p) noexcept {
    take(temporaries.data(), temporaries.data() + temporaries.size(), p);
}

void remove_live_temporaries() noexcept { remove_temporaries(); }

void install_interrupt_handlers() noexcept { install_interrupt_handlers_once(); }

void register_input(const std::filesystem::path& p) noexcept { put(inputs.data(), inputs.data() + inputs.size(), p); }

void unregister_input(const std::filesystem::path& p) noexcept { take(inputs.data(), inputs.data() + inputs.size(), p); }

void install_fault_guard(double stall_cpu_seconds, double poll_seconds) noexcept {
    static std::once_flag once;
    std::call_once(once, [&] {
        install_interrupt_handlers_once();
        stall_limit = stall_cpu_seconds;
        poll_period = poll_seconds;
        stderr_is_tty = ::isatty(STDERR_FILENO) == 1;
        struct sigaction sa {};
        sa.sa_handler = on_fault;
        sigemptyset(&sa.sa_mask);
        sa.sa_flags = SA_NODEFER | SA_RESETHAND;  // a fault inside the handler ends the process
        for (int sig : {SIGSEGV, SIGBUS, SIGILL, SIGFPE, SIGABRT}) ::sigaction(sig, &sa, nullptr);
        // SIGXFSZ too, unless the parent ignores it: then the write fails with EFBIG instead, and
        // that error (or HDF5's crash on it) is reported.
        struct sigaction old {};
        if (::sigaction(SIGXFSZ, nullptr, &old) == 0 && old.sa_handler != SIG_IGN) ::sigaction(SIGXFSZ, &sa, nullptr);
        try {
            std::thread(watch).detach();
            guard_installed.store(true, std::memory_order_release);
        } catch (...) {
            // No watchdog thread: the signal handlers still work.
        }
    });
}

StallGuard::StallGuard(const char* what) noexcept {
    if (!guard_installed.load(std::memory_order_acquire)) return;
    clockid_t clock{};
    if (::pthread_getcpuclockid(::pthread_self(), &clock) != 0) return;
    for (std::size_t i = 0; i < stalls.size(); ++i) {
        Stall& s = stalls[i];
        std::uint64_t word = s.word.load(std::memory_order_relaxed);
        if ((word & kStateMask) != kFree ||
            !s.word.compare_exchange_strong(word, word | kWriting, std::memory_order_acquire, std::memory_order_relaxed))
            continue;
        // The seqlock's writer side: the fields' new values are never seen with the old word.
        std::atomic_thread_fence(std::memory_order_release);
        s.clock.store(clock, std::memory_order_relaxed);
        s.cpu_start.store(cpu_seconds(clock), std::memory_order_relaxed);
        s.what.store(what, std::memory_order_relaxed);
        s.word.store((word & ~kStateMask) | kLive, std::memory_order_release);
        slot_ = int(i);
        return;
    }
}

StallGuard::~StallGuard() {
    if (slot_ < 0) return;
    Stall& s = stalls[std::size_t(slot_)];
    const std::uint64_t word = s.word.load(std::memory_order_relaxed);
    s.word.store((word & ~kStateMask) + kNextGeneration, std::memory_order_release);
}

}  // namespace qlift::io
