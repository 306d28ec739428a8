#pragma once
// The instruction sets qlift's kernels are compiled for, and their names on the command line and
// in $QLIFT_ARCH. Which of them this CPU runs is the kernels' business (kernels/cpu.hpp).

#include <optional>
#include <string_view>

namespace qlift {

enum class Arch {
    scalar,  ///< the reference: the same kernel bodies instantiated on float / double
    sse4_2,
    avx2,    ///< AVX2 + FMA3 CPUs
    avx512,  ///< AVX-512 F, CD, DQ, BW
};

/// Every architecture, the reference first (tests and benchmarks walk it, with arch_supported()).
inline constexpr Arch all_archs[] = {Arch::scalar, Arch::sse4_2, Arch::avx2, Arch::avx512};

constexpr std::string_view arch_name(Arch a) noexcept {
    switch (a) {
    case Arch::scalar: return "scalar";
    case Arch::sse4_2: return "sse4.2";
    case Arch::avx2: return "avx2";
    case Arch::avx512: return "avx512";
    }
    return "?";
}

constexpr std::optional<Arch> parse_arch(std::string_view name) noexcept {
    for (Arch a : all_archs)
        if (name == arch_name(a)) return a;
    return std::nullopt;
}

}  // namespace qlift
