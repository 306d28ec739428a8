// Compiled with -mavx2 -mfma -ffp-contract=fast (CMakeLists.txt): GCC fuses a*b+c into FMA here,
// so results differ from the scalar reference's by rounding (tests hold them to a few ulp). No
// decision depends on that rounding: kernels/rows.hpp records the choices that could.
#include "kernels/arch_impl.hpp"
QLIFT_ARCH_KERNELS(xsimd::fma3<xsimd::avx2>, avx2_kernels)
