#pragma once
// How the kernels see quaternion planes: raw pointers, no SIMD type (kernels/dispatch.hpp's
// callers use these too).

#include <cstddef>

namespace qlift::kernels {

/// Lane 0 of one row in each of the four planes.
template <class T>
struct Row {
    T* w;
    T* x;
    T* y;
    T* z;
    // Not templated on the architecture, so it must never be emitted out of line by an
    // architecture's file (the one-definition trap, kernels/arch_impl.hpp): always inlined.
    [[gnu::always_inline]] operator Row<const T>() const noexcept { return {w, x, y, z}; }
};

/// The four planes of a QuatPlanes, as raw pointers.
template <class T>
struct PlanesView {
    T* plane[4];
    std::size_t stride;  ///< elements between consecutive rows
    std::size_t frames;
};

}  // namespace qlift::kernels
