#pragma once
// A generic build on a CPU xsimd 8.1 has no architecture for (s390x, ppc64le, riscv64, ...):
// there xsimd defines XSIMD_NO_SUPPORTED_ARCHITECTURE and no batch type or batch function at all,
// and the kernel headers' batch overloads (kernels/rows.hpp, angles.hpp, fast_math.hpp) would not
// parse. This header declares the names they use, never defined: a generic build instantiates
// the kernels on float and double only (kernels/arch_scalar.cpp), so no batch code is emitted.
// CMakeLists.txt includes it first in every file of the engine and above in such a build
// (-include); elsewhere it is never included.

#include <xsimd/xsimd.hpp>

#if defined(XSIMD_NO_SUPPORTED_ARCHITECTURE)
namespace xsimd {
template <class T, class A>
class batch;
template <class T, class A>
class batch_bool;
template <class To, class From>
To bitwise_cast(const From&) noexcept;
template <class M, class B>
B select(const M&, const B&, const B&) noexcept;
}  // namespace xsimd
#endif
