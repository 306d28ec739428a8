#pragma once
// Multi-resolution editing's rule on one detail quaternion, written once for every element type V
// like base/quat.hpp (a scalar for the reference, an xsimd::batch in the kernels:
// kernels/threshold.hpp, gain_row).

#include <cmath>
#include <concepts>
#include <utility>

#include "base/quat.hpp"

namespace qlift {

/// (sin x, cos x) of a scalar; a batch finds xsimd::sincos by argument-dependent lookup.
template <std::floating_point T>
std::pair<T, T> sincos(T x) noexcept {
    return {std::sin(x), std::cos(x)};
}

/// Multi-resolution editing's gain on a detail (docs/method.md "Editing"): a detail
/// d = ±(cos θ/2, sin θ/2 u), θ = 2 atan2(|v|, |w|) in [0, π], becomes ±(cos gθ/2, sin gθ/2 u): the
/// same axis, the angle scaled by g >= 0, the hemisphere (the sign of w, on which the reconstructed
/// sample's sign depends) kept. Where gθ would pass π it is clamped to π, (0, ±u), and `clamped` is
/// set (else cleared). g = 1 and axis-free details (|v| = 0) come back bit for bit (so a decomposition's
/// recorded choices stay), and g = 0 gives exactly (1, 0, 0, 0), what resetting a level writes.
/// Contract: d unit, g >= 0 and finite.
template <class V, class M>
Quat<V> scale_angle(const Quat<V>& d, const V& g, M& clamped) noexcept {
    using std::abs;
    using std::atan2;
    using std::sqrt;
    const V vn = sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
    const V aw = abs(d.w);
    const V half = atan2(vn, aw);  // θ / 2 in [0, π/2]
    const V gh = g * half;
    const V quarter = V(1.57079632679489661923);
    const auto untouched = (g == V(1)) | (vn == V(0));
    const auto over = (gh > quarter) & !untouched;
    clamped = over;
    const V sign = select(d.w < V(0), V(-1), V(1));
    // One sine and cosine: sin(gh) / |v| keeps full relative precision for small |v| (both are
    // tiny together: gh ~ g |v| / |w|); |v| = 0 is left untouched above.
    const auto [s, c] = sincos(select(over, quarter, gh));
    const V safe_vn = select(vn == V(0), V(1), vn);
    const V k = s / safe_vn;
    const V w = select(over, V(0), sign * c);
    const auto zero = g == V(0);
    return {select(zero, V(1), select(untouched, d.w, w)), select(zero, V(0), select(untouched, d.x, d.x * k)),
            select(zero, V(0), select(untouched, d.y, d.y * k)), select(zero, V(0), select(untouched, d.z, d.z * k))};
}

}  // namespace qlift
