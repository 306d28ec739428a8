#include "engine/jobs/profile.hpp"

namespace qlift::jobs::profile {
namespace {

constexpr const char* names[stages] = {"reading stage", "read",   "decode", "transform",     "change",
                                       "encode", "write_prepare", "write_values", "commit"};

std::atomic<Totals*> active{nullptr};

}  // namespace

const char* stage_name(Stage s) noexcept { return s < stages ? names[s] : "?"; }

Recording::Recording(Totals* into) noexcept {
    Totals* none = nullptr;
    owner_ = into != nullptr && active.compare_exchange_strong(none, into, std::memory_order_acq_rel);
}

Recording::~Recording() {
    if (owner_) active.store(nullptr, std::memory_order_release);
}

bool enabled() noexcept { return active.load(std::memory_order_relaxed) != nullptr; }

void add(Stage s, std::chrono::steady_clock::duration d) noexcept {
    Totals* t = active.load(std::memory_order_acquire);
    if (t == nullptr) return;
    t->ns[s].fetch_add(std::chrono::duration_cast<std::chrono::nanoseconds>(d).count(), std::memory_order_relaxed);
    t->calls[s].fetch_add(1, std::memory_order_relaxed);
}

}  // namespace qlift::jobs::profile
