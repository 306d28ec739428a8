#pragma once
// How a transform runs: which instruction set, how many threads. Results do not depend on
// the thread count (bitwise), and every architecture agrees with the scalar reference to a
// few ulp, except where a linear-scheme choice ties to rounding (kernels/rows.hpp): there an
// architecture may take either candidate, and every architecture inverts either exactly.
//
// Part of the public API (engine/api/qlift.hpp): no SIMD or threading library type appears here.

#include <optional>
#include <string_view>

#include "base/arch.hpp"
#include "kernels/cpu.hpp"  // arch_supported, best_arch

namespace qlift {

/// The architecture used when none is asked for: best_arch(). The library reads no
/// environment variable; a program that honours $QLIFT_ARCH (the CLI, the benchmarks) asks
/// arch_from_environment() and puts the answer into Exec::arch.
Arch default_arch() noexcept;

/// The one resolution of an architecture's name (arch_name()) for every front end (the CLI's
/// --arch, Python's arch=, $QLIFT_ARCH, the benchmarks): empty gives std::nullopt (then
/// default_arch()); a name that is not an architecture, or one this CPU lacks, an InputError that
/// is an OptionHint naming Option::arch (base/errors.hpp), one message each: "unknown arch 'sve'
/// (expected scalar, sse4.2, avx2 or avx512)" (this build's names, arch_choices(): an x86-64
/// build does not know "neon"), "arch avx512: this CPU does not support it (best: avx2)".
std::optional<Arch> resolve_arch(std::string_view name);

/// $QLIFT_ARCH through resolve_arch(), for executables (the library reads no environment
/// variable): unset or empty gives std::nullopt; a bad name an InputError "QLIFT_ARCH=<name>:
/// <resolve_arch()'s message>".
std::optional<Arch> arch_from_environment();

/// The most worker threads a call may ask for: every front end's range is 0 (all cores) to this.
inline constexpr int max_threads = 1024;

/// The one check of a thread count for every entry point (the CLI's --threads, Python's threads=,
/// the C++ jobs): an OptionError naming Option::threads unless 0 <= threads <= max_threads
/// ("threads 100000 is out of range; expected 0 (all cores) to 1024").
void check_threads(int threads);

struct Exec {
    std::optional<Arch> arch;  ///< unset: default_arch()
    int threads = 0;           ///< 0: all cores; 1: serial, in the calling thread
};

}  // namespace qlift
