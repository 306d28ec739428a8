// The float noise estimate's radix selection (engine/denoise/noise.cpp) against the double overload's
// nth_element median: the same value bit for bit, for odd and even counts, ties, zeros, and
// middle pairs that straddle the selection's top-bit bins.

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "engine/denoise/noise.hpp"

namespace qlift {
namespace {

double reference(Scheme scheme, const std::vector<float>& a) {
    std::vector<double> d(a.begin(), a.end());
    return noise_from_finest(scheme, std::span<double>(d));
}

void expect_same(const std::vector<float>& a, const char* what) {
    for (Scheme s : {Scheme::haar, Scheme::linear}) {
        const double got = noise_from_finest(s, std::span<const float>(a));
        EXPECT_EQ(got, reference(s, a)) << what << ", " << a.size() << " values";
    }
}

TEST(NoiseMedian, RadixSelectionEqualsTheSortedMedian) {
    std::mt19937 rng(7);
    for (std::size_t n : {1, 2, 3, 4, 5, 16, 17, 1000, 2047, 2048}) {
        std::vector<float> a(n);
        std::lognormal_distribution<float> wide(-4.0f, 2.0f);  // many binades: many top-bit bins
        for (float& v : a) v = wide(rng);
        expect_same(a, "lognormal");
        std::uniform_int_distribution<int> few(0, 3);  // heavy ties, zeros included
        for (float& v : a) v = 0.25f * float(few(rng));
        expect_same(a, "ties");
        std::uniform_real_distribution<float> narrow(0.01f, 0.0100001f);  // one bin, low bits differ
        for (float& v : a) v = narrow(rng);
        expect_same(a, "narrow");
    }
    // The two middle values in different top-bit bins (the even count's lower one is selected apart).
    expect_same({1.0f, 2.0f}, "straddle");
    expect_same({1e-30f, 3.0f, 1e-20f, 5.0f}, "straddle");
    expect_same({0.0f, 0.0f, 7.0f, 7.0f, 0.5f, 9.0f}, "straddle");
}

TEST(NoiseMedian, NonFiniteOrNegativeFallsBackToTheSort) {
    const float inf = std::numeric_limits<float>::infinity();
    expect_same({1.0f, inf, 2.0f, 3.0f}, "inf");
    expect_same({-1.0f, 0.5f, 2.0f}, "negative");
}

}  // namespace
}  // namespace qlift
