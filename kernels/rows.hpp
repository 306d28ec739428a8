#pragma once
// The per-row lifting kernels, one body for every element type V: V = float or double is the
// scalar reference, V = xsimd::batch<T, Arch> the vectorized path. A row is one frame of all
// lanes; a kernel walks `n` lanes of its rows, n a multiple of lanes_per<V> (QuatPlanes pads
// rows to 64 bytes, so this holds for every lane block aligned to lane_pad<T>).
//
// All steps use the closed forms of base/quat.hpp (midpoint, half_rotation,
// reflect_through): no transcendental function is evaluated per sample.

#include <concepts>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <type_traits>

#include <xsimd/xsimd.hpp>

#include "base/quat.hpp"
#include "kernels/deinterleave.hpp"
#include "kernels/interleave.hpp"
#include "kernels/views.hpp"

// The helpers of the row kernels below are always inlined (GCC left record_choice out of line, a
// call per vector, in a larger kernel). So are the linear row kernels and the four-row Haar kernels,
// into the drivers' loops (kernels/levels.hpp): a call per row, its 12-16 row pointers passed on
// the stack, costs a noticeable share of a round trip on narrow rows (64 lanes); they are
// emitted on their own only for run_row (tests, benchmarks). Inlining changes no result.
#define QLIFT_KERNEL_INLINE [[gnu::always_inline]] inline

namespace qlift::kernels {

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
QLIFT_KERNEL_INLINE Quat<V> load(const Row<T>& r, std::size_t i) noexcept {
    return {vec<V>::load(r.w + i), vec<V>::load(r.x + i), vec<V>::load(r.y + i), vec<V>::load(r.z + i)};
}

template <class V, class T>
QLIFT_KERNEL_INLINE void store(const Row<T>& r, std::size_t i, const Quat<V>& q) noexcept {
    vec<V>::store(r.w + i, q.w);
    vec<V>::store(r.x + i, q.x);
    vec<V>::store(r.y + i, q.y);
    vec<V>::store(r.z + i, q.z);
}

// The inverse kernels read their operands from `in` rows and write `out` rows: the same rows for
// the in-place inverse, a read-only source's rows (the coefficients) for the out-of-place one
// (kernels/levels.hpp). Each lane's inputs are all loaded before its outputs are stored, so in ==
// out is the in-place kernel. (The in rows' type is not deduced: Row<T> converts to it.)
//
// The out-of-place inverse also takes the look at the coefficients it reads (a Look per operand:
// NoLook, or UnitLooks accumulating), so that it needs no pass over them of its own.
template <class T>
using InRow = std::type_identity_t<Row<const T>>;

struct NoLook {
    template <class V>
    QLIFT_KERNEL_INLINE void operator()(const Quat<V>&) noexcept {}
    QLIFT_KERNEL_INLINE void operator()(std::size_t) noexcept {}  // as a prefetch: none
};

// Prefetches the line at lane i of each plane of a row (the row a driver's next kernel call first
// touches), to read (write = 0) or to write (1). Always inlined (not templated on the architecture).
template <class T, int write>
struct Prefetch {
    Row<const T> r;
    QLIFT_KERNEL_INLINE void operator()(std::size_t i) noexcept {
        __builtin_prefetch(r.w + i, write), __builtin_prefetch(r.x + i, write);
        __builtin_prefetch(r.y + i, write), __builtin_prefetch(r.z + i, write);
    }
};

// v as it is, but opaque to the compiler: a product passed through it is never contracted into a
// fused multiply-add (the architectures' files are compiled with contraction on). The empty asm
// keeps v in its register: the constraint names the CPU family's floating-point / vector
// registers (x86-64 "v", aarch64 "w", s390x "f"); on any other CPU, memory, as safe and slower.
#if defined(__x86_64__)
#define QLIFT_OPAQUE_REG "+v"
#elif defined(__aarch64__)
#define QLIFT_OPAQUE_REG "+w"
#elif defined(__s390x__)
#define QLIFT_OPAQUE_REG "+f"
#else
#define QLIFT_OPAQUE_REG "+m"
#endif
template <std::floating_point T>
QLIFT_KERNEL_INLINE T opaque(T v) noexcept {
    asm("" : QLIFT_OPAQUE_REG(v));
    return v;
}
template <class T, class A>
QLIFT_KERNEL_INLINE xsimd::batch<T, A> opaque(const xsimd::batch<T, A>& v) noexcept {
    typename xsimd::batch<T, A>::register_type r = v;
    asm("" : QLIFT_OPAQUE_REG(r));
    return r;
}

/// kernels/interleave.hpp's UnitLook, its `far` bit, over vectors: the same |q|^2 (((w w + x x) +
/// y y) + z z in T, no contraction), so the same quaternions seen off unit (NaN too).
template <class V>
struct UnitLooks {
    V off = V(0);  // 1 in a lane that saw a quaternion off unit
    QLIFT_KERNEL_INLINE void operator()(const Quat<V>& q) noexcept {
        using std::abs;
        using T = typename vec<V>::element;
        // The components through opaque() too: their products are then never shared with the
        // kernel's own (which would change how those contract, and so the kernel's bits).
        const V w = opaque(q.w), x = opaque(q.x), y = opaque(q.y), z = opaque(q.z);
        const V n2 = ((opaque(w * w) + opaque(x * x)) + opaque(y * y)) + opaque(z * z);
        off = select(abs(n2 - V(1)) <= V(unit_renorm_tolerance<T>), off, V(1));
    }
    QLIFT_KERNEL_INLINE bool seen() const noexcept { return any(off > V(0)); }
};

// The forward's operands: a planes' row (Row<const T>: loaded as it is) or, at level 1 of the
// forward from an interleaved input (kernels/levels.hpp), a frame of the input, deinterleaved in
// registers (kernels/deinterleave.hpp), looked at (the kernel's Look: UnitLooks there) and, with
// `keep`, also stored into its planes' row for the steps that read it later.
template <class T>
struct InterleavedRow {
    const T* q;         // the block's lane 0 quaternion in this frame
    std::size_t real;   // lanes [0, real) are the input's, the rest padding: the identity
    Row<T> keep{};      // where the row is stored as read (keep.w == nullptr: nowhere)
};

template <class V, class T, class L>
QLIFT_KERNEL_INLINE Quat<V> fetch(const Row<const T>& r, std::size_t i, L&) noexcept {
    return load<V>(r, i);
}
template <class V, class T, class L>
QLIFT_KERNEL_INLINE Quat<V> fetch(const InterleavedRow<T>& r, std::size_t i, L& look) noexcept {
    constexpr std::size_t n = lanes_per<V>;
    const Quat<V> q = i + n <= r.real ? deinterleave4<V>(r.q + 4 * i) : deinterleave4_part<V>(r.q + 4 * i, r.real > i ? r.real - i : 0);
    look(q);
    if (r.keep.w) store(r.keep, i, q);
    return q;
}

// ---- Haar (paper V.B), one (even, odd) pair ---------------------------------------------
// forward: m = slerp(e, o, 1/2); d = o·m^-1 -> odd; c = d·e = m (up to sign) -> even. In place,
// or with operands from the input (the lanes of each loaded before any is stored).
template <class V, class T, class E, class O, class L>
void haar_forward_row(const E& even_in, const O& odd_in, Row<T> even, Row<T> odd, std::size_t n, L& look) noexcept {
    for (std::size_t i = 0; i < n; i += lanes_per<V>) {
        const Quat<V> e = fetch<V, T>(even_in, i, look), o = fetch<V, T>(odd_in, i, look);
        const Quat<V> m = midpoint(e, o);
        store(odd, i, mul_conj(o, m));
        store(even, i, m);
    }
}
template <class V, class T>
void haar_forward_row(Row<T> even, Row<T> odd, std::size_t n) noexcept {
    NoLook none;
    haar_forward_row<V, T>(Row<const T>(even), Row<const T>(odd), even, odd, n, none);
}

/// Prefetches, for the vector at lane i, the lines of `rows` interleaved frames starting at q
/// (frame stride apart), to read: the input rows the driver's next level-1 kernel first reads.
template <class V, class T, int rows>
struct PrefetchInterleaved {
    const T* q;
    std::ptrdiff_t stride;
    QLIFT_KERNEL_INLINE void operator()(std::size_t i) noexcept {
        constexpr std::size_t lines = 4 * lanes_per<V> * sizeof(T) / 64;
#pragma GCC unroll 8
        for (int r = 0; r < rows; ++r) {
            const char* p = reinterpret_cast<const char*>(q + std::ptrdiff_t(r) * stride + std::ptrdiff_t(4 * i));
            if constexpr (lines == 0) {
                if ((4 * i * sizeof(T)) % 64 == 0) __builtin_prefetch(p, 0);
            } else {
#pragma GCC unroll 8
                for (std::size_t b = 0; b < lines; ++b) __builtin_prefetch(p + 64 * b, 0);
            }
        }
    }
};

/// A row of the input into its planes' row (with the look): the rows of level 1 no kernel reads
/// (Haar, odd length: the last even passes through).
template <class V, class T, class L>
QLIFT_KERNEL_INLINE void copy_in_row(const InterleavedRow<T>& from, std::size_t n, L& look) noexcept {
    for (std::size_t i = 0; i < n; i += lanes_per<V>) fetch<V, T>(from, i, look);
}

// inverse: o = d·c; e = slerp(o, c, 2), with the sign that restores e exactly.
template <class V, class T, class LE, class LO>
void haar_inverse_row(InRow<T> even_in, InRow<T> odd_in, Row<T> even, Row<T> odd, std::size_t n, LE& look_even,
                      LO& look_odd) noexcept {
    for (std::size_t i = 0; i < n; i += lanes_per<V>) {
        const Quat<V> c = load<V>(even_in, i), d = load<V>(odd_in, i);
        look_even(c), look_odd(d);
        const Quat<V> o = d * c;
        store(even, i, reflect_through(o, c));
        store(odd, i, o);
    }
}
template <class V, class T>
void haar_inverse_row(Row<T> even, Row<T> odd, std::size_t n) noexcept {
    NoLook none;
    haar_inverse_row<V, T>(even, odd, even, odd, n, none, none);
}

// Two levels in one pass over four rows: the pairs (r0, r1) and (r2, r3) of a level, then the
// pair of their coarse samples (r0, r2) of the next, held in registers: the same arithmetic as
// haar_forward_row on (r0, r1), (r2, r3), then (r0, r2), so bitwise its results, with the coarse
// samples of the first level neither stored nor loaded again. (The drivers' wavefront runs the
// pairs of levels 1 and 2, 3 and 4, 5 and 6 so: levels.hpp.)
// Rows i0..i3 in (the planes' own, or the input's), r0..r3 out.
template <class V, class T, class I0, class I1, class I2, class I3, class L, class P = NoLook>
QLIFT_KERNEL_INLINE void haar_forward_rows4(const I0& i0, const I1& i1, const I2& i2, const I3& i3, Row<T> r0, Row<T> r1,
                                            Row<T> r2, Row<T> r3, std::size_t n, L& look, P&& prefetch = P{}) noexcept {
    for (std::size_t i = 0; i < n; i += lanes_per<V>) {
        prefetch(i);
        const Quat<V> e0 = fetch<V, T>(i0, i, look), o0 = fetch<V, T>(i1, i, look), e1 = fetch<V, T>(i2, i, look),
                      o1 = fetch<V, T>(i3, i, look);
        const Quat<V> m0 = midpoint(e0, o0), m1 = midpoint(e1, o1);
        store(r1, i, mul_conj(o0, m0));
        store(r3, i, mul_conj(o1, m1));
        const Quat<V> m = midpoint(m0, m1);
        store(r2, i, mul_conj(m1, m));
        store(r0, i, m);
    }
}
template <class V, class T>
QLIFT_KERNEL_INLINE void haar_forward_rows4(Row<T> r0, Row<T> r1, Row<T> r2, Row<T> r3, std::size_t n) noexcept {
    NoLook none;
    haar_forward_rows4<V, T>(Row<const T>(r0), Row<const T>(r1), Row<const T>(r2), Row<const T>(r3), r0, r1, r2, r3, n,
                             none);
}

// The inverse of haar_forward_rows4: haar_inverse_row on (r0, r2), then on (r0, r1) and (r2, r3);
// rows i0..i3 in, r0..r3 out (the same rows in place).
// look0 takes i0's quaternions, look the rest.
template <class V, class T, class L0, class L>
QLIFT_KERNEL_INLINE void haar_inverse_rows4(InRow<T> i0, InRow<T> i1, InRow<T> i2, InRow<T> i3, Row<T> r0, Row<T> r1,
                                            Row<T> r2, Row<T> r3, std::size_t n, L0& look0, L& look) noexcept {
    for (std::size_t i = 0; i < n; i += lanes_per<V>) {
        const Quat<V> c = load<V>(i0, i), d = load<V>(i2, i);
        look0(c), look(d);
        const Quat<V> m1 = d * c;
        const Quat<V> m0 = reflect_through(m1, c);
        const Quat<V> d0 = load<V>(i1, i), d1 = load<V>(i3, i);
        look(d0), look(d1);
        const Quat<V> o0 = d0 * m0, o1 = d1 * m1;
        store(r0, i, reflect_through(o0, m0));
        store(r1, i, o0);
        store(r2, i, reflect_through(o1, m1));
        store(r3, i, o1);
    }
}

// ---- Linear (paper V.C) -------------------------------------------------------------------
// The scheme's two decisions take b or -b by the sign of a dot product g = a·b: the predict's
// midpoint(e_i, e_i+1) and the update's midpoint(d_i-1, d_i). Near g = 0 (a and b a 180° turn
// apart) the two candidates are themselves a 180° turn apart, and the inverse may compute g
// with other rounding: the predict's evens are only reconstructed, and another architecture
// rounds the update's (exactly stored) details' dot product differently (FMA). Deciding by its
// own g, the inverse could take the other candidate and return a sample turned by about 180°.
// So where the forward's |g| <= Band::forward it records its choice in the lowest mantissa bit
// of a detail component (a change of at most one ulp), and where the inverse's
// |g| <= Band::inverse it reads the choice there instead of from g. The two agree while the
// inverse's g is within Band::inverse of the forward's: inside the inverse's band the forward
// (whose band is twice as wide) recorded its choice, and outside it g has the forward's sign.
// A sign could not carry the bit: d's sign decides the reconstructed odd's, on which the next
// finer level's decisions depend. An edited detail's bit picks either candidate, and in the
// band either is a valid one.
template <class T>
struct predict_band {  // reconstruction error of the evens: ~1e-13 in double, ~1e-5 in float
    static constexpr T inverse = sizeof(T) == 4 ? T(0x1p-12) : T(0x1p-30);  // 2.4e-4 | 9.3e-10
    static constexpr T forward = 2 * inverse;
};
template <class T>
struct update_band {  // the details' dot product across architectures: a few ulp
    static constexpr T inverse = sizeof(T) == 4 ? T(0x1p-16) : T(0x1p-44);  // 1.5e-5 | 5.7e-14
    static constexpr T forward = 2 * inverse;
};

// __builtin_bit_cast rather than std::bit_cast: a builtin is never emitted as a function that
// two architectures' objects would share (kernels/arch_impl.hpp).
template <std::floating_point T>
using bits_of = std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>;

/// -1 if the lowest mantissa bit of x is set, else +1.
template <std::floating_point T>
QLIFT_KERNEL_INLINE T low_bit_sign(T x) noexcept {
    return (__builtin_bit_cast(bits_of<T>, x) & 1) ? T(-1) : T(1);
}
template <class T, class A>
QLIFT_KERNEL_INLINE xsimd::batch<T, A> low_bit_sign(const xsimd::batch<T, A>& x) noexcept {
    using B = xsimd::batch<T, A>;
    using I = xsimd::batch<std::make_signed_t<bits_of<T>>, A>;
    // The low bit shifted into the sign bit of 1: bit operations only (no subnormal compare, and
    // no arithmetic beside the multiplications that bound the kernels).
    const I sign = xsimd::bitwise_cast<I>(x) << int(8 * sizeof(T) - 1);
    return xsimd::bitwise_cast<B>(sign) | B(1);
}

/// x with its lowest mantissa bit set where s < 0, cleared where s > 0.
template <std::floating_point T>
QLIFT_KERNEL_INLINE T with_low_bit_sign(T x, T s) noexcept {
    return __builtin_bit_cast(T, (__builtin_bit_cast(bits_of<T>, x) & ~bits_of<T>(1)) | bits_of<T>(s < 0));
}
template <class T, class A>
QLIFT_KERNEL_INLINE xsimd::batch<T, A> with_low_bit_sign(const xsimd::batch<T, A>& x, const xsimd::batch<T, A>& s) noexcept {
    using B = xsimd::batch<T, A>;
    // Bit masks as values of T (the second one is a NaN): only ever combined bitwise. (Not
    // xsimd::bitwise_andnot, which complements its first operand on SSE.)
    const B lowest(__builtin_bit_cast(T, bits_of<T>(1))), all_but_lowest(__builtin_bit_cast(T, ~bits_of<T>(1)));
    return (x & all_but_lowest) | xsimd::select(s < B(0), lowest, B(0));
}

/// The forward's choice for g: -1 if g < 0, else +1, recorded in `carrier` where |g| is in the band.
/// The bit work is skipped when no lane is in the band (nearly always): the same values either way,
/// and fewer instructions per quaternion. (The inverse's reading stays one select: an early-out
/// adds instructions there.)
template <template <class> class Band, class V>
QLIFT_KERNEL_INLINE V record_choice(const V& g, V& carrier) noexcept {
    using std::abs;
    const V s = select(g < V(0), V(-1), V(1));
    const auto in_band = abs(g) <= V(Band<typename vec<V>::element>::forward);
    if (any(in_band)) carrier = select(in_band, with_low_bit_sign(carrier, s), carrier);
    return s;
}

/// The inverse's reading of the forward's choice.
template <template <class> class Band, class V>
QLIFT_KERNEL_INLINE V recorded_choice(const V& g, const V& carrier) noexcept {
    using std::abs;
    return select(abs(g) <= V(Band<typename vec<V>::element>::inverse), low_bit_sign(carrier),
                  select(g < V(0), V(-1), V(1)));
}

// predict: d_i = slerp(e_i, e_i+1, 1/2)^-1 · o_i  (o -> d in place; the choice in d_i.w). With
// operands from the input (level 1 of the forward from an interleaved input): e0, e1 and o_in
// each a planes' row or an InterleavedRow, the result into o.
template <class V, class T, class E0, class E1, class O, class L, class P = NoLook>
QLIFT_KERNEL_INLINE void linear_predict_row(const E0& e0, const E1& e1, const O& o_in, Row<T> o, std::size_t n,
                                            L& look, P&& prefetch = P{}) noexcept {
    for (std::size_t i = 0; i < n; i += lanes_per<V>) {
        prefetch(i);
        const Quat<V> a = fetch<V, T>(e0, i, look), b = fetch<V, T>(e1, i, look);
        const V g = dot(a, b);
        Quat<V> d = conj_mul_normalized(a + b * select(g < V(0), V(-1), V(1)), fetch<V, T>(o_in, i, look));
        record_choice<predict_band>(g, d.w);
        store(o, i, d);
    }
}
template <class V, class T>
QLIFT_KERNEL_INLINE void linear_predict_row(Row<const T> e0, Row<const T> e1, Row<T> o, std::size_t n) noexcept {
    NoLook none;
    linear_predict_row<V, T>(e0, e1, Row<const T>(o), o, n, none);
}

// undo predict: o_i = slerp(e_i, e_i+1, 1/2) · d_i  (d_in -> o in d; in place: d_in = d; d_in is
// the second detail of an undo-update before: looked at there)
template <class V, class T, class P = NoLook>
QLIFT_KERNEL_INLINE void linear_undo_predict_row(Row<const T> e0, Row<const T> e1, InRow<T> d_in, Row<T> d, std::size_t n,
                                                 P&& prefetch = P{}) noexcept {
    for (std::size_t i = 0; i < n; i += lanes_per<V>) {
        prefetch(i);
        const Quat<V> a = load<V>(e0, i), b = load<V>(e1, i), q = load<V>(d_in, i);
        store(d, i, mul_normalized(a + b * recorded_choice<predict_band>(dot(a, b), q.w), q));
    }
}
template <class V, class T>
QLIFT_KERNEL_INLINE void linear_undo_predict_row(Row<const T> e0, Row<const T> e1, Row<T> d, std::size_t n) noexcept {
    linear_undo_predict_row<V, T>(e0, e1, d, d, n);
}

// update: c_i = e_i · slerp(d_i-1, d_i, 1/2)^(1/2)  (e -> c in place; the choice in d_i.x, so
// d1 is written too: each d_i is the second detail of one update only, c_i's)
template <class V, class T>
QLIFT_KERNEL_INLINE void linear_update_row(Row<const T> d0, Row<T> d1, Row<T> e, std::size_t n) noexcept {
    using std::abs;
    for (std::size_t i = 0; i < n; i += lanes_per<V>) {
        const Quat<V> a = load<V>(d0, i);
        Quat<V> b = load<V>(d1, i);
        const V g = dot(a, b);
        const V s = record_choice<update_band>(g, b.x);
        if (any(abs(g) <= V(update_band<T>::forward))) vec<V>::store(d1.x + i, b.x);
        store(e, i, mul_half_of_sum(load<V>(e, i), a, b, s));
    }
}

// undo update: e_i = c_i · slerp(d_i-1, d_i, 1/2)^(-1/2)  (c -> e in place; the paper prints
// the forward exponent here, the true inverse is this one)
// (c_in -> e in c; in place: c_in = c; look_c takes c_in's quaternions, look_d d1's: each detail
// is the second detail of one undo-update)
template <class V, class T, class LC, class LD, class P = NoLook>
QLIFT_KERNEL_INLINE void linear_undo_update_row(Row<const T> d0, Row<const T> d1, InRow<T> c_in, Row<T> c, std::size_t n,
                                                LC& look_c, LD& look_d, P&& prefetch = P{}) noexcept {
    for (std::size_t i = 0; i < n; i += lanes_per<V>) {
        prefetch(i);
        const Quat<V> a = load<V>(d0, i), b = load<V>(d1, i), e = load<V>(c_in, i);
        look_c(e), look_d(b);
        store(c, i, mul_conj_half_of_sum(e, a, b, recorded_choice<update_band>(dot(a, b), b.x)));
    }
}
template <class V, class T>
QLIFT_KERNEL_INLINE void linear_undo_update_row(Row<const T> d0, Row<const T> d1, Row<T> c, std::size_t n) noexcept {
    NoLook none;
    linear_undo_update_row<V, T>(d0, d1, c, c, n, none, none);
}

// ---- Linear, a level's two steps in one pass -----------------------------------------------
// The wavefront (kernels/levels.hpp) runs a level's predict i and update i back to back once the
// updates have caught up: update i reads d_(i-1), d_i (which predict i has just made) and e_i
// (which predict i has just read), and nothing between the two writes them. These kernels are
// the two steps over the same lanes in one loop: the same arithmetic on the same operands, so
// bitwise the two row kernels in turn, with e_i and d_i loaded once instead of twice and the
// update's recorded choice stored with the predict's detail. The value handed from one step to
// the other passes through opaque(), as it passes through memory between the row kernels: the
// compiler can then contract no product of the first step into a sum of the second (the
// architectures' files contract), so every rounding is the row kernels'.
template <class V>
QLIFT_KERNEL_INLINE Quat<V> opaque(const Quat<V>& q) noexcept {
    return {opaque(q.w), opaque(q.x), opaque(q.y), opaque(q.z)};
}

// The second step of a vector depends on its first (d_i, e_i), so one vector's two steps form a
// chain twice as long as either step's, and fewer vectors are in flight at once. With 32 vector
// registers (AVX-512) the forward's loop is skewed by one vector: each pass runs the first step
// of vector k + 1 and the second step of vector k, whose operands it carries in registers from
// the pass before, so the two chains of a pass are independent. It costs instructions (the
// carried vectors' copies: 158 per vector against 129, bench/hot_loops) for a shorter chain per
// pass. (With 16 registers the 8 carried vectors would be spilled; the inverse's skewed loop
// spilled on AVX-512 too: not skewed.) Either way every vector gets the same arithmetic on the
// same operands.
template <class V>
inline constexpr bool skew_fused = sizeof(V) >= 64;

// Runs first(i, x, y) then second(i, x, y) for every vector i of n lanes, x and y what the
// first step hands to the second, skewed by one vector where skew_fused<V>. (Two quaternions,
// not a struct of them: GCC keeps a struct of eight vectors in memory.)
template <class V, class F, class S>
QLIFT_KERNEL_INLINE void fused_lanes(std::size_t n, F&& first, S&& second) noexcept {
    constexpr std::size_t step = lanes_per<V>;
    Quat<V> x, y;
    if constexpr (skew_fused<V>) {
        first(std::size_t(0), x, y);
        std::size_t i = 0;
        for (; i + step < n; i += step) {
            Quat<V> x1, y1;
            first(i + step, x1, y1);
            second(i, x, y);
            x = x1, y = y1;
        }
        second(i, x, y);
    } else {
        for (std::size_t i = 0; i < n; i += step) first(i, x, y), second(i, x, y);
    }
}

// predict i then update i, i >= 1: d_i = predict(e_i, e_i+1, o_i) into o, then c_i =
// update(d_i-1, d_i, e_i) into e (its choice in d_i.x). e0 is e_i (a planes' row), e1 and o_in
// as for linear_predict_row (a planes' row or, at level 1 from an interleaved input, the input's
// frame); d_prev is d_(i-1), final. (The vectors of a row are independent: the skew reorders
// only the lanes' loads and stores of different vectors.)
template <class V, class T, class E0, class E1, class O, class L, class P = NoLook>
QLIFT_KERNEL_INLINE void linear_predict_update_row(const E0& e0, const E1& e1, const O& o_in, Row<const T> d_prev,
                                                   Row<T> o, Row<T> e, std::size_t n, L& look,
                                                   P&& prefetch = P{}) noexcept {
    fused_lanes<V>(
        n,  // x: e_i as read, y: d_i as made
        [&](std::size_t i, Quat<V>& x, Quat<V>& y) __attribute__((always_inline)) {
            prefetch(i);
            const Quat<V> a = fetch<V, T>(e0, i, look), b = fetch<V, T>(e1, i, look);
            const V g = dot(a, b);
            Quat<V> d = conj_mul_normalized(a + b * select(g < V(0), V(-1), V(1)), fetch<V, T>(o_in, i, look));
            record_choice<predict_band>(g, d.w);
            x = opaque(a), y = opaque(d);
        },
        [&](std::size_t i, const Quat<V>& x, Quat<V>& y) __attribute__((always_inline)) {
            const Quat<V> p = load<V>(d_prev, i);
            const V s = record_choice<update_band>(dot(p, y), y.x);
            store(o, i, y);
            store(e, i, mul_half_of_sum(x, p, y, s));
        });
}

// undo update i then undo predict i - 1, i >= 1: e_i = undo_update(d_i-1, d_i, c_i) into e, then
// o_i-1 = undo_predict(e_i-1, e_i, d_i-1) into o (d_i-1's row in place). d_prev, d and c_in as
// for linear_undo_update_row (look_c takes c_in's quaternions, look_d d's); e_prev is e_(i-1),
// restored.
template <class V, class T, class LC, class LD, class P = NoLook>
QLIFT_KERNEL_INLINE void linear_undo_update_predict_row(InRow<T> d_prev, InRow<T> d, InRow<T> c_in, Row<const T> e_prev,
                                                        Row<T> e, Row<T> o, std::size_t n, LC& look_c, LD& look_d,
                                                        P&& prefetch = P{}) noexcept {
    for (std::size_t i = 0; i < n; i += lanes_per<V>) {
        prefetch(i);
        const Quat<V> a = load<V>(d_prev, i), b = load<V>(d, i), c = load<V>(c_in, i);
        look_c(c), look_d(b);
        const Quat<V> r = opaque(mul_conj_half_of_sum(c, a, b, recorded_choice<update_band>(dot(a, b), b.x)));
        store(e, i, r);
        const Quat<V> q = load<V>(e_prev, i);
        store(o, i, mul_normalized(q + r * recorded_choice<predict_band>(dot(q, r), a.w), opaque(a)));
    }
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
