// The baseline file of kernels/interleave.hpp (no architecture flags): the scalar reference
// instantiation and the run-time choice among the architectures' files.
#include "kernels/interleave_impl.hpp"

QLIFT_INTERLEAVE_KERNELS(qlift::Arch::scalar, scalar_interleave)

namespace qlift::kernels {

template <class T> InterleaveKernels<T> sse4_2_interleave() noexcept;
template <class T> InterleaveKernels<T> avx2_interleave() noexcept;
template <class T> InterleaveKernels<T> avx512_interleave() noexcept;

template <class T>
InterleaveKernels<T> interleave_kernels_for(Arch a) noexcept {
    switch (a) {
    case Arch::sse4_2: return sse4_2_interleave<T>();
    case Arch::avx2: return avx2_interleave<T>();
    case Arch::avx512: return avx512_interleave<T>();
    case Arch::scalar: break;
    }
    return scalar_interleave<T>();
}
template InterleaveKernels<float> interleave_kernels_for<float>(Arch) noexcept;
template InterleaveKernels<double> interleave_kernels_for<double>(Arch) noexcept;

}  // namespace qlift::kernels
