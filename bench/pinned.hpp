// qlift_bench --qlift_iterations=N: every kernel/ and roundtrip/ case runs exactly N iterations,
// once, instead of as many as Google Benchmark's timer asks for. With the inputs fixed (they are
// built from fixed seeds), a case's work, and so its instruction count under valgrind, is then
// the same in every run: bench/instructions relies on it. The other cases ignore the flag.
#pragma once

#include <benchmark/benchmark.h>

namespace qlift::bench {

/// The pinned iteration count, 0 when the timer decides (set by main() before registration).
int& pinned_iterations() noexcept;

/// b, with its iteration count pinned when --qlift_iterations was given.
inline benchmark::internal::Benchmark* pin(benchmark::internal::Benchmark* b) {
    if (pinned_iterations() > 0) b->Iterations(pinned_iterations());
    return b;
}

}  // namespace qlift::bench
