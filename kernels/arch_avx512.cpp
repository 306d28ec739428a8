// Compiled with -mavx512f -mavx512cd -mavx512dq -mavx512bw -ffp-contract=fast (clang: =off; CMakeLists.txt):
// xsimd's avx512bw target needs DQ intrinsics that -mavx512f alone lacks. GCC fuses a*b+c into
// FMA here, so results differ from the scalar reference's by rounding (tests hold them to a few
// ulp); kernels/rows.hpp records the choices that could depend on it.
// xsimd's sin and cos (the resampling kernels, kernels/resample_rows.hpp) reduce large
// arguments with two non-template inline functions of xsimd/math/xsimd_rem_pio2.hpp; emitted by
// every architecture's object they would be one weak symbol, possibly the AVX-512 copy (the
// one-definition trap, kernels/arch_impl.hpp; tests/kernels/odr_check.sh). Named per architecture here.
#define __ieee754_rem_pio2 qlift_avx512_ieee754_rem_pio2
#define __kernel_rem_pio2 qlift_avx512_kernel_rem_pio2
#include "kernels/arch_impl.hpp"
QLIFT_ARCH_KERNELS(xsimd::avx512bw, avx512_kernels)
