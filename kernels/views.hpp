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
