// The detail-angle kernel (kernels/angles.hpp) the threshold rules and the noise estimate read:
// the scalar reference against the direct angle 2 atan2(|v|, |w|) (its series is within 0.1% up to
// 60 degrees, 0.8% at 90), every SIMD architecture against the scalar reference, unaligned and on adversarial
// details (the identity, 90 and 180 degrees, |v| rounded above 1, tiny angles). And the
// rotation-change kernel (the denoise jobs' statistic): its scalar reference against the exact
// 2 atan2(|v|, |w|) of each relative rotation, every SIMD architecture against the scalar reference.

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "engine/parallel/exec.hpp"
#include "kernels/dispatch.hpp"

namespace qlift {
namespace {

constexpr double pi = 3.14159265358979323846;
struct Details {
    std::vector<float> x, y, z;
    std::vector<double> theta;  // the direct angle of the unit quaternion each stands for
};

// n unit details (w >= 0) with angles spread over [0, 180] degrees, the first ones adversarial.
Details details(std::size_t n, unsigned seed) {
    Details d;
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1), a(0, pi);
    const double special[] = {0, 1e-6, 1e-3, pi / 2, pi};
    for (std::size_t i = 0; i < n; ++i) {
        double ax, ay, az, nrm;
        do ax = u(rng), ay = u(rng), az = u(rng), nrm = std::sqrt(ax * ax + ay * ay + az * az);
        while (nrm < 1e-3);
        const double t = i < std::size(special) ? special[i] : a(rng), s = std::sin(t / 2) / nrm;
        d.x.push_back(float(ax * s)), d.y.push_back(float(ay * s)), d.z.push_back(float(az * s));
        d.theta.push_back(2 * std::atan2(std::sin(t / 2), std::cos(t / 2)));
    }
    // |v| rounded above 1 (a 180-degree detail in float): the kernel clamps to 1.
    d.x[5] = 1.0000001f, d.y[5] = 0, d.z[5] = 0, d.theta[5] = pi;
    return d;
}

TEST(DetailAngles, ScalarSeriesAgainstTheDirectAngle) {
    const Details d = details(512, 1);
    std::vector<float> out(512);
    kernels::kernels_for<float>(Arch::scalar).angles(d.x.data(), d.y.data(), d.z.data(), out.data(), 512);
    for (std::size_t i = 0; i < 512; ++i) {
        const double th = d.theta[i];
        if (th <= pi / 3) EXPECT_NEAR(out[i], th, 1e-3 * th + 1e-7) << i << ": " << th * 180 / pi << " deg";
        else if (th <= pi / 2) EXPECT_NEAR(out[i], th, 8e-3 * th) << i << ": " << th * 180 / pi << " deg";
        // Beyond 90 degrees the truncated series falls below the angle, to 2.483 at 180 degrees
        // (2 (1 + 1/6 + 3/40)): those angles are far above any threshold the rules choose.
        else EXPECT_TRUE(out[i] <= th && out[i] >= 0.79 * th) << i << ": " << out[i] << " for " << th;
    }
    EXPECT_EQ(out[0], 0.0f);             // the identity
    EXPECT_LE(out[5], out[4] * 1.0001f);  // clamped: no NaN from |v| > 1
}

TEST(DetailAngles, EveryArchitectureAgainstTheScalarReference) {
    const std::size_t n = 16 * 7;
    const Details d = details(n + 1, 2);
    std::vector<float> ref(n), out(n + 1);
    // Unaligned: from element 1 of every array.
    kernels::kernels_for<float>(Arch::scalar).angles(d.x.data() + 1, d.y.data() + 1, d.z.data() + 1, ref.data(), n);
    for (Arch arch : all_archs) {
        if (!arch_supported(arch)) continue;
        SCOPED_TRACE(arch_name(arch));
        for (int t = 0; t < 2; ++t) {  // both element types' tables carry the same float kernel
            const auto f = t == 0 ? kernels::kernels_for<float>(arch).angles : kernels::kernels_for<double>(arch).angles;
            f(d.x.data() + 1, d.y.data() + 1, d.z.data() + 1, out.data() + 1, n);
            for (std::size_t i = 0; i < n; ++i)
                EXPECT_NEAR(out[i + 1], ref[i], 4 * std::numeric_limits<float>::epsilon() * ref[i]) << i;
        }
    }
}

// n pairs of unit quaternions (interleaved w x y z) in T, the relative angles spread over
// [0, 360) degrees (both hemispheres), the first pairs adversarial: equal, opposite (the same
// rotation), tiny, 90 and 180 degrees apart.
template <class T>
struct Pairs {
    std::vector<T> a, b;
    std::vector<double> theta;  // 2 atan2(|v|, |w|) of conj(a) b, in double from the T values
};
template <class T>
Pairs<T> pairs(std::size_t n, unsigned seed) {
    Pairs<T> p;
    std::mt19937 rng(seed);
    std::normal_distribution<double> g;
    std::uniform_real_distribution<double> u(0, 2 * pi);
    const double special[] = {0, 2 * pi, 1e-6, pi / 2, pi, 3 * pi / 2};
    auto unit = [&](double q[4]) {
        double nrm = 0;
        for (int c = 0; c < 4; ++c) q[c] = g(rng), nrm += q[c] * q[c];
        for (int c = 0; c < 4; ++c) q[c] /= std::sqrt(nrm);
    };
    for (std::size_t i = 0; i < n; ++i) {
        double qa[4], ax[4], qb[4];
        unit(qa), unit(ax);
        const double t = i < std::size(special) ? special[i] : u(rng);  // b = a (cos t/2, sin t/2 axis)
        const double an = std::sqrt(ax[1] * ax[1] + ax[2] * ax[2] + ax[3] * ax[3]);
        const double r[4] = {std::cos(t / 2), std::sin(t / 2) * ax[1] / an, std::sin(t / 2) * ax[2] / an,
                             std::sin(t / 2) * ax[3] / an};
        qb[0] = qa[0] * r[0] - qa[1] * r[1] - qa[2] * r[2] - qa[3] * r[3];
        qb[1] = qa[0] * r[1] + qa[1] * r[0] + qa[2] * r[3] - qa[3] * r[2];
        qb[2] = qa[0] * r[2] - qa[1] * r[3] + qa[2] * r[0] + qa[3] * r[1];
        qb[3] = qa[0] * r[3] + qa[1] * r[2] - qa[2] * r[1] + qa[3] * r[0];
        double ea[4], eb[4];
        for (int c = 0; c < 4; ++c) ea[c] = double(T(qa[c])), eb[c] = double(T(qb[c]));
        for (int c = 0; c < 4; ++c) p.a.push_back(T(qa[c])), p.b.push_back(T(qb[c]));
        // conj(ea) eb, directly
        const double w = ea[0] * eb[0] + ea[1] * eb[1] + ea[2] * eb[2] + ea[3] * eb[3];
        const double x = ea[0] * eb[1] - ea[1] * eb[0] - ea[2] * eb[3] + ea[3] * eb[2];
        const double y = ea[0] * eb[2] + ea[1] * eb[3] - ea[2] * eb[0] - ea[3] * eb[1];
        const double z = ea[0] * eb[3] - ea[1] * eb[2] + ea[2] * eb[1] - ea[3] * eb[0];
        p.theta.push_back(2 * std::atan2(std::sqrt(x * x + y * y + z * z), std::abs(w)));
    }
    return p;
}

template <class T>
void rotation_change_against_exact() {
    const std::size_t n = 1001;
    const Pairs<T> p = pairs<T>(n, 3);
    double exact_sum = 0, exact_max = 0;
    for (double t : p.theta) exact_sum += t, exact_max = std::max(exact_max, t);
    // Element by element: the kernel on one pair at a time.
    for (std::size_t i = 0; i < n; ++i) {
        double s = -1, m = -1;
        kernels::kernels_for<T>(Arch::scalar).rotation_change(&p.a[4 * i], &p.b[4 * i], 1, s, m);
        EXPECT_NEAR(s, p.theta[i], 2e-7 * p.theta[i] + 1e-12) << i << ": " << p.theta[i] * 180 / pi << " deg";
        EXPECT_EQ(s, m) << i;
    }
    double s = -1, m = -1;
    kernels::kernels_for<T>(Arch::scalar).rotation_change(p.a.data(), p.b.data(), n, s, m);
    EXPECT_NEAR(s, exact_sum, 2e-7 * exact_sum);
    EXPECT_NEAR(m, exact_max, 2e-7 * exact_max);
    kernels::kernels_for<T>(Arch::scalar).rotation_change(p.a.data(), p.b.data(), 0, s, m);
    EXPECT_EQ(s, 0.0);
    EXPECT_EQ(m, 0.0);
}
TEST(RotationChange, ScalarAgainstTheExactAngleFloat) { rotation_change_against_exact<float>(); }
TEST(RotationChange, ScalarAgainstTheExactAngleDouble) { rotation_change_against_exact<double>(); }

template <class T>
void rotation_change_every_architecture() {
    const Pairs<T> p = pairs<T>(200, 4);
    // Counts that leave every vector width's tail non-empty, and from quaternion 1 on (unaligned).
    for (std::size_t n : {std::size_t(0), std::size_t(1), std::size_t(7), std::size_t(63), std::size_t(199)}) {
        double ref_sum, ref_max;
        kernels::kernels_for<T>(Arch::scalar).rotation_change(&p.a[4], &p.b[4], n, ref_sum, ref_max);
        for (Arch arch : all_archs) {
            if (!arch_supported(arch)) continue;
            double s = -1, m = -1;
            kernels::kernels_for<T>(arch).rotation_change(&p.a[4], &p.b[4], n, s, m);
            // Contraction into FMA changes the relative rotation's rounding: a few ulp of each angle,
            // and absolutely a few eps where the angle is rounding noise (b = -a); the sum's order
            // changes with the vector width.
            constexpr double eps = std::numeric_limits<double>::epsilon();
            EXPECT_NEAR(s, ref_sum, 8 * eps * (ref_sum * double(n + 1) + double(n))) << arch_name(arch) << " n " << n;
            EXPECT_NEAR(m, ref_max, 8 * eps * (ref_max + 1)) << arch_name(arch) << " n " << n;
        }
    }
}
TEST(RotationChange, EveryArchitectureAgainstTheScalarReferenceFloat) { rotation_change_every_architecture<float>(); }
TEST(RotationChange, EveryArchitectureAgainstTheScalarReferenceDouble) { rotation_change_every_architecture<double>(); }

}  // namespace
}  // namespace qlift
