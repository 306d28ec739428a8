#include "engine/exec.hpp"

#include <cstdlib>
#include <stdexcept>
#include <string>

namespace qlift {

Arch default_arch() {
    const char* env = std::getenv("QLIFT_ARCH");
    if (!env || !*env) return best_arch();
    const auto a = parse_arch(env);
    if (!a) throw std::invalid_argument(std::string("QLIFT_ARCH=") + env + ": unknown architecture (expected scalar, sse4.2, avx2 or avx512)");
    if (!arch_supported(*a)) throw std::invalid_argument(std::string("QLIFT_ARCH=") + env + ": this CPU does not support it");
    return *a;
}

}  // namespace qlift
