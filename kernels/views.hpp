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

/// Row r from lane `lane0` of the four planes at plane[0..3], whose rows are `stride` elements
/// apart: the one place that points into a row of planes (QuatPlanes::row, rows_from, the
/// drivers' blocks, a lane block's frames). Always inlined, as Row's conversion.
template <class T>
[[gnu::always_inline]] inline Row<T> row_at(T* const* plane, std::size_t stride, std::size_t r,
                                            std::size_t lane0 = 0) noexcept {
    const std::size_t i = r * stride + lane0;
    return {plane[0] + i, plane[1] + i, plane[2] + i, plane[3] + i};
}

/// Rows [first, first + count) of v, as planes of their own.
template <class T>
[[gnu::always_inline]] inline PlanesView<T> rows_from(const PlanesView<T>& v, std::size_t first,
                                                      std::size_t count) noexcept {
    const Row<T> r = row_at(v.plane, v.stride, first);
    return {{r.w, r.x, r.y, r.z}, v.stride, count};
}

/// An interleaved input (w x y z side by side, joints one after another) as the forward reads it
/// (kernels/levels.hpp, forward_levels with an input): q is frame 0's joint 0, frame f's joint j
/// at q + f frame_stride + 4 j; lanes from `joints` on are padding.
template <class T>
struct InterleavedView {
    const T* q;
    std::ptrdiff_t frame_stride;
    std::size_t joints;
};

/// What a multi-level driver (kernels/levels.hpp) calls between its wavefront's steps, so that a
/// caller's per-row work runs while the rows are still in cache; every member is optional. One
/// block of lanes per call: the hooks address the same lanes the driver was given. Hooks must not
/// throw (the drivers are noexcept).
struct LevelHooks {
    void* ctx = nullptr;
    /// Rows [r0, r1) are about to be read for the first time: write them now (forward: input
    /// frames; inverse: coefficients). Called in order, the ranges consecutive from row 0, every
    /// row exactly once.
    void (*feed)(void* ctx, std::size_t r0, std::size_t r1) noexcept = nullptr;
    /// Level `level`'s details [d0, d1) (rows (2i + 1) 2^(level - 1)) are final, the forward
    /// never reads them again, and no inverse step has read them yet: they may be changed now
    /// (e.g. thresholded). Each detail exactly once, in order within a level.
    void (*details)(void* ctx, int level, std::size_t d0, std::size_t d1) noexcept = nullptr;
    /// Inverse: output rows [r0, r1) are final and never touched again by the driver. Consecutive
    /// from row 0, every row exactly once.
    void (*done)(void* ctx, std::size_t r0, std::size_t r1) noexcept = nullptr;
    /// The out-of-place inverse (inverse_levels with a source): some quaternion of the source, in
    /// the block's lanes, is off unit norm by the 16 eps look, or NaN (kernels/interleave.hpp's
    /// UnitLook, its first flag). Called at most once, after the last done hook. The forward
    /// from an interleaved input (forward_levels with an input) the same for the input's
    /// quaternions, at its end.
    void (*off_unit)(void* ctx) noexcept = nullptr;
};

}  // namespace qlift::kernels
