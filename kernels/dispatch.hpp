#pragma once
// The entry points each architecture's translation unit exports (kernels/arch_*.cpp), and the
// table that picks one at run time. No SIMD type appears here, and nothing here includes xsimd:
// callers pass raw planes (kernels/views.hpp). Every call walks `width` lanes of its rows from
// lane0: padding lanes included, a multiple of the vector (lanes_per_vector) unless said otherwise.

#include <cstddef>

#include "base/arch.hpp"
#include "base/interp.hpp"
#include "base/scheme.hpp"
#include "kernels/views.hpp"

namespace qlift::kernels {

/// What a multi-level call does (kernels/levels.hpp); round_trip: forward then inverse as one
/// wavefront, the details hook between them.
enum class Direction { forward, inverse, round_trip };

/// Detail thresholds (kernels/threshold.hpp).
enum class ThresholdKind { hard, soft };

/// The per-row kernels, one code each, for tests and benchmarks. For haar_* rows a and b are
/// (even, odd) in place and c is unused; for linear_* (a, b, c) = (e_i or d_(i-1), e_(i+1) or
/// d_i, the row transformed in place); for the rest c = op(a, b).
enum class RowOp {
    midpoint,
    product,
    conj_product,
    haar_forward,
    haar_inverse,
    linear_predict,
    linear_undo_predict,
    linear_update,
    linear_undo_update,
};

template <class T>
struct ArchKernels {
    void (*levels)(Direction, const PlanesView<T>&, Scheme, int levels, std::size_t lane0, std::size_t width,
                   std::size_t window, const LevelHooks* hooks) noexcept;
    void (*row)(RowOp, Row<T> a, Row<T> b, Row<T> c, std::size_t width) noexcept;
    std::size_t lanes_per_vector;
    /// Resampling (kernels/resample_rows.hpp): out = control point of q between prev and next.
    void (*control)(Row<const T> prev, Row<const T> q, Row<const T> next, Row<T> out, std::size_t width) noexcept;
    /// out = interpolation m between keys q0, q1 (control points s0, s1) at h in [0, 1].
    void (*interpolate)(Interp m, Row<const T> q0, Row<const T> q1, Row<const T> s0, Row<const T> s1, T h, Row<T> out,
                        std::size_t width) noexcept;
    /// Thresholds `width` details of row d in place; lane i's threshold tau_i as cos(tau_i / 2),
    /// sin(tau_i / 2) in cos_half[i], sin_half[i] (64-byte aligned, width a multiple of the vector).
    void (*threshold)(ThresholdKind, Row<T> d, const T* cos_half, const T* sin_half, std::size_t width) noexcept;
    /// Scales the rotation angle of `width` details of row d in place by lane i's gain[i] (>= 0,
    /// finite; 64-byte aligned; 1 leaves a detail bit for bit), clamped at 180 degrees
    /// (base/quat.hpp, scale_angle; kernels/threshold.hpp). Returns the details clamped.
    std::size_t (*gain)(Row<T> d, const T* gain, std::size_t width) noexcept;
    /// sum = (first ? 0 : sum) + x or -x, whichever lies in ref's hemisphere (kernels/threshold.hpp).
    void (*mean_add)(Row<const T> ref, Row<const T> x, Row<T> sum, bool first, std::size_t width) noexcept;
    /// q = q / |q| in place.
    void (*normalize)(Row<T> q, std::size_t width) noexcept;
    /// out[i] = the rotation angle of a unit detail with vector part (x[i], y[i], z[i]), in float for
    /// both T (kernels/angles.hpp); width a multiple of 16, no alignment needed.
    void (*angles)(const float* x, const float* y, const float* z, float* out, std::size_t width) noexcept;
    /// sum and max of the rotation angles between interleaved quaternions a[i] and b[i] (w x y z at
    /// 4 i), i < n, in double for both T, each angle to about 1e-7 relative (kernels/angles.hpp);
    /// any n, no alignment needed.
    void (*rotation_change)(const T* a, const T* b, std::size_t n, double& sum, double& max) noexcept;
    /// The out-of-place inverse (kernels/levels.hpp, inverse_levels with a source): the
    /// coefficients read from `source`, the result built in `s`.
    void (*inverse_from)(const PlanesView<const T>& source, const PlanesView<T>& s, Scheme, int levels, std::size_t lane0,
                         std::size_t width, std::size_t window, const LevelHooks* hooks) noexcept;
    /// The forward from an interleaved input (kernels/levels.hpp, forward_levels with an input):
    /// level 1 reads `input`'s frames, the result is built in `s`.
    void (*forward_from)(const InterleavedView<T>& input, const PlanesView<T>& s, Scheme, int levels, std::size_t lane0,
                         std::size_t width, std::size_t window, const LevelHooks* hooks) noexcept;
};

/// Contract: arch_supported(a).
template <class T>
ArchKernels<T> kernels_for(Arch a) noexcept;

}  // namespace qlift::kernels
