#pragma once
// Shared helpers for the tests: random rotations, rotation comparison that knows q == -q,
// and an independent angle-axis construction.

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "base/arrays.hpp"
#include "base/levels.hpp"
#include "base/quat.hpp"
#include "base/scheme.hpp"

#include "engine/planes.hpp"
#include "engine/transform.hpp"
#include "kernels/views.hpp"
#include "kernels/cpu.hpp"

namespace qlift::testing {

/// The architectures this CPU runs, the scalar reference first.
inline std::vector<Arch> supported_archs() {
    std::vector<Arch> r;
    for (Arch a : all_archs)
        if (arch_supported(a)) r.push_back(a);
    return r;
}

/// The planes as the level drivers take them (kernels/views.hpp).
template <class T>
kernels::PlanesView<T> view_of(QuatPlanes<T>& q) {
    return {{q.plane(0), q.plane(1), q.plane(2), q.plane(3)}, q.stride(), q.frames()};
}

/// Every element of q NaN (rows a driver must write before it reads them show if it does not).
template <class T>
void fill_nan(QuatPlanes<T>& q) {
    for (std::size_t p = 0; p < 4; ++p)
        std::fill(q.plane(p), q.plane(p) + q.frames() * q.stride(), std::numeric_limits<T>::quiet_NaN());
}

/// Rows [r0, r1), lanes [l0, l1) of a and b bitwise the same.
template <class T>
bool same_rows(const QuatPlanes<T>& a, const QuatPlanes<T>& b, std::size_t r0, std::size_t r1, std::size_t l0,
               std::size_t l1) {
    for (std::size_t r = r0; r < r1; ++r)
        for (std::size_t p = 0; p < 4; ++p)
            if (std::memcmp(a.plane(p) + r * a.stride() + l0, b.plane(p) + r * b.stride() + l0, (l1 - l0) * sizeof(T)) != 0)
                return false;
    return true;
}

/// The level drivers' cases the out-of-place drivers' tests walk: every architecture the CPU runs,
/// 18 lengths (short, odd, even, 2^L - 1, 2^L, 2^L + 1, ...), Haar and linear, every level count,
/// windows of 1 and 256 rows (window 1 only for the two coarsest level counts past 64 frames: kept
/// fast at -O0). case_(arch, frames, scheme, levels, window) runs with the case in a SCOPED_TRACE.
template <class F>
void for_each_driver_case(F&& case_) {
    for (Arch arch : supported_archs())
        for (std::size_t frames : {2, 3, 4, 5, 6, 7, 8, 9, 15, 16, 17, 31, 33, 63, 64, 65, 100, 257})
            for (Scheme scheme : {Scheme::haar, Scheme::linear})
                for (int levels = 1; levels <= max_levels(frames); ++levels)
                    for (std::size_t window : {1, 256}) {
                        if (window == 1 && frames > 64 && levels < max_levels(frames) - 1) continue;
                        SCOPED_TRACE(std::string(arch_name(arch)) + " " + std::string(scheme_name(scheme)) + " " +
                                     std::to_string(frames) + " frames, L " + std::to_string(levels) + ", window " +
                                     std::to_string(window));
                        case_(arch, frames, scheme, levels, window);
                    }
}

/// (cos(angle/2), sin(angle/2) * axis/|axis|), built directly, not through the code under test.
template <class T>
Quat<T> axis_angle(double ax, double ay, double az, double angle) {
    const double n = std::sqrt(ax * ax + ay * ay + az * az);
    const double s = std::sin(angle / 2) / n;
    return {T(std::cos(angle / 2)), T(ax * s), T(ay * s), T(az * s)};
}

/// Uniformly distributed unit quaternion (normalized 4-D Gaussian).
template <class T>
Quat<T> random_rotation(std::mt19937_64& rng) {
    std::normal_distribution<double> n;
    double w = n(rng), x = n(rng), y = n(rng), z = n(rng);
    const double s = 1 / std::sqrt(w * w + x * x + y * y + z * z);
    return {T(w * s), T(x * s), T(y * s), T(z * s)};
}

/// A [frames, joints, 4] array of independent uniformly distributed unit quaternions.
template <class T>
QuatArray<T> random_unit_array(std::size_t frames, std::size_t joints, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n;
    QuatArray<T> q{frames, joints, std::vector<T>(frames * joints * 4)};
    for (std::size_t i = 0; i < frames * joints; ++i) {
        double v[4], s = 0;
        for (double& c : v) c = n(rng), s += c * c;
        for (int c = 0; c < 4; ++c) q.data[4 * i + c] = T(v[c] / std::sqrt(s));
    }
    return q;
}

/// A C-contiguous [frames, joints, 4] array: per joint a random walk of rotations (steps up to
/// about 0.15 rad about random axes) from a random start.
template <class T>
std::vector<T> random_walk_array(std::size_t frames, std::size_t joints, unsigned seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1);
    std::vector<T> a(frames * joints * 4);
    for (std::size_t j = 0; j < joints; ++j) {
        Quat<double> q = random_rotation<double>(rng);
        for (std::size_t f = 0; f < frames; ++f) {
            q = normalize(q * axis_angle<double>(u(rng), u(rng), u(rng) + 0.01, 0.3 * u(rng)));
            T* p = &a[(f * joints + j) * 4];
            p[0] = T(q.w), p[1] = T(q.x), p[2] = T(q.y), p[3] = T(q.z);
        }
    }
    return a;
}

/// Whether two views hold the same shape and the same values, bit for bit (as ==: -0 == +0).
template <class T>
bool bitwise_equal(QuatView<const T> a, QuatView<const T> b) {
    if (a.frames != b.frames || a.joints != b.joints) return false;
    for (std::size_t f = 0; f < a.frames; ++f)
        for (std::size_t j = 0; j < a.joints; ++j)
            for (std::size_t c = 0; c < 4; ++c)
                if (a(f, j, c) != b(f, j, c)) return false;
    return true;
}

/// Rotation angle between a and b in double, sign- and norm-invariant: the robust formula
/// 2 atan2(|vec(a* b)|, |w(a* b)|), evaluated here independently of base/quat.hpp.
template <class T>
double rotation_distance(const Quat<T>& a, const Quat<T>& b) {
    const double aw = a.w, ax = a.x, ay = a.y, az = a.z, bw = b.w, bx = b.x, by = b.y, bz = b.z;
    const double rw = aw * bw + ax * bx + ay * by + az * bz;
    const double rx = aw * bx - ax * bw - ay * bz + az * by;
    const double ry = aw * by + ax * bz - ay * bw - az * bx;
    const double rz = aw * bz - ax * by + ay * bx - az * bw;
    return 2 * std::atan2(std::sqrt(rx * rx + ry * ry + rz * rz), std::abs(rw));
}

/// Largest component difference, for checks that must hold as 4-vectors, not only rotations.
template <class T>
double component_distance(const Quat<T>& a, const Quat<T>& b) {
    return std::max({std::abs(double(a.w) - b.w), std::abs(double(a.x) - b.x),
                     std::abs(double(a.y) - b.y), std::abs(double(a.z) - b.z)});
}

inline ::testing::AssertionResult same_rotation(const Quat<double>& a, const Quat<double>& b,
                                               double tol) {
    const double d = rotation_distance(a, b);
    if (d <= tol) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << "rotations differ by " << d << " rad (tolerance " << tol
                                         << "): (" << a.w << ", " << a.x << ", " << a.y << ", " << a.z
                                         << ") vs (" << b.w << ", " << b.x << ", " << b.y << ", " << b.z << ")";
}

template <class T>
Quat<double> to_double(const Quat<T>& q) {
    return {double(q.w), double(q.x), double(q.y), double(q.z)};
}

/// The quaternion at (row, lane) of SoA planes, in double; and the other way.
template <class T>
Quat<double> at(const QuatPlanes<T>& q, std::size_t row, std::size_t lane) {
    const std::size_t i = row * q.stride() + lane;
    return {double(q.plane(0)[i]), double(q.plane(1)[i]), double(q.plane(2)[i]), double(q.plane(3)[i])};
}
template <class T>
void put(QuatPlanes<T>& q, std::size_t row, std::size_t lane, const Quat<double>& v) {
    const std::size_t i = row * q.stride() + lane;
    q.plane(0)[i] = T(v.w), q.plane(1)[i] = T(v.x), q.plane(2)[i] = T(v.y), q.plane(3)[i] = T(v.z);
}

/// Random unit quaternions, a random walk in most lanes (steps of about 0.05 rad) and random in
/// every 5th lane (adversarial for the linear scheme's recorded choices after a forward).
template <class T>
QuatPlanes<T> random_walk_planes(std::size_t frames, std::size_t lanes, unsigned seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> step(0, 0.05);
    QuatPlanes<T> q(frames, lanes);
    for (std::size_t l = 0; l < lanes; ++l) {
        Quat<double> v = random_rotation<double>(rng);
        for (std::size_t f = 0; f < frames; ++f) {
            v = l % 5 == 0 ? random_rotation<double>(rng) : normalize(v * Quat<double>{1, step(rng), step(rng), step(rng)});
            put(q, f, l, v);
        }
    }
    return q;
}

/// Planes of smooth motion per lane (an oscillation about a lane's axis, faster for some lanes,
/// still for every fourth, plus `drift` radians per unit of speed and frame) with tangent-space
/// Gaussian noise of 1 degree per axis, renormalized.
template <class T>
QuatPlanes<T> noisy_motion(std::size_t frames, std::size_t lanes, std::uint64_t seed, double drift) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0.0, 3.14159265358979323846 / 180);
    QuatPlanes<T> q(frames, lanes);
    for (std::size_t l = 0; l < lanes; ++l) {
        const Quat<double> base = random_rotation<double>(rng);
        const double speed = double(l % 4) * 0.02;
        for (std::size_t f = 0; f < frames; ++f) {
            const Quat<double> c =
                base * axis_angle<double>(1, double(l % 3), 0.5, 0.8 * std::sin(speed * double(f)) + drift * speed * double(f));
            const double nx = g(rng), ny = g(rng), nz = g(rng), t = std::sqrt(nx * nx + ny * ny + nz * nz);
            put(q, f, l, c * axis_angle<double>(nx, ny, nz, t));
        }
    }
    renormalize(q);
    return q;
}

}  // namespace qlift::testing
