#include "engine/parallel/exec.hpp"

#include <cstdlib>
#include <stdexcept>
#include <string>

namespace qlift {

Arch default_arch() noexcept { return best_arch(); }

std::optional<Arch> arch_from_environment() {
    const char* env = std::getenv("QLIFT_ARCH");
    if (!env || !*env) return std::nullopt;
    const auto a = parse_arch(env);
    if (!a) throw std::invalid_argument(std::string("QLIFT_ARCH=") + env + ": unknown architecture (expected scalar, sse4.2, avx2 or avx512)");
    if (!arch_supported(*a)) throw std::invalid_argument(std::string("QLIFT_ARCH=") + env + ": this CPU does not support it");
    return a;
}

}  // namespace qlift
