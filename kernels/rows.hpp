#pragma once
// The per-row lifting kernels, one body for every element type V: V = float or double is the
// scalar reference, V = xsimd::batch<T, Arch> the vectorized path. A row is one frame of all
// lanes; a kernel walks `n` lanes of its rows, n a multiple of lanes_per<V> (QuatPlanes pads
// rows to 64 bytes, so this holds for every lane block aligned to lane_pad<T>).
//
// All steps use the closed forms of engine/quat.hpp (midpoint, half_rotation,
// reflect_through): no transcendental function is evaluated per sample.

#include <concepts>
#include <cstddef>

#include <xsimd/xsimd.hpp>

#include "engine/quat.hpp"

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

template <class V>
struct vec;  // how V moves lanes of its element type to and from memory

template <std::floating_point T>
struct vec<T> {
    using element = T;
    static constexpr std::size_t size = 1;
    static T load(const T* p) noexcept { return *p; }
    static void store(T* p, T v) noexcept { *p = v; }
};

template <class T, class A>
struct vec<xsimd::batch<T, A>> {
    using element = T;
    static constexpr std::size_t size = xsimd::batch<T, A>::size;
    // Aligned: rows start on 64-byte boundaries and lane blocks are multiples of size.
    static xsimd::batch<T, A> load(const T* p) noexcept { return xsimd::batch<T, A>::load_aligned(p); }
    static void store(T* p, const xsimd::batch<T, A>& v) noexcept { v.store_aligned(p); }
};

template <class V>
inline constexpr std::size_t lanes_per = vec<V>::size;

template <class V, class T>
Quat<V> load(const Row<T>& r, std::size_t i) noexcept {
    return {vec<V>::load(r.w + i), vec<V>::load(r.x + i), vec<V>::load(r.y + i), vec<V>::load(r.z + i)};
}

template <class V, class T>
void store(const Row<T>& r, std::size_t i, const Quat<V>& q) noexcept {
    vec<V>::store(r.w + i, q.w);
    vec<V>::store(r.x + i, q.x);
    vec<V>::store(r.y + i, q.y);
    vec<V>::store(r.z + i, q.z);
}

// ---- Haar (paper V.B), one (even, odd) pair in place ------------------------------------
// forward: m = slerp(e, o, 1/2); d = o·m^-1 -> odd; c = d·e = m (up to sign) -> even.
template <class V, class T>
void haar_forward_row(Row<T> even, Row<T> odd, std::size_t n) noexcept {
    for (std::size_t i = 0; i < n; i += lanes_per<V>) {
        const Quat<V> e = load<V>(even, i), o = load<V>(odd, i);
        const Quat<V> m = midpoint(e, o);
        store(odd, i, mul_conj(o, m));
        store(even, i, m);
    }
}

// inverse: o = d·c; e = slerp(o, c, 2), with the sign that restores e exactly.
template <class V, class T>
void haar_inverse_row(Row<T> even, Row<T> odd, std::size_t n) noexcept {
    for (std::size_t i = 0; i < n; i += lanes_per<V>) {
        const Quat<V> c = load<V>(even, i), d = load<V>(odd, i);
        const Quat<V> o = d * c;
        store(even, i, reflect_through(o, c));
        store(odd, i, o);
    }
}

// ---- Linear (paper V.C) -------------------------------------------------------------------
// predict: d_i = slerp(e_i, e_i+1, 1/2)^-1 · o_i  (o -> d in place)
template <class V, class T>
void linear_predict_row(Row<const T> e0, Row<const T> e1, Row<T> o, std::size_t n) noexcept {
    for (std::size_t i = 0; i < n; i += lanes_per<V>)
        store(o, i, conj_mul(midpoint(load<V>(e0, i), load<V>(e1, i)), load<V>(o, i)));
}

// undo predict: o_i = slerp(e_i, e_i+1, 1/2) · d_i  (d -> o in place)
template <class V, class T>
void linear_undo_predict_row(Row<const T> e0, Row<const T> e1, Row<T> d, std::size_t n) noexcept {
    for (std::size_t i = 0; i < n; i += lanes_per<V>)
        store(d, i, midpoint(load<V>(e0, i), load<V>(e1, i)) * load<V>(d, i));
}

// update: c_i = e_i · slerp(d_i-1, d_i, 1/2)^(1/2)  (e -> c in place)
template <class V, class T>
void linear_update_row(Row<const T> d0, Row<const T> d1, Row<T> e, std::size_t n) noexcept {
    for (std::size_t i = 0; i < n; i += lanes_per<V>)
        store(e, i, load<V>(e, i) * half_of_midpoint(load<V>(d0, i), load<V>(d1, i)));
}

// undo update: e_i = c_i · slerp(d_i-1, d_i, 1/2)^(-1/2)  (c -> e in place; the paper prints
// the forward exponent here, the true inverse is this one)
template <class V, class T>
void linear_undo_update_row(Row<const T> d0, Row<const T> d1, Row<T> c, std::size_t n) noexcept {
    for (std::size_t i = 0; i < n; i += lanes_per<V>)
        store(c, i, mul_conj(load<V>(c, i), half_of_midpoint(load<V>(d0, i), load<V>(d1, i))));
}

// ---- Building blocks, exposed for per-kernel tests and benchmarks --------------------------
template <class V, class T>
void midpoint_row(Row<const T> a, Row<const T> b, Row<T> out, std::size_t n) noexcept {
    for (std::size_t i = 0; i < n; i += lanes_per<V>) store(out, i, midpoint(load<V>(a, i), load<V>(b, i)));
}

template <class V, class T>
void product_row(Row<const T> a, Row<const T> b, Row<T> out, std::size_t n) noexcept {
    for (std::size_t i = 0; i < n; i += lanes_per<V>) store(out, i, load<V>(a, i) * load<V>(b, i));
}

template <class V, class T>
void conj_product_row(Row<const T> a, Row<const T> b, Row<T> out, std::size_t n) noexcept {
    for (std::size_t i = 0; i < n; i += lanes_per<V>) store(out, i, conj_mul(load<V>(a, i), load<V>(b, i)));
}

}  // namespace qlift::kernels
