#include "engine/jobs/profile.hpp"

#include <atomic>
#include <cstdio>
#include <cstdlib>

namespace qlift::jobs::profile {
namespace {

constexpr const char* names[stages] = {"reading stage", "read",   "decode", "transform",     "change",
                                       "encode", "write_prepare", "write_values", "commit"};

struct Totals {
    std::atomic<long long> ns[stages]{};
    std::atomic<long long> calls[stages]{};
    std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
    ~Totals() { report(); }
};

Totals& totals() {
    static Totals t;
    return t;
}

const bool on = [] {
    const char* v = std::getenv("QLIFT_PROFILE");
    const bool yes = v != nullptr && *v != '\0' && *v != '0';
    if (yes) totals();  // start the clock (and register the report at exit)
    return yes;
}();

std::atomic<bool> reported{false};

}  // namespace

bool enabled() noexcept { return on; }

void add(Stage s, std::chrono::steady_clock::duration d) noexcept {
    Totals& t = totals();
    t.ns[s].fetch_add(std::chrono::duration_cast<std::chrono::nanoseconds>(d).count(), std::memory_order_relaxed);
    t.calls[s].fetch_add(1, std::memory_order_relaxed);
}

void report() noexcept {
    if (!on || reported.exchange(true)) return;
    Totals& t = totals();
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t.start).count();
    std::fprintf(stderr, "QLIFT_PROFILE: wall %.3f s (from start-up); thread-seconds per stage:\n", wall);
    for (std::size_t i = 0; i < stages; ++i)
        if (const long long n = t.calls[i].load())
            std::fprintf(stderr, "  %-14s %8.3f s  %7lld calls\n", names[i], double(t.ns[i].load()) * 1e-9, n);
}

}  // namespace qlift::jobs::profile
