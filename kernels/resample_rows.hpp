#pragma once
// The per-row resampling kernels (paper, section IV), one body for every element type V like
// kernels/rows.hpp: V = float or double is the scalar reference, V = xsimd::batch the vectorized
// path over lanes (joints). Rows are padded to whole vectors with identity quaternions
// (engine/transform/planes.hpp), so `n` is a multiple of lanes_per<V>.

#include <cstddef>

#include "base/interp.hpp"
#include "base/quat.hpp"
#include "kernels/rows.hpp"

namespace qlift::kernels {

// out = s_i = q_i exp(-(log(q_i^-1 q_i+1) + log(q_i^-1 q_i-1)) / 4), the control point of q_i
// that squad and the paper's Bezier share.
template <class V, class T>
void control_row(Row<const T> prev, Row<const T> q, Row<const T> next, Row<T> out, std::size_t n) noexcept {
    for (std::size_t i = 0; i < n; i += lanes_per<V>)
        store(out, i, squad_control(load<V>(prev, i), load<V>(q, i), load<V>(next, i)));
}

// out = the curve between keys q0 (h = 0) and q1 (h = 1) at h; s0, s1 are the keys' control
// points (unused by slerp).
template <class V, class T>
void interpolate_row(Interp m, Row<const T> q0, Row<const T> q1, Row<const T> s0, Row<const T> s1, T h, Row<T> out,
                     std::size_t n) noexcept {
    const V hv(h);
    switch (m) {
    case Interp::slerp:
        for (std::size_t i = 0; i < n; i += lanes_per<V>) store(out, i, slerp(load<V>(q0, i), load<V>(q1, i), hv));
        break;
    case Interp::squad:
        for (std::size_t i = 0; i < n; i += lanes_per<V>)
            store(out, i, squad(load<V>(q0, i), load<V>(q1, i), load<V>(s0, i), load<V>(s1, i), hv));
        break;
    case Interp::bezier:
        for (std::size_t i = 0; i < n; i += lanes_per<V>)
            store(out, i, bezier(load<V>(q0, i), load<V>(q1, i), load<V>(s0, i), load<V>(s1, i), hv));
        break;
    }
}

}  // namespace qlift::kernels
