// Compiled with -mavx512f -mavx512cd -mavx512dq -mavx512bw -ffp-contract=fast (CMakeLists.txt):
// xsimd's avx512bw target needs DQ intrinsics that -mavx512f alone lacks. GCC fuses a*b+c into
// FMA here, so results differ from the scalar reference's by rounding (tests hold them to a few
// ulp); kernels/rows.hpp records the choices that could depend on it.
#include "kernels/arch_impl.hpp"
QLIFT_ARCH_KERNELS(xsimd::avx512bw, avx512_kernels)
