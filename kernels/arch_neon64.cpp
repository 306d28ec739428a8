// Compiled for aarch64 with -ffp-contract=fast (clang: =off; CMakeLists.txt; NEON itself needs no flag, every
// ARMv8-A CPU has it): GCC fuses a*b+c into FMA here, as in the AVX2 and AVX-512 files, so
// results differ from the scalar reference's by rounding (tests hold them to a few ulp).
// xsimd's sin and cos reduce large arguments with two non-template inline functions of
// xsimd/math/xsimd_rem_pio2.hpp: named per architecture here, as in every architecture's file
// (the one-definition trap, kernels/arch_impl.hpp; tests/kernels/odr_check.sh).
#define __ieee754_rem_pio2 qlift_neon64_ieee754_rem_pio2
#define __kernel_rem_pio2 qlift_neon64_kernel_rem_pio2
#include "kernels/arch_impl.hpp"
QLIFT_ARCH_KERNELS(xsimd::neon64, neon64_kernels)
