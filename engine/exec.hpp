#pragma once
// How a transform runs: which instruction set, how many threads. Results do not depend on
// the thread count (bitwise), and every architecture agrees with the scalar reference to a
// few ulp, except where a linear-scheme choice ties to rounding (kernels/rows.hpp): there an
// architecture may take either candidate, and every architecture inverts either exactly.

#include <optional>

#include "base/arch.hpp"
#include "kernels/cpu.hpp"

namespace qlift {

/// The architecture used when none is asked for: $QLIFT_ARCH if set (must name a supported
/// architecture, else TransformError-like std::invalid_argument), else best_arch().
Arch default_arch();

struct Exec {
    std::optional<Arch> arch;  ///< unset: default_arch()
    int threads = 0;           ///< 0: all cores; 1: serial, in the calling thread
};

}  // namespace qlift
