#pragma once
// Euler angles in BVH channel order on top of the one quaternion algebra (base/quat.hpp):
// the rotation of one channel, a quaternion's rotation matrix, and the inverse of the reader's
// composition, euler_from_quat.
//
// Conventions are those of io/bvh.hpp: a joint's rotation channels, in file order a, b, c, mean
// R = Ra(a) * Rb(b) * Rc(c) (intrinsic, degrees), with Rx, Ry, Rz the usual right-handed
// active rotations and quaternions (w, x, y, z) composed by the Hamilton product.

#include "base/quat.hpp"
#include "io/bvh.hpp"

#include <array>
#include <span>

namespace qlift::io {

inline bool is_rotation_channel(BvhChannel c) noexcept {
    return c >= BvhChannel::Xrotation && c <= BvhChannel::Zrotation;
}
inline bool is_position_channel(BvhChannel c) noexcept { return c <= BvhChannel::Zposition; }

/// The rotation by `degrees` about a rotation channel's axis: (cos(h), sin(h) e_axis), h = degrees/2.
/// Contract: is_rotation_channel(rotation).
Quat<double> channel_rotation(BvhChannel rotation, double degrees) noexcept;

/// The rotation matrix (row-major) of a unit quaternion.
std::array<std::array<double, 3>, 3> rotation_matrix(const Quat<double>& q) noexcept;

/// Euler angles in degrees of the rotation q = (w, x, y, z) (normalized here; q and -q give the
/// same angles) for the rotation axes `axes` (0 to 3 distinct rotation channels, in channel
/// order): angles[i] belongs to axes[i], and R(q) = R_axes[0](angles[0]) * R_axes[1](angles[1])
/// * R_axes[2](angles[2]). Entries past axes.size() are 0.
///
/// - 3 axes: exact for every rotation. Without `previous` the middle angle is in [-90, 90] and
///   the outer ones in (-180, 180]. At gimbal lock (middle angle +-90 degrees, to within
///   cos(middle) < 1e-12) only the sum or difference of the outer angles is defined: the last
///   angle is set to 0 (or, with `previous`, kept at the previous frame's last angle) and the
///   first one takes the rest of the rotation.
/// - 2 axes (a, b): the (a, b, c) decomposition with c the remaining axis, taking the one of
///   its two solutions with |c| <= 90 and dropping c; exact when the rotation is Ra * Rb (at
///   gimbal lock c is 0 by the convention above, so exact there too). The second angle is in
///   (-180, 180]. For other rotations it is an approximation, not a best fit.
/// - 1 axis: the twist about that axis, 2 atan2(q_axis, w); exact for rotations about it.
/// - 0 axes: nothing (all zeros).
///
/// `previous` (the same joint's angles one frame earlier) asks for continuity: each angle is
/// moved by a multiple of 360 degrees to lie within 180 of its previous value and, for 3 axes,
/// the other solution (a + 180, 180 - b, c + 180) of the same rotation is used if it is closer.
/// The rotation is the same either way.
///
/// Throws std::invalid_argument for a non-rotation or repeated axis, more than 3 axes, or a
/// q that is non-finite or zero.
std::array<double, 3> euler_from_quat(const std::array<double, 4>& q, std::span<const BvhChannel> axes,
                                      const std::array<double, 3>* previous = nullptr);

}  // namespace qlift::io
