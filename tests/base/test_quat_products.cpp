// The lifting kernels' fused products of base/quat.hpp (mul_half_of_sum, mul_conj_half_of_sum,
// conj_mul_normalized, mul_normalized) against the products they stand for, formed step by step
// in double from the general formulas: pow(normalize(a + s·b), 1/2) for the half rotation,
// u / |u| for the normalization. Compared component by component (the transforms depend on the
// sign, not only the rotation), in float and double, on random and adversarial inputs.

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "base/quat.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace qlift {
namespace {

using testing::axis_angle;
using testing::component_distance;
using testing::random_rotation;
using testing::to_double;

template <class T>
Quat<T> from_double(const Quat<double>& q) {
    return {T(q.w), T(q.x), T(q.y), T(q.z)};
}

// Pairs (a, b) of unit quaternions: random, equal, antipodal, nearly identical, a quarter turn
// apart with a + b on w = 0, nearly orthogonal (g ~ 1e-6), and ones whose sum has w < 0.
std::vector<std::pair<Quat<double>, Quat<double>>> pairs(std::mt19937_64& rng) {
    std::vector<std::pair<Quat<double>, Quat<double>>> out;
    for (int n = 0; n < 300; ++n) {
        const Quat<double> a = random_rotation<double>(rng);
        Quat<double> b = random_rotation<double>(rng);
        switch (n % 7) {
        case 1: b = a; break;
        case 2: b = a * -1.0; break;
        case 3: b = a * axis_angle<double>(1, 2, 3, 1e-6); break;
        case 4: out.push_back({{0, 1, 0, 0}, {0, 0, 1, 0}}); continue;
        case 5: b = a * Quat<double>{1e-6, 1, 0, 0}; b = normalize(b); break;
        case 6: out.push_back({{-0.6, 0.8, 0, 0}, {-0.28, 0, 0.96, 0}}); continue;
        }
        out.push_back({a, b});
    }
    return out;
}

template <class T>
class QuatProducts : public ::testing::Test {
protected:
    static constexpr double tol = 16 * std::numeric_limits<T>::epsilon();
    std::mt19937_64 rng{20261216};
};
using Precisions = ::testing::Types<float, double>;
TYPED_TEST_SUITE(QuatProducts, Precisions);

TYPED_TEST(QuatProducts, HalfOfSumProductsAreTheProductsWithTheHalfRotation) {
    using T = TypeParam;
    for (const auto& [ad, bd] : pairs(this->rng)) {
        const Quat<T> a = from_double<T>(ad), b = from_double<T>(bd);
        const Quat<T> e = random_rotation<T>(this->rng);
        for (T s : {T(1), T(-1)}) {
            const Quat<double> u = to_double(a) + to_double(b) * double(s);
            if (norm(u) < 1e-3) continue;  // a = -s·b: no half rotation (the kernels' s never gives it)
            const Quat<double> h = pow(normalize(u), 0.5);  // the general power, on the shortest arc
            const Quat<T> c = mul_half_of_sum(e, a, b, s);
            // |u| small makes the half rotation sensitive to the rounding of a and b themselves.
            const double tol = this->tol * (1 + 4 / norm(u));
            EXPECT_LE(component_distance(to_double(c), to_double(e) * h), tol) << "s " << s;
            EXPECT_LE(component_distance(to_double(mul_conj_half_of_sum(e, a, b, s)), mul_conj(to_double(e), h)), tol);
            // The undo: c·conj(h) restores e.
            EXPECT_LE(component_distance(mul_conj_half_of_sum(c, a, b, s), e), 2 * tol);
            // And the same as the unfused form of base/quat.hpp.
            EXPECT_LE(component_distance(c, e * half_of_sum(a, b, s)), tol);
        }
    }
}

TYPED_TEST(QuatProducts, NormalizedProductsAreTheProductsWithTheUnitQuaternion) {
    using T = TypeParam;
    for (const auto& [ad, bd] : pairs(this->rng)) {
        const Quat<T> a = from_double<T>(ad), b = from_double<T>(bd);
        const Quat<T> q = random_rotation<T>(this->rng);
        const Quat<T> u = a + align_to(a, b);  // a midpoint's sum, |u| >= sqrt(2)
        const Quat<double> m = normalize(to_double(u));
        EXPECT_LE(component_distance(to_double(conj_mul_normalized(u, q)), conj_mul(m, to_double(q))), this->tol);
        EXPECT_LE(component_distance(to_double(mul_normalized(u, q)), m * to_double(q)), this->tol);
        // The undo-predict inverts the predict for the same u.
        EXPECT_LE(component_distance(mul_normalized(u, conj_mul_normalized(u, q)), q), 2 * this->tol);
    }
}

}  // namespace
}  // namespace qlift
