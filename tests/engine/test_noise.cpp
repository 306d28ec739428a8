// Noise estimation (engine/denoise/noise.hpp): the chi(3) median and the schemes' gains against
// independent values, and the estimate within 3% on synthetic isotropic tangent-space noise.

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "engine/denoise/denoise.hpp"
#include "engine/denoise/noise.hpp"
#include "engine/transform/transform.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace qlift {
namespace {

constexpr double pi = 3.14159265358979323846;

// The chi(3) CDF in closed form: erf(m / sqrt 2) - sqrt(2 / pi) m exp(-m^2 / 2); the median is where it is 1/2.
TEST(Noise, Chi3MedianSolvesTheClosedFormCdf) {
    const double m = chi3_median;
    const double cdf = std::erf(m / std::sqrt(2.0)) - std::sqrt(2 / pi) * m * std::exp(-m * m / 2);
    EXPECT_NEAR(cdf, 0.5, 1e-12);
}

TEST(Noise, GainsMatchTheLinearizedSchemes) {
    // Haar averages pairs: 2^(-j/2) per level, by hand.
    for (int j = 1; j <= 10; ++j) EXPECT_NEAR(detail_gain(Scheme::haar, j), std::pow(2.0, -0.5 * j), 1e-12) << j;
    // Linear level 1: o - (e0 + e1) / 2 -> sqrt(1 + 1/4 + 1/4).
    EXPECT_NEAR(detail_gain(Scheme::linear, 1), std::sqrt(1.5), 1e-12);
    // Level 2, by hand: the level-1 coarse c_i = e_i + (d_(i-1) + d_i) / 4 has the taps
    // (-1/8, 1/4, 3/4, 1/4, -1/8) on x_(2i-2 .. 2i+2) (CDF 5/3 analysis, unnormalized); the level-2
    // detail c_1 - (c_0 + c_2) / 2 then has taps with sum of squares 0.65625.
    const double c[5] = {-0.125, 0.25, 0.75, 0.25, -0.125};
    std::vector<double> h(9, 0.0);
    for (int k = 0; k < 5; ++k) h[std::size_t(k + 2)] += c[k], h[std::size_t(k)] -= c[k] / 2, h[std::size_t(k + 4)] -= c[k] / 2;
    double s = 0;
    for (double v : h) s += v * v;
    EXPECT_NEAR(detail_gain(Scheme::linear, 2), std::sqrt(s), 1e-12);
}

// A smoothly turning rotation per lane, turned by exp(n / 2), n ~ N(0, sigma^2 I_3).
template <class T>
QuatPlanes<T> noisy_signal(std::size_t frames, std::size_t lanes, double sigma, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0.0, sigma);
    QuatPlanes<T> q(frames, lanes);
    for (std::size_t l = 0; l < lanes; ++l) {
        const Quat<double> base = testing::random_rotation<double>(rng);
        for (std::size_t f = 0; f < frames; ++f) {
            const Quat<double> motion = testing::axis_angle<double>(1, 2, 0.5, 0.3 * std::sin(double(f) * 0.01));
            const double nx = g(rng), ny = g(rng), nz = g(rng), t = std::sqrt(nx * nx + ny * ny + nz * nz);
            const Quat<double> noise = t > 0 ? testing::axis_angle<double>(nx, ny, nz, t) : Quat<double>{1, 0, 0, 0};
            const Quat<double> v = base * motion * noise;
            const std::size_t i = f * q.stride() + l;
            q.plane(0)[i] = T(v.w), q.plane(1)[i] = T(v.x), q.plane(2)[i] = T(v.y), q.plane(3)[i] = T(v.z);
        }
    }
    renormalize(q);
    return q;
}

TEST(Noise, EstimateWithinThreePercentForEachScheme) {
    for (Scheme scheme : {Scheme::haar, Scheme::linear})
        for (double deg : {0.5, 2.0, 5.0}) {
            SCOPED_TRACE(std::string(scheme_name(scheme)) + " sigma " + std::to_string(deg));
            const double sigma = deg * pi / 180;
            QuatPlanes<double> q = noisy_signal<double>(4096, 8, sigma, 7);
            // Directly: the finest details' angles of a one-level decomposition, pooled over lanes.
            QuatPlanes<double> d = q.clone();
            forward(d, scheme, 1);
            const Band b = detail_band(d.frames(), 1);
            std::vector<double> angles;
            for (std::size_t k = 0; k < b.count; ++k)
                for (std::size_t l = 0; l < d.lanes(); ++l) {
                    const std::size_t i = (b.first + k * b.step) * d.stride() + l;
                    const Quat<double> v{d.plane(0)[i], d.plane(1)[i], d.plane(2)[i], d.plane(3)[i]};
                    angles.push_back(testing::rotation_distance(v, Quat<double>{1, 0, 0, 0}));
                }
            EXPECT_NEAR(noise_from_finest(scheme, angles) / sigma, 1.0, 0.03);
            // Through the denoiser's report: per lane (2048 details each), their mean.
            QuatPlanes<float> f = noisy_signal<float>(4096, 8, sigma, 11);
            ThresholdOptions o;
            o.rule = ThresholdRule::fixed;
            const ThresholdReport r = threshold_denoise(f, scheme, 3, o);
            double mean = 0;
            for (double s : r.noise) mean += s / double(r.noise.size());
            EXPECT_NEAR(mean / sigma, 1.0, 0.03);
        }
}

}  // namespace
}  // namespace qlift
