#pragma once
// The detail angles the threshold rules and the noise estimate read (threshold denoising;
// engine/denoise/stream.cpp): theta = 2 asin(|v|) of a unit detail (w, v), by its series to |v|^5,
//   s2 = min(1, x^2 + y^2 + z^2),  theta = 2 sqrt(s2) (1 + s2 (1/6 + s2 3/40)),
// within 0.1% of 2 atan2(|v|, |w|) up to 60 degrees, 0.8% below it at 90 (the rules and the noise
// look at angles of a few sigmas). In float for both element types (the callers convert double rows). One body for the
// scalar reference (V = float) and every SIMD architecture (V = xsimd::batch<float, A>), like
// kernels/rows.hpp; unaligned loads and stores (the rules' sample tiles are not 64-byte aligned).
// The architectures' translation units contract a*b+c into FMA: results differ from the scalar
// reference's by rounding (tests/kernels/test_detail_angles.cpp holds them to a few ulp).
// Below them, the rotation change between two clips' quaternions (the denoise jobs' statistic):
// angle_between's formula with a cheaper atan, in double for both element types.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <type_traits>

#include "kernels/rows.hpp"

namespace qlift::kernels {

/// The vector of element E on V's architecture (E itself for the scalar reference): the float
/// vector the detail angles run on, the double vector of the rotation change.
template <class V, class E>
struct vec_of {
    using type = E;
};
template <class T, class A, class E>
struct vec_of<xsimd::batch<T, A>, E> {
    using type = xsimd::batch<E, A>;
};

template <class V>
QLIFT_KERNEL_INLINE V load_floats(const float* p) noexcept {
    if constexpr (std::is_same_v<V, float>) return *p;
    else return V::load_unaligned(p);
}
template <class V>
QLIFT_KERNEL_INLINE void store_floats(float* p, const V& v) noexcept {
    if constexpr (std::is_same_v<V, float>) *p = v;
    else v.store_unaligned(p);
}

// out[i] = theta of (x[i], y[i], z[i]), i < n (n a multiple of lanes_per<V>).
template <class V>
void detail_angles_row(const float* x, const float* y, const float* z, float* out, std::size_t n) noexcept {
    using std::min;
    using std::sqrt;
    for (std::size_t i = 0; i < n; i += lanes_per<V>) {
        const V a = load_floats<V>(x + i), b = load_floats<V>(y + i), c = load_floats<V>(z + i);
        const V s2 = min(V(1.0f), a * a + b * b + c * c);
        store_floats<V>(out + i, V(2.0f) * sqrt(s2) * (V(1.0f) + s2 * (V(1.0f / 6) + s2 * V(3.0f / 40))));
    }
}

// 2 atan2(s, c) for s, c >= 0 (the rotation angle of a quaternion with |vec| = s, |w| = c) to
// about 1e-7 relative: t = min/max in [0, 1], reduced to |u| <= tan(pi/8) around pi/4, Cephes'
// single-precision atan polynomial there. A statistic, not a reconstruction: a quarter of
// denoise's instructions went to the exact atan2, this takes about a fifth of that.
template <class V>
QLIFT_KERNEL_INLINE V half_turns_angle(V s, V c) noexcept {
    using std::max;
    using std::min;
    const V lo = min(s, c), hi = max(s, c);
    const V t = lo / max(hi, V(1e-300));  // both 0: t = 0, angle 0
    const auto big = t > V(0.41421356237309503);
    const V x = select(big, (t - V(1)) / (t + V(1)), t);
    const V z = x * x;
    const V p = ((V(8.05374449538e-2) * z - V(1.38776856032e-1)) * z + V(1.99777106478e-1)) * z - V(3.33329491539e-1);
    const V at = select(big, V(0.78539816339744831), V(0)) + (x + x * z * p);  // atan(t)
    return V(2) * select(s > c, V(1.5707963267948966) - at, at);
}

// The rotation angle between unit quaternions a and b: angle_between's formula (base/quat.hpp)
// with half_turns_angle for its atan2.
template <class V>
QLIFT_KERNEL_INLINE V rotation_angle(const Quat<V>& a, const Quat<V>& b) noexcept {
    using std::abs;
    using std::sqrt;
    const Quat<V> rel = conj_mul(a, b);
    return half_turns_angle(sqrt(rel.x * rel.x + rel.y * rel.y + rel.z * rel.z), abs(rel.w));
}

// sum and max of the rotation angles between a[i] and b[i], i < n, each an interleaved quaternion
// (w x y z at 4 i); any n, no alignment needed. V is a double vector (vec_of<..., double>): each of its
// lanes sums its own share (lanes i = k mod lanes_per<V>), the lanes' sums are then added in
// order, and the n mod lanes_per<V> last quaternions one by one.
template <class V, class T>
void rotation_change_row(const T* a, const T* b, std::size_t n, double& sum, double& max) noexcept {
    constexpr std::size_t W = lanes_per<V>;
    V s(0.0), top(0.0);
    std::size_t i = 0;
    for (; i + W <= n; i += W) {
        alignas(64) double pa[4][W], pb[4][W];
        const T* p = a + 4 * i;
        const T* r = b + 4 * i;
        for (std::size_t k = 0; k < W; ++k)
            for (std::size_t c = 0; c < 4; ++c) pa[c][k] = double(p[4 * k + c]), pb[c][k] = double(r[4 * k + c]);
        const Quat<V> qa{vec<V>::load(pa[0]), vec<V>::load(pa[1]), vec<V>::load(pa[2]), vec<V>::load(pa[3])};
        const Quat<V> qb{vec<V>::load(pb[0]), vec<V>::load(pb[1]), vec<V>::load(pb[2]), vec<V>::load(pb[3])};
        const V d = rotation_angle(qa, qb);
        s += d;
        using std::max;
        top = max(top, d);
    }
    alignas(64) double sums[W], tops[W];
    vec<V>::store(sums, s);
    vec<V>::store(tops, top);
    sum = 0, max = 0;
    for (std::size_t k = 0; k < W; ++k) sum += sums[k], max = std::max(max, tops[k]);
    for (; i < n; ++i) {
        const T* p = a + 4 * i;
        const T* r = b + 4 * i;
        const Quat<double> qa{double(p[0]), double(p[1]), double(p[2]), double(p[3])};
        const Quat<double> qb{double(r[0]), double(r[1]), double(r[2]), double(r[3])};
        const double d = rotation_angle(qa, qb);
        sum += d;
        max = std::max(max, d);
    }
}

}  // namespace qlift::kernels
