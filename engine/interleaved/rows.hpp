#pragma once
// One row of quaternions, a range of its lanes, between a strided view of interleaved
// quaternions (base/arrays.hpp) and the engine's planes (engine/transform/planes.hpp): the row copies that
// engine/interleaved/transpose.cpp makes in whole passes over the memory and engine/interleaved/fused.cpp
// makes inside the transforms' wavefront, while a lane block's rows are in cache. Internal.
//
// Every copy of an interleaved view (components side by side, joints one after another) goes
// through the architecture's rows of kernels/interleave.hpp, the one transpose; a view in another
// layout (strided components or joints) is read or written quaternion by quaternion, and its norms
// looked at by the same kernels' flags.

#include <cstddef>

#include "base/arrays.hpp"
#include "engine/parallel/exec.hpp"
#include "engine/transform/planes.hpp"
#include "engine/transform/transform.hpp"
#include "engine/interleaved/transpose.hpp"  // planes_check_slack
#include "kernels/interleave.hpp"

namespace qlift::rows {

/// norm_flags() bits (kernels/interleave.hpp, UnitLook's flags with planes_check_slack).
inline constexpr unsigned off_unit = 1;  ///< some quaternion off unit norm by more than 16 eps (or NaN)
inline constexpr unsigned doubtful = 2;  ///< some quaternion off by more than planes_check_slack (or NaN)

template <class T>
using Interleave = kernels::InterleaveKernels<T>;

/// exec's architecture's rows (the scalar reference's when the CPU lacks it: the transform that
/// follows throws then).
template <class T>
Interleave<T> interleave_for(const Exec& exec) noexcept {
    const Arch a = exec.arch ? *exec.arch : default_arch();
    return kernels::interleave_kernels_for<T>(arch_supported(a) ? a : Arch::scalar);
}

/// Whether the view's quaternions are interleaved (what the kernels' rows read and write).
template <class T>
bool interleaved(const QuatView<T>& v) noexcept {
    return v.component_stride == 1 && v.joint_stride == 4;
}

template <class T>
kernels::Row<T> lanes_from(const kernels::Row<T>& r, std::size_t l0) noexcept {
    return {r.w + l0, r.x + l0, r.y + l0, r.z + l0};
}

/// The flags of lanes [l0, l1) of a row. The sum in T, as renormalize_rows() takes it (a few eps
/// from its own, whatever the rounding).
template <class T>
unsigned norm_flags(const Interleave<T>& k, const kernels::Row<const T>& r, std::size_t l0, std::size_t l1) noexcept {
    return l0 < l1 ? k.flags(lanes_from(r, l0), l1 - l0, T(planes_check_slack)) : 0u;
}

/// Lanes [l0, l1) of a row renormalized as renormalize_rows() does them when norm_flags() says
/// off_unit (the rest are left alone by renormalize_rows() anyway): returns the flags.
template <class T>
unsigned renormalize_flagged(unsigned flags, const kernels::Row<T>& r, std::size_t l0, std::size_t l1) noexcept {
    if (flags & off_unit) renormalize_span(r.w + l0, r.x + l0, r.y + l0, r.z + l0, l1 - l0);
    return flags;
}

/// Joints [l0, l1) of frame f of q into lanes [l0, l1) of a planes' row, as they are; returns the
/// norm_flags() of what was read.
template <class T>
unsigned load_flags(const Interleave<T>& k, QuatView<const T> q, std::size_t f, const kernels::Row<T>& r, std::size_t l0,
                    std::size_t l1) noexcept {
    if (l0 >= l1) return 0;
    if (interleaved(q)) return k.load(&q(f, l0, 0), lanes_from(r, l0), l1 - l0, T(planes_check_slack));
    for (std::size_t l = l0; l < l1; ++l) r.w[l] = q(f, l, 0), r.x[l] = q(f, l, 1), r.y[l] = q(f, l, 2), r.z[l] = q(f, l, 3);
    return norm_flags(k, kernels::Row<const T>(r), l0, l1);
}

/// load_flags() without the flags (a strided view's norms are not looked at).
template <class T>
void load(const Interleave<T>& k, QuatView<const T> q, std::size_t f, const kernels::Row<T>& r, std::size_t l0,
          std::size_t l1) noexcept {
    if (l0 >= l1) return;
    if (interleaved(q)) {
        (void)k.load(&q(f, l0, 0), lanes_from(r, l0), l1 - l0, T(planes_check_slack));
        return;
    }
    for (std::size_t l = l0; l < l1; ++l) r.w[l] = q(f, l, 0), r.x[l] = q(f, l, 1), r.y[l] = q(f, l, 2), r.z[l] = q(f, l, 3);
}

/// load_flags(), renormalized as unit_planes_of() does it.
template <class T>
unsigned load_unit(const Interleave<T>& k, QuatView<const T> q, std::size_t f, const kernels::Row<T>& r, std::size_t l0,
                   std::size_t l1) noexcept {
    return renormalize_flagged(load_flags(k, q, f, r, l0, l1), r, l0, l1);
}

/// Lanes [l0, l1) of a planes' row into joints [l0, l1) of frame f of out.
template <class T>
void store(const Interleave<T>& k, const kernels::Row<const T>& r, QuatView<T> out, std::size_t f, std::size_t l0,
           std::size_t l1) noexcept {
    if (l0 >= l1) return;
    if (interleaved(out)) return k.store(lanes_from(r, l0), &out(f, l0, 0), l1 - l0);
    for (std::size_t l = l0; l < l1; ++l) out(f, l, 0) = r.w[l], out(f, l, 1) = r.x[l], out(f, l, 2) = r.y[l], out(f, l, 3) = r.z[l];
}

/// unit_copy()'s row: lanes [l0, l1) of `from` into `to`, renormalized where the 16 eps look says
/// so.
template <class T>
void unit_copy_row(const Interleave<T>& k, const kernels::Row<const T>& from, const kernels::Row<T>& to, std::size_t l0,
                   std::size_t l1) noexcept {
    if (l0 >= l1) return;
    renormalize_flagged(k.copy(lanes_from(from, l0), lanes_from(to, l0), l1 - l0, T(planes_check_slack)), to, l0, l1);
}

}  // namespace qlift::rows
