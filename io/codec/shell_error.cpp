#include "io/codec/shell_error.hpp"

#include <algorithm>
#include <cmath>

namespace qlift::io::codec {

void object_pose(const Skeleton& s, const double* rot, const double* trans, ObjectPose& out) {
    const std::size_t joints = s.parents.size();
    out.m.resize(joints * 9);
    out.p.resize(joints * 3);
    for (std::size_t j = 0; j < joints; ++j) object_pose_of(s, j, rot, trans, out);
}

void object_pose_of(const Skeleton& s, std::size_t j, const double* rot, const double* trans, ObjectPose& out) {
    const double* q = rot + 4 * j;
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    const double w = q[0] / n, x = q[1] / n, y = q[2] / n, z = q[3] / n;
    // The local rotation matrix of the unit quaternion (w, x, y, z).
    const double l[9] = {1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
                         2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                         2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
    const std::array<double, 3> t = local_translation(s, j, trans);
    double* m = &out.m[9 * j];
    double* p = &out.p[3 * j];
    const int parent = s.parents[j];
    if (parent < 0) {
        std::copy(l, l + 9, m);
        std::copy(t.begin(), t.end(), p);
        return;
    }
    const double* pm = &out.m[9 * std::size_t(parent)];
    const double* pp = &out.p[3 * std::size_t(parent)];
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) m[3 * r + c] = pm[3 * r] * l[c] + pm[3 * r + 1] * l[3 + c] + pm[3 * r + 2] * l[6 + c];
        p[r] = pp[r] + pm[3 * r] * t[0] + pm[3 * r + 1] * t[1] + pm[3 * r + 2] * t[2];
    }
}

double vertex_error(const ObjectPose& a, const ObjectPose& b, std::size_t j, double shell) noexcept {
    const double* am = &a.m[9 * j];
    const double* bm = &b.m[9 * j];
    const double* ap = &a.p[3 * j];
    const double* bp = &b.p[3 * j];
    double worst = 0;
    for (int axis = 0; axis < 3; ++axis) {  // vertex p + shell * (column `axis` of m)
        double d2 = 0;
        for (int r = 0; r < 3; ++r) {
            const double d = (ap[r] - bp[r]) + shell * (am[3 * r + axis] - bm[3 * r + axis]);
            d2 += d * d;
        }
        worst = std::max(worst, d2);
    }
    return std::sqrt(worst);
}

void shell_errors(const Skeleton& s, double shell, std::size_t frames, const double* a_rot, const double* a_trans,
                  const double* b_rot, const double* b_trans, double* out) {
    const std::size_t joints = s.parents.size();
    ObjectPose a, b;
    for (std::size_t f = 0; f < frames; ++f) {
        object_pose(s, a_rot + f * joints * 4, a_trans ? a_trans + f * joints * 3 : nullptr, a);
        object_pose(s, b_rot + f * joints * 4, b_trans ? b_trans + f * joints * 3 : nullptr, b);
        for (std::size_t j = 0; j < joints; ++j) out[f * joints + j] = vertex_error(a, b, j, shell);
    }
}

}  // namespace qlift::io::codec
