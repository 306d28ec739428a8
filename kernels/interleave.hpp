#pragma once
// Rows between interleaved quaternions (w x y z side by side, one quaternion after another) and
// the engine's planes, with the look at the norms that the unit checks make (engine/interleaved/rows.hpp
// is the scalar reference: these are its contiguous loops, compiled for each architecture).
// They are the copies the public API's fused transforms make inside the wavefront
// (engine/interleaved/fused.cpp): at the baseline's SSE2 they took as long as the lifting itself.
// Every result is bitwise the reference's on every architecture: copies, and the norms in the
// reference's order without contraction (the files are compiled with -ffp-contract=off).

#include <cmath>
#include <cstddef>
#include <limits>

#include "base/arch.hpp"
#include "kernels/views.hpp"

namespace qlift::kernels {

/// The unit look's rule, for these rows and engine/interleaved/rows.hpp's reference alike: a quaternion
/// is renormalized when unit_deviation() is not <= unit_renorm_tolerance (or NaN), and doubtful when
/// it is not <= the caller's slack. |q|^2 = ((w w + x x) + y y) + z z in T, in that order.
template <class T>
inline constexpr T unit_renorm_tolerance = 16 * std::numeric_limits<T>::epsilon();
template <class T>
inline T unit_deviation(T w, T x, T y, T z) noexcept {
    return std::abs(w * w + x * x + y * y + z * z - T(1));
}

/// The look over quaternions one at a time: flags() is bit 0 (1) if some quaternion's
/// unit_deviation() was not <= unit_renorm_tolerance (or NaN), bit 1 (2) if not <= slack.
template <class T>
struct UnitLook {
    T slack;
    unsigned far = 0, very = 0;
    void operator()(T w, T x, T y, T z) noexcept {
        const T dev = unit_deviation(w, x, y, z);
        far |= !(dev <= unit_renorm_tolerance<T>);
        very |= !(dev <= slack);
    }
    unsigned flags() const noexcept { return far | (very << 1); }
};

/// The rows' flags are UnitLook's.
template <class T>
struct InterleaveKernels {
    /// n quaternions of src (4 n values) into lanes 0..n-1 of dst; the flags of what was read.
    unsigned (*load)(const T* src, Row<T> dst, std::size_t n, T slack) noexcept;
    /// Lanes 0..n-1 of src into 4 n values at dst.
    void (*store)(Row<const T> src, T* dst, std::size_t n) noexcept;
    /// Lanes 0..n-1 of src into those of dst (no overlap); the flags of what was copied.
    unsigned (*copy)(Row<const T> src, Row<T> dst, std::size_t n, T slack) noexcept;
    /// The flags of lanes 0..n-1 of src.
    unsigned (*flags)(Row<const T> src, std::size_t n, T slack) noexcept;
};

/// Contract: arch_supported(a).
template <class T>
InterleaveKernels<T> interleave_kernels_for(Arch a) noexcept;

}  // namespace qlift::kernels
