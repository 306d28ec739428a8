// The public API's decompose of an interleaved [8192, 1000, 4] float array (the Python module's
// qlift.decompose, linear or Haar, 6 levels) and its parts, one thread:
//
//   decompose/forward/<scheme>/float/1000x8192       the in-place forward alone, on planes already
//                                                    holding the input (restored before each
//                                                    iteration, not timed)
//   decompose/feed/float/1000x8192                   the feed alone: every input row deinterleaved
//                                                    into the planes with the unit look
//                                                    (kernels/interleave.hpp's load), no lifting
//   decompose/feeding/<scheme>/float/1000x8192       forward_of_view the feeding way (the rows fed by
//                                                    the deinterleave between the driver's steps)
//   decompose/direct/<scheme>/float/1000x8192        forward_of_view the direct way (level 1's row
//                                                    kernels read the interleaved input)
//
// Compare feeding and direct in one run with --benchmark_enable_random_interleaving=true and
// repetitions (min). items = lanes * frames quaternions per iteration. The planes are made once.

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <string>

#include "engine/transform/planes.hpp"
#include "bench/array_signal.hpp"
#include "engine/api/qlift.hpp"
#include "engine/transform/transform.hpp"
#include "engine/interleaved/transpose.hpp"
#include "engine/interleaved/rows.hpp"
#include "engine/interleaved/fused.hpp"
#include "kernels/interleave.hpp"

namespace qlift::bench {
namespace {

constexpr std::size_t kLanes = 1000, kFrames = 8192;
constexpr int kLevels = 6;

QuatView<const float> input() { return wandering_input(kFrames, kLanes); }  // bench/array_signal.hpp
void items(benchmark::State& st) { st.SetItemsProcessed(std::int64_t(st.iterations()) * std::int64_t(kLanes * kFrames)); }
const Exec one{std::nullopt, 1};

void bm_forward(benchmark::State& st, Scheme scheme) {
    std::size_t first = 0;
    const QuatPlanes<float> pristine = unit_planes_checked(input(), one, first);
    QuatPlanes<float> p(kFrames, kLanes);
    const std::size_t bytes = p.frames() * p.stride() * sizeof(float);
    for (auto _ : st) {
        st.PauseTiming();
        for (std::size_t c = 0; c < 4; ++c) std::memcpy(p.plane(c), pristine.plane(c), bytes);
        st.ResumeTiming();
        forward(p, scheme, kLevels, one);
        benchmark::ClobberMemory();
    }
    items(st);
}

void bm_feed(benchmark::State& st) {
    QuatPlanes<float> p(kFrames, kLanes);
    const auto k = kernels::interleave_kernels_for<float>(default_arch());
    const QuatView<const float> q = input();
    for (auto _ : st) {
        unsigned flags = 0;
        for (std::size_t r = 0; r < kFrames; ++r) {
            const kernels::Row<float> row = p.row(r);
            flags |= k.load(&q(r, 0, 0), kernels::Row<float>{row.w, row.x, row.y, row.z}, kLanes, float(planes_check_slack));
        }
        benchmark::DoNotOptimize(flags);
        benchmark::ClobberMemory();
    }
    items(st);
}

void bm_decompose(benchmark::State& st, Scheme scheme, bool direct) {
    QuatPlanes<float> p(kFrames, kLanes, padding_unset);
    std::size_t first = 0;
    input();  // made before the timing
    for (auto _ : st) {
        forward_of_view<float>(input(), scheme, kLevels, one, first, p, nullptr, direct ? InputWay::direct_first : InputWay::feed);
        benchmark::ClobberMemory();
    }
    if (first != kFrames) st.SkipWithError("a doubtful row in the bench's signal");
    items(st);
}

const bool registered = [] {
    const std::string shape = "/float/" + std::to_string(kLanes) + "x" + std::to_string(kFrames);
    for (Scheme s : {Scheme::linear, Scheme::haar}) {
        const std::string name = s == Scheme::linear ? "linear" : "haar";
        benchmark::RegisterBenchmark(("decompose/forward/" + name + shape).c_str(), bm_forward, s)->Unit(benchmark::kMillisecond);
        benchmark::RegisterBenchmark(("decompose/feeding/" + name + shape).c_str(), bm_decompose, s, false)
            ->Unit(benchmark::kMillisecond);
        benchmark::RegisterBenchmark(("decompose/direct/" + name + shape).c_str(), bm_decompose, s, true)
            ->Unit(benchmark::kMillisecond);
    }
    benchmark::RegisterBenchmark(("decompose/feed" + shape).c_str(), bm_feed)->Unit(benchmark::kMillisecond);
    return true;
}();

}  // namespace
}  // namespace qlift::bench
