#pragma once
// The instruction sets qlift's kernels are compiled for, and their names on the command line and
// in $QLIFT_ARCH. Which of them a build has is CMake's choice by target CPU (CMakeLists.txt: the
// x86-64 ones on x86-64, NEON on aarch64, the scalar reference alone on any other CPU or with
// QLIFT_GENERIC), which it tells this header as QLIFT_ARCHS_X86 or QLIFT_ARCHS_NEON (an interface
// definition of qlift::base). Which of them this CPU runs is the kernels' business (kernels/cpu.hpp).

#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <string_view>

namespace qlift {

enum class Arch {
    scalar,  ///< the reference: the same kernel bodies instantiated on float / double
    sse4_2,
    avx2,    ///< AVX2 + FMA3 CPUs
    avx512,  ///< AVX-512 F, CD, DQ, BW
    neon64,  ///< aarch64's Advanced SIMD (every ARMv8-A CPU), "neon" by name
};

/// Every architecture this build has, the reference first (tests and benchmarks walk it, with
/// arch_supported()). An architecture of another CPU family is not compiled, not named here and
/// not parsed.
inline constexpr Arch all_archs[] = {
    Arch::scalar,
#if defined(QLIFT_ARCHS_X86)
    Arch::sse4_2, Arch::avx2, Arch::avx512,
#elif defined(QLIFT_ARCHS_NEON)
    Arch::neon64,
#endif
};
/// all_archs without the reference (empty in a generic build).
inline constexpr std::span<const Arch> simd_archs{all_archs + 1, std::size(all_archs) - 1};

constexpr std::string_view arch_name(Arch a) noexcept {
    switch (a) {
    case Arch::scalar: return "scalar";
    case Arch::sse4_2: return "sse4.2";
    case Arch::avx2: return "avx2";
    case Arch::avx512: return "avx512";
    case Arch::neon64: return "neon";
    }
    return "?";
}

/// The architecture of this build named `name`.
constexpr std::optional<Arch> parse_arch(std::string_view name) noexcept {
    for (Arch a : all_archs)
        if (name == arch_name(a)) return a;
    return std::nullopt;
}

/// This build's names as a choice: "scalar, sse4.2, avx2 or avx512", "scalar or neon", "scalar".
inline std::string arch_choices() {
    std::string s;
    for (std::size_t i = 0; i < std::size(all_archs); ++i) {
        if (i > 0) s += i + 1 == std::size(all_archs) ? " or " : ", ";
        s += arch_name(all_archs[i]);
    }
    return s;
}

}  // namespace qlift
