// Compiled with -mavx2 -mfma only (CMakeLists.txt). Strict ISO mode keeps GCC from fusing
// a*b+c, so results round exactly as the scalar reference's do.
#include "kernels/arch_impl.hpp"
QLIFT_ARCH_KERNELS(xsimd::fma3<xsimd::avx2>, avx2_kernels)
