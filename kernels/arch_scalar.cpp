// The baseline file (no architecture flags): the scalar reference instantiation, the run-time
// choice among the architectures this build has (base/arch.hpp), and their CPU checks. An
// architecture the build does not have is never chosen: arch_supported says no.
#include <cstdlib>

#include <xsimd/xsimd.hpp>

#include "kernels/arch_impl.hpp"

namespace qlift::kernels {

#if defined(QLIFT_ARCHS_X86)
template <class T> ArchKernels<T> sse4_2_kernels() noexcept;
template <class T> ArchKernels<T> avx2_kernels() noexcept;
template <class T> ArchKernels<T> avx512_kernels() noexcept;
#elif defined(QLIFT_ARCHS_NEON)
template <class T> ArchKernels<T> neon64_kernels() noexcept;
#endif

template <class T>
ArchKernels<T> kernels_for(Arch a) noexcept {
    switch (a) {
#if defined(QLIFT_ARCHS_X86)
    case Arch::sse4_2: return sse4_2_kernels<T>();
    case Arch::avx2: return avx2_kernels<T>();
    case Arch::avx512: return avx512_kernels<T>();
#elif defined(QLIFT_ARCHS_NEON)
    case Arch::neon64: return neon64_kernels<T>();
#endif
    default: break;
    }
    return make_kernels<T, T>();
}
template ArchKernels<float> kernels_for<float>(Arch) noexcept;
template ArchKernels<double> kernels_for<double>(Arch) noexcept;

}  // namespace qlift::kernels

namespace qlift {

bool arch_supported(Arch a) noexcept {
    [[maybe_unused]] const auto cpu = xsimd::available_architectures();
    switch (a) {
    case Arch::scalar: return true;
#if defined(QLIFT_ARCHS_X86)
    case Arch::sse4_2: return cpu.sse4_2;
    case Arch::avx2: return cpu.avx2 && cpu.fma3_avx2;
    case Arch::avx512: return cpu.avx512f && cpu.avx512cd && cpu.avx512dq && cpu.avx512bw;
#elif defined(QLIFT_ARCHS_NEON)
    case Arch::neon64: return cpu.neon64;  // every aarch64 CPU
#endif
    default: return false;  // not in this build
    }
}

Arch best_arch() noexcept {
    // all_archs runs from the narrowest to the widest.
    for (std::size_t i = std::size(all_archs); i-- > 1;)
        if (arch_supported(all_archs[i])) return all_archs[i];
    return Arch::scalar;
}

}  // namespace qlift
