#pragma once
// The detail-threshold row kernel of threshold denoising, one body for the scalar reference (V = T) and every
// SIMD architecture (V = xsimd::batch<T, A>), like kernels/rows.hpp.
//
// A detail d = (w, v) is a rotation by theta = 2 atan2(|v|, |w|) about v / |v|. Each lane i has its
// own threshold tau_i, given as c_i = cos(tau_i / 2), s_i = sin(tau_i / 2) (tau_i >= pi: c = 0,
// s = 1 exactly), so that no transcendental function is evaluated per sample:
//   hard: theta < tau -> identity, else d unchanged.
//         theta < tau  <=>  |v| c < |w| s  (half-angles in [0, pi/2], where tan is monotone).
//   soft: d -> d^(max(0, theta - tau) / theta), the same axis, the angle shrunk by tau:
//         cos((theta - tau)/2) = |w| c + |v| s,  sin((theta - tau)/2) = |v| c - |w| s,
//         so w' = sign(w) (|w| c + |v| s), v' = v (c - |w| s / |v|), identity where |v| c <= |w| s.
// The hemisphere of d (the sign of w) is kept. A lane with tau = 0 (c = 1, s = 0) and a detail that
// is exactly the identity's axis-free (|v| = 0) are left bit for bit as they are, so tau = 0
// reproduces the decomposition exactly (the linear scheme's recorded choices included); a changed
// detail may lose its recorded choice, which is harmless (kernels/rows.hpp: either candidate is
// valid in the band).

#include <cstddef>

#include "base/edit_gain.hpp"
#include "base/quat.hpp"
#include "kernels/dispatch.hpp"
#include "kernels/rows.hpp"

namespace qlift::kernels {

template <class V, class T>
void threshold_row(ThresholdKind kind, Row<T> d, const T* cos_half, const T* sin_half, std::size_t n) noexcept {
    using std::abs;
    using std::sqrt;
    for (std::size_t i = 0; i < n; i += lanes_per<V>) {
        const Quat<V> q = load<V>(d, i);
        const V c = vec<V>::load(cos_half + i), s = vec<V>::load(sin_half + i);
        const V vv = q.x * q.x + q.y * q.y + q.z * q.z;
        const V aw = abs(q.w);
        const V vn = sqrt(vv);
        const V keep_scalar = vn * c - aw * s;  // sin((theta - tau)/2), up to scale
        const auto below = keep_scalar <= V(0);
        // Lanes left as they are: tau = 0 and axis-free details.
        const auto untouched = (s == V(0)) | (vn == V(0));
        Quat<V> r;
        if (kind == ThresholdKind::hard) {
            r = {select(below, V(1), q.w), select(below, V(0), q.x), select(below, V(0), q.y), select(below, V(0), q.z)};
        } else {
            const V sign = select(q.w < V(0), V(-1), V(1));
            const V safe = select(vn == V(0), V(1), vn);
            const V f = c - aw * s / safe;
            r = {select(below, V(1), sign * (aw * c + vn * s)), select(below, V(0), q.x * f),
                 select(below, V(0), q.y * f), select(below, V(0), q.z * f)};
        }
        r = {select(untouched, q.w, r.w), select(untouched, q.x, r.x), select(untouched, q.y, r.y),
             select(untouched, q.z, r.z)};
        store(d, i, r);
    }
}

// ---- Multi-resolution editing's gains (engine/transform/transform.hpp, scale_details) -------------
// Each detail of row d by base/quat.hpp's scale_angle with lane i's gain gain[i] (>= 0, finite;
// 1: left bit for bit). Returns the details whose scaled angle was clamped to 180 degrees.
template <class V, class T>
std::size_t gain_row(Row<T> d, const T* gain, std::size_t n) noexcept {
    V count(0);
    for (std::size_t i = 0; i < n; i += lanes_per<V>) {
        decltype(V(0) == V(0)) clamped{};
        const Quat<V> r = scale_angle(load<V>(Row<const T>(d), i), vec<V>::load(gain + i), clamped);
        count += select(clamped, V(1), V(0));
        store(d, i, r);
    }
    alignas(64) T lanes[lanes_per<V>];
    vec<V>::store(lanes, count);
    double total = 0;
    for (std::size_t l = 0; l < lanes_per<V>; ++l) total += double(lanes[l]);
    return std::size_t(total);
}

// ---- The rotation mean of cycle spinning (engine/denoise/denoise.hpp) ------------------------------
// sum = (first ? 0 : sum) + x * sign(dot(ref, x)): x in ref's hemisphere, added.
template <class V, class T>
void mean_add_row(Row<const T> ref, Row<const T> x, Row<T> sum, bool first, std::size_t n) noexcept {
    for (std::size_t i = 0; i < n; i += lanes_per<V>) {
        const Quat<V> a = load<V>(x, i);
        const Quat<V> b = a * select(dot(load<V>(ref, i), a) < V(0), V(-1), V(1));
        store(sum, i, first ? b : load<V>(Row<const T>(sum), i) + b);
    }
}

// q = q / |q|. Contract: q != 0.
template <class V, class T>
void normalize_row(Row<T> q, std::size_t n) noexcept {
    for (std::size_t i = 0; i < n; i += lanes_per<V>) store(q, i, normalize(load<V>(Row<const T>(q), i)));
}

}  // namespace qlift::kernels
