#pragma once
// Quaternion algebra and interpolation, written once for every element type V: a scalar
// (float, double) or an xsimd::batch. Nothing here includes xsimd; for batches, the
// unqualified calls below (sqrt, select, any, atan2, ...) find xsimd's overloads by
// argument-dependent lookup, for scalars they find std:: and the scalar select/any below.
//
// Convention: q = w + x i + y j + z k, Hamilton product, stored (w, x, y, z).
// Unit quaternions represent rotations, and q and -q are the same rotation: every function
// documented as acting on rotations picks the shortest-arc representative itself.

#include <cmath>
#include <concepts>

// The small algebra below is always inlined into its caller: GCC otherwise emitted the Hamilton
// product out of line in the AVX-512 kernels (a call per vector, all four operands spilled to
// the stack and a vzeroupper on every call). Inlining changes no result: no product or sum here
// is rounded differently (every rounding is that of the expression as written, FMA contraction
// included, which is decided within each expression).
#define QLIFT_ALGEBRA [[gnu::always_inline]] inline

namespace qlift {

// Scalar twins of xsimd::select / xsimd::any, so generic code reads the same for both.
template <std::floating_point T>
constexpr T select(bool mask, T if_true, T if_false) noexcept {
    return mask ? if_true : if_false;
}
constexpr bool any(bool mask) noexcept { return mask; }

/// 1/sqrt(x), the one reciprocal square root every normalization goes through. A customization
/// point: an architecture's kernels may specialize it for their batch type with an estimate
/// refined by Newton steps to within an ulp or two (kernels/fast_math.hpp); the scalar
/// reference always divides by the correctly rounded square root.
template <class V>
struct inv_sqrt_impl {
    static V apply(const V& x) noexcept {
        using std::sqrt;
        return V(1) / sqrt(x);
    }
};
template <class V>
QLIFT_ALGEBRA V inv_sqrt(const V& x) noexcept {
    return inv_sqrt_impl<V>::apply(x);
}

template <class V>
struct Quat {
    V w, x, y, z;
};

template <class V>
constexpr Quat<V> identity() noexcept {
    return {V(1), V(0), V(0), V(0)};
}

template <class V>
QLIFT_ALGEBRA Quat<V> operator+(const Quat<V>& a, const Quat<V>& b) noexcept {
    return {a.w + b.w, a.x + b.x, a.y + b.y, a.z + b.z};
}
template <class V>
QLIFT_ALGEBRA Quat<V> operator-(const Quat<V>& a, const Quat<V>& b) noexcept {
    return {a.w - b.w, a.x - b.x, a.y - b.y, a.z - b.z};
}
template <class V>
QLIFT_ALGEBRA Quat<V> operator*(const Quat<V>& q, const V& s) noexcept {
    return {q.w * s, q.x * s, q.y * s, q.z * s};
}

/// Hamilton product a·b (rotation b first, then a).
template <class V>
QLIFT_ALGEBRA Quat<V> operator*(const Quat<V>& a, const Quat<V>& b) noexcept {
    return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
            a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
            a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
            a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

template <class V>
QLIFT_ALGEBRA Quat<V> conj(const Quat<V>& q) noexcept {
    return {q.w, -q.x, -q.y, -q.z};
}

/// conj(a)·b without forming conj(a): the rotation taking a to b. The Hamilton product with
/// conj(a)'s signs taken into its terms: bitwise conj(a) * b (a negation is exact, x - (-y) is
/// x + y, and the terms and their order are the product's), without the three negations that
/// the vector kernels otherwise spend on conj(a) before the product.
template <class V>
QLIFT_ALGEBRA Quat<V> conj_mul(const Quat<V>& a, const Quat<V>& b) noexcept {
    return {a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z,
            a.w * b.x - a.x * b.w - a.y * b.z + a.z * b.y,
            a.w * b.y + a.x * b.z - a.y * b.w - a.z * b.x,
            a.w * b.z - a.x * b.y + a.y * b.x - a.z * b.w};
}

/// a·conj(b), the signs taken into the terms as in conj_mul (bitwise a * conj(b)).
template <class V>
QLIFT_ALGEBRA Quat<V> mul_conj(const Quat<V>& a, const Quat<V>& b) noexcept {
    return {a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z,
            -(a.w * b.x) + a.x * b.w - a.y * b.z + a.z * b.y,
            -(a.w * b.y) + a.x * b.z + a.y * b.w - a.z * b.x,
            -(a.w * b.z) - a.x * b.y + a.y * b.x + a.z * b.w};
}

/// Summed pairwise, (w + x) + (y + z): two multiply-adds and an add deep instead of four, so the
/// vector kernels' chains of dependent steps (dot, sign, sum, norm, root, product) are shorter and
/// more of a row's vectors are in flight at once.
template <class V>
QLIFT_ALGEBRA V dot(const Quat<V>& a, const Quat<V>& b) noexcept {
    return (a.w * b.w + a.x * b.x) + (a.y * b.y + a.z * b.z);
}

template <class V>
QLIFT_ALGEBRA V norm2(const Quat<V>& q) noexcept {
    return dot(q, q);
}

template <class V>
V norm(const Quat<V>& q) noexcept {
    using std::sqrt;
    return sqrt(norm2(q));
}

/// q / |q|. Contract: q != 0.
template <class V>
QLIFT_ALGEBRA Quat<V> normalize(const Quat<V>& q) noexcept {
    return q * inv_sqrt(norm2(q));
}

/// q^-1 = conj(q) / |q|^2 (for a unit quaternion, conj(q)).
template <class V>
QLIFT_ALGEBRA Quat<V> inverse(const Quat<V>& q) noexcept {
    return conj(q) * (V(1) / norm2(q));
}

/// q or -q, whichever has w >= 0: the representative whose powers take the short way round.
template <class V>
QLIFT_ALGEBRA Quat<V> shortest_arc(const Quat<V>& q) noexcept {
    const V s = select(q.w < V(0), V(-1), V(1));
    return q * s;
}

/// b or -b, whichever lies in a's hemisphere (dot >= 0).
template <class V>
QLIFT_ALGEBRA Quat<V> align_to(const Quat<V>& a, const Quat<V>& b) noexcept {
    const V s = select(dot(a, b) < V(0), V(-1), V(1));
    return b * s;
}

namespace detail {
// sin(t)/t, accurate for all t including 0 (Taylor series below the point where the
// quotient stops being exact to the last bit).
template <class V>
V sinc(const V& t) noexcept {
    using std::abs;
    using std::sin;
    const V t2 = t * t;
    const V series = V(1) - t2 * (V(1) / V(6)) * (V(1) - t2 * (V(1) / V(20)));
    const V safe_t = select(t == V(0), V(1), t);
    return select(abs(t) < V(1e-4), series, sin(safe_t) / safe_t);
}
}  // namespace detail

/// Quaternion exponential, any quaternion: e^w (cos|v|, sin|v| v/|v|).
template <class V>
Quat<V> exp(const Quat<V>& q) noexcept {
    using std::cos;
    using std::exp;
    using std::sqrt;
    const V angle = sqrt(q.x * q.x + q.y * q.y + q.z * q.z);
    const V ew = exp(q.w);
    const V k = ew * detail::sinc(angle);
    return {ew * cos(angle), q.x * k, q.y * k, q.z * k};
}

/// The vector part of log(q), atan2(|v|, w) v/|v|, with the real part 0: log(q) of a unit
/// quaternion, log|q| = 0 taken as exact. No logarithm is evaluated (xsimd 8.1's batch log does not compile
/// for AVX-512 at -O0: an integer select of avx512bw).
template <class V>
Quat<V> log_unit(const Quat<V>& q) noexcept {
    using std::atan2;
    using std::sqrt;
    const V vnorm = sqrt(q.x * q.x + q.y * q.y + q.z * q.z);
    const V theta = atan2(vnorm, q.w);
    const V qnorm = sqrt(q.w * q.w + vnorm * vnorm);
    const V safe_v = select(vnorm == V(0), V(1), vnorm);
    const V k = select(vnorm < V(1e-30) * qnorm, V(1) / qnorm, theta / safe_v);
    return {V(0), q.x * k, q.y * k, q.z * k};
}

/// Quaternion logarithm (principal branch), q != 0: (log|q|, atan2(|v|, w) v/|v|).
/// atan2 keeps full precision at small angles where acos(w/|q|) would not.
template <class V>
Quat<V> log(const Quat<V>& q) noexcept {
    using std::log;
    using std::sqrt;
    Quat<V> r = log_unit(q);  // the vector part is the same for any norm
    r.w = log(sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z));
    return r;
}

namespace detail {
// r^t for a unit r with w >= 0 (half-angle theta = atan2(|v|, w) in [0, pi/2]):
// (cos t*theta, v sin(t*theta)/|v|), with sin(t*theta)/sin(theta) = t sinc(t*theta)/sinc(theta)
// so no quotient ever divides by a vanishing |v|. The 1/|r| absorbs rounding off unit norm.
template <class V>
Quat<V> unit_pow(const Quat<V>& r, const V& t) noexcept {
    using std::atan2;
    using std::cos;
    using std::sqrt;
    const V vnorm = sqrt(r.x * r.x + r.y * r.y + r.z * r.z);
    const V theta = atan2(vnorm, r.w);
    const V rnorm = sqrt(r.w * r.w + vnorm * vnorm);
    const V k = t * sinc(t * theta) / (sinc(theta) * rnorm);
    return {cos(t * theta), r.x * k, r.y * k, r.z * k};
}
}  // namespace detail

/// Rotation power q^t of a unit quaternion, taken on the shortest-arc representative
/// (w >= 0), so q^t and (-q)^t agree. t = 0.5 is the half rotation, t = -1 the inverse.
template <class V>
Quat<V> pow(const Quat<V>& q, const V& t) noexcept {
    return detail::unit_pow(shortest_arc(q), t);
}

/// The rotation angle between a and b in radians, in [0, pi]: 2 atan2(|vec(a*b)|, |w(a*b)|).
/// Invariant under the sign and the norm of either argument, precise near zero.
template <class V>
V angle_between(const Quat<V>& a, const Quat<V>& b) noexcept {
    using std::abs;
    using std::atan2;
    using std::sqrt;
    const Quat<V> r = conj_mul(a, b);
    return V(2) * atan2(sqrt(r.x * r.x + r.y * r.y + r.z * r.z), abs(r.w));
}

/// Spherical linear interpolation along the shortest arc: a·(a*·b')^t, b' = align_to(a, b).
/// slerp(a, b, 0) = a exactly; NaN-free for identical, near-identical and antipodal inputs
/// (antipodal quaternions are one rotation: the arc has length 0). Any real t extrapolates.
/// Contract: a and b are unit quaternions.
template <class V>
Quat<V> slerp(const Quat<V>& a, const Quat<V>& b, const V& t) noexcept {
    return a * detail::unit_pow(conj_mul(a, align_to(a, b)), t);
}

/// Normalized linear interpolation (1-t)·a + t·b' along the shortest arc, b' = align_to(a, b).
/// (The paper prints the weights swapped, lerp(q_i, q_i+1, 0) = q_i+1; we keep lerp(a, b, 0) = a
/// like slerp.) Contract: unit a, b; (1-t)a + tb' != 0, which holds for t in [0, 1].
template <class V>
Quat<V> lerp(const Quat<V>& a, const Quat<V>& b, const V& t) noexcept {
    return normalize(a * (V(1) - t) + align_to(a, b) * t);
}

/// exp(p) of a pure quaternion p = (0, v): (cos|v|, sin|v| v/|v|), a unit quaternion.
template <class V>
Quat<V> exp_pure(const Quat<V>& p) noexcept {
    using std::cos;
    using std::sqrt;
    const V angle = sqrt(p.x * p.x + p.y * p.y + p.z * p.z);
    const V k = detail::sinc(angle);
    return {cos(angle), p.x * k, p.y * k, p.z * k};
}

/// The squad control point of key q with neighbours prev and next (paper, section IV):
/// s = q·exp(-(log(q^-1 next) + log(q^-1 prev)) / 4), logs taken on the shortest arc.
/// Contract: unit quaternions.
template <class V>
Quat<V> squad_control(const Quat<V>& prev, const Quat<V>& q, const Quat<V>& next) noexcept {
    const Quat<V> ln = log_unit(shortest_arc(conj_mul(q, next)));
    const Quat<V> lp = log_unit(shortest_arc(conj_mul(q, prev)));
    const V k(-0.25);
    return q * exp_pure(Quat<V>{V(0), (ln.x + lp.x) * k, (ln.y + lp.y) * k, (ln.z + lp.z) * k});
}

/// squad(q0, q1, s0, s1, h) = slerp(slerp(q0, q1, h), slerp(s0, s1, h), 2h(1-h)).
/// Passes through q0 at h = 0 and q1 at h = 1 (as a rotation).
template <class V>
Quat<V> squad(const Quat<V>& q0, const Quat<V>& q1, const Quat<V>& s0, const Quat<V>& s1,
              const V& h) noexcept {
    return slerp(slerp(q0, q1, h), slerp(s0, s1, h), V(2) * h * (V(1) - h));
}

/// Shoemake's Bezier curve through control points q0, s0, s1, q1 by De Casteljau's
/// construction with slerp (paper, section IV). Passes through q0 at h = 0, q1 at h = 1.
template <class V>
Quat<V> bezier(const Quat<V>& q0, const Quat<V>& q1, const Quat<V>& s0, const Quat<V>& s1,
               const V& h) noexcept {
    const Quat<V> q11 = slerp(q0, s0, h);
    const Quat<V> q12 = slerp(s0, s1, h);
    const Quat<V> q13 = slerp(s1, q1, h);
    return slerp(slerp(q11, q12, h), slerp(q12, q13, h), h);
}

// ---- Closed forms used by the lifting kernels: no transcendental functions ----------------

/// slerp(a, b, 1/2) for unit a, b: the geodesic midpoint (a + b')/|a + b'|, b' = align_to(a, b).
template <class V>
QLIFT_ALGEBRA Quat<V> midpoint(const Quat<V>& a, const Quat<V>& b) noexcept {
    return normalize(a + align_to(a, b));
}

/// q^(1/2) for a unit q, on the shortest arc: (1 + q')/|1 + q'|, q' = shortest_arc(q).
template <class V>
QLIFT_ALGEBRA Quat<V> half_rotation(const Quat<V>& q) noexcept {
    const Quat<V> p = shortest_arc(q);
    return normalize(Quat<V>{p.w + V(1), p.x, p.y, p.z});
}

namespace detail {
// The sum u = a + s·b of half_of_sum() and its two roots: n = |u| and r = 1/sqrt(2n(n + |u_w|)).
// Results through references, not a returned struct: GCC kept a struct of seven AVX-512 vectors
// in memory (nine dead stores to the stack per vector of the linear updates).
template <class V>
QLIFT_ALGEBRA void sum_roots(const Quat<V>& a, const Quat<V>& b, const V& s, Quat<V>& u, V& n, V& aw, V& r) noexcept {
    using std::abs;
    using std::sqrt;
    u = a + b * s;
    n = sqrt(norm2(u));
    aw = abs(u.w);
    r = inv_sqrt(V(2) * n * (n + aw));
}
}  // namespace detail

/// half_rotation(normalize(a + s·b)) for s = +1 or -1, in one normalization: with u = a + s·b,
/// 1 + sign(u_w)·u/|u| is parallel to (|u| + |u_w|, sign(u_w)·u_xyz), whose squared norm is
/// 2|u|(|u| + |u_w|). Saves a division and a norm per sample of the linear update. |u| is the
/// square root itself, not u2·inv_sqrt(u2): a vector square root runs on the divider, beside the
/// multiplications that bound the vector kernels, where the estimate and its Newton step cost five.
template <class V>
QLIFT_ALGEBRA Quat<V> half_of_sum(const Quat<V>& a, const Quat<V>& b, const V& s) noexcept {
    Quat<V> u;
    V n, aw, r;
    detail::sum_roots(a, b, s, u, n, aw, r);
    const V k = select(u.w < V(0), -r, r);
    return {(n + aw) * r, u.x * k, u.y * k, u.z * k};
}

/// conj(normalize(u))·q with the normalization applied to the product: the product is formed beside
/// the norm and its root instead of after them (a shorter chain of dependent steps, the same work).
template <class V>
QLIFT_ALGEBRA Quat<V> conj_mul_normalized(const Quat<V>& u, const Quat<V>& q) noexcept {
    return conj_mul(u, q) * inv_sqrt(norm2(u));
}

/// normalize(u)·q, the normalization applied to the product (as conj_mul_normalized).
template <class V>
QLIFT_ALGEBRA Quat<V> mul_normalized(const Quat<V>& u, const Quat<V>& q) noexcept {
    return (u * q) * inv_sqrt(norm2(u));
}

namespace detail {
// e·half_of_sum(a, b, s) (conjugate = false) or e·conj(half_of_sum(a, b, s)) (true), with the
// product taken apart so that most of it runs beside the two roots rather than after them. With
// u = a + s·b, n = |u|, σ = sign(u_w) and r = 1/sqrt(2n(n + |u_w|)), half_of_sum is
// r·(n + |u_w|, σ·u_xyz); writing p = σ(n + |u_w|) = σn + u_w and Q = e·(0, u_xyz),
//   e·h       = σr·(p·e + Q),    e·conj(h) = σr·(p·e - Q).
// Q (12 of the product's 16 multiplications) needs only u; p needs n; σr the second root.
template <class V, bool conjugate>
QLIFT_ALGEBRA Quat<V> mul_half_of_sum(const Quat<V>& e, const Quat<V>& a, const Quat<V>& b, const V& s) noexcept {
    Quat<V> u;
    V n, aw, r;
    sum_roots(a, b, s, u, n, aw, r);
    // Q = (-qw, qx, qy, qz): its real part's sign is taken into the sums below (x - (-y) is x + y).
    const V qw = e.x * u.x + e.y * u.y + e.z * u.z;
    const V qx = e.w * u.x + e.y * u.z - e.z * u.y, qy = e.w * u.y - e.x * u.z + e.z * u.x,
            qz = e.w * u.z + e.x * u.y - e.y * u.x;
    const V sigma = select(u.w < V(0), V(-1), V(1));
    const V p = sigma * n + u.w;
    const V k = sigma * r;
    if constexpr (conjugate) return Quat<V>{p * e.w + qw, p * e.x - qx, p * e.y - qy, p * e.z - qz} * k;
    else return Quat<V>{p * e.w - qw, p * e.x + qx, p * e.y + qy, p * e.z + qz} * k;
}
}  // namespace detail

/// e·half_of_sum(a, b, s), arranged for a short dependency chain (detail::mul_half_of_sum).
template <class V>
QLIFT_ALGEBRA Quat<V> mul_half_of_sum(const Quat<V>& e, const Quat<V>& a, const Quat<V>& b, const V& s) noexcept {
    return detail::mul_half_of_sum<V, false>(e, a, b, s);
}

/// c·conj(half_of_sum(a, b, s)): the inverse of mul_half_of_sum for the same a, b, s.
template <class V>
QLIFT_ALGEBRA Quat<V> mul_conj_half_of_sum(const Quat<V>& c, const Quat<V>& a, const Quat<V>& b, const V& s) noexcept {
    return detail::mul_half_of_sum<V, true>(c, a, b, s);
}

/// half_rotation(midpoint(a, b)): half_of_sum with b's sign taken by align_to(a, b).
template <class V>
QLIFT_ALGEBRA Quat<V> half_of_midpoint(const Quat<V>& a, const Quat<V>& b) noexcept {
    return half_of_sum(a, b, select(dot(a, b) < V(0), V(-1), V(1)));
}

/// slerp(o, m, 2) = 2(o·m)m - o for unit o, m: o reflected through m along their great
/// circle. The factor sign(o·m) undoes the hemisphere flip of the midpoint m = midpoint(e, o),
/// so reflect_through(o, midpoint(e, o)) returns e itself, not only e's rotation.
/// Projecting with (o·m)/(m·m) rather than o·m keeps the reflection exact when m is off unit
/// norm by rounding: with the unit formula a norm error of m grows threefold per level of a
/// multi-level inverse.
template <class V>
QLIFT_ALGEBRA Quat<V> reflect_through(const Quat<V>& o, const Quat<V>& m) noexcept {
    using std::abs;
    const V om = dot(o, m);
    const V s = select(om < V(0), V(-1), V(1));
    return m * (V(2) * abs(om) / norm2(m)) - o * s;
}

}  // namespace qlift
