// Threshold denoising (kernels/threshold.hpp, engine/denoise/denoise.hpp): the threshold kernel against a
// direct axis-angle formula on every architecture, the limits tau = 0 and tau = infinity, the
// rules, the rotation mean, and determinism across threads and architectures.

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "engine/denoise/denoise.hpp"
#include "engine/transform/transform.hpp"
#include "kernels/dispatch.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace qlift {
namespace {

constexpr double pi = 3.14159265358979323846;
using testing::at;
using testing::put;

// The slow formula: axis and angle by atan2 (of the shortest-arc representative), the angle
// shrunk (soft) or the detail kept or dropped (hard), rebuilt by cos/sin.
Quat<double> slow_threshold(const Quat<double>& d, double tau, bool soft) {
    const Quat<double> p = d.w < 0 ? d * -1.0 : d;
    const double v = std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z);
    const double theta = 2 * std::atan2(v, p.w);
    if (theta < tau || (soft && theta <= tau)) return {1, 0, 0, 0};
    if (!soft || v == 0) return p;
    return testing::axis_angle<double>(p.x, p.y, p.z, theta - tau);
}

template <class T>
void kernel_against_slow_formula() {
    for (Arch arch : all_archs) {
        if (!arch_supported(arch)) continue;
        SCOPED_TRACE(arch_name(arch));
        const auto k = kernels::kernels_for<T>(arch);
        std::mt19937_64 rng(5);
        std::uniform_real_distribution<double> u(0, 1);
        const std::size_t lanes = 96;
        for (bool soft : {false, true}) {
            QuatPlanes<T> d(1, lanes), taus(2, lanes);
            std::vector<Quat<double>> in(lanes);
            std::vector<double> tau(taus.stride(), 0.0);
            for (std::size_t l = 0; l < taus.stride(); ++l) {
                // Angles over (0, pi], some tiny, some at tau; thresholds 0 .. pi and beyond.
                double angle = pi * u(rng);
                if (l % 7 == 3) angle = 1e-6;
                tau[l] = l % 5 == 0 ? 0.0 : (l % 11 == 0 ? 1e30 : pi * u(rng) * 0.5);
                Quat<double> q = testing::axis_angle<double>(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5, angle);
                if (l % 3 == 1) q = q * -1.0;
                if (l % 13 == 0) q = {1, 0, 0, 0};
                if (l < lanes) in[l] = q, put(d, 0, l, q);
                const bool all = !(tau[l] < pi);
                taus.plane(0)[l] = all ? T(0) : T(std::cos(tau[l] / 2));
                taus.plane(1)[l] = all ? T(1) : T(std::sin(tau[l] / 2));
            }
            QuatPlanes<T> before = d.clone();
            k.threshold(soft ? kernels::ThresholdKind::soft : kernels::ThresholdKind::hard,
                        {d.plane(0), d.plane(1), d.plane(2), d.plane(3)}, taus.plane(0), taus.plane(1), d.stride());
            const double tol = sizeof(T) == 4 ? 2e-6 : 1e-13;
            for (std::size_t l = 0; l < lanes; ++l) {
                SCOPED_TRACE(l);
                const Quat<double> got = at(d, 0, l);
                // Near theta = tau (within rounding) either side is right.
                const double theta = testing::rotation_distance(in[l], Quat<double>{1, 0, 0, 0});
                if (std::abs(theta - tau[l]) < 1e-5) continue;
                EXPECT_TRUE(testing::same_rotation(got, slow_threshold(at(before, 0, l), tau[l], soft), tol));
                EXPECT_NEAR(got.w * got.w + got.x * got.x + got.y * got.y + got.z * got.z, 1.0, 8 * tol);
                if (tau[l] == 0) {  // tau = 0: the detail bit for bit
                    for (std::size_t p = 0; p < 4; ++p)
                        EXPECT_EQ(std::memcmp(d.plane(p) + l, before.plane(p) + l, sizeof(T)), 0);
                }
                if (!(tau[l] < pi)) {  // tau = infinity: the identity, exactly as reset_details writes it
                    EXPECT_EQ(got.w, 1.0);
                    EXPECT_EQ(got.x, 0.0);
                    EXPECT_EQ(got.y, 0.0);
                    EXPECT_EQ(got.z, 0.0);
                }
            }
        }
    }
}
TEST(Threshold, KernelAgainstSlowAxisAngleFormulaFloat) { kernel_against_slow_formula<float>(); }
TEST(Threshold, KernelAgainstSlowAxisAngleFormulaDouble) { kernel_against_slow_formula<double>(); }

template <class T>
QuatPlanes<T> noisy_motion(std::size_t frames, std::size_t lanes, double sigma, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0.0, sigma);
    QuatPlanes<T> q(frames, lanes);
    for (std::size_t l = 0; l < lanes; ++l) {
        const Quat<double> base = testing::random_rotation<double>(rng);
        for (std::size_t f = 0; f < frames; ++f) {
            const Quat<double> motion = testing::axis_angle<double>(1, double(l % 3), 0.5, 1.5 * std::sin(double(f) * 0.03 + double(l)));
            const double nx = g(rng), ny = g(rng), nz = g(rng), t = std::sqrt(nx * nx + ny * ny + nz * nz);
            const Quat<double> n = t > 0 ? testing::axis_angle<double>(nx, ny, nz, t) : Quat<double>{1, 0, 0, 0};
            put(q, f, l, base * motion * n);
        }
    }
    renormalize(q);
    return q;
}

template <class T>
double mean_error(const QuatPlanes<T>& a, const QuatPlanes<T>& b) {
    double s = 0;
    for (std::size_t f = 0; f < a.frames(); ++f)
        for (std::size_t l = 0; l < a.lanes(); ++l) s += testing::rotation_distance(at(a, f, l), at(b, f, l));
    return s / double(a.frames() * a.lanes());
}

TEST(Denoise, ZeroThresholdReproducesTheInput) {
    for (Scheme scheme : {Scheme::haar, Scheme::linear})
        for (std::size_t frames : {2u, 3u, 17u, 200u}) {
            SCOPED_TRACE(std::string(scheme_name(scheme)) + " frames " + std::to_string(frames));
            QuatPlanes<double> q = noisy_motion<double>(frames, 5, 0.02, 3);
            const QuatPlanes<double> in = q.clone();
            ThresholdOptions o;
            o.rule = ThresholdRule::fixed, o.tau = 0;
            for (int shifts : {1, 2}) {
                QuatPlanes<double> r = q.clone();
                o.shifts = shifts;
                threshold_denoise(r, scheme, 1, o);
                for (std::size_t f = 0; f < frames; ++f)
                    for (std::size_t l = 0; l < 5; ++l) EXPECT_TRUE(testing::same_rotation(at(r, f, l), at(in, f, l), 1e-12));
            }
        }
}

TEST(Denoise, InfiniteThresholdEqualsZeroing) {
    // Haar: the groups of 2^L frames are independent, and the point-reflected ends add whole groups,
    // so tau = infinity is the paper's zeroing of every level, frame for frame.
    const std::size_t frames = 256;
    QuatPlanes<double> q = noisy_motion<double>(frames, 6, 0.03, 9);
    for (int levels : {1, 3}) {
        QuatPlanes<double> zeroed = q.clone(), thresholded = q.clone();
        denoise(zeroed, Scheme::haar, levels, levels);
        ThresholdOptions o;
        o.rule = ThresholdRule::fixed, o.tau = std::numeric_limits<double>::infinity(), o.shifts = 1;
        threshold_denoise(thresholded, Scheme::haar, levels, o);
        for (std::size_t f = 0; f < frames; ++f)
            for (std::size_t l = 0; l < 6; ++l)
                EXPECT_TRUE(testing::same_rotation(at(thresholded, f, l), at(zeroed, f, l), 1e-12)) << f;
    }
    // Linear: the same away from the ends (which the extension changes on purpose).
    for (int levels : {1, 2}) {
        QuatPlanes<double> zeroed = q.clone(), thresholded = q.clone();
        denoise(zeroed, Scheme::linear, levels, levels);
        ThresholdOptions o;
        o.rule = ThresholdRule::fixed, o.tau = 1e9, o.shifts = 1;
        threshold_denoise(thresholded, Scheme::linear, levels, o);
        const std::size_t margin = std::size_t(4) << levels;
        for (std::size_t f = margin; f < frames - margin; ++f)
            for (std::size_t l = 0; l < 6; ++l)
                EXPECT_TRUE(testing::same_rotation(at(thresholded, f, l), at(zeroed, f, l), 1e-9)) << f;
    }
}

TEST(Denoise, RotationMeanOfIdenticalInputsIsTheInputAndSignInvariant) {
    QuatPlanes<float> a = noisy_motion<float>(9, 20, 0.5, 1), ref = noisy_motion<float>(9, 20, 0.5, 2);
    for (std::size_t n : {1u, 2u, 3u, 7u}) {
        std::vector<const QuatPlanes<float>*> same(n, &a);
        const QuatPlanes<float> m = rotation_mean(same, ref);
        for (std::size_t f = 0; f < 9; ++f)
            for (std::size_t l = 0; l < 20; ++l) EXPECT_TRUE(testing::same_rotation(at(m, f, l), at(a, f, l), 3e-7));
    }
    // Flipping the sign of an input changes nothing, bit for bit.
    QuatPlanes<float> b = noisy_motion<float>(9, 20, 0.1, 1), flipped = b.clone();
    for (std::size_t p = 0; p < 4; ++p)
        for (std::size_t i = 0; i < 9 * flipped.stride(); i += 2) flipped.plane(p)[i] = -flipped.plane(p)[i];
    const QuatPlanes<float> m1 = rotation_mean<float>({&a, &b}, ref), m2 = rotation_mean<float>({&a, &flipped}, ref);
    for (std::size_t p = 0; p < 4; ++p) EXPECT_EQ(std::memcmp(m1.plane(p), m2.plane(p), 9 * m1.stride() * sizeof(float)), 0);
    // The mean of a rotation and its turn by 2 t about an axis is its turn by t.
    QuatPlanes<double> x(1, 1), y(1, 1), r(1, 1);
    const Quat<double> base = testing::axis_angle<double>(1, 2, 3, 0.7), turn = testing::axis_angle<double>(0, 1, 0, 0.4);
    put(x, 0, 0, base), put(y, 0, 0, base * turn * -1.0), put(r, 0, 0, base);
    const QuatPlanes<double> mid = rotation_mean<double>({&x, &y}, r);
    EXPECT_TRUE(testing::same_rotation(at(mid, 0, 0), base * testing::axis_angle<double>(0, 1, 0, 0.2), 1e-12));
}

TEST(Denoise, RulesReduceTheErrorOnNoisySmoothMotion) {
    const double sigma = 2 * pi / 180;
    const QuatPlanes<float> noisy = noisy_motion<float>(1024, 8, sigma, 21), clean = noisy_motion<float>(1024, 8, 0, 21);
    const double before = mean_error(noisy, clean);
    for (ThresholdRule rule : {ThresholdRule::universal, ThresholdRule::sure, ThresholdRule::bayes})
        for (Scheme scheme : {Scheme::haar, Scheme::linear}) {
            SCOPED_TRACE(std::string(threshold_rule_name(rule)) + " " + std::string(scheme_name(scheme)));
            QuatPlanes<float> q = noisy.clone();
            ThresholdOptions o;
            o.rule = rule, o.shifts = 4;
            threshold_denoise(q, scheme, 5, o);
            EXPECT_LT(mean_error(q, clean), (rule == ThresholdRule::universal ? 0.75 : 0.6) * before);
        }
}

TEST(Denoise, SureRuleAgainstBruteForceRisk) {
    // SURE of the 3-D soft threshold minimized by brute force over a fine grid, directly.
    std::mt19937_64 rng(4);
    std::normal_distribution<double> g;
    std::vector<double> r;
    for (int i = 0; i < 3000; ++i) {
        const double sx = i % 10 == 0 ? 6 : 0;  // a sparse signal
        const double x = g(rng) + sx, y = g(rng), z = g(rng);
        r.push_back(std::sqrt(x * x + y * y + z * z));
    }
    auto risk = [&](double t) {
        double s = 0;
        for (double v : r) s += v <= t ? v * v - 3 : t * t + 3 - 4 * t / v;
        return s;
    };
    double best_t = 0, best = risk(0);
    for (double t = 0; t <= 8; t += 1.0 / 16)
        if (risk(t) < best) best = risk(t), best_t = t;
    std::vector<double> angles = r;
    EXPECT_NEAR(rule_threshold(ThresholdRule::sure, angles, 1.0), best_t, 1e-9);
    // Scaling the data and sigma together scales tau.
    for (double& a : angles) a *= 0.01;
    EXPECT_NEAR(rule_threshold(ThresholdRule::sure, angles, 0.01), 0.01 * best_t, 1e-11);
    // Universal and Bayes in closed form.
    std::vector<double> u(100, 1.0);
    EXPECT_NEAR(rule_threshold(ThresholdRule::universal, u, 0.5), 0.5 * std::sqrt(2 * std::log(100.0)), 1e-12);
    std::vector<double> b(100, 2.0);  // mean(theta^2) / 3 = 4/3, sigma 1: sigma_x^2 = 1/3
    EXPECT_NEAR(rule_threshold(ThresholdRule::bayes, b, 1.0), std::sqrt(3.0), 1e-12);
}

TEST(Denoise, BitwiseForAnyThreadCountAndCloseAcrossArchitectures) {
    for (Scheme scheme : {Scheme::haar, Scheme::linear}) {
        const QuatPlanes<float> noisy = noisy_motion<float>(400, 70, 0.03, 5);  // 70 lanes: two blocks, one partial
        const ThresholdOptions o = default_threshold_options();
        QuatPlanes<float> one = noisy.clone();
        threshold_denoise(one, scheme, 4, o, Exec{Arch::scalar, 1});
        for (Arch arch : all_archs) {
            if (!arch_supported(arch)) continue;
            QuatPlanes<float> a = noisy.clone(), b = noisy.clone();
            threshold_denoise(a, scheme, 4, o, Exec{arch, 1});
            threshold_denoise(b, scheme, 4, o, Exec{arch, 3});
            for (std::size_t p = 0; p < 4; ++p)
                EXPECT_EQ(std::memcmp(a.plane(p), b.plane(p), a.frames() * a.stride() * sizeof(float)), 0) << arch_name(arch);
            // Against the scalar reference: rounding (FMA, the reciprocal square root), which can move
            // a SURE threshold to the next step of its grid (sigma / 16) for a joint and level: a
            // change far below the noise (here 0.03 rad per axis).
            EXPECT_LT(mean_error(a, one), 2e-4) << arch_name(arch);
        }
    }
}

TEST(Denoise, BadArgumentsAreRefused) {
    QuatPlanes<float> q = noisy_motion<float>(64, 2, 0.01, 1);
    ThresholdOptions o;
    o.shifts = 9;
    EXPECT_THROW(threshold_denoise(q, Scheme::haar, 3, o), TransformError);
    o.shifts = 0;
    EXPECT_THROW(threshold_denoise(q, Scheme::haar, 3, o), TransformError);
    o.shifts = 1, o.rule = ThresholdRule::fixed, o.tau = -1;
    EXPECT_THROW(threshold_denoise(q, Scheme::haar, 3, o), TransformError);
    o.tau = std::nan("");
    EXPECT_THROW(threshold_denoise(q, Scheme::haar, 3, o), TransformError);
    o.tau = 0;
    EXPECT_THROW(threshold_denoise(q, Scheme::haar, 7, o), TransformError);
}

}  // namespace
}  // namespace qlift
