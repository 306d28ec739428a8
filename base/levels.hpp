#pragma once
// The level-length rule of the lifting scheme, written once for every layer (kernels, engine,
// archive schema). Level j (1 = finest) splits the n_(j-1) samples of the previous coarse signal
// into n_j = ceil(n_(j-1) / 2) evens, which become the coarse signal, and floor(n_(j-1) / 2)
// odds, which become detail_j. n_0 is the signal's length. A level needs at least two samples.

#include <cstddef>

// Always inlined: the kernels' architecture files call these, and an out-of-line copy (as -O0
// would emit) would be one weak symbol shared by every architecture's object, possibly compiled
// for AVX-512 (the one-definition trap, kernels/arch_impl.hpp; tests/kernels/odr_check.sh finds it).
#define QLIFT_BASE_INLINE [[gnu::always_inline]] inline

namespace qlift {

/// More levels than any signal that fits in memory allows (2^64 frames); the bound of every
/// per-level array.
inline constexpr int max_supported_levels = 64;

/// n_level: the coarse length after `level` levels. Defined for any level >= 0 (stays 1 once
/// the signal is one sample long).
QLIFT_BASE_INLINE constexpr std::size_t level_length(std::size_t frames, int level) noexcept {
    std::size_t n = frames;
    for (int j = 0; j < level && n > 1; ++j) n = (n + 1) / 2;
    return n;
}

/// Rows of detail_level (level >= 1): floor(n_(level-1) / 2).
QLIFT_BASE_INLINE constexpr std::size_t detail_length(std::size_t frames, int level) noexcept {
    return level_length(frames, level - 1) / 2;
}

/// Levels a signal of `frames` samples allows: every level needs at least two samples.
QLIFT_BASE_INLINE constexpr int max_levels(std::size_t frames) noexcept {
    int levels = 0;
    for (std::size_t n = frames; n >= 2; n = (n + 1) / 2) ++levels;
    return levels;
}

}  // namespace qlift
