#pragma once
// The error metric of the codec's shell bound (ACL's qvvf_transform_error_metric, with three
// vertices): for a joint and a frame, the largest distance between the object-space positions,
// in the original and in the decoded clip, of the virtual vertices at distance `shell` along the
// joint's local x, y and z axes. Object space is reached through the whole hierarchy: a joint's
// local transform is its rotation and its local translation (the offset, with the components it
// has position channels for replaced by them: io/codec/clip_codec.hpp, Skeleton).

#include <array>
#include <cstddef>
#include <vector>

#include "io/codec/clip_codec.hpp"

namespace qlift::io::codec {

/// One frame's joints in object space: a rotation matrix (row-major, 9 values) and a position
/// (3 values) per joint.
struct ObjectPose {
    std::vector<double> m, p;
};

/// Joint j's local translation: its offset, with the components it has position channels for
/// (s.position_axes) taken from `trans` ([joints, 3]; nullptr: the offset alone).
inline std::array<double, 3> local_translation(const Skeleton& s, std::size_t j, const double* trans) noexcept {
    std::array<double, 3> t = s.offsets[j];
    if (trans)
        for (int c = 0; c < 3; ++c)
            if (s.position_axes[j] >> c & 1) t[std::size_t(c)] = trans[3 * j + std::size_t(c)];
    return t;
}

/// Frame `rot` ([joints, 4], normalized here) and `trans` ([joints, 3] or nullptr: zero) of a
/// clip with skeleton `s`, in object space.
void object_pose(const Skeleton& s, const double* rot, const double* trans, ObjectPose& out);

/// Joint j's entry of object_pose (the same values), given out sized for every joint and its
/// ancestors' entries already made: a coder that decides joint by joint checks as it goes.
void object_pose_of(const Skeleton& s, std::size_t j, const double* rot, const double* trans, ObjectPose& out);

/// The largest distance between poses a and b of the three vertices at `shell` along joint j's
/// local x, y and z axes.
double vertex_error(const ObjectPose& a, const ObjectPose& b, std::size_t j, double shell) noexcept;

/// Object-space vertex errors of frames [0, frames): out[f * joints + j] (in the clip's unit).
/// a_rot, b_rot: [frames, joints, 4] (w, x, y, z), normalized here; a_trans, b_trans:
/// [frames, joints, 3] or nullptr (zero).
void shell_errors(const Skeleton& s, double shell, std::size_t frames, const double* a_rot, const double* a_trans,
                  const double* b_rot, const double* b_trans, double* out);

}  // namespace qlift::io::codec
