// Compiled with -msse4.2 only (CMakeLists.txt).
#include "kernels/arch_impl.hpp"
QLIFT_ARCH_KERNELS(xsimd::sse4_2, sse4_2_kernels)
