#pragma once
// lanes_per<V> interleaved quaternions (w x y z side by side, one quaternion after another) into
// the four component vectors of a Quat<V>, in registers: the forward's level-1 row kernels read
// the input so (kernels/rows.hpp, InterleavedRow). xsimd 8.1 has no four-way deinterleave, so
// one body per architecture family (the permutes of each; NEON's vld4q de-interleaves as it
// loads); V = float or double is the scalar reference. Only moves: bitwise the values in memory
// on every architecture (tests/engine/test_forward_from.cpp).
//
// Everything is always inlined or templated on V (the one-definition trap, kernels/arch_impl.hpp).

#include <concepts>
#include <cstddef>
#include <type_traits>

#include <xsimd/xsimd.hpp>
#if defined(__x86_64__)
#include <immintrin.h>
#elif defined(__aarch64__)
#include <arm_neon.h>
#endif

#include "base/quat.hpp"

namespace qlift::kernels {

/// The quaternion at p (4 values, no alignment needed).
template <std::floating_point V>
[[gnu::always_inline]] inline Quat<V> deinterleave4(const V* p) noexcept {
    return {p[0], p[1], p[2], p[3]};
}

/// The batch's size of quaternions at p (4 per lane, no alignment needed): lane k of each
/// component is quaternion k's.
template <class V>
    requires(!std::floating_point<V>)
[[gnu::always_inline]] inline Quat<V> deinterleave4(const typename V::value_type* p) noexcept {
    using T = typename V::value_type;
    using A = typename V::arch_type;
#if defined(__aarch64__)
    static_assert(std::is_base_of_v<xsimd::neon64, A>, "deinterleave4: no body for this architecture");
    if constexpr (sizeof(T) == 4) {  // 4 lanes: one de-interleaving load of 4 quaternions
        const float32x4x4_t q = vld4q_f32(p);
        return {V(q.val[0]), V(q.val[1]), V(q.val[2]), V(q.val[3])};
    } else {  // 2 lanes: of 2 quaternions
        const float64x2x4_t q = vld4q_f64(p);
        return {V(q.val[0]), V(q.val[1]), V(q.val[2]), V(q.val[3])};
    }
#elif defined(__x86_64__)
    if constexpr (std::is_base_of_v<xsimd::avx512f, A>) {
        if constexpr (sizeof(T) == 4) {  // 16 lanes: 4 registers of 4 quaternions
            const __m512 a0 = _mm512_loadu_ps(p), a1 = _mm512_loadu_ps(p + 16), a2 = _mm512_loadu_ps(p + 32),
                         a3 = _mm512_loadu_ps(p + 48);
            const __m512i wx = _mm512_setr_epi32(0, 4, 8, 12, 16, 20, 24, 28, 1, 5, 9, 13, 17, 21, 25, 29);
            const __m512i yz = _mm512_setr_epi32(2, 6, 10, 14, 18, 22, 26, 30, 3, 7, 11, 15, 19, 23, 27, 31);
            const __m512 t0 = _mm512_permutex2var_ps(a0, wx, a1), t1 = _mm512_permutex2var_ps(a0, yz, a1);  // q0..7
            const __m512 t2 = _mm512_permutex2var_ps(a2, wx, a3), t3 = _mm512_permutex2var_ps(a2, yz, a3);  // q8..15
            const __m512i lo = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 16, 17, 18, 19, 20, 21, 22, 23);
            const __m512i hi = _mm512_setr_epi32(8, 9, 10, 11, 12, 13, 14, 15, 24, 25, 26, 27, 28, 29, 30, 31);
            return {V(_mm512_permutex2var_ps(t0, lo, t2)), V(_mm512_permutex2var_ps(t0, hi, t2)),
                    V(_mm512_permutex2var_ps(t1, lo, t3)), V(_mm512_permutex2var_ps(t1, hi, t3))};
        } else {  // 8 lanes: 4 registers of 2 quaternions
            const __m512d a0 = _mm512_loadu_pd(p), a1 = _mm512_loadu_pd(p + 8), a2 = _mm512_loadu_pd(p + 16),
                          a3 = _mm512_loadu_pd(p + 24);
            const __m512i wx = _mm512_setr_epi64(0, 4, 8, 12, 1, 5, 9, 13);
            const __m512i yz = _mm512_setr_epi64(2, 6, 10, 14, 3, 7, 11, 15);
            const __m512d t0 = _mm512_permutex2var_pd(a0, wx, a1), t1 = _mm512_permutex2var_pd(a0, yz, a1);  // q0..3
            const __m512d t2 = _mm512_permutex2var_pd(a2, wx, a3), t3 = _mm512_permutex2var_pd(a2, yz, a3);  // q4..7
            const __m512i lo = _mm512_setr_epi64(0, 1, 2, 3, 8, 9, 10, 11);
            const __m512i hi = _mm512_setr_epi64(4, 5, 6, 7, 12, 13, 14, 15);
            return {V(_mm512_permutex2var_pd(t0, lo, t2)), V(_mm512_permutex2var_pd(t0, hi, t2)),
                    V(_mm512_permutex2var_pd(t1, lo, t3)), V(_mm512_permutex2var_pd(t1, hi, t3))};
        }
    } else if constexpr (std::is_base_of_v<xsimd::avx, A>) {
        if constexpr (sizeof(T) == 4) {  // 8 lanes: quaternions k and k + 4 side by side, then 4x4 in each half
            const auto pair = [p](int k) {
                return _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(p + 4 * k)), _mm_loadu_ps(p + 16 + 4 * k), 1);
            };
            const __m256 r0 = pair(0), r1 = pair(1), r2 = pair(2), r3 = pair(3);
            const __m256 t0 = _mm256_unpacklo_ps(r0, r1), t1 = _mm256_unpacklo_ps(r2, r3);  // w w x x
            const __m256 t2 = _mm256_unpackhi_ps(r0, r1), t3 = _mm256_unpackhi_ps(r2, r3);  // y y z z
            return {V(_mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(1, 0, 1, 0))), V(_mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(3, 2, 3, 2))),
                    V(_mm256_shuffle_ps(t2, t3, _MM_SHUFFLE(1, 0, 1, 0))), V(_mm256_shuffle_ps(t2, t3, _MM_SHUFFLE(3, 2, 3, 2)))};
        } else {  // 4 lanes: one quaternion a register, 4x4
            const __m256d a0 = _mm256_loadu_pd(p), a1 = _mm256_loadu_pd(p + 4), a2 = _mm256_loadu_pd(p + 8),
                          a3 = _mm256_loadu_pd(p + 12);
            const __m256d t0 = _mm256_unpacklo_pd(a0, a1), t1 = _mm256_unpackhi_pd(a0, a1);  // w w y y, x x z z
            const __m256d t2 = _mm256_unpacklo_pd(a2, a3), t3 = _mm256_unpackhi_pd(a2, a3);
            return {V(_mm256_permute2f128_pd(t0, t2, 0x20)), V(_mm256_permute2f128_pd(t1, t3, 0x20)),
                    V(_mm256_permute2f128_pd(t0, t2, 0x31)), V(_mm256_permute2f128_pd(t1, t3, 0x31))};
        }
    } else {
        static_assert(std::is_base_of_v<xsimd::sse2, A>, "deinterleave4: no body for this architecture");
        if constexpr (sizeof(T) == 4) {  // 4 lanes: a 4x4 transpose
            __m128 a0 = _mm_loadu_ps(p), a1 = _mm_loadu_ps(p + 4), a2 = _mm_loadu_ps(p + 8), a3 = _mm_loadu_ps(p + 12);
            _MM_TRANSPOSE4_PS(a0, a1, a2, a3);
            return {V(a0), V(a1), V(a2), V(a3)};
        } else {  // 2 lanes: (w x) and (y z) of each quaternion
            const __m128d a0 = _mm_loadu_pd(p), a1 = _mm_loadu_pd(p + 2), a2 = _mm_loadu_pd(p + 4), a3 = _mm_loadu_pd(p + 6);
            return {V(_mm_unpacklo_pd(a0, a2)), V(_mm_unpackhi_pd(a0, a2)), V(_mm_unpacklo_pd(a1, a3)),
                    V(_mm_unpackhi_pd(a1, a3))};
        }
    }
#else
    static_assert(sizeof(A) == 0 && sizeof(T) > 0, "deinterleave4: no SIMD body on this CPU family (a generic build has none)");
#endif
}

/// The first `count` (< the batch's size) quaternions at p, the identity in the lanes after them
/// (the planes' padding lanes).
template <class V, class T>
[[gnu::always_inline]] inline Quat<V> deinterleave4_part(const T* p, std::size_t count) noexcept {
    constexpr std::size_t n = sizeof(V) / sizeof(T);
    alignas(64) T q[4 * n];
    for (std::size_t k = 0; k < n; ++k) {
        const bool real = k < count;
        q[4 * k] = real ? p[4 * k] : T(1);
        for (std::size_t c = 1; c < 4; ++c) q[4 * k + c] = real ? p[4 * k + c] : T(0);
    }
    return deinterleave4<V>(q);
}

}  // namespace qlift::kernels
