// The linear scheme's level drivers alone (kernels/levels.hpp through the dispatched
// ArchKernels::levels, L = 6, one thread, one lane block of whole rows as the transforms take it):
// the forward, the inverse and the round-trip driver timed on their own, so that a change to the
// forward or the inverse rows shows in its own case. Two shapes: 1,000 x 8,192 float (the
// suite's round trip, rows from memory) and 256 x 1,024 float (4 MiB: the rows stay in L2/L3,
// so the case measures the kernels' compute with little of the host's memory noise).
//
//   levels/linear/<forward|inverse|round_trip>/float/<lanes>x<frames>
//
// items = lanes x frames per iteration. The input is restored before every iteration (untimed);
// the inverse cases start from the forward's coefficients. QLIFT_ARCH picks the architecture.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <utility>

#include "engine/parallel/exec.hpp"
#include "engine/transform/planes.hpp"
#include "kernels/dispatch.hpp"

namespace qlift::bench {
namespace {

constexpr int kLevels = 6;

struct Signal {
    QuatPlanes<float> input, coefficients, restored, work;  // restored: the inverse of the coefficients
};

std::uint64_t mix64(std::uint64_t x) noexcept {  // splitmix64
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}

kernels::PlanesView<float> view_of(QuatPlanes<float>& q) noexcept {
    return {{q.plane(0), q.plane(1), q.plane(2), q.plane(3)}, q.stride(), q.frames()};
}

void copy_all(QuatPlanes<float>& dst, const QuatPlanes<float>& src) {
    std::memcpy(dst.plane(0), src.plane(0), 4 * src.frames() * src.stride() * sizeof(float));
}

Arch bench_arch() { return arch_from_environment().value_or(default_arch()); }

// Per lane a smooth rotation about a slowly turning axis with a little jitter (as the suite's).
Signal& signal(std::size_t lanes, std::size_t frames) {
    static std::map<std::pair<std::size_t, std::size_t>, Signal> cache;
    auto it = cache.find({lanes, frames});
    if (it != cache.end()) return it->second;
    Signal s{QuatPlanes<float>(frames, lanes), QuatPlanes<float>(frames, lanes), QuatPlanes<float>(frames, lanes),
             QuatPlanes<float>(frames, lanes)};
    for (std::size_t f = 0; f < frames; ++f)
        for (std::size_t l = 0; l < lanes; ++l) {
            const std::uint64_t h = mix64(f * 1315423911u + l);
            const double jitter = 0.003 * (double(h >> 11) * 0x1p-53 - 0.5);
            const double t = 0.01 * double(f) * (1 + 0.1 * double(l % 7)) + jitter, a = 0.3 * std::sin(0.002 * double(f) + double(l));
            const double ax = std::cos(a), ay = std::sin(a) * 0.6, az = std::sin(a) * 0.8;
            const double c = std::cos(t / 2), sn = std::sin(t / 2);
            const std::size_t i = f * s.input.stride() + l;
            s.input.plane(0)[i] = float(c), s.input.plane(1)[i] = float(sn * ax), s.input.plane(2)[i] = float(sn * ay),
            s.input.plane(3)[i] = float(sn * az);
        }
    copy_all(s.coefficients, s.input);
    const auto k = kernels::kernels_for<float>(bench_arch());
    k.levels(kernels::Direction::forward, view_of(s.coefficients), Scheme::linear, kLevels, 0, s.input.stride(), 32,
             nullptr);
    copy_all(s.restored, s.coefficients);
    k.levels(kernels::Direction::inverse, view_of(s.restored), Scheme::linear, kLevels, 0, s.input.stride(), 32, nullptr);
    return cache.emplace(std::make_pair(lanes, frames), std::move(s)).first->second;
}

void bm_levels(benchmark::State& state, kernels::Direction d, std::size_t lanes, std::size_t frames) {
    Signal& s = signal(lanes, frames);
    const Arch arch = bench_arch();
    const auto k = kernels::kernels_for<float>(arch);
    const QuatPlanes<float>& from = d == kernels::Direction::inverse ? s.coefficients : s.input;
    // The transforms' window for one block of whole rows: about 512 KiB of rows per step.
    const std::size_t window = std::min<std::size_t>(256, std::max<std::size_t>(16, (std::size_t(512) << 10) /
                                                                                      (s.work.stride() * 16)));
    for (auto _ : state) {
        state.PauseTiming();
        copy_all(s.work, from);
        state.ResumeTiming();
        k.levels(d, view_of(s.work), Scheme::linear, kLevels, 0, s.work.stride(), window, nullptr);
        benchmark::ClobberMemory();
    }
    state.SetItemsProcessed(state.iterations() * std::int64_t(lanes * frames));
    state.SetLabel(std::string(arch_name(arch)));
    // Bitwise what the drivers gave at setup (window 32): the forward the coefficients, the inverse
    // and the round trip the coefficients' inverse (any window computes the same bits).
    const QuatPlanes<float>& want = d == kernels::Direction::forward ? s.coefficients : s.restored;
    // A hash of the result's bits (FNV-1a, 32 bits: exact as a counter), to compare builds.
    std::uint32_t h = 2166136261u;
    const auto* bytes = reinterpret_cast<const unsigned char*>(s.work.plane(0));
    for (std::size_t i = 0; i < 4 * frames * s.work.stride() * sizeof(float); ++i) h = (h ^ bytes[i]) * 16777619u;
    state.counters["bits_hash"] = double(h);
    if (std::memcmp(s.work.plane(0), want.plane(0), 4 * frames * s.work.stride() * sizeof(float)) != 0) state.SkipWithError("the driver's result differs from the expected coefficients or input");
}

int register_cases() {
    const std::pair<kernels::Direction, const char*> dirs[] = {{kernels::Direction::forward, "forward"},
                                                               {kernels::Direction::inverse, "inverse"},
                                                               {kernels::Direction::round_trip, "round_trip"}};
    const std::pair<std::size_t, std::size_t> shapes[] = {{1000, 8192}, {256, 1024}};
    for (auto [lanes, frames] : shapes)
        for (auto [d, name] : dirs) {
            const std::string n = std::string("levels/linear/") + name + "/float/" + std::to_string(lanes) + "x" +
                                  std::to_string(frames);
            benchmark::RegisterBenchmark(n.c_str(), [d = d, lanes = lanes, frames = frames](benchmark::State& st) {
                bm_levels(st, d, lanes, frames);
            })->Unit(benchmark::kMillisecond);
        }
    return 0;
}
const int registered = register_cases();

}  // namespace
}  // namespace qlift::bench
