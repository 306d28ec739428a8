// Full round trips (forward + inverse, L = 6 levels) of qlift at three shapes, and the two
// peers they are judged against, on identical data:
//
//   roundtrip/<haar|linear>/<float|double>/<lanes>x<frames>/threads:<n>   qlift, SoA planes
//   peer_eigen/<haar|linear>/<lanes>x<frames>     a plain loop over Eigen::Quaternionf (AoS),
//                                                 Eigen's slerp, float, one thread
//   memcpy/<lanes>x<frames>[/double]              two memcpy passes (src -> dst -> src) over the
//                                                 SoA planes' bytes of the float [double] case
//   inplace/<lanes>x<frames>[/double]             two in-place streaming passes p = p * s + t
//                                                 over the same planes (the in-place limit)
//
// Every case counts items = lanes * frames quaternions once per iteration (one round trip, or
// the two memcpy passes) and bytes = 16 B per float quaternion, 32 B per double, so items/s and
// bytes/s of a qlift case and of its peers are directly comparable. Setup (building the signal,
// restoring the input before each iteration) is never timed; results are checked after the
// timed loop and a wrong result fails the case with SkipWithError.

#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <tbb/info.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <exception>
#include <latch>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "bench/median.hpp"
#include "bench/pinned.hpp"
#include "engine/parallel/exec.hpp"
#include "engine/parallel/tasks.hpp"
#include "engine/transform/planes.hpp"
#include "engine/transform/transform.hpp"

namespace qlift::bench {
namespace {

constexpr int kLevels = 6;
// Reconstruction tolerances of one round trip, as rotation angles (the tests' tolerances).
constexpr double kTolFloat = 2e-5;
constexpr double kTolDouble = 1e-12;
template <class T>
constexpr double kTol = sizeof(T) == 4 ? kTolFloat : kTolDouble;

struct Shape {
    std::size_t lanes, frames;
    std::string name() const { return std::to_string(lanes) + "x" + std::to_string(frames); }
    bool operator==(const Shape&) const = default;
};

// ---- The signal -------------------------------------------------------------------------------
// Motion-capture-like: every lane is one joint sampled at 120 Hz, a smooth rotation about a
// slowly wandering axis by an oscillating angle (its own frequencies and phases per lane), times
// a small per-sample jitter of up to ~0.2 degrees (sensor noise). Deterministic.

std::uint64_t mix(std::uint64_t x) noexcept {  // splitmix64
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}
double unit01(std::uint64_t h) noexcept { return double(h >> 11) * 0x1p-53; }

struct LaneMotion {
    double f1, f2, f3, p1, p2, p3, amp, bias;
};

LaneMotion lane_motion(std::size_t lane) noexcept {
    const std::uint64_t h = mix(lane + 1);
    const double two_pi = 6.283185307179586;
    return {0.2 + 1.5 * unit01(mix(h ^ 1)), 0.3 + 2.0 * unit01(mix(h ^ 2)), 0.5 + 3.0 * unit01(mix(h ^ 3)),
            two_pi * unit01(mix(h ^ 4)),     two_pi * unit01(mix(h ^ 5)),     two_pi * unit01(mix(h ^ 6)),
            0.2 + 1.2 * unit01(mix(h ^ 7)), 0.5 * (unit01(mix(h ^ 8)) - 0.5)};
}

// The sample of `lane` at `frame` as (w, x, y, z), unit to double precision.
void sample(const LaneMotion& m, std::size_t lane, std::size_t frame, double* q) noexcept {
    const double t = double(frame) / 120.0;
    double ax = std::cos(m.f1 * t + m.p1), ay = std::sin(m.f2 * t + m.p2), az = 0.6 + 0.4 * std::cos(m.f3 * t);
    const double an = 1 / std::sqrt(ax * ax + ay * ay + az * az);
    const double angle = m.bias + m.amp * std::sin(m.f3 * t + m.p3);
    const double s = std::sin(angle / 2) * an;
    const double rw = std::cos(angle / 2), rx = ax * s, ry = ay * s, rz = az * s;
    // Jitter: (1, j) with |j_k| <= 1e-3, i.e. at most ~0.2 degrees.
    const std::uint64_t h = mix((std::uint64_t(lane) << 32) ^ frame ^ 0xA5A5A5A5ull);
    const double jx = 2e-3 * (unit01(mix(h ^ 1)) - 0.5), jy = 2e-3 * (unit01(mix(h ^ 2)) - 0.5),
                 jz = 2e-3 * (unit01(mix(h ^ 3)) - 0.5);
    // r * (1, j)
    double w = rw - rx * jx - ry * jy - rz * jz;
    double x = rx + rw * jx + ry * jz - rz * jy;
    double y = ry + rw * jy - rx * jz + rz * jx;
    double z = rz + rw * jz + rx * jy - ry * jx;
    const double n = 1 / std::sqrt(w * w + x * x + y * y + z * z);
    q[0] = w * n, q[1] = x * n, q[2] = y * n, q[3] = z * n;
}

using EQ = Eigen::Quaternionf;
using EigenLane = std::vector<EQ>;  // one lane over time, AoS

// Everything one shape needs, built once (untimed) and kept while that shape's cases run.
struct Dataset {
    Shape shape;
    QuatPlanes<double> d;  // the signal
    QuatPlanes<float> f;   // the same signal rounded to float and renormalized
    std::optional<QuatPlanes<double>> work_d;
    std::optional<QuatPlanes<float>> work_f;
    std::vector<EigenLane> eigen, eigen_work;  // [lanes][frames], the exact values of f

    explicit Dataset(Shape s) : shape(s), d(s.frames, s.lanes), f(s.frames, s.lanes) {
        const std::size_t stride_d = d.stride(), stride_f = f.stride();
        std::vector<LaneMotion> motion(s.lanes);
        for (std::size_t l = 0; l < s.lanes; ++l) motion[l] = lane_motion(l);
        for (std::size_t fr = 0; fr < s.frames; ++fr)
            for (std::size_t l = 0; l < s.lanes; ++l) {
                double q[4];
                sample(motion[l], l, fr, q);
                for (std::size_t p = 0; p < 4; ++p) {
                    d.plane(p)[fr * stride_d + l] = q[p];
                    f.plane(p)[fr * stride_f + l] = float(q[p]);
                }
            }
        renormalize(f);  // the transforms' contract: unit quaternions
    }

    template <class T>
    QuatPlanes<T>& original() {
        if constexpr (sizeof(T) == 4) return f;
        else return d;
    }
    template <class T>
    QuatPlanes<T>& work() {
        auto& w = [this]() -> std::optional<QuatPlanes<T>>& {
            if constexpr (sizeof(T) == 4) return work_f;
            else return work_d;
        }();
        if (!w) w.emplace(shape.frames, shape.lanes);
        return *w;
    }
    void make_eigen() {
        if (!eigen.empty()) return;
        eigen.assign(shape.lanes, EigenLane(shape.frames));
        for (std::size_t l = 0; l < shape.lanes; ++l)
            for (std::size_t fr = 0; fr < shape.frames; ++fr) {
                const std::size_t i = fr * f.stride() + l;
                eigen[l][fr] = EQ(f.plane(0)[i], f.plane(1)[i], f.plane(2)[i], f.plane(3)[i]);  // (w, x, y, z)
            }
        eigen_work = eigen;
    }
};

// One shape at a time: the suite registers each shape's cases together.
Dataset& dataset(const Shape& s) {
    static std::unique_ptr<Dataset> current;
    if (!current || !(current->shape == s)) {
        current.reset();
        current = std::make_unique<Dataset>(s);
    }
    return *current;
}

template <class T>
std::size_t plane_bytes(const QuatPlanes<T>& q) noexcept {
    return 4 * q.frames() * q.stride() * sizeof(T);
}

template <class T>
void copy_planes(QuatPlanes<T>& dst, const QuatPlanes<T>& src) noexcept {
    std::memcpy(dst.plane(0), src.plane(0), plane_bytes(src));
}

double process_cpu_seconds() noexcept {
    timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

// ---- Checks -----------------------------------------------------------------------------------
// Rotation angle between a and b (sign- and norm-invariant), tracked as the largest
// sin^2(angle / 2) = |vec(a* b)|^2 / |a* b|^2 and turned into an angle once at the end.
struct WorstAngle {
    double s2 = 0;
    bool bad = false;
    void add(double aw, double ax, double ay, double az, double bw, double bx, double by, double bz) noexcept {
        const double rw = aw * bw + ax * bx + ay * by + az * bz;
        const double rx = aw * bx - ax * bw - ay * bz + az * by;
        const double ry = aw * by + ax * bz - ay * bw - az * bx;
        const double rz = aw * bz - ax * by + ay * bx - az * bw;
        const double v2 = rx * rx + ry * ry + rz * rz;
        const double s = v2 / (v2 + rw * rw);
        if (!std::isfinite(s)) bad = true;
        else s2 = std::max(s2, s);
    }
    double radians() const noexcept { return bad ? INFINITY : 2 * std::asin(std::sqrt(std::min(1.0, s2))); }
};

template <class T>
double max_angle(const QuatPlanes<T>& a, const QuatPlanes<T>& b) {
    WorstAngle worst;
    const std::size_t st = a.stride();
    const T *aw = a.plane(0), *ax = a.plane(1), *ay = a.plane(2), *az = a.plane(3);
    const T *bw = b.plane(0), *bx = b.plane(1), *by = b.plane(2), *bz = b.plane(3);
    for (std::size_t r = 0; r < a.frames(); ++r)
        for (std::size_t l = 0, i = r * st; l < a.lanes(); ++l, ++i)
            worst.add(aw[i], ax[i], ay[i], az[i], bw[i], bx[i], by[i], bz[i]);
    return worst.radians();
}

double max_angle(const std::vector<EigenLane>& a, const std::vector<EigenLane>& b) {
    WorstAngle worst;
    for (std::size_t l = 0; l < a.size(); ++l)
        for (std::size_t i = 0; i < a[l].size(); ++i) {
            const EQ &p = a[l][i], &q = b[l][i];
            worst.add(p.w(), p.x(), p.y(), p.z(), q.w(), q.x(), q.y(), q.z());
        }
    return worst.radians();
}

std::string angle_text(double rad) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.3g rad", rad);
    return buf;
}

// ---- The naive Eigen peer ---------------------------------------------------------------------
// The paper's formulas (section V) over one lane, in place, written the way an Eigen user would:
// Eigen::Quaternionf, operator*, conjugate() as the inverse of a unit quaternion, and
// q.slerp(t, other) for every interpolation and power (q^t = Identity().slerp(t, q), Eigen
// having no quaternion power). Level j (0-based) works on every 2^j-th sample, the coarse
// output of level j - 1; evens become coarse, odds details (the same in-place layout as
// qlift). Boundaries: a missing e_(i+1) is e_i, a missing d_(-1) is d_0, with odd length the
// last even's missing d_i is d_(i-1); Haar with odd length passes the last even unchanged.
//
// Haar normalizes the coarse sample (forward) and the restored even (inverse), as an Eigen user
// keeping rotations unit would: slerp(o, c, 2) is an extrapolation that assumes |c| = 1, and
// without the normalization the rounding off unit norm roughly triples per level, so that a
// 6-level float round trip reconstructs only to ~1.4e-3 rad (measured on this suite's signal)
// instead of ~1.5e-6 rad. The linear scheme reconstructs to ~1e-6 rad as written.

void eigen_haar_forward(EigenLane& s, int levels) {
    std::size_t n = s.size();
    for (int j = 0; j < levels; ++j, n = (n + 1) / 2) {
        const std::size_t step = std::size_t(1) << j;
        for (std::size_t i = 0; 2 * i + 1 < n; ++i) {
            EQ& e = s[2 * i * step];
            EQ& o = s[(2 * i + 1) * step];
            const EQ d = o * e.slerp(0.5f, o).conjugate();  // d = o · slerp(e, o, 1/2)^-1
            e = (d * e).normalized();                        // c = d · e
            o = d;
        }
    }
}

void eigen_haar_inverse(EigenLane& s, int levels) {
    std::vector<std::size_t> n(levels);
    n[0] = s.size();
    for (int j = 1; j < levels; ++j) n[j] = (n[j - 1] + 1) / 2;
    for (int j = levels - 1; j >= 0; --j) {
        const std::size_t step = std::size_t(1) << j;
        for (std::size_t i = 0; 2 * i + 1 < n[j]; ++i) {
            EQ& c = s[2 * i * step];
            EQ& d = s[(2 * i + 1) * step];
            const EQ o = d * c;                // o = d · c
            c = o.slerp(2.0f, c).normalized(); // e = slerp(o, c, 2)
            d = o;
        }
    }
}

void eigen_linear_forward(EigenLane& s, int levels) {
    std::size_t n = s.size();
    for (int j = 0; j < levels; ++j, n = (n + 1) / 2) {
        const std::size_t step = std::size_t(1) << j, n_even = (n + 1) / 2, n_odd = n / 2;
        auto e = [&](std::size_t i) -> EQ& { return s[2 * i * step]; };
        auto o = [&](std::size_t i) -> EQ& { return s[(2 * i + 1) * step]; };
        // predict: d_i = slerp(e_i, e_(i+1), 1/2)^-1 · o_i
        for (std::size_t i = 0; i < n_odd; ++i)
            o(i) = e(i).slerp(0.5f, e(i + 1 < n_even ? i + 1 : i)).conjugate() * o(i);
        // update: c_i = e_i · slerp(d_(i-1), d_i, 1/2)^(1/2)
        for (std::size_t i = 0; i < n_even; ++i) {
            const EQ m = o(i > 0 ? i - 1 : 0).slerp(0.5f, o(i < n_odd ? i : i - 1));
            e(i) = e(i) * EQ::Identity().slerp(0.5f, m);
        }
    }
}

void eigen_linear_inverse(EigenLane& s, int levels) {
    std::vector<std::size_t> ns(levels);
    ns[0] = s.size();
    for (int j = 1; j < levels; ++j) ns[j] = (ns[j - 1] + 1) / 2;
    for (int j = levels - 1; j >= 0; --j) {
        const std::size_t step = std::size_t(1) << j, n_even = (ns[j] + 1) / 2, n_odd = ns[j] / 2;
        auto e = [&](std::size_t i) -> EQ& { return s[2 * i * step]; };
        auto o = [&](std::size_t i) -> EQ& { return s[(2 * i + 1) * step]; };
        // undo update: e_i = c_i · slerp(d_(i-1), d_i, 1/2)^(-1/2)
        for (std::size_t i = 0; i < n_even; ++i) {
            const EQ m = o(i > 0 ? i - 1 : 0).slerp(0.5f, o(i < n_odd ? i : i - 1));
            e(i) = e(i) * EQ::Identity().slerp(-0.5f, m);
        }
        // undo predict: o_i = slerp(e_i, e_(i+1), 1/2) · d_i
        for (std::size_t i = 0; i < n_odd; ++i) o(i) = e(i).slerp(0.5f, e(i + 1 < n_even ? i + 1 : i)) * o(i);
    }
}

void eigen_forward(EigenLane& s, Scheme scheme, int levels) {
    if (scheme == Scheme::haar) eigen_haar_forward(s, levels);
    else eigen_linear_forward(s, levels);
}
void eigen_inverse(EigenLane& s, Scheme scheme, int levels) {
    if (scheme == Scheme::haar) eigen_haar_inverse(s, levels);
    else eigen_linear_inverse(s, levels);
}

// The peer must compute the same transform as qlift, not merely something invertible: its
// forward coefficients on a few lanes are compared with qlift's (serial, default arch).
double eigen_vs_qlift_coefficients(const Dataset& ds, Scheme scheme) {
    const std::size_t take = std::min<std::size_t>(ds.shape.lanes, 8);
    std::vector<std::size_t> lanes(take);
    for (std::size_t k = 0; k < take; ++k) lanes[k] = k * (ds.shape.lanes / take);
    QuatPlanes<float> q(ds.shape.frames, take);
    std::vector<EigenLane> e(take);
    for (std::size_t k = 0; k < take; ++k) {
        e[k] = ds.eigen[lanes[k]];
        for (std::size_t fr = 0; fr < ds.shape.frames; ++fr)
            for (std::size_t p = 0; p < 4; ++p) q.plane(p)[fr * q.stride() + k] = ds.f.plane(p)[fr * ds.f.stride() + lanes[k]];
        eigen_forward(e[k], scheme, kLevels);
    }
    forward(q, scheme, kLevels, Exec{arch_from_environment(), 1});
    WorstAngle worst;
    for (std::size_t k = 0; k < take; ++k)
        for (std::size_t fr = 0; fr < ds.shape.frames; ++fr) {
            const std::size_t i = fr * q.stride() + k;
            const EQ& a = e[k][fr];
            worst.add(a.w(), a.x(), a.y(), a.z(), q.plane(0)[i], q.plane(1)[i], q.plane(2)[i], q.plane(3)[i]);
        }
    return worst.radians();
}

// ---- The cases --------------------------------------------------------------------------------

void label_and_count(benchmark::State& state, const Shape& shape, std::size_t bytes_per_quat, const std::string& label) {
    const auto items = std::int64_t(shape.lanes * shape.frames);
    state.SetItemsProcessed(state.iterations() * items);
    state.SetBytesProcessed(state.iterations() * items * std::int64_t(bytes_per_quat));
    state.SetLabel(label);
}

// The timed body of every qlift round trip case: forward + inverse in place, L = kLevels.
template <class T>
void round_trip(QuatPlanes<T>& q, Scheme scheme, const Exec& exec) {
    forward(q, scheme, kLevels, exec);
    inverse(q, scheme, kLevels, exec);
    benchmark::ClobberMemory();
}

template <class T>
void bm_roundtrip(benchmark::State& state, Shape shape, Scheme scheme, int threads) {
    Dataset& ds = dataset(shape);
    const QuatPlanes<T>& original = ds.original<T>();
    QuatPlanes<T>& q = ds.work<T>();
    Exec exec{std::nullopt, threads};
    std::string arch;
    double process_cpu = 0;  // CPU seconds of all the process's threads (TBB workers too)
    try {
        exec.arch = arch_from_environment().value_or(default_arch());
        arch = std::string(arch_name(*exec.arch));
        for (auto _ : state) {
            state.PauseTiming();
            copy_planes(q, original);  // every round trip starts from the signal itself
            state.ResumeTiming();
            const double t0 = process_cpu_seconds();
            round_trip(q, scheme, exec);
            process_cpu += process_cpu_seconds() - t0;
        }
    } catch (const std::exception& e) {
        state.SkipWithError(e.what());
        return;
    }
    label_and_count(state, shape, 4 * sizeof(T), arch);
    // Per round trip; with threads:1 about the CPU time, with more threads the sum over them
    // (work, waiting for memory and TBB's spinning), which shows how well the threads are used.
    state.counters["process_cpu_ms"] = 1e3 * process_cpu / double(state.iterations());
    const double err = max_angle(q, original), tol = kTol<T>;
    state.counters["max_err_rad"] = err;
    if (!(err <= tol)) {
        const std::string msg = "round trip does not reconstruct the input: max error " + angle_text(err) + " > " + angle_text(tol);
        state.SkipWithError(msg.c_str());
    }
}

void bm_eigen(benchmark::State& state, Shape shape, Scheme scheme) {
    Dataset& ds = dataset(shape);
    ds.make_eigen();
    for (auto _ : state) {
        state.PauseTiming();
        for (std::size_t l = 0; l < ds.eigen.size(); ++l) std::copy(ds.eigen[l].begin(), ds.eigen[l].end(), ds.eigen_work[l].begin());
        state.ResumeTiming();
        for (EigenLane& lane : ds.eigen_work) eigen_forward(lane, scheme, kLevels);
        for (EigenLane& lane : ds.eigen_work) eigen_inverse(lane, scheme, kLevels);
        benchmark::ClobberMemory();
    }
    label_and_count(state, shape, sizeof(EQ), "eigen " + std::to_string(EIGEN_WORLD_VERSION) + "." +
                                                  std::to_string(EIGEN_MAJOR_VERSION) + "." +
                                                  std::to_string(EIGEN_MINOR_VERSION) + ", float, 1 thread");
    const double err = max_angle(ds.eigen_work, ds.eigen);
    const double coef = eigen_vs_qlift_coefficients(ds, scheme);
    state.counters["max_err_rad"] = err;
    state.counters["coef_vs_qlift_rad"] = coef;
    if (!(err <= kTolFloat)) {
        const std::string msg = "Eigen peer does not reconstruct the input: max error " + angle_text(err) + " > " + angle_text(kTolFloat);
        state.SkipWithError(msg.c_str());
    } else if (!(coef <= 1e-4)) {
        const std::string msg = "Eigen peer's coefficients differ from qlift's by " + angle_text(coef) + " > 1e-4 rad";
        state.SkipWithError(msg.c_str());
    }
}

// All cores against one thread in adjacent pairs: every iteration runs, back to back, the round
// trip on one thread, on all cores, and the host's own ceiling for it: `threads` copies
// of the one-thread round trip at once, each on planes of its own (no sharing, no scheduling, no
// synchronization: what `threads` cores give this job at best on the host it runs on, where cores slow each
// other down through shared caches and memory). The order of the three rotates, so that each
// meets the same state of a shared host. roundtrip/.../threads:N against threads:1 compares
// repetitions that lie minutes apart. The counters are medians over the iterations: speedup =
// one / all, host_ceiling = threads * one / twins, of_ceiling = speedup / host_ceiling.
template <class T>
void bm_paired_threads(benchmark::State& state, Shape shape, Scheme scheme, int threads) {
    Dataset& ds = dataset(shape);
    const QuatPlanes<T>& original = ds.original<T>();
    QuatPlanes<T>& q = ds.work<T>();
    std::vector<QuatPlanes<T>> twins;
    std::vector<double> one, all, twin, speedup, ceiling, of_ceiling;
    try {
        const Arch arch = arch_from_environment().value_or(default_arch());
        auto timed = [&](int n) {
            copy_planes(q, original);
            const auto t0 = std::chrono::steady_clock::now();
            round_trip(q, scheme, Exec{arch, n});
            return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        };
        for (int i = 0; i < threads; ++i) twins.emplace_back(shape.frames, shape.lanes);
        auto twins_timed = [&] {
            for (QuatPlanes<T>& t : twins) copy_planes(t, original);
            std::latch start(threads);
            std::vector<std::thread> others;
            for (int i = 1; i < threads; ++i)
                others.emplace_back([&, i] {
                    start.arrive_and_wait();
                    round_trip(twins[std::size_t(i)], scheme, Exec{arch, 1});
                });
            start.arrive_and_wait();
            const auto t0 = std::chrono::steady_clock::now();
            round_trip(twins[0], scheme, Exec{arch, 1});
            for (std::thread& t : others) t.join();
            return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        };
        int turn = 0;
        for (auto _ : state) {
            double t1 = 0, tn = 0, tt = 0;
            for (int k = 0; k < 3; ++k) switch ((turn + k) % 3) {
                case 0: t1 = timed(1); break;
                case 1: tn = timed(threads); break;
                default: tt = twins_timed();
                }
            turn = (turn + 1) % 3;
            state.SetIterationTime(t1 + tn + tt);
            one.push_back(t1), all.push_back(tn), twin.push_back(tt);
            speedup.push_back(t1 / tn), ceiling.push_back(threads * t1 / tt), of_ceiling.push_back(speedup.back() / ceiling.back());
        }
        state.SetLabel(std::string(arch_name(arch)));
    } catch (const std::exception& e) {
        state.SkipWithError(e.what());
        return;
    }
    state.counters["one_thread_ms"] = 1e3 * median(one);
    state.counters["all_threads_ms"] = 1e3 * median(all);
    state.counters["twins_ms"] = 1e3 * median(twin);
    state.counters["speedup"] = median(speedup);
    state.counters["host_ceiling"] = median(ceiling);
    state.counters["of_ceiling"] = median(of_ceiling);
    double err = max_angle(q, original);
    for (const QuatPlanes<T>& t : twins) err = std::max(err, max_angle(t, original));
    if (!(err <= kTol<T>)) state.SkipWithError(("round trip does not reconstruct the input: max error " + angle_text(err)).c_str());
}

template <class T>
void bm_memcpy(benchmark::State& state, Shape shape) {
    Dataset& ds = dataset(shape);
    QuatPlanes<T>& src = ds.original<T>();
    QuatPlanes<T>& dst = ds.work<T>();
    const std::size_t bytes = plane_bytes(src);
    for (auto _ : state) {
        std::memcpy(dst.plane(0), src.plane(0), bytes);  // pass 1: src -> dst
        benchmark::ClobberMemory();
        std::memcpy(src.plane(0), dst.plane(0), bytes);  // pass 2: dst -> src (the same bytes back)
        benchmark::ClobberMemory();
    }
    label_and_count(state, shape, 4 * sizeof(T), "2 passes of " + std::to_string(bytes >> 20) + " MiB, 1 thread");
    state.counters["copy_bytes_per_second"] =
        benchmark::Counter(double(state.iterations()) * 2 * double(bytes), benchmark::Counter::kIsRate, benchmark::Counter::kIs1024);
    if (std::memcmp(src.plane(0), dst.plane(0), bytes) != 0) state.SkipWithError("memcpy passes disagree");
}

// The true limit of an in-place round trip: two streaming passes p[i] = p[i] * s + t over the
// same SoA planes (no second buffer, so no write-allocate), s = 1 and t = 0 chosen at run time so
// that the values stay and the compiler cannot drop the passes. One thread.
// With threads > 1 the planes' bytes are split into contiguous pieces over the transforms' own
// arena (run_in_arena, parallel_tasks): the ceiling of the threaded round trips.
template <class T>
void bm_inplace(benchmark::State& state, Shape shape, int threads) {
    Dataset& ds = dataset(shape);
    QuatPlanes<T>& q = ds.work<T>();
    const std::size_t n = plane_bytes(q) / sizeof(T);
    T scale = 1, shift = 0;
    benchmark::DoNotOptimize(scale);
    benchmark::DoNotOptimize(shift);
    T* p = q.plane(0);
    constexpr std::size_t pieces = 64;
    auto stream = [&](std::size_t b0, std::size_t b1) {
        const std::size_t i1 = n / pieces * b1 + (b1 == pieces ? n % pieces : 0);
        for (std::size_t i = n / pieces * b0; i < i1; ++i) p[i] = p[i] * scale + shift;
    };
    for (auto _ : state) {
        for (int pass = 0; pass < 2; ++pass) {
            if (threads == 1) stream(0, pieces);
            else run_in_arena(threads, [&] { parallel_tasks(pieces, stream); });
            benchmark::ClobberMemory();
        }
    }
    label_and_count(state, shape, 4 * sizeof(T),
                    "2 in-place passes of " + std::to_string(n * sizeof(T) >> 20) + " MiB, " + std::to_string(threads) +
                        (threads == 1 ? " thread" : " threads"));
    state.counters["stream_bytes_per_second"] = benchmark::Counter(double(state.iterations()) * 4 * double(n * sizeof(T)),
                                                                   benchmark::Counter::kIsRate, benchmark::Counter::kIs1024);
}

}  // namespace

void register_roundtrip_cases() {
    const Shape shapes[] = {{1000, 8192}, {64, 131072}, {16384, 512}};
    const int all = tbb::info::default_concurrency();
    std::vector<int> thread_counts{1};
    if (all > 1) thread_counts.push_back(all);
    for (const Shape& s : shapes) {
        const std::string shape = s.name();
        benchmark::RegisterBenchmark(("memcpy/" + shape).c_str(), [s](benchmark::State& st) { bm_memcpy<float>(st, s); })
            ->Unit(benchmark::kMillisecond);
        benchmark::RegisterBenchmark(("memcpy/" + shape + "/double").c_str(),
                                     [s](benchmark::State& st) { bm_memcpy<double>(st, s); })
            ->Unit(benchmark::kMillisecond);
        benchmark::RegisterBenchmark(("inplace/" + shape).c_str(), [s](benchmark::State& st) { bm_inplace<float>(st, s, 1); })
            ->Unit(benchmark::kMillisecond);
        benchmark::RegisterBenchmark(("inplace/" + shape + "/double").c_str(),
                                     [s](benchmark::State& st) { bm_inplace<double>(st, s, 1); })
            ->Unit(benchmark::kMillisecond);
        if (all > 1) {  // the threaded round trips' ceiling (real time)
            benchmark::RegisterBenchmark(("inplace_threads/" + shape + "/threads:" + std::to_string(all)).c_str(),
                                         [s, all](benchmark::State& st) { bm_inplace<float>(st, s, all); })
                ->Unit(benchmark::kMillisecond)
                ->UseRealTime();
            benchmark::RegisterBenchmark(("inplace_threads/" + shape + "/double/threads:" + std::to_string(all)).c_str(),
                                         [s, all](benchmark::State& st) { bm_inplace<double>(st, s, all); })
                ->Unit(benchmark::kMillisecond)
                ->UseRealTime();
        }
        for (Scheme scheme : {Scheme::haar, Scheme::linear}) {
            const std::string sn(scheme_name(scheme));
            benchmark::RegisterBenchmark(("peer_eigen/" + sn + "/" + shape).c_str(),
                                         [s, scheme](benchmark::State& st) { bm_eigen(st, s, scheme); })
                ->Unit(benchmark::kMillisecond);
        }
        for (Scheme scheme : {Scheme::haar, Scheme::linear})
            for (bool is_float : {true, false})
                for (int n : thread_counts) {
                    const std::string name = "roundtrip/" + std::string(scheme_name(scheme)) + "/" +
                                             (is_float ? "float" : "double") + "/" + shape + "/threads:" + std::to_string(n);
                    auto* b = is_float ? benchmark::RegisterBenchmark(name.c_str(),
                                                                      [=](benchmark::State& st) { bm_roundtrip<float>(st, s, scheme, n); })
                                       : benchmark::RegisterBenchmark(name.c_str(),
                                                                      [=](benchmark::State& st) { bm_roundtrip<double>(st, s, scheme, n); });
                    pin(b)->Unit(benchmark::kMillisecond);
                    if (n > 1) b->UseRealTime();
                }
        if (all > 1)
            for (Scheme scheme : {Scheme::haar, Scheme::linear})
                for (bool is_float : {true, false}) {
                    const std::string name = "paired_threads/" + std::string(scheme_name(scheme)) + "/" +
                                             (is_float ? "float" : "double") + "/" + shape + "/threads:" + std::to_string(all);
                    auto* b = is_float ? benchmark::RegisterBenchmark(
                                             name.c_str(), [=](benchmark::State& st) { bm_paired_threads<float>(st, s, scheme, all); })
                                       : benchmark::RegisterBenchmark(
                                             name.c_str(), [=](benchmark::State& st) { bm_paired_threads<double>(st, s, scheme, all); });
                    b->Unit(benchmark::kMillisecond)->UseManualTime();
                }
    }
    // A small shape, one thread (4 MiB of float planes: the rows stay in cache): cheap enough to
    // run under valgrind, where bench/instructions counts its instructions per quaternion.
    const Shape small{256, 1024};
    for (Scheme scheme : {Scheme::haar, Scheme::linear})
        for (bool is_float : {true, false}) {
            const std::string name = "roundtrip/" + std::string(scheme_name(scheme)) + "/" + (is_float ? "float" : "double") +
                                     "/" + small.name() + "/threads:1";
            auto* b = is_float ? benchmark::RegisterBenchmark(name.c_str(),
                                                              [=](benchmark::State& st) { bm_roundtrip<float>(st, small, scheme, 1); })
                               : benchmark::RegisterBenchmark(name.c_str(),
                                                              [=](benchmark::State& st) { bm_roundtrip<double>(st, small, scheme, 1); });
            pin(b)->Unit(benchmark::kMillisecond);
        }
}

}  // namespace qlift::bench
