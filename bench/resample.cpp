// Resampling (engine/analysis/resample.hpp): resample/<method>/float/<arch>, a 4096-frame clip of 32
// joints (about 34 s at 120 Hz) to 50 Hz (every output frame between two keys), serial. items =
// output quaternions; bytes = the output's quaternion bytes. resample/memcpy copies the same
// bytes (the output's planes) in the same run: the floor a resampler cannot beat.
// Registered at static initialization (no edit of bench/main.cpp needed).

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "engine/transform/planes.hpp"
#include "engine/analysis/resample.hpp"

namespace qlift::bench {
namespace {

constexpr std::size_t kFrames = 4096, kLanes = 32;
constexpr double kRateIn = 120, kRateOut = 50;

const QuatPlanes<float>& clip() {
    static const QuatPlanes<float> q = [] {
        QuatPlanes<float> p(kFrames, kLanes);
        for (std::size_t f = 0; f < kFrames; ++f)
            for (std::size_t l = 0; l < kLanes; ++l) {
                const double t = double(f) / kRateIn, a = 0.8 * std::sin(1.3 * t + double(l)), b = 0.5 * std::cos(2.1 * t);
                double q4[4] = {std::cos(a) * std::cos(b), std::sin(a) * std::cos(b), std::cos(a) * std::sin(b),
                                std::sin(a) * std::sin(b)};
                const std::size_t i = f * p.stride() + l;
                for (std::size_t c = 0; c < 4; ++c) p.plane(c)[i] = float(q4[c]);
            }
        return p;
    }();
    return q;
}

void bm_resample(benchmark::State& state, Interp m, Arch arch) {
    const QuatPlanes<float>& q = clip();
    ResampleOptions o;
    o.method = m;
    o.exec.arch = arch;
    o.exec.threads = 1;
    std::size_t frames = 0;
    for (auto _ : state) {
        QuatPlanes<float> r = resample(q, kRateIn, kRateOut, o);
        frames = r.frames();
        benchmark::DoNotOptimize(r.plane(0));
    }
    const auto items = std::int64_t(frames * kLanes);
    state.SetItemsProcessed(state.iterations() * items);
    state.SetBytesProcessed(state.iterations() * items * 16);
    state.SetLabel(std::to_string(kFrames) + " frames x " + std::to_string(kLanes) + " joints, 120 -> 50 Hz");
}

void bm_memcpy(benchmark::State& state) {
    const std::size_t frames = resampled_frames(kFrames, kRateIn, kRateOut);
    const QuatPlanes<float>& q = clip();
    QuatPlanes<float> out(frames, kLanes);
    const std::size_t plane_bytes = frames * out.stride() * sizeof(float);
    for (auto _ : state) {
        for (std::size_t p = 0; p < 4; ++p) std::memcpy(out.plane(p), q.plane(p), plane_bytes);
        benchmark::DoNotOptimize(out.plane(0));
        benchmark::ClobberMemory();
    }
    const auto items = std::int64_t(frames * kLanes);
    state.SetItemsProcessed(state.iterations() * items);
    state.SetBytesProcessed(state.iterations() * items * 16);
}

const bool registered = [] {
    for (Interp m : {Interp::slerp, Interp::squad, Interp::bezier})
        for (Arch a : all_archs) {
            if (!arch_supported(a)) continue;
            const std::string name =
                "resample/" + std::string(interp_name(m)) + "/float/" + std::string(arch_name(a));
            benchmark::RegisterBenchmark(name.c_str(), [=](benchmark::State& s) { bm_resample(s, m, a); })
                ->Unit(benchmark::kMicrosecond);
        }
    benchmark::RegisterBenchmark("resample/memcpy", bm_memcpy)->Unit(benchmark::kMicrosecond);
    return true;
}();

}  // namespace
}  // namespace qlift::bench
