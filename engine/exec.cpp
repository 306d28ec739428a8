#include "engine/exec.hpp"

#include <cstdlib>
#include <stdexcept>

namespace qlift {

std::string_view arch_name(Arch a) noexcept {
    switch (a) {
    case Arch::scalar: return "scalar";
    case Arch::sse4_2: return "sse4.2";
    case Arch::avx2: return "avx2";
    case Arch::avx512: return "avx512";
    }
    return "?";
}

std::optional<Arch> parse_arch(std::string_view name) noexcept {
    for (Arch a : {Arch::scalar, Arch::sse4_2, Arch::avx2, Arch::avx512})
        if (name == arch_name(a)) return a;
    return std::nullopt;
}

Arch default_arch() {
    const char* env = std::getenv("QLIFT_ARCH");
    if (!env || !*env) return best_arch();
    const auto a = parse_arch(env);
    if (!a) throw std::invalid_argument(std::string("QLIFT_ARCH=") + env + ": unknown architecture (expected scalar, sse4.2, avx2 or avx512)");
    if (!arch_supported(*a)) throw std::invalid_argument(std::string("QLIFT_ARCH=") + env + ": this CPU does not support it");
    return *a;
}

}  // namespace qlift
