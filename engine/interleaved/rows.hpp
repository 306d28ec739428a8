#pragma once
// One row of quaternions, a range of its lanes, between a strided view of interleaved
// quaternions (base/arrays.hpp) and the engine's planes (engine/transform/planes.hpp): the row copies that
// engine/interleaved/transpose.cpp makes in whole passes over the memory and engine/interleaved/fused.cpp
// makes inside the transforms' wavefront, while a lane block's rows are in cache. Internal.

#include <cmath>
#include <cstddef>
#include <limits>

#include "base/arrays.hpp"
#include "engine/transform/planes.hpp"
#include "engine/transform/transform.hpp"
#include "engine/interleaved/transpose.hpp"  // planes_check_slack
#include "kernels/interleave.hpp"   // the unit look's rule

namespace qlift::rows {

/// Row r of four planes (lane 0 of each).
template <class T>
struct PlaneRow {
    T* w;
    T* x;
    T* y;
    T* z;
};

template <class T>
PlaneRow<T> row_of(QuatPlanes<T>& p, std::size_t r) noexcept {
    const std::size_t o = r * p.stride();
    return {p.plane(0) + o, p.plane(1) + o, p.plane(2) + o, p.plane(3) + o};
}
template <class T>
PlaneRow<const T> row_of(const QuatPlanes<T>& p, std::size_t r) noexcept {
    const std::size_t o = r * p.stride();
    return {p.plane(0) + o, p.plane(1) + o, p.plane(2) + o, p.plane(3) + o};
}

/// norm_flags() bits.
inline constexpr unsigned off_unit = 1;  ///< some quaternion off unit norm by more than 16 eps (or NaN)
inline constexpr unsigned doubtful = 2;  ///< some quaternion off by more than planes_check_slack (or NaN)

/// The flags of lanes [l0, l1) of a row. The sum in T, as renormalize_rows() takes it (a few eps
/// from its own, whatever the rounding).
template <class T>
unsigned norm_flags(const PlaneRow<const T>& r, std::size_t l0, std::size_t l1) noexcept {
    const T* __restrict w = r.w;
    const T* __restrict x = r.x;
    const T* __restrict y = r.y;
    const T* __restrict z = r.z;
    kernels::UnitLook<T> look{T(planes_check_slack)};
    for (std::size_t l = l0; l < l1; ++l) look(w[l], x[l], y[l], z[l]);
    return look.flags();
}
template <class T>
unsigned norm_flags(const PlaneRow<T>& r, std::size_t l0, std::size_t l1) noexcept {
    return norm_flags(PlaneRow<const T>{r.w, r.x, r.y, r.z}, l0, l1);
}

/// Lanes [l0, l1) of a row renormalized as renormalize_rows() does them when norm_flags() says
/// off_unit (the rest are left alone by renormalize_rows() anyway): returns the flags.
template <class T>
unsigned renormalize_flagged(unsigned flags, const PlaneRow<T>& r, std::size_t l0, std::size_t l1) noexcept {
    if (flags & off_unit) renormalize_span(r.w + l0, r.x + l0, r.y + l0, r.z + l0, l1 - l0);
    return flags;
}

/// Joints [l0, l1) of frame f of q into lanes [l0, l1) of a planes' row, renormalized as
/// unit_planes_of() does it; returns the norm_flags() of what was read.
template <class T>
unsigned load_unit(QuatView<const T> q, std::size_t f, const PlaneRow<T>& r, std::size_t l0, std::size_t l1) noexcept {
    T* __restrict w = r.w;
    T* __restrict x = r.x;
    T* __restrict y = r.y;
    T* __restrict z = r.z;
    unsigned flags;
    if (q.component_stride == 1 && q.joint_stride == 4) {  // one loop: the row is read once
        const T* __restrict s = &q(f, 0, 0);
        kernels::UnitLook<T> look{T(planes_check_slack)};
        for (std::size_t l = l0; l < l1; ++l) {
            const T a = s[4 * l], b = s[4 * l + 1], c = s[4 * l + 2], d = s[4 * l + 3];
            w[l] = a, x[l] = b, y[l] = c, z[l] = d;
            look(a, b, c, d);
        }
        flags = look.flags();
    } else {
        for (std::size_t l = l0; l < l1; ++l) w[l] = q(f, l, 0), x[l] = q(f, l, 1), y[l] = q(f, l, 2), z[l] = q(f, l, 3);
        flags = norm_flags(r, l0, l1);
    }
    return renormalize_flagged(flags, r, l0, l1);
}

/// Joints [l0, l1) of frame f of q into lanes [l0, l1) of a planes' row, as they are.
template <class T>
void load(QuatView<const T> q, std::size_t f, const PlaneRow<T>& r, std::size_t l0, std::size_t l1) noexcept {
    T* __restrict w = r.w;
    T* __restrict x = r.x;
    T* __restrict y = r.y;
    T* __restrict z = r.z;
    if (q.component_stride == 1 && q.joint_stride == 4) {
        const T* __restrict s = &q(f, 0, 0);
        for (std::size_t l = l0; l < l1; ++l) w[l] = s[4 * l], x[l] = s[4 * l + 1], y[l] = s[4 * l + 2], z[l] = s[4 * l + 3];
    } else {
        for (std::size_t l = l0; l < l1; ++l) w[l] = q(f, l, 0), x[l] = q(f, l, 1), y[l] = q(f, l, 2), z[l] = q(f, l, 3);
    }
}

/// Lanes [l0, l1) of a planes' row into joints [l0, l1) of frame f of out.
template <class T>
void store(const PlaneRow<const T>& r, QuatView<T> out, std::size_t f, std::size_t l0, std::size_t l1) noexcept {
    const T* __restrict w = r.w;
    const T* __restrict x = r.x;
    const T* __restrict y = r.y;
    const T* __restrict z = r.z;
    if (out.component_stride == 1 && out.joint_stride == 4) {
        T* __restrict d = &out(f, 0, 0);
        for (std::size_t l = l0; l < l1; ++l) d[4 * l] = w[l], d[4 * l + 1] = x[l], d[4 * l + 2] = y[l], d[4 * l + 3] = z[l];
    } else {
        for (std::size_t l = l0; l < l1; ++l) out(f, l, 0) = w[l], out(f, l, 1) = x[l], out(f, l, 2) = y[l], out(f, l, 3) = z[l];
    }
}
template <class T>
void store(const PlaneRow<T>& r, QuatView<T> out, std::size_t f, std::size_t l0, std::size_t l1) noexcept {
    store(PlaneRow<const T>{r.w, r.x, r.y, r.z}, out, f, l0, l1);
}

}  // namespace qlift::rows
