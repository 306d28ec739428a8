// Per-row kernels (kernels/dispatch.hpp), one case per operation, element type and supported
// architecture (scalar included): kernel/<op>/<float|double>/<arch>. Each iteration runs the
// kernel over every row of 1024 rows x 1024 lanes.
//
// items = rows * lanes quaternions per iteration; bytes = the quaternion bytes the kernel
// streams (rows read + rows written, 16 B per float quaternion, 32 B per double): 3 rows for
// midpoint / product / conj_product (c = op(a, b)), 4 for the in-place lifting steps.

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>

#include "bench/pinned.hpp"
#include "engine/parallel/exec.hpp"
#include "engine/transform/planes.hpp"
#include "kernels/dispatch.hpp"

namespace qlift::bench {
namespace {

using kernels::RowOp;

constexpr std::size_t kRows = 1024, kLanes = 1024;
constexpr int kRestoreEvery = 8;

struct OpInfo {
    RowOp op;
    const char* name;
    int streams;  // rows read + rows written per row step
};
constexpr OpInfo kOps[] = {
    {RowOp::midpoint, "midpoint", 3},
    {RowOp::product, "product", 3},
    {RowOp::conj_product, "conj_product", 3},
    {RowOp::haar_forward, "haar_forward", 4},
    {RowOp::haar_inverse, "haar_inverse", 4},
    {RowOp::linear_predict, "linear_predict", 4},
    {RowOp::linear_undo_predict, "linear_undo_predict", 4},
    {RowOp::linear_update, "linear_update", 4},
    {RowOp::linear_undo_update, "linear_undo_update", 4},
};

std::uint64_t mix(std::uint64_t x) noexcept {  // splitmix64
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}
double sym(std::uint64_t h) noexcept { return double(h >> 11) * 0x1p-52 - 1; }  // [-1, 1)

// Three planes a, b, c of neighbouring samples, as the lifting steps see them: a is a rotation,
// b = a turned by up to ~0.1 rad, c = b turned by up to ~0.1 rad again.
template <class T>
struct Rows {
    QuatPlanes<T> a{kRows, kLanes}, b{kRows, kLanes}, c{kRows, kLanes};

    void fill() {
        for (std::size_t r = 0; r < kRows; ++r)
            for (std::size_t l = 0; l < kLanes; ++l) {
                const std::uint64_t h = mix(r * kLanes + l);
                double q[4] = {sym(mix(h ^ 1)), sym(mix(h ^ 2)), sym(mix(h ^ 3)), sym(mix(h ^ 4))};
                const std::size_t i = r * a.stride() + l;
                for (int k = 0; k < 3; ++k) {
                    if (k > 0) {  // q = q * (1, small)
                        const double jx = 0.05 * sym(mix(h ^ (8 + k))), jy = 0.05 * sym(mix(h ^ (16 + k))),
                                     jz = 0.05 * sym(mix(h ^ (24 + k)));
                        const double w = q[0] - q[1] * jx - q[2] * jy - q[3] * jz, x = q[1] + q[0] * jx + q[2] * jz - q[3] * jy,
                                     y = q[2] + q[0] * jy - q[1] * jz + q[3] * jx, z = q[3] + q[0] * jz + q[1] * jy - q[2] * jx;
                        q[0] = w, q[1] = x, q[2] = y, q[3] = z;
                    }
                    const double n = 1 / std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
                    QuatPlanes<T>& dst = k == 0 ? a : k == 1 ? b : c;
                    for (std::size_t p = 0; p < 4; ++p) dst.plane(p)[i] = T(q[p] * n);
                }
            }
    }
    void copy_from(const Rows& o) {
        const std::size_t bytes = 4 * kRows * a.stride() * sizeof(T);
        std::memcpy(a.plane(0), o.a.plane(0), bytes);
        std::memcpy(b.plane(0), o.b.plane(0), bytes);
        std::memcpy(c.plane(0), o.c.plane(0), bytes);
    }
};

template <class T>
kernels::Row<T> row(QuatPlanes<T>& q, std::size_t r) noexcept {
    const std::size_t o = r * q.stride();
    return {q.plane(0) + o, q.plane(1) + o, q.plane(2) + o, q.plane(3) + o};
}

// The pristine input (built once per element type) and the copy a case works on.
template <class T>
Rows<T>& pristine() {
    static std::optional<Rows<T>> rows;
    if (!rows) rows.emplace().fill();
    return *rows;
}
template <class T>
Rows<T>& scratch() {
    static std::optional<Rows<T>> rows;
    if (!rows) rows.emplace();
    return *rows;
}

// Every kernel output is a rotation: after the timed loop all three planes must still hold
// finite, unit quaternions (the in-place steps ran on their own output up to kRestoreEvery
// times, so allow for the drift of |q| that repeated products accumulate).
template <class T>
bool all_unit(const QuatPlanes<T>& q) {
    for (std::size_t i = 0; i < kRows * q.stride(); ++i) {
        const double w = q.plane(0)[i], x = q.plane(1)[i], y = q.plane(2)[i], z = q.plane(3)[i];
        const double n2 = w * w + x * x + y * y + z * z;
        if (!(std::abs(n2 - 1) < 1e-3)) return false;
    }
    return true;
}

template <class T>
void bm_kernel(benchmark::State& state, Arch arch, OpInfo op) {
    const kernels::ArchKernels<T> k = kernels::kernels_for<T>(arch);
    Rows<T>& x = scratch<T>();
    x.copy_from(pristine<T>());
    // The in-place steps feed on their own output; Haar's inverse multiplies two outputs, so
    // rounding off unit norm compounds (Fibonacci-like) from one pass to the next. Restoring
    // the input every few passes (untimed) keeps every pass on realistic, unit data.
    const bool in_place = op.streams == 4;
    int passes = 0;
    for (auto _ : state) {
        if (in_place && passes == kRestoreEvery) {
            state.PauseTiming();
            x.copy_from(pristine<T>());
            passes = 0;
            state.ResumeTiming();
        }
        for (std::size_t r = 0; r < kRows; ++r) k.row(op.op, row(x.a, r), row(x.b, r), row(x.c, r), kLanes);
        benchmark::ClobberMemory();
        ++passes;
    }
    const auto items = std::int64_t(kRows * kLanes);
    state.SetItemsProcessed(state.iterations() * items);
    state.SetBytesProcessed(state.iterations() * items * op.streams * std::int64_t(4 * sizeof(T)));
    state.SetLabel(std::string(arch_name(arch)));
    if (!all_unit(x.a) || !all_unit(x.b) || !all_unit(x.c))
        state.SkipWithError("kernel output is not a set of finite unit quaternions");
}

}  // namespace

void register_kernel_cases() {
    for (const OpInfo& op : kOps)
        for (bool is_float : {true, false})
            for (Arch arch : all_archs) {
                if (!arch_supported(arch)) continue;
                const std::string name = std::string("kernel/") + op.name + "/" + (is_float ? "float" : "double") + "/" +
                                         std::string(arch_name(arch));
                auto* b = is_float ? benchmark::RegisterBenchmark(name.c_str(), [=](benchmark::State& st) { bm_kernel<float>(st, arch, op); })
                                   : benchmark::RegisterBenchmark(name.c_str(), [=](benchmark::State& st) { bm_kernel<double>(st, arch, op); });
                pin(b)->Unit(benchmark::kMicrosecond);
            }
}

}  // namespace qlift::bench
