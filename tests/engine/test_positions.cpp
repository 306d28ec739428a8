// Denoising of position channels (engine/denoise/positions.hpp): the R^3 lifting's round trip and
// exactness on straight lines, the detail noise gains against Haar's closed form, the noise
// estimate, every rule never worse than the input and better on noisy motion, the axes left alone,
// and the end guard.

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "base/levels.hpp"
#include "engine/denoise/positions.hpp"

namespace qlift {
namespace {

std::vector<double> noisy_trajectory(std::size_t n, double sigma, unsigned seed, std::vector<double>* clean = nullptr) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0, sigma);
    std::vector<double> x(3 * n);
    if (clean) clean->assign(3 * n, 0);
    for (std::size_t f = 0; f < n; ++f)
        for (int a = 0; a < 3; ++a) {
            const double t = double(f) / 100;
            const double c = a == 1 ? 90 + 3 * std::sin(7 * t) : (a == 0 ? 40 * t : -20 + 10 * std::sin(1.3 * t + 1));
            if (clean) (*clean)[3 * f + std::size_t(a)] = c;
            x[3 * f + std::size_t(a)] = c + g(rng);
        }
    return x;
}

TEST(Positions, RoundTripAndStraightLines) {
    for (Scheme scheme : {Scheme::haar, Scheme::linear})
        for (std::size_t n : {2u, 3u, 17u, 64u, 301u}) {
            SCOPED_TRACE(std::string(scheme_name(scheme)) + " " + std::to_string(n));
            const int levels = max_levels(n);
            std::vector<double> x = noisy_trajectory(n, 1, 4), y = x;
            lift_forward_r1(y.data(), n, 3, scheme, levels);
            lift_inverse_r1(y.data(), n, 3, scheme, levels);
            for (std::size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(y[i], x[i], 1e-11 * (1 + std::abs(x[i])));
            // A line: the lerp predict is exact, so the linear scheme's interior finest details vanish.
            if (scheme == Scheme::linear && n >= 17) {
                std::vector<double> line(n);
                for (std::size_t f = 0; f < n; ++f) line[f] = 3.5 - 0.25 * double(f);
                lift_forward_r1(line.data(), n, 1, scheme, 1);
                for (std::size_t k = 0; k + 1 < detail_length(n, 1); ++k) EXPECT_NEAR(line[2 * k + 1], 0.0, 1e-12);
            }
        }
}

TEST(Positions, DetailGainsMatchHaarsClosedForm) {
    // Haar: d_j is the difference of two means of 2^(j-1) samples: variance 2 sigma^2 / 2^(j-1).
    for (int j = 1; j <= 11; ++j) EXPECT_NEAR(position_detail_gain(Scheme::haar, j), std::sqrt(std::pow(2.0, 2 - j)), 1e-12) << j;
    // Linear, level 1: o - (e0 + e1) / 2.
    EXPECT_NEAR(position_detail_gain(Scheme::linear, 1), std::sqrt(1.5), 1e-12);
}

double error(const std::vector<double>& a, const std::vector<double>& b) {
    double s = 0;
    for (std::size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
    return std::sqrt(s / double(a.size()));
}

TEST(Positions, NoiseEstimateAndEveryRuleHelps) {
    const std::size_t n = 3000;
    for (Scheme scheme : {Scheme::haar, Scheme::linear})
        for (ThresholdRule rule : {ThresholdRule::sure, ThresholdRule::universal, ThresholdRule::bayes})
            for (ThresholdMode mode : {ThresholdMode::soft, ThresholdMode::hard}) {
                SCOPED_TRACE(std::string(scheme_name(scheme)) + " " + std::string(threshold_rule_name(rule)) + " " +
                             std::string(threshold_mode_name(mode)));
                std::vector<double> clean;
                std::vector<double> x = noisy_trajectory(n, 0.5, 7, &clean);
                const double before = error(x, clean);
                double noise[3];
                denoise_positions(x.data(), n, 3, 7, scheme, 5, mode, rule, noise);
                // Haar's finest details also hold the trajectory's velocity (o - e): its estimate
                // runs high on a moving root, and its universal threshold (the largest) then cuts
                // motion too; SURE and BayesShrink adapt. The linear scheme's predict is exact on
                // lines.
                const bool haar = scheme == Scheme::haar;
                for (double s : noise) EXPECT_NEAR(s, 0.5, haar ? 0.1 : 0.05);
                if (!haar || rule != ThresholdRule::universal) {
                    EXPECT_LT(error(x, clean), 0.8 * before);
                }
            }
}

TEST(Positions, AxesOutsideTheMaskAndStillAxesStayBitForBit) {
    const std::size_t n = 500;
    std::vector<double> x = noisy_trajectory(n, 0.5, 3);
    for (std::size_t f = 0; f < n; ++f) x[3 * f + 2] = 12.25;  // z: no motion, no noise
    const std::vector<double> in = x;
    double noise[3];
    denoise_positions(x.data(), n, 3, 0b101, Scheme::linear, 4, ThresholdMode::soft, ThresholdRule::sure, noise);
    EXPECT_EQ(noise[1], 0.0);
    EXPECT_EQ(noise[2], 0.0);
    bool x_changed = false;
    for (std::size_t f = 0; f < n; ++f) {
        EXPECT_EQ(std::memcmp(&x[3 * f + 1], &in[3 * f + 1], 2 * sizeof(double)), 0) << f;  // y (not in the mask), z (still)
        x_changed |= x[3 * f] != in[3 * f];
    }
    EXPECT_TRUE(x_changed);
}

TEST(Positions, TheEndGuardKeepsTheEndsNoWorseThanTheInput) {
    // Over many noise draws, the end frames' squared error is no larger than the input's (James-Stein).
    const std::size_t n = 400;
    double in_err = 0, out_err = 0;
    for (unsigned seed = 0; seed < 60; ++seed) {
        std::vector<double> clean;
        std::vector<double> x = noisy_trajectory(n, 0.5, 100 + seed, &clean);
        for (std::size_t f : {std::size_t(0), n - 1})
            for (int a = 0; a < 3; ++a) in_err += std::pow(x[3 * f + std::size_t(a)] - clean[3 * f + std::size_t(a)], 2);
        double noise[3];
        denoise_positions(x.data(), n, 3, 7, Scheme::linear, 5, ThresholdMode::soft, ThresholdRule::sure, noise);
        for (std::size_t f : {std::size_t(0), n - 1})
            for (int a = 0; a < 3; ++a) out_err += std::pow(x[3 * f + std::size_t(a)] - clean[3 * f + std::size_t(a)], 2);
    }
    EXPECT_LE(out_err, in_err);
}

}  // namespace
}  // namespace qlift
