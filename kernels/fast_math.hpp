#pragma once
// Faster reciprocal square roots for the batch types of the architecture this translation unit
// is compiled for (included by kernels/arch_impl.hpp, so only under that file's flags). The
// hardware estimate is refined by Newton steps y <- y (3 - x y^2) / 2 to about an ulp, and
// replaces a square root and a division (tens of cycles per AVX-512 vector each) in every
// normalization. The scalar reference keeps 1/sqrt(x).

#include <xsimd/xsimd.hpp>

#include "base/quat.hpp"

namespace qlift {

namespace detail {
template <class B>
B newton_rsqrt_step(const B& x, const B& y) noexcept {
    return y * xsimd::fma(B(-0.5) * x, y * y, B(1.5));
}
}  // namespace detail

#if defined(__AVX512F__)
template <>
struct inv_sqrt_impl<xsimd::batch<float, xsimd::avx512bw>> {
    using B = xsimd::batch<float, xsimd::avx512bw>;
    static B apply(const B& x) noexcept {  // 14-bit estimate, one step: ~1 ulp
        return detail::newton_rsqrt_step(x, B(_mm512_rsqrt14_ps(x)));
    }
};
template <>
struct inv_sqrt_impl<xsimd::batch<double, xsimd::avx512bw>> {
    using B = xsimd::batch<double, xsimd::avx512bw>;
    static B apply(const B& x) noexcept {  // 14-bit estimate, two steps: ~56 bits
        const B y = detail::newton_rsqrt_step(x, B(_mm512_rsqrt14_pd(x)));
        return detail::newton_rsqrt_step(x, y);
    }
};
#elif defined(__AVX2__) && defined(__FMA__)
template <>
struct inv_sqrt_impl<xsimd::batch<float, xsimd::fma3<xsimd::avx2>>> {
    using B = xsimd::batch<float, xsimd::fma3<xsimd::avx2>>;
    static B apply(const B& x) noexcept {  // 12-bit estimate, one step: ~2 ulp
        return detail::newton_rsqrt_step(x, B(_mm256_rsqrt_ps(x)));
    }
};
#endif

}  // namespace qlift
