// Compiled with -msse4.2 only (CMakeLists.txt).
// xsimd's sin and cos (the resampling kernels, kernels/resample_rows.hpp) reduce large
// arguments with two non-template inline functions of xsimd/math/xsimd_rem_pio2.hpp; emitted by
// every architecture's object they would be one weak symbol, possibly the AVX-512 copy (the
// one-definition trap, kernels/arch_impl.hpp; tests/kernels/odr_check.sh). Named per architecture here.
#define __ieee754_rem_pio2 qlift_sse4_2_ieee754_rem_pio2
#define __kernel_rem_pio2 qlift_sse4_2_kernel_rem_pio2
#include "kernels/arch_impl.hpp"
QLIFT_ARCH_KERNELS(xsimd::sse4_2, sse4_2_kernels)
