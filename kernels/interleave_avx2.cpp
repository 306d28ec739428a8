// kernels/interleave.hpp's rows for avx2: compiled with -mavx2 -mfma -ffp-contract=off (CMakeLists.txt).
#include "kernels/interleave_impl.hpp"

QLIFT_INTERLEAVE_KERNELS(qlift::Arch::avx2, avx2_interleave)
