// The automatic denoiser against the paper's zeroing of the same levels, on the same data
// (the speed target: at most 4x), one thread, float:
//
//   denoise/zero/float/1000x8192      decompose (linear, default levels), reset the finest 2 levels, reconstruct
//   denoise/edit/float/1000x8192      qlift edit of the same levels, gains 1.5 on the finest 2 (the speed
//                                     target: within 1.2x of denoise/zero)
//   denoise/default/float/1000x8192   qlift denoise's default (engine/denoise/denoise.hpp: default_threshold_options())
//   denoise/default-2-shifts/...   the default with --shifts 2 (a second interior shift)
//   denoise/default-3-shifts/..., denoise/default-4-shifts/...   the default with --shifts 3 or 4
//
// items = lanes * frames quaternions per iteration. The input is restored before each iteration
// (untimed). The signal: smooth motions of every lane plus 1 degree of tangent-space noise per axis.
// Registered statically (no entry in bench/main.cpp).

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <string>

#include "engine/denoise/denoise.hpp"
#include "engine/transform/planes.hpp"
#include "engine/transform/transform.hpp"

namespace qlift::bench {
namespace {

constexpr std::size_t kLanes = 1000, kFrames = 8192;

const QuatPlanes<float>& signal() {
    static const QuatPlanes<float> q = [] {
        QuatPlanes<float> s(kFrames, kLanes);
        std::mt19937_64 rng(42);
        std::normal_distribution<double> noise(0.0, 3.14159265358979 / 180);
        for (std::size_t f = 0; f < kFrames; ++f)
            for (std::size_t l = 0; l < kLanes; ++l) {
                const double t = double(f) / 120, a = 0.8 * std::sin(1.3 * t + double(l)) + double(l % 7) * 0.1;
                const double nx = noise(rng), ny = noise(rng), nz = noise(rng);
                // (cos a/2, sin a/2 (0.6, 0.8, 0)) * (1, n/2), normalized below
                const double cw = std::cos(a / 2), sx = 0.6 * std::sin(a / 2), sy = 0.8 * std::sin(a / 2);
                const double w = cw - (sx * nx + sy * ny) / 2, x = sx + (cw * nx + sy * nz) / 2,
                             y = sy + (cw * ny - sx * nz) / 2, z = (cw * nz + sx * ny - sy * nx) / 2;
                const double n = 1 / std::sqrt(w * w + x * x + y * y + z * z);
                const std::size_t i = f * s.stride() + l;
                s.plane(0)[i] = float(w * n), s.plane(1)[i] = float(x * n), s.plane(2)[i] = float(y * n),
                s.plane(3)[i] = float(z * n);
            }
        renormalize(s);
        return s;
    }();
    return q;
}

template <bool automatic, int shifts = 0>
void run_case(benchmark::State& state) {
    const QuatPlanes<float>& in = signal();
    const int levels = default_denoise_levels(kFrames);
    const Scheme scheme = default_denoise_scheme();
    ThresholdOptions o = default_threshold_options();
    if (shifts > 0) o.shifts = shifts;
    const Exec exec{std::nullopt, 1};
    QuatPlanes<float> q = in.clone();
    for (auto _ : state) {
        state.PauseTiming();
        q = in.clone();
        state.ResumeTiming();
        if constexpr (automatic) threshold_denoise(q, scheme, levels, o, exec);
        else denoise(q, scheme, levels, 2, exec);
        benchmark::DoNotOptimize(q.plane(0));
    }
    state.SetItemsProcessed(std::int64_t(state.iterations()) * std::int64_t(kLanes * kFrames));
    state.SetLabel(std::string(scheme_name(scheme)) + ", " + std::to_string(levels) + " levels" +
                   (automatic ? ", " + std::to_string(o.shifts) + (o.shifts == 1 ? " shift" : " shifts") +
                                    (o.end_shifts > o.shifts ? " (" + std::to_string(o.end_shifts) + " at the ends)" : "")
                              : ", zero 2"));
}

void edit_case(benchmark::State& state) {
    const QuatPlanes<float>& in = signal();
    const int levels = default_denoise_levels(kFrames);
    const Scheme scheme = default_denoise_scheme();
    LevelGains<float> gains(2, kLanes);
    for (std::size_t j = 0; j < 2; ++j)
        for (std::size_t l = 0; l < kLanes; ++l) gains.plane(0)[j * gains.stride() + l] = 1.5f;
    const Exec exec{std::nullopt, 1};
    QuatPlanes<float> q = in.clone();
    for (auto _ : state) {
        state.PauseTiming();
        q = in.clone();
        state.ResumeTiming();
        benchmark::DoNotOptimize(edit(q, scheme, levels, gains, exec));
        benchmark::DoNotOptimize(q.plane(0));
    }
    state.SetItemsProcessed(std::int64_t(state.iterations()) * std::int64_t(kLanes * kFrames));
    state.SetLabel(std::string(scheme_name(scheme)) + ", " + std::to_string(levels) + " levels, gains 1.5 on levels 1, 2");
}

BENCHMARK(run_case<false>)->Name("denoise/zero/float/1000x8192")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(edit_case)->Name("denoise/edit/float/1000x8192")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(run_case<true>)->Name("denoise/default/float/1000x8192")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(run_case<true, 2>)->Name("denoise/default-2-shifts/float/1000x8192")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(run_case<true, 3>)->Name("denoise/default-3-shifts/float/1000x8192")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(run_case<true, 4>)->Name("denoise/default-4-shifts/float/1000x8192")->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace qlift::bench
