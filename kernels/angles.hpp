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

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <type_traits>

#include "kernels/rows.hpp"

namespace qlift::kernels {

/// The float vector of V's architecture (V = T for the scalar reference).
template <class V>
struct float_vec {
    using type = float;
};
template <class T, class A>
struct float_vec<xsimd::batch<T, A>> {
    using type = xsimd::batch<float, A>;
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

}  // namespace qlift::kernels
