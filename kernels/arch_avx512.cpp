// Compiled with -mavx512f -mavx512cd -mavx512dq -mavx512bw only (CMakeLists.txt): xsimd's
// avx512bw target needs DQ intrinsics that -mavx512f alone lacks.
#include "kernels/arch_impl.hpp"
QLIFT_ARCH_KERNELS(xsimd::avx512bw, avx512_kernels)
