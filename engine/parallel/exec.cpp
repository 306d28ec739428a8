#include "engine/parallel/exec.hpp"

#include <cstdlib>
#include <stdexcept>
#include <string>

#include "base/errors.hpp"

namespace qlift {

Arch default_arch() noexcept { return best_arch(); }

void check_threads(int threads) {
    if (threads < 0 || threads > max_threads)
        throw OptionError(Option::threads, std::to_string(threads),
                          "is out of range; expected 0 (all cores) to " + std::to_string(max_threads));
}

std::optional<Arch> resolve_arch(std::string_view name) {
    if (name.empty()) return std::nullopt;
    const std::string given(name);
    const auto a = parse_arch(name);
    if (!a)
        throw Hinted<InputError>(
            Phrase("unknown ").add(Option::arch).add(" '" + given + "' (expected " + arch_choices() + ")"));
    if (!arch_supported(*a))
        throw Hinted<InputError>(Phrase().add(Option::arch)
                                     .add(" " + given + ": this CPU does not support it (best: " +
                                          std::string(arch_name(best_arch())) + ")"));
    return a;
}

std::optional<Arch> arch_from_environment() {
    const char* env = std::getenv("QLIFT_ARCH");
    if (!env || !*env) return std::nullopt;
    try {
        return resolve_arch(env);
    } catch (const InputError& e) {
        throw InputError(std::string("QLIFT_ARCH=") + env + ": " + e.what());
    }
}

}  // namespace qlift
