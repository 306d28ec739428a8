#pragma once
// How a transform runs: which instruction set, how many threads. Results do not depend on
// the thread count (bitwise), and every architecture agrees with the scalar reference to a
// few ulp.

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace qlift {

enum class Arch {
    scalar,  ///< the reference: the same kernel bodies instantiated on float / double
    sse4_2,
    avx2,    ///< AVX2 + FMA3 CPUs
    avx512,  ///< AVX-512 F, CD, DQ, BW
};

std::string_view arch_name(Arch a) noexcept;
std::optional<Arch> parse_arch(std::string_view name) noexcept;
/// This CPU can run `a` (scalar always).
bool arch_supported(Arch a) noexcept;
/// The widest supported architecture.
Arch best_arch() noexcept;
/// The architecture used when none is asked for: $QLIFT_ARCH if set (must name a supported
/// architecture, else TransformError-like std::invalid_argument), else best_arch().
Arch default_arch();

struct Exec {
    std::optional<Arch> arch;  ///< unset: default_arch()
    int threads = 0;           ///< 0: all cores; 1: serial, in the calling thread
};

}  // namespace qlift
