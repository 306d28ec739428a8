// Multi-resolution editing (base/edit_gain.hpp, kernels/threshold.hpp gain_row, engine/transform/transform.hpp
// edit): the gain kernel against a direct axis-angle formula on every architecture (gain 1 bit for
// bit, gain 0 exactly the identity, clamps at 180 degrees counted), gain 0 equal to resetting the
// level, an edit undone by the inverse gains, and the same bits for any thread count.

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "engine/transform/transform.hpp"
#include "kernels/dispatch.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace qlift {
namespace {

constexpr double pi = 3.14159265358979323846;
using testing::at;
using testing::put;

// The slow formula: axis and angle by atan2 (of the shortest-arc representative), the angle
// scaled and clamped at pi, rebuilt by cos/sin, put back in d's hemisphere.
Quat<double> slow_gain(const Quat<double>& d, double g, bool& clamped) {
    const double s = d.w < 0 ? -1 : 1;
    const Quat<double> p = d * s;
    const double v = std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z);
    const double theta = 2 * std::atan2(v, p.w);
    clamped = v > 0 && g * theta > pi;
    if (v == 0) return d;
    return testing::axis_angle<double>(p.x, p.y, p.z, std::min(g * theta, pi)) * s;
}

template <class T>
void gain_kernel_against_slow_formula() {
    for (Arch arch : all_archs) {
        if (!arch_supported(arch)) continue;
        SCOPED_TRACE(arch_name(arch));
        const auto k = kernels::kernels_for<T>(arch);
        std::mt19937_64 rng(11);
        std::uniform_real_distribution<double> u(0, 1);
        const std::size_t lanes = 200;
        QuatPlanes<T> d(1, lanes), gains(1, lanes);  // gains: plane 0, padding lanes 1
        std::vector<Quat<double>> in(lanes);
        std::vector<double> g(lanes);
        for (std::size_t l = 0; l < lanes; ++l) {
            double angle = pi * u(rng);
            if (l % 7 == 3) angle = 1e-6;
            const double choices[] = {0.0, 1.0, 0.5, 1.5, 2.0, 3.0, 0.25 * u(rng), 1 + 4 * u(rng)};
            g[l] = choices[l % 8];
            Quat<double> q = testing::axis_angle<double>(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5, angle);
            if (l % 3 == 1) q = q * -1.0;
            if (l % 13 == 0) q = l % 2 ? Quat<double>{-1, 0, 0, 0} : Quat<double>{1, 0, 0, 0};
            in[l] = q;
            put(d, 0, l, q);
            gains.plane(0)[l] = T(g[l]);
        }
        const QuatPlanes<T> before = d.clone();
        const std::size_t count =
            k.gain({d.plane(0), d.plane(1), d.plane(2), d.plane(3)}, gains.plane(0), d.stride());
        const double tol = sizeof(T) == 4 ? 4e-6 : 1e-13;
        std::size_t expected = 0, ties = 0;
        for (std::size_t l = 0; l < lanes; ++l) {
            SCOPED_TRACE(l);
            const Quat<double> x = at(before, 0, l), got = at(d, 0, l);
            bool clamped = false;
            const Quat<double> want = slow_gain(x, g[l], clamped);
            const double theta = testing::rotation_distance(x, Quat<double>{1, 0, 0, 0});
            const bool tie = std::abs(g[l] * theta - pi) < 1e-4;  // either side of the clamp is right
            ties += tie;
            expected += clamped && !tie;
            if (g[l] == 1) {  // bit for bit
                for (std::size_t p = 0; p < 4; ++p) EXPECT_EQ(std::memcmp(d.plane(p) + l, before.plane(p) + l, sizeof(T)), 0);
                continue;
            }
            if (g[l] == 0) {  // exactly the identity reset_details writes
                EXPECT_EQ(got.w, 1.0);
                EXPECT_EQ(got.x, 0.0);
                EXPECT_EQ(got.y, 0.0);
                EXPECT_EQ(got.z, 0.0);
                continue;
            }
            if (tie) continue;
            EXPECT_TRUE(testing::same_rotation(got, want, tol));
            EXPECT_NEAR(got.w * got.w + got.x * got.x + got.y * got.y + got.z * got.z, 1.0, 8 * tol);
            // The hemisphere is kept (the sign of w decides the reconstructed sample's sign).
            if (std::abs(want.w) > 1e-3) {
                EXPECT_EQ(got.w < 0, want.w < 0);
            }
            if (clamped) {
                EXPECT_EQ(got.w, 0.0);
            }
        }
        EXPECT_GT(expected, 10u);
        EXPECT_GE(count, expected);
        EXPECT_LE(count, expected + ties);
    }
}
TEST(EditGain, KernelAgainstSlowAxisAngleFormulaFloat) { gain_kernel_against_slow_formula<float>(); }
TEST(EditGain, KernelAgainstSlowAxisAngleFormulaDouble) { gain_kernel_against_slow_formula<double>(); }

template <class T>
LevelGains<T> gains_of(int levels, std::size_t lanes, const std::vector<double>& g) {
    LevelGains<T> t(std::size_t(levels), lanes);
    for (std::size_t j = 0; j < g.size(); ++j)
        for (std::size_t l = 0; l < lanes; ++l) t.plane(0)[j * t.stride() + l] = T(g[j]);
    return t;
}

Exec on_threads(int n) {
    Exec e;
    e.threads = n;
    return e;
}

bool same_bits(const QuatPlanes<double>& a, const QuatPlanes<double>& b) {
    for (std::size_t p = 0; p < 4; ++p)
        if (std::memcmp(a.plane(p), b.plane(p), a.frames() * a.stride() * sizeof(double)) != 0) return false;
    return true;
}

TEST(Edit, GainZeroEqualsResettingTheLevels) {
    for (Scheme scheme : {Scheme::haar, Scheme::linear}) {
        SCOPED_TRACE(scheme_name(scheme));
        const QuatPlanes<double> x = testing::random_walk_planes<double>(301, 7, 4);
        QuatPlanes<double> e = x.clone(), z = x.clone();
        EXPECT_EQ(edit(e, scheme, 4, gains_of<double>(4, 7, {0, 0})), 0u);
        denoise(z, scheme, 4, 2);
        EXPECT_TRUE(same_bits(e, z));
    }
}

TEST(Edit, InverseGainsUndoAnEdit) {
    // forward(inverse(D)) = D to rounding (the lifting is a bijection), so editing by G and then by
    // 1 / G returns the signal while no detail is clamped.
    for (Scheme scheme : {Scheme::haar, Scheme::linear}) {
        SCOPED_TRACE(scheme_name(scheme));
        const QuatPlanes<double> x = testing::noisy_motion<double>(257, 5, 9, 0.0);
        QuatPlanes<double> e = x.clone();
        ASSERT_EQ(edit(e, scheme, 3, gains_of<double>(3, 5, {1.5, 0.5, 2})), 0u);
        double moved = 0;
        for (std::size_t f = 0; f < x.frames(); ++f)
            for (std::size_t l = 0; l < 5; ++l) moved = std::max(moved, testing::rotation_distance(at(e, f, l), at(x, f, l)));
        EXPECT_GT(moved, 1e-3);  // the edit did something
        ASSERT_EQ(edit(e, scheme, 3, gains_of<double>(3, 5, {1 / 1.5, 2, 0.5})), 0u);
        for (std::size_t f = 0; f < x.frames(); ++f)
            for (std::size_t l = 0; l < 5; ++l) EXPECT_TRUE(testing::same_rotation(at(e, f, l), at(x, f, l), 1e-10));
    }
}

TEST(Edit, BitwiseForAnyThreadCountAndClampsCounted) {
    for (Scheme scheme : {Scheme::haar, Scheme::linear}) {
        SCOPED_TRACE(scheme_name(scheme));
        const QuatPlanes<double> x = testing::random_walk_planes<double>(4099, 70, 3);
        const LevelGains<double> g = gains_of<double>(3, 70, {40, 0.3, 2.5});
        QuatPlanes<double> one = x.clone();
        const std::size_t c1 = edit(one, scheme, 3, g, on_threads(1));
        EXPECT_GT(c1, 0u);
        for (int threads : {2, 3}) {
            QuatPlanes<double> r = x.clone();
            EXPECT_EQ(edit(r, scheme, 3, g, on_threads(threads)), c1);
            EXPECT_TRUE(same_bits(one, r)) << threads << " threads";
        }
    }
}

TEST(Edit, OneWavefrontIsTheThreeStepsBitForBit) {
    // edit() scales the details in the round trip's hook: bitwise forward, scale_details, inverse.
    for (Scheme scheme : {Scheme::haar, Scheme::linear})
        for (int threads : {1, 3}) {
            SCOPED_TRACE(std::string(scheme_name(scheme)) + " " + std::to_string(threads));
            const QuatPlanes<double> x = testing::random_walk_planes<double>(2050, 40, 6);
            const LevelGains<double> g = gains_of<double>(3, 40, {1.7, 0.6, 30});
            QuatPlanes<double> fused = x.clone(), steps = x.clone();
            const std::size_t c = edit(fused, scheme, 4, g, on_threads(threads));
            forward(steps, scheme, 4, on_threads(threads));
            EXPECT_EQ(scale_details(steps, g, on_threads(threads)), c);
            inverse(steps, scheme, 4, on_threads(threads));
            EXPECT_TRUE(same_bits(fused, steps));
            EXPECT_GT(c, 0u);
        }
}

TEST(Edit, BadArgumentsAreRefused) {
    QuatPlanes<double> q = testing::random_walk_planes<double>(16, 2, 1);
    EXPECT_THROW(edit(q, Scheme::haar, 2, gains_of<double>(3, 2, {1, 1, 2})), TransformError);
    EXPECT_THROW(edit(q, Scheme::haar, 9, gains_of<double>(1, 2, {2})), TransformError);
    EXPECT_THROW(check_gains({1, -0.5}, 2), OptionError);
    EXPECT_THROW(check_gains({1, std::nan("")}, 2), OptionError);
    EXPECT_THROW(check_gains({1, 1, 2}, 2), OptionError);
    EXPECT_NO_THROW(check_gains({0, 1, 3.5}, 3));
}

}  // namespace
}  // namespace qlift
