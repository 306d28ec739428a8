// The baseline file of kernels/interleave.hpp (no architecture flags): the scalar reference
// instantiation and the run-time choice among the architectures' files this build has.
#include "kernels/interleave_impl.hpp"

QLIFT_INTERLEAVE_KERNELS(qlift::Arch::scalar, scalar_interleave)

namespace qlift::kernels {

#if defined(QLIFT_ARCHS_X86)
template <class T> InterleaveKernels<T> sse4_2_interleave() noexcept;
template <class T> InterleaveKernels<T> avx2_interleave() noexcept;
template <class T> InterleaveKernels<T> avx512_interleave() noexcept;
#elif defined(QLIFT_ARCHS_NEON)
template <class T> InterleaveKernels<T> neon64_interleave() noexcept;
#endif

template <class T>
InterleaveKernels<T> interleave_kernels_for(Arch a) noexcept {
    switch (a) {
#if defined(QLIFT_ARCHS_X86)
    case Arch::sse4_2: return sse4_2_interleave<T>();
    case Arch::avx2: return avx2_interleave<T>();
    case Arch::avx512: return avx512_interleave<T>();
#elif defined(QLIFT_ARCHS_NEON)
    case Arch::neon64: return neon64_interleave<T>();
#endif
    default: break;
    }
    return scalar_interleave<T>();
}
template InterleaveKernels<float> interleave_kernels_for<float>(Arch) noexcept;
template InterleaveKernels<double> interleave_kernels_for<double>(Arch) noexcept;

}  // namespace qlift::kernels
