// Algebra identities and interpolation properties of base/quat.hpp, in float and double.
// Expected values come from closed forms (axis-angle constructions, known products), never
// from the functions under test.

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "base/quat.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace qlift {
namespace {

using testing::axis_angle;
using testing::component_distance;
using testing::random_rotation;
using testing::rotation_distance;
using testing::same_rotation;
using testing::to_double;

constexpr double pi = std::numbers::pi;

template <class T>
class QuatAlgebra : public ::testing::Test {
protected:
    // Tolerances scale with the type's epsilon.
    static constexpr double eps = std::numeric_limits<T>::epsilon();
    static constexpr double tol = 64 * eps;
    std::mt19937_64 rng{20261213};
};
using Precisions = ::testing::Types<float, double>;
TYPED_TEST_SUITE(QuatAlgebra, Precisions);

TYPED_TEST(QuatAlgebra, UnitProductsFollowHamilton) {
    using Q = Quat<TypeParam>;
    const Q one{1, 0, 0, 0}, i{0, 1, 0, 0}, j{0, 0, 1, 0}, k{0, 0, 0, 1};
    const auto equal = [](const Q& a, const Q& b) { return component_distance(a, b) == 0; };
    EXPECT_TRUE(equal(i * j, k));
    EXPECT_TRUE(equal(j * k, i));
    EXPECT_TRUE(equal(k * i, j));
    EXPECT_TRUE(equal(j * i, Q{0, 0, 0, -1}));
    EXPECT_TRUE(equal(i * i, Q{-1, 0, 0, 0}));
    EXPECT_TRUE(equal(i * j * k, Q{-1, 0, 0, 0}));
    EXPECT_TRUE(equal(one * i, i));
}

TYPED_TEST(QuatAlgebra, ProductComposesRotations) {
    // Rotations about one axis add their angles.
    const auto a = axis_angle<TypeParam>(1, 2, 3, 0.3), b = axis_angle<TypeParam>(1, 2, 3, 0.9);
    EXPECT_TRUE(same_rotation(to_double(a * b), to_double(axis_angle<TypeParam>(1, 2, 3, 1.2)), this->tol));
    for (int n = 0; n < 200; ++n) {
        const auto p = random_rotation<TypeParam>(this->rng), q = random_rotation<TypeParam>(this->rng),
                   r = random_rotation<TypeParam>(this->rng);
        EXPECT_LE(component_distance((p * q) * r, p * (q * r)), this->tol);
        EXPECT_LE(std::abs(double(norm(p * q)) - 1), this->tol);
        EXPECT_LE(component_distance(conj(p * q), conj(q) * conj(p)), this->tol);
        EXPECT_LE(component_distance(conj_mul(p, q), conj(p) * q), 0.0);
        EXPECT_LE(component_distance(mul_conj(p, q), p * conj(q)), 0.0);
    }
}

TYPED_TEST(QuatAlgebra, InverseOfNonUnit) {
    const Quat<TypeParam> q{TypeParam(0.5), TypeParam(-1.5), TypeParam(2), TypeParam(0.25)};
    EXPECT_LE(component_distance(q * inverse(q), identity<TypeParam>()), this->tol);
    EXPECT_LE(component_distance(inverse(q) * q, identity<TypeParam>()), this->tol);
    EXPECT_NEAR(double(norm2(q)), 0.25 + 2.25 + 4 + 0.0625, this->tol * 8);
    EXPECT_NEAR(double(norm(normalize(q))), 1.0, this->tol);
}

TYPED_TEST(QuatAlgebra, ExpAndLogOfKnownValues) {
    using T = TypeParam;
    // exp of a pure quaternion (0, theta u) is (cos theta, sin theta u).
    const Quat<T> e = exp(Quat<T>{0, T(0.6), T(0), T(0.8)});
    EXPECT_NEAR(double(e.w), std::cos(1.0), this->tol);
    EXPECT_NEAR(double(e.x), 0.6 * std::sin(1.0), this->tol);
    EXPECT_NEAR(double(e.z), 0.8 * std::sin(1.0), this->tol);
    // exp(w) scales by e^w.
    const Quat<T> s = exp(Quat<T>{T(0.5), 0, 0, 0});
    EXPECT_NEAR(double(s.w), std::exp(0.5), this->tol * 2);
    // log of (cos a, sin a u) is (0, a u); log|q| appears in w.
    const Quat<T> l = log(Quat<T>{T(2 * std::cos(0.7)), 0, T(2 * std::sin(0.7)), 0});
    EXPECT_NEAR(double(l.w), std::log(2.0), this->tol);
    EXPECT_NEAR(double(l.y), 0.7, this->tol);
    // The identity and tiny rotations: no NaN, exact limits.
    const Quat<T> l0 = log(identity<T>());
    EXPECT_EQ(l0.w, T(0));
    EXPECT_EQ(l0.x, T(0));
    const Quat<T> tiny = log(Quat<T>{1, T(1e-20), 0, 0});
    EXPECT_NEAR(double(tiny.x), 1e-20, 1e-20 * this->tol);
}

TYPED_TEST(QuatAlgebra, ExpInvertsLog) {
    for (int n = 0; n < 200; ++n) {
        auto q = random_rotation<TypeParam>(this->rng) * TypeParam(0.3 + n * 0.01);  // non-unit too
        EXPECT_LE(component_distance(exp(log(q)), q), this->tol * (1 + double(norm(q))));
    }
}

TYPED_TEST(QuatAlgebra, PowerActsOnTheRotation) {
    using T = TypeParam;
    for (double angle : {0.0, 1e-9, 0.4, 2.0, 3.0, pi}) {
        const auto q = axis_angle<T>(0.3, -1, 0.5, angle);
        for (double t : {-1.0, -0.5, 0.0, 0.25, 0.5, 1.0, 2.0}) {
            // The shortest-arc angle of q is min(angle, 2pi - angle) = angle here.
            const auto expected = axis_angle<T>(0.3, -1, 0.5, t * angle);
            EXPECT_TRUE(same_rotation(to_double(pow(q, T(t))), to_double(expected), this->tol))
                << "angle " << angle << " t " << t;
            // q and -q are one rotation: their powers agree.
            EXPECT_TRUE(same_rotation(to_double(pow(q * T(-1), T(t))), to_double(expected), this->tol));
        }
    }
    // A rotation by 300 degrees is -60 degrees: its half is -30, not 150.
    const auto big = axis_angle<T>(0, 0, 1, 5 * pi / 3);
    EXPECT_TRUE(same_rotation(to_double(pow(big, T(0.5))), to_double(axis_angle<T>(0, 0, 1, -pi / 6)), this->tol));
}

TYPED_TEST(QuatAlgebra, RobustAngleIsPreciseNearZeroAndInvariant) {
    using T = TypeParam;
    const auto a = random_rotation<T>(this->rng);
    for (double angle : {1e-7, 1e-3, 0.5, 3.0}) {
        const auto b = a * axis_angle<T>(1, 1, 0, angle);
        const double tol = this->tol * std::max(1.0, angle) + (sizeof(T) == 4 ? 2e-7 : 1e-15);
        EXPECT_NEAR(double(angle_between(a, b)), angle, tol);
        EXPECT_NEAR(double(angle_between(a * T(-1), b)), angle, tol);     // sign
        EXPECT_NEAR(double(angle_between(a * T(3), b * T(0.5))), angle, tol);  // norm
    }
    EXPECT_LE(double(angle_between(a, a)), 4 * this->eps);
}

TYPED_TEST(QuatAlgebra, SlerpEndpointsAndConstantSpeed) {
    using T = TypeParam;
    for (int n = 0; n < 100; ++n) {
        const auto a = random_rotation<T>(this->rng), b = random_rotation<T>(this->rng);
        EXPECT_TRUE(same_rotation(to_double(slerp(a, b, T(0))), to_double(a), this->tol));
        EXPECT_TRUE(same_rotation(to_double(slerp(a, b, T(1))), to_double(b), this->tol));
        const double total = rotation_distance(a, b);
        for (double t : {0.1, 0.25, 0.5, 0.8}) {
            const auto s = slerp(a, b, T(t));
            EXPECT_NEAR(rotation_distance(a, s), t * total, this->tol * 4);
            EXPECT_NEAR(rotation_distance(s, b), (1 - t) * total, this->tol * 4);
            EXPECT_NEAR(double(norm(s)), 1.0, this->tol);
        }
    }
}

TYPED_TEST(QuatAlgebra, SlerpIsNanFreeOnDegenerateInputs) {
    using T = TypeParam;
    const auto a = random_rotation<T>(this->rng);
    const auto near = a * axis_angle<T>(0, 1, 0, 1e-8);
    for (double t : {0.0, 0.3, 0.5, 1.0, 2.0}) {
        for (const auto& b : {a, a * T(-1), near, near * T(-1)}) {
            const auto s = slerp(a, b, T(t));
            ASSERT_FALSE(std::isnan(double(s.w)) || std::isnan(double(s.x)) || std::isnan(double(s.y)) ||
                         std::isnan(double(s.z)));
            EXPECT_NEAR(rotation_distance(a, s), t * rotation_distance(a, b), this->tol);
        }
    }
}

TYPED_TEST(QuatAlgebra, SlerpTakesTheShortestArc) {
    using T = TypeParam;
    const auto a = identity<T>(), b = axis_angle<T>(1, 0, 0, 4.0);  // 4 rad one way = 2pi-4 the other
    const auto expected = axis_angle<T>(1, 0, 0, -(2 * pi - 4.0) / 2);
    EXPECT_TRUE(same_rotation(to_double(slerp(a, b, T(0.5))), to_double(expected), this->tol));
}

TYPED_TEST(QuatAlgebra, LerpEndpointsUnitAndShortArc) {
    using T = TypeParam;
    for (int n = 0; n < 50; ++n) {
        const auto a = random_rotation<T>(this->rng), b = random_rotation<T>(this->rng);
        EXPECT_TRUE(same_rotation(to_double(lerp(a, b, T(0))), to_double(a), this->tol));
        EXPECT_TRUE(same_rotation(to_double(lerp(a, b, T(1))), to_double(b), this->tol));
        const auto h = lerp(a, b, T(0.5));
        EXPECT_NEAR(double(norm(h)), 1.0, this->tol);
        // At t = 1/2, the normalized chord midpoint is the geodesic midpoint.
        EXPECT_TRUE(same_rotation(to_double(h), to_double(slerp(a, b, T(0.5))), this->tol * 4));
    }
}

TYPED_TEST(QuatAlgebra, SquadAndBezierPassThroughTheirKeys) {
    using T = TypeParam;
    for (int n = 0; n < 50; ++n) {
        Quat<T> q[4];
        for (auto& k : q) k = random_rotation<T>(this->rng);
        const auto s1 = squad_control(q[0], q[1], q[2]), s2 = squad_control(q[1], q[2], q[3]);
        for (auto f : {squad<T>, bezier<T>}) {
            EXPECT_TRUE(same_rotation(to_double(f(q[1], q[2], s1, s2, T(0))), to_double(q[1]), this->tol));
            EXPECT_TRUE(same_rotation(to_double(f(q[1], q[2], s1, s2, T(1))), to_double(q[2]), this->tol * 4));
            EXPECT_NEAR(double(norm(f(q[1], q[2], s1, s2, T(0.4)))), 1.0, this->tol * 4);
        }
    }
}

TYPED_TEST(QuatAlgebra, SquadReproducesUniformRotation) {
    using T = TypeParam;
    // Keys of a uniform rotation about one axis: log(q^-1 next) = -log(q^-1 prev), so every
    // control point equals its key. Squad then follows the rotation at constant speed; the
    // Bezier curve with controls (q1, q1, q2, q2) on one great circle moves by the Bernstein
    // weights of those positions, 3h^2 - 2h^3 of the way.
    Quat<T> q[4];
    for (int k = 0; k < 4; ++k) q[k] = axis_angle<T>(2, -1, 1, 0.35 * k);
    const auto s1 = squad_control(q[0], q[1], q[2]), s2 = squad_control(q[1], q[2], q[3]);
    EXPECT_TRUE(same_rotation(to_double(s1), to_double(q[1]), this->tol));
    for (double h : {0.25, 0.5, 0.75}) {
        const auto uniform = to_double(axis_angle<T>(2, -1, 1, 0.35 * (1 + h)));
        EXPECT_TRUE(same_rotation(to_double(squad(q[1], q[2], s1, s2, T(h))), uniform, this->tol * 4));
        const auto eased = to_double(axis_angle<T>(2, -1, 1, 0.35 * (1 + 3 * h * h - 2 * h * h * h)));
        EXPECT_TRUE(same_rotation(to_double(bezier(q[1], q[2], s1, s2, T(h))), eased, this->tol * 4));
    }
}

// The kernels' closed forms against the general (transcendental) formulas.
TYPED_TEST(QuatAlgebra, ClosedFormsMatchGeneralFormulas) {
    using T = TypeParam;
    for (int n = 0; n < 500; ++n) {
        const auto a = random_rotation<T>(this->rng);
        const auto b = n % 5 == 0 ? a * T(-1) : n % 5 == 1 ? a * axis_angle<T>(1, 0, 0, 1e-6) : random_rotation<T>(this->rng);
        EXPECT_TRUE(same_rotation(to_double(midpoint(a, b)), to_double(slerp(a, b, T(0.5))), this->tol));
        EXPECT_TRUE(same_rotation(to_double(half_rotation(b)), to_double(pow(b, T(0.5))), this->tol));
        const auto half_mid = half_of_midpoint(a, b);
        EXPECT_TRUE(same_rotation(to_double(half_mid), to_double(pow(slerp(a, b, T(0.5)), T(0.5))), this->tol));
        EXPECT_GE(double(half_mid.w), 0.0);
        EXPECT_NEAR(double(norm(half_mid)), 1.0, this->tol);
        const auto m = midpoint(a, b);
        EXPECT_TRUE(same_rotation(to_double(reflect_through(b, m)), to_double(slerp(b, m, T(2))), this->tol * 2));
        // The sign factor makes the reflection return a itself, not only a's rotation.
        EXPECT_LE(component_distance(reflect_through(b, m), a), this->tol * 2);
    }
}

}  // namespace
}  // namespace qlift
