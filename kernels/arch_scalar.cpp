// The baseline file (no architecture flags): the scalar reference instantiation, the run-time
// choice among the architectures, and their CPU checks.
#include <cstdlib>

#include <xsimd/xsimd.hpp>

#include "kernels/arch_impl.hpp"

namespace qlift::kernels {

template <class T> ArchKernels<T> sse4_2_kernels() noexcept;
template <class T> ArchKernels<T> avx2_kernels() noexcept;
template <class T> ArchKernels<T> avx512_kernels() noexcept;

template <class T>
ArchKernels<T> kernels_for(Arch a) noexcept {
    switch (a) {
    case Arch::sse4_2: return sse4_2_kernels<T>();
    case Arch::avx2: return avx2_kernels<T>();
    case Arch::avx512: return avx512_kernels<T>();
    case Arch::scalar: break;
    }
    return make_kernels<T, T>();
}
template ArchKernels<float> kernels_for<float>(Arch) noexcept;
template ArchKernels<double> kernels_for<double>(Arch) noexcept;

}  // namespace qlift::kernels

namespace qlift {

bool arch_supported(Arch a) noexcept {
    const auto cpu = xsimd::available_architectures();
    switch (a) {
    case Arch::scalar: return true;
    case Arch::sse4_2: return cpu.sse4_2;
    case Arch::avx2: return cpu.avx2 && cpu.fma3_avx2;
    case Arch::avx512: return cpu.avx512f && cpu.avx512cd && cpu.avx512dq && cpu.avx512bw;
    }
    return false;
}

Arch best_arch() noexcept {
    for (Arch a : {Arch::avx512, Arch::avx2, Arch::sse4_2})
        if (arch_supported(a)) return a;
    return Arch::scalar;
}

}  // namespace qlift
