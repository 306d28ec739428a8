// kernels/interleave.hpp's rows for neon: compiled for aarch64 with -ffp-contract=off (CMakeLists.txt).
#include "kernels/interleave_impl.hpp"

QLIFT_INTERLEAVE_KERNELS(qlift::Arch::neon64, neon64_interleave)
