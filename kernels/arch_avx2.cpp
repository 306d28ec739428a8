// Compiled with -mavx2 -mfma -ffp-contract=fast (clang: =off; CMakeLists.txt says why): GCC fuses a*b+c into FMA here,
// so results differ from the scalar reference's by rounding (tests hold them to a few ulp). No
// decision depends on that rounding: kernels/rows.hpp records the choices that could.
// xsimd's sin and cos (the resampling kernels, kernels/resample_rows.hpp) reduce large
// arguments with two non-template inline functions of xsimd/math/xsimd_rem_pio2.hpp; emitted by
// every architecture's object they would be one weak symbol, possibly the AVX-512 copy (the
// one-definition trap, kernels/arch_impl.hpp; tests/kernels/odr_check.sh). Named per architecture here.
#define __ieee754_rem_pio2 qlift_avx2_ieee754_rem_pio2
#define __kernel_rem_pio2 qlift_avx2_kernel_rem_pio2
#include "kernels/arch_impl.hpp"
QLIFT_ARCH_KERNELS(xsimd::fma3<xsimd::avx2>, avx2_kernels)
