// The public API's round trip over an interleaved [8192, 1000, 4] float array (what the Python
// module runs), and its stages, against a memcpy of the same bytes (target: within 1.3x of the engine's):
//
//   api/planar/linear/float/1000x8192/threads:<n>   decompose_planar + reconstruct_in_buffer:
//                                                   the Python module's path
//   api/planar_reuse/linear/float/1000x8192/threads:<n>
//                                                   decompose_planar_into (the last iteration's planes
//                                                   reused) + reconstruct_in_buffer: the module's
//                                                   decompose(out=) / reconstruct(out=) path
//   api/arrays/linear/float/1000x8192/threads:<n>   decompose into band arrays + reconstruct from
//                                                   them (the module's path before)
//   api/stage/<transpose_in|copy|transpose_out>/1000x8192/threads:<n>
//                                                   unit_planes_checked, unit_copy, write_planes
//   api/stage/memcpy/1000x8192                      one memcpy of the array's bytes (one thread)
//
// items = lanes * frames quaternions per iteration, like roundtrip/ (bench/roundtrip.cpp), whose
// roundtrip/linear/float/1000x8192 case is the engine alone on planes. Output buffers are
// allocated once, before timing (the module's come from the kept blocks, engine/transform/planes_memory.cpp).
// Registered at static initialization (no entry in bench/main.cpp).

#include <benchmark/benchmark.h>

#include <tbb/info.h>

#include <cmath>
#include <cstring>
#include <ctime>
#include <optional>
#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "bench/array_signal.hpp"
#include "engine/api/qlift.hpp"
#include "engine/transform/transform.hpp"
#include "engine/interleaved/transpose.hpp"

namespace qlift::bench {
namespace {

constexpr std::size_t kLanes = 1000, kFrames = 8192;
constexpr int kLevels = 6;

// untimed_first: every case runs its body once before the timing. That first run makes the signal
// (in the first case) and faults in the memory the later runs reuse (the kept blocks); it takes
// longer than the minimum time, so a case that timed it would report that one run alone.

QuatView<const float> input() { return wandering_input(kFrames, kLanes); }  // bench/array_signal.hpp

void items(benchmark::State& st) { st.SetItemsProcessed(std::int64_t(st.iterations()) * std::int64_t(kLanes * kFrames)); }

double process_cpu_seconds() noexcept {
    timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}
// CPU seconds of all the process's threads per iteration, as roundtrip/ reports it.
// (A constructor, not an aggregate: clang 14 has no parenthesized aggregate initialization, which
// std::optional's in-place construction needs.)
struct ProcessCpu {
    explicit ProcessCpu(benchmark::State& s) : st(s) {}
    benchmark::State& st;
    double t0 = process_cpu_seconds();
    ~ProcessCpu() { st.counters["process_cpu_ms"] = 1e3 * (process_cpu_seconds() - t0) / double(std::max<benchmark::IterationCount>(st.iterations(), 1)); }
};

// Largest 1 - |a.b| of back against the input (unit float quaternions round to ~1e-7): a wrong
// result fails.
void check(benchmark::State& st, const float* back) {
    const float* q = input().data;
    double worst = 0;
    for (std::size_t i = 0; i < kFrames * kLanes; ++i) {
        double d = 0;
        for (int k = 0; k < 4; ++k) d += double(q[4 * i + k]) * back[4 * i + k];
        worst = std::max(worst, 1 - std::abs(d));
    }
    if (!(worst < 5e-6)) st.SkipWithError(("round trip off: 1 - |a.b| = " + std::to_string(worst)).c_str());
}

void bm_planar(benchmark::State& st, int threads) {
    const DecomposeOptions o{Scheme::linear, kLevels, false, Exec{std::nullopt, threads}};
    const ReconstructOptions r{false, Exec{std::nullopt, threads}};
    // The result's buffer with the room the one-thread inverse keeps its planes in, as the module's.
    ArrayBuffer out = array_buffer(std::max(kFrames * kLanes * 4, result_buffer_elements<float>(kFrames, kLanes)));
    auto once = [&] {
        const PlanarDecomposition<float> d = decompose_planar(input(), o);
        reconstruct_in_buffer(d, out.get(), r);
        benchmark::ClobberMemory();
    };
    once();  // untimed: see untimed_first
    std::optional<ProcessCpu> cpu(std::in_place, st);
    for (auto _ : st) once();
    cpu.reset();
    items(st);
    check(st, out.get());
}

void bm_planar_reuse(benchmark::State& st, int threads) {
    const DecomposeOptions o{Scheme::linear, kLevels, false, Exec{std::nullopt, threads}};
    const ReconstructOptions r{false, Exec{std::nullopt, threads}};
    ArrayBuffer out = array_buffer(std::max(kFrames * kLanes * 4, result_buffer_elements<float>(kFrames, kLanes)));
    PlanarDecomposition<float> d = decompose_planar(input(), o);
    auto once = [&] {
        decompose_planar_into(input(), o, d);
        reconstruct_in_buffer(d, out.get(), r);
        benchmark::ClobberMemory();
    };
    once();  // untimed: see untimed_first
    std::optional<ProcessCpu> cpu(std::in_place, st);
    for (auto _ : st) once();
    cpu.reset();
    items(st);
    check(st, out.get());
}

void bm_arrays(benchmark::State& st, int threads) {
    const DecomposeOptions o{Scheme::linear, kLevels, false, Exec{std::nullopt, threads}};
    const ReconstructOptions r{false, Exec{std::nullopt, threads}};
    std::vector<ArrayBuffer> bands;
    DecompositionSpan<float> span;
    DecompositionView<float> view{Scheme::linear, kLevels, kFrames, kLanes, {}, {}};
    for (int j = 0; j <= kLevels; ++j) {
        const std::size_t rows = j == 0 ? level_length(kFrames, kLevels) : detail_length(kFrames, j);
        bands.push_back(array_buffer(rows * kLanes * 4));
        const auto v = QuatView<float>::contiguous(bands.back().get(), rows, kLanes);
        if (j == 0) span.coarse = v, view.coarse = v;
        else span.details.push_back(v), view.details.push_back(v);
    }
    ArrayBuffer out = array_buffer(kFrames * kLanes * 4);
    const auto ov = QuatView<float>::contiguous(out.get(), kFrames, kLanes);
    auto once = [&] {
        decompose(input(), span, o);
        reconstruct(view, ov, r);
        benchmark::ClobberMemory();
    };
    once();  // untimed: see untimed_first
    std::optional<ProcessCpu> cpu(std::in_place, st);
    for (auto _ : st) once();
    cpu.reset();
    items(st);
    check(st, out.get());
}

void bm_transpose_in(benchmark::State& st, int threads) {
    std::size_t first = 0;
    auto once = [&] { benchmark::DoNotOptimize(unit_planes_checked(input(), Exec{std::nullopt, threads}, first)); };
    once();  // untimed: see untimed_first
    for (auto _ : st) once();
    items(st);
}

void bm_copy(benchmark::State& st, int threads) {
    std::size_t first = 0;
    const QuatPlanes<float> p = unit_planes_checked(input(), Exec{}, first);
    auto once = [&] { benchmark::DoNotOptimize(unit_copy(p, Exec{std::nullopt, threads})); };
    once();  // untimed: see untimed_first
    for (auto _ : st) once();
    items(st);
}

void bm_transpose_out(benchmark::State& st, int threads) {
    std::size_t first = 0;
    const QuatPlanes<float> p = unit_planes_checked(input(), Exec{}, first);
    ArrayBuffer out = array_buffer(kFrames * kLanes * 4);
    auto once = [&] {
        write_planes(p, QuatView<float>::contiguous(out.get(), kFrames, kLanes), Exec{std::nullopt, threads});
        benchmark::ClobberMemory();
    };
    once();  // untimed: see untimed_first
    for (auto _ : st) once();
    items(st);
    check(st, out.get());
}

void bm_memcpy(benchmark::State& st) {
    ArrayBuffer out = array_buffer(kFrames * kLanes * 4);
    auto once = [&] {
        std::memcpy(out.get(), input().data, kFrames * kLanes * 4 * sizeof(float));
        benchmark::ClobberMemory();
    };
    once();  // untimed: see untimed_first
    for (auto _ : st) once();
    items(st);
}

const bool registered = [] {
    const std::string shape = std::to_string(kLanes) + "x" + std::to_string(kFrames);
    std::vector<int> counts{1};
    if (tbb::info::default_concurrency() > 1) counts.push_back(tbb::info::default_concurrency());
    for (int n : counts) {
        const std::string t = "/threads:" + std::to_string(n);
        auto reg = [&](const std::string& name, void (*f)(benchmark::State&, int)) {
            auto* b = benchmark::RegisterBenchmark(name.c_str(), [f, n](benchmark::State& st) { f(st, n); });
            b->Unit(benchmark::kMillisecond);
            if (n > 1) b->UseRealTime();
        };
        reg("api/planar/linear/float/" + shape + t, bm_planar);
        reg("api/planar_reuse/linear/float/" + shape + t, bm_planar_reuse);
        reg("api/arrays/linear/float/" + shape + t, bm_arrays);
        reg("api/stage/transpose_in/" + shape + t, bm_transpose_in);
        reg("api/stage/copy/" + shape + t, bm_copy);
        reg("api/stage/transpose_out/" + shape + t, bm_transpose_out);
    }
    benchmark::RegisterBenchmark(("api/stage/memcpy/" + shape).c_str(), bm_memcpy)->Unit(benchmark::kMillisecond);
    return true;
}();

}  // namespace
}  // namespace qlift::bench
