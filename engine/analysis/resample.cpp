#include "engine/analysis/resample.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <tbb/info.h>
#include <tbb/parallel_for.h>

#include "base/text.hpp"
#include "engine/parallel/tasks.hpp"
#include "engine/transform/transform.hpp"
#include "kernels/dispatch.hpp"

namespace qlift {

namespace {

void check_rate(double rate, const char* which) {
    if (!std::isfinite(rate) || rate <= 0)
        throw ResampleError(std::string(which) + " must be a finite number of Hz > 0, got " + std::to_string(rate));
}

template <class T>
kernels::Row<T> row(QuatPlanes<T>& q, std::size_t r) noexcept {
    return q.row(r);
}
template <class T>
kernels::Row<const T> row(const QuatPlanes<T>& q, std::size_t r) noexcept {
    return q.row(r);
}

// Runs body(first, last) over [0, n) in chunks of 32 rows, on `threads` threads (1: in this
// thread), in the engine's kept arena with the TSan-announced blocks (engine/parallel/tasks.hpp).
template <class F>
void for_rows(std::size_t n, int threads, F&& body) {
    if (threads == 1 || n < 64) {
        body(std::size_t(0), n);
        return;
    }
    constexpr std::size_t chunk = 32;
    auto task = [&](std::size_t c0, std::size_t c1) { body(c0 * chunk, std::min(n, c1 * chunk)); };
    run_in_arena(threads > 0 ? threads : tbb::info::default_concurrency(),
                 [&] { parallel_tasks((n + chunk - 1) / chunk, task); });
}

}  // namespace

std::size_t resampled_frames(std::size_t frames, double rate_in, double rate_out) {
    check_rate(rate_in, "the input frame rate");
    check_rate(rate_out, "the output frame rate");
    if (frames == 0) throw ResampleError("cannot resample a clip of 0 frames");
    if (rate_in == rate_out) return frames;
    const double last = std::floor(double(frames - 1) * rate_out / rate_in * (1 + 1e-9));
    // Bounded before any work: a tiny input rate would otherwise ask for more frames than a
    // size_t holds (the count wrapped) or than any memory holds (the control points' walk ran for hours).
    if (!(last < double(max_resampled_frames)))
        throw ResampleError("resampling " + std::to_string(frames) + " frames from " + num(rate_in) + " Hz to " + num(rate_out) +
                            " Hz gives " + num(last + 1) + " frames, more than the " + std::to_string(max_resampled_frames) +
                            " a clip may have");
    return std::size_t(last) + 1;
}

SamplePoint sample_point(std::size_t k, std::size_t frames, double rate_in, double rate_out) noexcept {
    const double u = double(k) * rate_in / rate_out;
    const double fl = std::floor(u);
    if (fl >= double(frames - 1)) return {frames - 1, 0.0};
    return {std::size_t(fl), u - fl};
}

template <class T>
QuatPlanes<T> resample(const QuatPlanes<T>& q, double rate_in, double rate_out, const ResampleOptions& options) {
    const std::size_t n = q.frames();
    const std::size_t m = resampled_frames(n, rate_in, rate_out);
    if (rate_in == rate_out) return q.clone();
    const Arch arch = options.exec.arch ? *options.exec.arch : default_arch();
    if (!arch_supported(arch)) throw ResampleError("this CPU does not support " + std::string(arch_name(arch)));
    const kernels::ArchKernels<T> k = kernels::kernels_for<T>(arch);
    const std::size_t lanes = q.stride();

    // The control points s_i (squad and bezier), once for each key an output frame uses (when
    // downsampling, most keys are not used); s_i = q_i at the end keys.
    QuatPlanes<T> s;
    if (options.method != Interp::slerp) {
        s = q.clone();
        std::vector<std::size_t> used;
        std::vector<bool> mark(n, false);
        for (std::size_t j = 0; j < m; ++j) {
            const std::size_t i = sample_point(j, n, rate_in, rate_out).key;
            for (std::size_t u : {i, i + 1})
                if (u > 0 && u + 1 < n && !mark[u]) mark[u] = true, used.push_back(u);
        }
        for_rows(used.size(), options.exec.threads, [&](std::size_t a, std::size_t b) {
            for (std::size_t x = a; x < b; ++x) {
                const std::size_t i = used[x];
                k.control(row(q, i - 1), row(q, i), row(q, i + 1), row(s, i), lanes);
            }
        });
    }
    const QuatPlanes<T>& ctrl = options.method == Interp::slerp ? q : s;
    QuatPlanes<T> out(m, q.lanes());
    for_rows(m, options.exec.threads, [&](std::size_t a, std::size_t b) {
        for (std::size_t j = a; j < b; ++j) {
            const SamplePoint p = sample_point(j, n, rate_in, rate_out);
            const std::size_t i1 = p.key + 1 < n ? p.key + 1 : p.key;
            k.interpolate(options.method, row(q, p.key), row(q, i1), row(ctrl, p.key), row(ctrl, i1), T(p.h), row(out, j),
                          lanes);
        }
    });
    return out;
}

namespace {

// a + (b - a) h for h in [0, 1]. Where b - a overflows (finite a and b of opposite signs near the
// largest value: translations of +-1.7e308) the same point from the halves, which cannot
// overflow: |b/2 - a/2| is at most the largest value, and the point lies between a and b
// (clamped there against the last rounding), so it is finite whenever a and b are.
template <class T>
T between(T a, T b, T h) {
    const T d = b - a;
    if (std::isfinite(d) || !std::isfinite(a) || !std::isfinite(b)) return a + d * h;
    const T m = T(2) * (a / T(2) + (b / T(2) - a / T(2)) * h);
    return std::clamp(m, std::min(a, b), std::max(a, b));
}

}  // namespace

template <class T>
std::vector<T> resample_linear(const T* rows, std::size_t frames, std::size_t width, double rate_in, double rate_out) {
    const std::size_t m = resampled_frames(frames, rate_in, rate_out);
    if (rate_in == rate_out) return std::vector<T>(rows, rows + frames * width);
    std::vector<T> out(m * width);
    for (std::size_t j = 0; j < m; ++j) {
        const SamplePoint p = sample_point(j, frames, rate_in, rate_out);
        const T* a = rows + p.key * width;
        const T* b = p.key + 1 < frames ? a + width : a;
        const T h = T(p.h);
        for (std::size_t c = 0; c < width; ++c) out[j * width + c] = h == T(0) ? a[c] : between(a[c], b[c], h);
    }
    return out;
}

template QuatPlanes<float> resample(const QuatPlanes<float>&, double, double, const ResampleOptions&);
template QuatPlanes<double> resample(const QuatPlanes<double>&, double, double, const ResampleOptions&);
template std::vector<float> resample_linear(const float*, std::size_t, std::size_t, double, double);
template std::vector<double> resample_linear(const double*, std::size_t, std::size_t, double, double);

}  // namespace qlift
