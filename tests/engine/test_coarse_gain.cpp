// The coarse gain of multi-resolution editing (engine/transform/coarse_gain.hpp; edit's `coarse`):
// the mean orientation against a direct sum (signs flipped, in pieces: the same bits), each coarse
// sample against an axis-angle formula about the mean (clamps counted), gain 1 bit for bit, gain 0
// the mean pose exactly and, with every detail level reset, the whole signal at the mean pose, the
// same bits for any thread count, and every architecture against the scalar reference.

#include <cmath>
#include <cstring>
#include <vector>

#include <gtest/gtest.h>

#include "engine/transform/coarse_gain.hpp"
#include "engine/transform/transform.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace qlift {
namespace {

constexpr double pi = 3.14159265358979323846;
using testing::at;
using testing::put;

Exec on(int threads, Arch arch = Arch::scalar) {
    Exec e;
    e.threads = threads;
    e.arch = arch;
    return e;
}

bool same_bits(const QuatPlanes<double>& a, const QuatPlanes<double>& b) {
    for (std::size_t p = 0; p < 4; ++p)
        if (std::memcmp(a.plane(p), b.plane(p), a.frames() * a.stride() * sizeof(double)) != 0) return false;
    return true;
}

// The chordal mean written out: every frame put in the first frame's hemisphere, summed, normalized.
Quat<double> direct_mean(const QuatPlanes<double>& q, std::size_t lane) {
    const Quat<double> first = at(q, 0, lane);
    double s[4] = {0, 0, 0, 0};
    for (std::size_t f = 0; f < q.frames(); ++f) {
        Quat<double> v = at(q, f, lane);
        if (v.w * first.w + v.x * first.x + v.y * first.y + v.z * first.z < 0) v = Quat<double>{-v.w, -v.x, -v.y, -v.z};
        s[0] += v.w, s[1] += v.x, s[2] += v.y, s[3] += v.z;
    }
    const double n = std::sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2] + s[3] * s[3]);
    return {s[0] / n, s[1] / n, s[2] / n, s[3] / n};
}

CoarseGains coarse_of(const QuatPlanes<double>& x, double g) {
    MeanOrientation<double> mean(x.lanes());
    mean.add(x, 0, x.frames());
    return {std::vector<double>(x.lanes(), g), mean.mean()};
}

TEST(CoarseGain, MeanIsTheChordalMeanAndPiecesGiveTheSameBits) {
    QuatPlanes<double> x = testing::noisy_motion<double>(1001, 6, 3, 0.0);
    // Flip every third sample's sign: q and -q are one rotation, the mean must not change.
    QuatPlanes<double> flipped = x.clone();
    for (std::size_t f = 0; f < x.frames(); f += 3)
        for (std::size_t l = 0; l < 6; ++l) put(flipped, f, l, at(x, f, l) * -1.0);
    MeanOrientation<double> whole(6), pieces(6), signs(6);
    whole.add(x, 0, x.frames());
    for (std::size_t r = 0; r < x.frames(); r += 137) pieces.add(x, r, std::min(x.frames(), r + 137));
    signs.add(flipped, 0, x.frames());
    const auto m = whole.mean(), p = pieces.mean(), s = signs.mean();
    for (std::size_t l = 0; l < 6; ++l) {
        SCOPED_TRACE(l);
        EXPECT_EQ(std::memcmp(&m[l], &p[l], sizeof m[l]), 0);
        EXPECT_TRUE(testing::same_rotation(m[l], direct_mean(x, l), 1e-12));
        EXPECT_TRUE(testing::same_rotation(s[l], m[l], 1e-12));
        EXPECT_NEAR(norm2(m[l]), 1.0, 1e-15);
    }
}

TEST(CoarseGain, EachSampleAgainstTheAxisAngleFormulaAboutTheMean) {
    for (double g : {0.0, 0.4, 1.7, 40.0}) {
        SCOPED_TRACE(g);
        const QuatPlanes<double> x = testing::random_walk_planes<double>(515, 9, 5);
        QuatPlanes<double> d = x.clone();
        forward(d, Scheme::linear, 3, on(1));
        const QuatPlanes<double> before = d.clone();
        const CoarseGains c = coarse_of(x, g);
        const std::size_t clamped = scale_coarse(d, 3, c);
        const Band b = coarse_band(d.frames(), 3);
        std::size_t expected = 0;
        for (std::size_t l = 0; l < 9; ++l)
            for (std::size_t k = 0; k < b.count; ++k) {
                const std::size_t row = b.first + k * b.step;
                const Quat<double> v = at(before, row, l), m = c.reference[l];
                // r = m^-1 v, in its hemisphere; its axis and angle, the angle scaled and clamped at pi.
                const Quat<double> r = conj(m) * v;
                const double s = r.w < 0 ? -1 : 1, vn = std::sqrt(r.x * r.x + r.y * r.y + r.z * r.z);
                const double theta = 2 * std::atan2(vn, s * r.w);
                const bool over = vn > 0 && g * theta > pi;
                expected += over;
                const Quat<double> want =
                    g == 0 ? m : m * (testing::axis_angle<double>(s * r.x, s * r.y, s * r.z, std::min(g * theta, pi)) * s);
                const Quat<double> got = at(d, row, l);
                if (g == 0) {  // exactly the mean, sign included
                    EXPECT_EQ(std::memcmp(&got, &m, sizeof got), 0) << l << " " << k;
                    continue;
                }
                for (int i = 0; i < 4; ++i)
                    EXPECT_NEAR((&got.w)[i], (&want.w)[i], 1e-12) << l << " " << k;
            }
        // The details are not touched.
        for (int j = 1; j <= 3; ++j) {
            const Band db = detail_band(d.frames(), j);
            for (std::size_t i = 0; i < db.count; ++i)
                for (std::size_t l = 0; l < 9; ++l) {
                    const Quat<double> a = at(d, db.first + i * db.step, l), e = at(before, db.first + i * db.step, l);
                    ASSERT_EQ(std::memcmp(&a, &e, sizeof a), 0);
                }
        }
        EXPECT_EQ(clamped, expected);
        if (g == 40.0) {
            EXPECT_GT(clamped, 0u);
        }
        if (g <= 1) {
            EXPECT_EQ(clamped, 0u);  // an angle <= 180 degrees scaled down stays below
        }
    }
}

TEST(CoarseGain, GainOneLeavesTheEditBitForBit) {
    for (Scheme scheme : {Scheme::haar, Scheme::linear}) {
        const QuatPlanes<double> x = testing::random_walk_planes<double>(700, 11, 2);
        LevelGains<double> g(3, 11);
        for (std::size_t l = 0; l < 11; ++l) g.plane(0)[l] = 1.6;
        QuatPlanes<double> a = x.clone(), b = x.clone(), c = x.clone();
        const CoarseGains one = coarse_of(x, 1.0);
        edit(a, scheme, 3, g, on(2));
        edit(b, scheme, 3, g, on(2), nullptr, &one);
        EXPECT_TRUE(same_bits(a, b)) << scheme_name(scheme);
        // And with every detail gain 1 too: scale_coarse leaves every sample as it was.
        forward(c, scheme, 3, on(1));
        const QuatPlanes<double> d = c.clone();
        EXPECT_EQ(scale_coarse(c, 3, one), 0u);
        EXPECT_TRUE(same_bits(c, d));
    }
}

TEST(CoarseGain, GainZeroWithEveryLevelResetIsTheMeanPose) {
    // Coarse samples all m and every detail the identity: the inverse rebuilds m at every frame
    // (a constant signal is every scheme's fixed point), to rounding.
    for (Scheme scheme : {Scheme::haar, Scheme::linear}) {
        SCOPED_TRACE(scheme_name(scheme));
        const QuatPlanes<double> x = testing::noisy_motion<double>(333, 7, 8, 0.01);
        LevelGains<double> g(4, 7);
        for (std::size_t j = 0; j < 4; ++j)
            for (std::size_t l = 0; l < 7; ++l) g.plane(0)[j * g.stride() + l] = 0;
        QuatPlanes<double> e = x.clone();
        const CoarseGains zero = coarse_of(x, 0.0);
        EXPECT_EQ(edit(e, scheme, 4, g, on(1), nullptr, &zero), 0u);
        for (std::size_t l = 0; l < 7; ++l) {
            const Quat<double> m = direct_mean(x, l);
            for (std::size_t f = 0; f < x.frames(); ++f) ASSERT_TRUE(testing::same_rotation(at(e, f, l), m, 1e-12)) << l << " " << f;
        }
    }
}

TEST(CoarseGain, BitwiseForAnyThreadCountAndEveryArchAgainstScalar) {
    for (Scheme scheme : {Scheme::haar, Scheme::linear}) {
        SCOPED_TRACE(scheme_name(scheme));
        const QuatPlanes<double> x = testing::random_walk_planes<double>(4099, 40, 4);
        LevelGains<double> g(2, 40);
        for (std::size_t l = 0; l < 40; ++l) g.plane(0)[l] = 1.5, g.plane(0)[g.stride() + l] = 0.7;
        const CoarseGains c = coarse_of(x, 1.4);
        QuatPlanes<double> ref = x.clone();
        const std::size_t n = edit(ref, scheme, 3, g, on(1), nullptr, &c);
        for (int threads : {2, 3}) {
            QuatPlanes<double> r = x.clone();
            EXPECT_EQ(edit(r, scheme, 3, g, on(threads), nullptr, &c), n);
            EXPECT_TRUE(same_bits(ref, r)) << threads;
        }
        for (Arch arch : testing::supported_archs()) {
            SCOPED_TRACE(arch_name(arch));
            QuatPlanes<double> r = x.clone();
            edit(r, scheme, 3, g, on(2, arch), nullptr, &c);
            for (std::size_t f = 0; f < x.frames(); ++f)
                for (std::size_t l = 0; l < 40; ++l) ASSERT_TRUE(testing::same_rotation(at(r, f, l), at(ref, f, l), 1e-9));
        }
    }
}

TEST(CoarseGain, BadGainsAreRefused) {
    EXPECT_THROW(check_coarse_gain(-0.1), OptionError);
    EXPECT_THROW(check_coarse_gain(std::nan("")), OptionError);
    EXPECT_THROW(check_coarse_gain(INFINITY), OptionError);
    EXPECT_NO_THROW(check_coarse_gain(0));
    EXPECT_NO_THROW(check_coarse_gain(2.5));
}

}  // namespace
}  // namespace qlift
