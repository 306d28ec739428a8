#pragma once
// How a transform runs: which instruction set, how many threads. Results do not depend on
// the thread count (bitwise), and every architecture agrees with the scalar reference to a
// few ulp, except where a linear-scheme choice ties to rounding (kernels/rows.hpp): there an
// architecture may take either candidate, and every architecture inverts either exactly.
//
// Part of the public API (engine/api/qlift.hpp): no SIMD or threading library type appears here.

#include <optional>

#include "base/arch.hpp"
#include "kernels/cpu.hpp"  // arch_supported, best_arch

namespace qlift {

/// The architecture used when none is asked for: best_arch(). The library reads no
/// environment variable; a program that honours $QLIFT_ARCH (the CLI, the benchmarks) asks
/// arch_from_environment() and puts the answer into Exec::arch.
Arch default_arch() noexcept;

/// $QLIFT_ARCH, for executables: unset or empty gives std::nullopt; a name that is not an
/// architecture, or one this CPU lacks, throws std::invalid_argument ("QLIFT_ARCH=...: ...").
std::optional<Arch> arch_from_environment();

struct Exec {
    std::optional<Arch> arch;  ///< unset: default_arch()
    int threads = 0;           ///< 0: all cores; 1: serial, in the calling thread
};

}  // namespace qlift
