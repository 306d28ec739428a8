// kernels/interleave.hpp's rows for avx512: compiled with -mavx512f -mavx512cd -mavx512dq -mavx512bw -ffp-contract=off (CMakeLists.txt).
#include "kernels/interleave_impl.hpp"

QLIFT_INTERLEAVE_KERNELS(qlift::Arch::avx512, avx512_interleave)
