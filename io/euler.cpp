// Euler angles: see io/euler.hpp for the contract.
//
// Every order (a, b, c) is reduced to X-Y-Z: with P the permutation matrix whose rows are the
// unit vectors of a, b, c, M = P R P^T is Rx(a') Ry(b') Rz(c'), and (a, b, c) = s (a', b', c')
// with s = +1 for the cyclic orders XYZ, YZX, ZXY (P is a rotation) and -1 for XZY, YXZ, ZYX
// (P is a reflection, which reverses the sense of rotation). For M = Rx(a) Ry(b) Rz(c):
//
//   M = [ cb cc              -cb sc              sb    ]
//       [ ca sc + sa sb cc    ca cc - sa sb sc  -sa cb ]
//       [ sa sc - ca sb cc    sa cc + ca sb sc   ca cb ]
//
// so b = atan2(M02, hypot(M00, M01)) (atan2, never asin: no domain trouble at |M02| ~ 1, full
// accuracy near +-90 degrees), c = atan2(-M01, M00), and a comes from the residual
// M Rz(c)^T = Rx(a) Ry(b): a = atan2(M20 sc + M21 cc, M10 sc + M11 cc). Taking a from the
// residual (rather than from M12, M22, which shrink with cos b) makes the triple exact for the
// c actually used, however poorly c itself is determined near gimbal lock; at lock (cos b below
// 1e-12) c is chosen (0, or the previous frame's) and a absorbs the whole rotation.

#include "io/euler.hpp"

#include "base/quote.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace qlift::io {

namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;
constexpr double kRadPerDeg = std::numbers::pi / 180.0;
/// cos(middle angle) below this counts as gimbal lock: choosing the last angle freely there
/// costs at most about pi * 1e-12 rad.
constexpr double kLockCos = 1e-12;

using Mat3 = std::array<std::array<double, 3>, 3>;

std::size_t axis_of(BvhChannel c) noexcept {
    return static_cast<std::size_t>(c) - static_cast<std::size_t>(BvhChannel::Xrotation);
}

/// `a` moved by a multiple of 360 to lie within 180 of `ref`.
double unwrap_near(double a, double ref) noexcept { return a + 360.0 * std::round((ref - a) / 360.0); }

double squared_distance(const std::array<double, 3>& a, const std::array<double, 3>& b, std::size_t n) noexcept {
    double d = 0;
    for (std::size_t i = 0; i < n; ++i) d += (a[i] - b[i]) * (a[i] - b[i]);
    return d;
}

}  // namespace

Quat<double> channel_rotation(BvhChannel rotation, double degrees) noexcept {
    const double half = degrees * (std::numbers::pi / 360.0);
    const double s = std::sin(half);
    Quat<double> q{std::cos(half), 0, 0, 0};
    switch (rotation) {
        case BvhChannel::Xrotation: q.x = s; break;
        case BvhChannel::Yrotation: q.y = s; break;
        default: q.z = s; break;
    }
    return q;
}

Mat3 rotation_matrix(const Quat<double>& q) noexcept {
    const double w = q.w, x = q.x, y = q.y, z = q.z;
    return {{{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
             {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
             {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}}};
}

std::array<double, 3> euler_from_quat(const std::array<double, 4>& q, std::span<const BvhChannel> axes,
                                      const std::array<double, 3>* previous) {
    const std::size_t n = axes.size();
    if (n > 3) throw std::invalid_argument("euler_from_quat: " + std::to_string(n) + " rotation axes, at most 3");
    std::array<std::size_t, 3> ax{};
    for (std::size_t i = 0; i < n; ++i) {
        if (!is_rotation_channel(axes[i]))
            throw std::invalid_argument("euler_from_quat: " + in_quotes(channel_name(axes[i])) +
                                        " is not a rotation channel");
        ax[i] = axis_of(axes[i]);
        for (std::size_t k = 0; k < i; ++k)
            if (ax[k] == ax[i])
                throw std::invalid_argument("euler_from_quat: axis " + in_quotes(channel_name(axes[i])) + " repeated");
    }
    const Quat<double> given{q[0], q[1], q[2], q[3]};
    const double length = norm(given);
    if (!std::isfinite(length) || length == 0)
        throw std::invalid_argument("euler_from_quat: the quaternion is not finite and nonzero");
    if (previous != nullptr && !(std::isfinite((*previous)[0]) && std::isfinite((*previous)[1]) &&
                                 std::isfinite((*previous)[2])))
        throw std::invalid_argument("euler_from_quat: previous angles are not finite");
    // Divided, not multiplied by 1 / length: the angles stay bitwise those of earlier versions.
    const Quat<double> u{q[0] / length, q[1] / length, q[2] / length, q[3] / length};
    const double w = u.w, x = u.x, y = u.y, z = u.z;

    std::array<double, 3> out{0, 0, 0};
    if (n == 0) return out;
    if (n == 1) {
        // The twist about the axis; w >= 0 keeps it in [-180, 180].
        double v = std::array<double, 3>{x, y, z}[ax[0]];
        double s = w;
        if (s < 0) {
            s = -s;
            v = -v;
        }
        out[0] = 2 * std::atan2(v, s) * kDegPerRad;
        if (previous != nullptr) out[0] = unwrap_near(out[0], (*previous)[0]);
        return out;
    }

    const std::size_t i = ax[0], j = ax[1], k = n == 3 ? ax[2] : 3 - ax[0] - ax[1];
    const std::array<std::size_t, 3> p{i, j, k};
    const double sign = (j == (i + 1) % 3) ? 1.0 : -1.0;  // cyclic order: P is a proper rotation
    const Mat3 r = rotation_matrix(u);
    Mat3 m{};
    for (std::size_t row = 0; row < 3; ++row)
        for (std::size_t col = 0; col < 3; ++col) m[row][col] = r[p[row]][p[col]];

    const double cos_b = std::hypot(m[0][0], m[0][1]);
    const double b = std::atan2(m[0][2], cos_b);
    double c = 0;
    if (cos_b >= kLockCos) {
        c = std::atan2(-m[0][1], m[0][0]);
    } else if (n == 3 && previous != nullptr) {
        c = sign * (*previous)[2] * kRadPerDeg;  // any c is exact at lock: keep the curve flat
    }
    // With two axes c stays 0 at lock: Ra * Rb itself.
    const double sc = std::sin(c), cc = std::cos(c);
    double a = std::atan2(m[2][0] * sc + m[2][1] * cc, m[1][0] * sc + m[1][1] * cc);
    double b2 = b;
    if (n == 2 && std::abs(c) > std::numbers::pi / 2) {
        // Ra(a) Rb(b) with |b| > 90 comes out as (a - 180, 180 - b, +-180): use the other
        // solution (a + 180, 180 - b, c - 180), whose c is near 0, before dropping c.
        a += a > 0 ? -std::numbers::pi : std::numbers::pi;
        b2 = (b >= 0 ? std::numbers::pi : -std::numbers::pi) - b;
    }

    out = {sign * a * kDegPerRad, sign * b2 * kDegPerRad, n == 3 ? sign * c * kDegPerRad : 0.0};
    if (previous == nullptr) return out;

    const std::array<double, 3>& prev = *previous;
    auto unwrapped = [&](std::array<double, 3> v) {
        for (std::size_t t = 0; t < n; ++t) v[t] = unwrap_near(v[t], prev[t]);
        return v;
    };
    std::array<double, 3> best = unwrapped(out);
    if (n == 3) {
        // Ra(a + 180) Rb(180 - b) Rc(c + 180) is the same rotation.
        const std::array<double, 3> other = unwrapped({out[0] + 180.0, 180.0 - out[1], out[2] + 180.0});
        if (squared_distance(other, prev, 3) < squared_distance(best, prev, 3)) best = other;
    }
    return best;
}

}  // namespace qlift::io
