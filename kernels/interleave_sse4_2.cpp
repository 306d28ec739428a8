// kernels/interleave.hpp's rows for sse4.2: compiled with -msse4.2 -ffp-contract=off (CMakeLists.txt).
#include "kernels/interleave_impl.hpp"

QLIFT_INTERLEAVE_KERNELS(qlift::Arch::sse4_2, sse4_2_interleave)
