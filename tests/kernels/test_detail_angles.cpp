// The detail-angle kernel (kernels/angles.hpp) the threshold rules and the noise estimate read:
// the scalar reference against the direct angle 2 atan2(|v|, |w|) (its series is within 0.1% up to
// 60 degrees, 0.8% at 90), every SIMD architecture against the scalar reference, unaligned and on adversarial
// details (the identity, 90 and 180 degrees, |v| rounded above 1, tiny angles).

#include <cmath>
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

}  // namespace
}  // namespace qlift
