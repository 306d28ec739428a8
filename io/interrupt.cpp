#include "io/interrupt.hpp"

#include <signal.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cstring>
#include <mutex>

namespace qlift::io {
namespace {

// A fixed table, so that the handler touches no allocator and no lock: only atomics, the
// path bytes and unlink(), which is async-signal-safe.
struct Slot {
    std::atomic<int> state{0};  // 0 free, 1 being written, 2 live
    char path[4096];
};
std::array<Slot, 64> slots;

constexpr int handled[] = {SIGINT, SIGTERM, SIGHUP};

extern "C" void remove_temporaries_and_reraise(int sig) {
    for (auto& s : slots)
        if (s.state.load(std::memory_order_acquire) == 2) ::unlink(s.path);
    ::signal(sig, SIG_DFL);
    ::raise(sig);
}

void install_once() noexcept {
    static std::once_flag once;
    std::call_once(once, [] {
        struct sigaction sa {};
        sa.sa_handler = remove_temporaries_and_reraise;
        sigemptyset(&sa.sa_mask);
        for (int sig : handled) {
            // Leave a signal alone that the parent told us to ignore (nohup, a shell's background job).
            struct sigaction old {};
            if (::sigaction(sig, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
            ::sigaction(sig, &sa, nullptr);
        }
    });
}

}  // namespace

void register_temporary(const std::filesystem::path& p) noexcept {
    install_once();
    const std::string& s = p.native();
    if (s.size() >= sizeof(Slot::path)) return;
    for (auto& slot : slots) {
        int expected = 0;
        if (!slot.state.compare_exchange_strong(expected, 1, std::memory_order_acq_rel)) continue;
        std::memcpy(slot.path, s.c_str(), s.size() + 1);
        slot.state.store(2, std::memory_order_release);
        return;
    }
}

void unregister_temporary(const std::filesystem::path& p) noexcept {
    for (auto& slot : slots)
        if (slot.state.load(std::memory_order_acquire) == 2 && p.native() == slot.path) {
            slot.state.store(0, std::memory_order_release);
            return;
        }
}

}  // namespace qlift::io
