// Resampling (engine/analysis/resample.hpp) against independent references: the closed form of a uniform
// rotation, the curves written out directly with base/quat.hpp in double, keys reproduced,
// the same rate returning the input bit for bit, every SIMD architecture against the scalar
// reference, and the 120 -> 30 -> 120 Hz round trip of a bundled capture.

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstring>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "base/quat.hpp"
#include "engine/analysis/resample.hpp"
#include "io/bvh.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace qlift {
namespace {

using testing::axis_angle;
using testing::rotation_distance;

template <class T>
Quat<T> get(const QuatPlanes<T>& q, std::size_t f, std::size_t l) {
    const std::size_t o = f * q.stride() + l;
    return {q.plane(0)[o], q.plane(1)[o], q.plane(2)[o], q.plane(3)[o]};
}
using testing::put;  // tests/fixtures/quat_testing.hpp

// Hamilton product in double, written out here (not base/quat.hpp's).
Quat<double> mul(const Quat<double>& a, const Quat<double>& b) {
    return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
            a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

// Lane l: a fixed base rotation b_l times a rotation about axis a_l at omega_l rad/s:
// q_l(t) = b_l * axis_angle(a_l, omega_l t). Some lanes flip sign every other frame (q == -q).
struct Uniform {
    std::vector<Quat<double>> base;
    std::vector<double> ax, ay, az, omega;
    explicit Uniform(std::size_t lanes, std::uint64_t seed) {
        std::mt19937_64 rng(seed);
        std::uniform_real_distribution<double> u(-1, 1);
        for (std::size_t l = 0; l < lanes; ++l) {
            base.push_back(testing::random_rotation<double>(rng));
            ax.push_back(u(rng)), ay.push_back(u(rng)), az.push_back(u(rng) + 0.1);
            omega.push_back(l % 5 == 0 ? 0.0 : 6 * u(rng));  // up to 6 rad/s, and a still lane
        }
    }
    Quat<double> at(std::size_t l, double t) const { return mul(base[l], axis_angle<double>(ax[l], ay[l], az[l], omega[l] * t)); }
    template <class T>
    QuatPlanes<T> sample(std::size_t frames, double rate) const {
        QuatPlanes<T> q(frames, base.size());
        for (std::size_t f = 0; f < frames; ++f)
            for (std::size_t l = 0; l < base.size(); ++l) {
                Quat<double> v = at(l, double(f) / rate);
                if (l % 3 == 1 && f % 2 == 1) v = {-v.w, -v.x, -v.y, -v.z};
                put(q, f, l, v);
            }
        return q;
    }
};

// The logarithm-free forms squad_control uses (base/quat.hpp) against the general log and exp.
TEST(ResampleAlgebra, LogUnitAndExpPureMatchLogAndExp) {
    std::mt19937_64 rng(9);
    for (int i = 0; i < 200; ++i) {
        const Quat<double> q = testing::random_rotation<double>(rng);
        const Quat<double> a = log_unit(q), b = log(q);
        EXPECT_EQ(a.w, 0.0);
        EXPECT_LE(testing::component_distance(Quat<double>{0, a.x, a.y, a.z}, Quat<double>{0, b.x, b.y, b.z}), 1e-15);
        const Quat<double> p{0, a.x * 0.7, a.y * 0.7, a.z * 0.7};
        EXPECT_LE(testing::component_distance(exp_pure(p), exp(p)), 1e-15);
    }
    EXPECT_LE(testing::component_distance(log_unit(identity<double>()), Quat<double>{0, 0, 0, 0}), 0.0);
    EXPECT_LE(testing::component_distance(exp_pure(Quat<double>{0, 0, 0, 0}), identity<double>()), 0.0);
}

TEST(ResampleFrames, CountsUpToTheLastInputTime) {
    EXPECT_EQ(resampled_frames(1102, 120, 30), 276u);  // 1101 / 4 = 275.25
    EXPECT_EQ(resampled_frames(1102, 120.00048, 30), 276u);
    EXPECT_EQ(resampled_frames(5, 30, 60), 9u);        // times 0 .. 4/30 in steps of 1/60
    EXPECT_EQ(resampled_frames(1, 30, 60), 1u);
    EXPECT_EQ(resampled_frames(10, 30, 30), 10u);
    EXPECT_EQ(resampled_frames(31, 30, 10), 11u);
    EXPECT_THROW(resampled_frames(0, 30, 60), ResampleError);
    EXPECT_THROW(resampled_frames(5, 30, 0), ResampleError);
    EXPECT_THROW(resampled_frames(5, -1, 30), ResampleError);
    EXPECT_THROW(resampled_frames(5, 30, std::nan("")), ResampleError);
}

// A count past what a clip may have is refused, never wrapped (10 frames at 1 Hz to 1e300 Hz
// used to give 1 frame) and never walked (6.2e18 frames spun for hours): the bound is exact.
TEST(ResampleFrames, ACountPastTheBoundIsRefusedNotWrapped) {
    EXPECT_THROW(resampled_frames(10, 1, 1e300), ResampleError);
    EXPECT_THROW(resampled_frames(10, 30, 6.2e18), ResampleError);
    EXPECT_THROW(resampled_frames(10, 1e-300, 30), ResampleError);
    static_assert(max_resampled_frames == std::size_t(1) << 32);
    const std::size_t below = resampled_frames(2, 1, 4.2e9);  // frames 0 .. about 4.2e9 < 2^32
    EXPECT_GT(below, std::size_t(4.2e9));
    EXPECT_LE(below, max_resampled_frames);
    EXPECT_THROW(resampled_frames(2, 1, 4.3e9), ResampleError);  // > 2^32 = 4.295e9
    try {
        resampled_frames(10, 1, 1e300);
    } catch (const ResampleError& e) {
        EXPECT_NE(std::string(e.what()).find("more than the 4294967296 a clip may have"), std::string::npos) << e.what();
    }
}

TEST(Resample, UniformRotationIsExactForSlerpAndSquad) {
    const Uniform u(37, 1);
    const double rate_in = 30, rate_out = 47;
    const auto q = u.sample<float>(40, rate_in);
    for (Interp m : {Interp::slerp, Interp::squad}) {
        for (Arch a : all_archs) {
            if (!arch_supported(a)) continue;
            ResampleOptions o;
            o.method = m;
            o.exec.arch = a;
            const auto r = resample(q, rate_in, rate_out, o);
            ASSERT_EQ(r.frames(), resampled_frames(40, rate_in, rate_out));
            double worst = 0;
            for (std::size_t k = 0; k < r.frames(); ++k)
                for (std::size_t l = 0; l < 37; ++l)
                    worst = std::max(worst, rotation_distance(testing::to_double(get(r, k, l)), u.at(l, k / rate_out)));
            EXPECT_LE(worst, 1e-6) << interp_name(m) << " on " << arch_name(a);
        }
    }
}

TEST(Resample, BezierFollowsTheGeodesicOfAUniformRotation) {
    // The paper's Bezier has s_i = q_i on a uniform rotation: De Casteljau on (q_i, q_i, q_i+1,
    // q_i+1) stays on the geodesic at the eased fraction 3h^2 - 2h^3 of the way.
    const Uniform u(8, 2);
    const auto q = u.sample<double>(12, 30);
    ResampleOptions o;
    o.method = Interp::bezier;
    const auto r = resample(q, 30, 100, o);
    for (std::size_t k = 0; k < r.frames(); ++k) {
        const SamplePoint p = sample_point(k, 12, 30, 100);
        const double e = 3 * p.h * p.h - 2 * p.h * p.h * p.h;
        for (std::size_t l = 0; l < 8; ++l)
            EXPECT_LE(rotation_distance(get(r, k, l), u.at(l, (p.key + e) / 30)), 1e-12) << k << " " << l;
    }
}

// A smooth random signal: a different slow rotation per lane with wobble.
template <class T>
QuatPlanes<T> wobble(std::size_t frames, std::size_t lanes, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1);
    QuatPlanes<T> q(frames, lanes);
    for (std::size_t l = 0; l < lanes; ++l) {
        const Quat<double> b = testing::random_rotation<double>(rng);
        const double f1 = 2 * u(rng), f2 = 3 * u(rng), p = u(rng);
        for (std::size_t f = 0; f < frames; ++f) {
            const double t = f / 30.0;
            Quat<double> v = mul(b, mul(axis_angle<double>(1, 0.2, 0, std::sin(f1 * t + p)),
                                        axis_angle<double>(0, 1, 0.5, 0.7 * std::cos(f2 * t))));
            if ((f * 7 + l) % 5 == 0) v = {-v.w, -v.x, -v.y, -v.z};
            put(q, f, l, v);
        }
    }
    return q;
}

TEST(Resample, MatchesTheCurvesWrittenOutDirectly) {
    const std::size_t n = 23, lanes = 19;
    const auto q = wobble<float>(n, lanes, 3);
    const double ri = 30, ro = 71.5;
    for (Interp m : {Interp::slerp, Interp::squad, Interp::bezier}) {
        ResampleOptions o;
        o.method = m;
        o.exec.arch = Arch::scalar;
        const auto r = resample(q, ri, ro, o);
        double worst = 0;
        for (std::size_t k = 0; k < r.frames(); ++k) {
            // u = k ri / ro, key i = floor(u), h = u - i: computed here in long double.
            const long double uu = (long double)k * ri / ro;
            const std::size_t i = std::min<std::size_t>(std::size_t(uu), n - 1);
            const double h = double(uu - i);
            for (std::size_t l = 0; l < lanes; ++l) {
                auto key = [&](std::size_t f) { return testing::to_double(get(q, std::min(f, n - 1), l)); };
                auto ctrl = [&](std::size_t f) {
                    if (f == 0 || f >= n - 1) return key(f);
                    return squad_control(key(f - 1), key(f), key(f + 1));
                };
                const Quat<double> q0 = key(i), q1 = key(i + 1);
                Quat<double> want;
                if (m == Interp::slerp) want = slerp(q0, q1, h);
                else if (m == Interp::squad) want = squad(q0, q1, ctrl(i), ctrl(i + 1), h);
                else want = bezier(q0, q1, ctrl(i), ctrl(i + 1), h);
                worst = std::max(worst, rotation_distance(testing::to_double(get(r, k, l)), want));
            }
        }
        EXPECT_LE(worst, 2e-6) << interp_name(m);
    }
}

TEST(Resample, CurvesPassThroughTheirKeys) {
    const auto q = wobble<float>(20, 21, 4);
    for (Interp m : {Interp::slerp, Interp::squad, Interp::bezier})
        for (Arch a : all_archs) {
            if (!arch_supported(a)) continue;
            ResampleOptions o;
            o.method = m;
            o.exec.arch = a;
            const auto r = resample(q, 30, 90, o);  // every third output frame is a key
            ASSERT_EQ(r.frames(), 58u);
            for (std::size_t f = 0; f < 20; ++f)
                for (std::size_t l = 0; l < 21; ++l) {
                    const Quat<float> got = get(r, 3 * f, l), want = get(q, f, l);
                    EXPECT_TRUE(got.w == want.w && got.x == want.x && got.y == want.y && got.z == want.z)
                        << interp_name(m) << " " << arch_name(a) << " key " << f << " lane " << l;
                }
        }
}

TEST(Resample, SameRateReturnsTheInputBitForBit) {
    const auto q = wobble<double>(17, 5, 5);
    const auto r = resample(q, 120.00048, 120.00048);
    ASSERT_EQ(r.frames(), q.frames());
    for (std::size_t p = 0; p < 4; ++p)
        EXPECT_EQ(std::memcmp(r.plane(p), q.plane(p), sizeof(double) * q.frames() * q.stride()), 0);
}

TEST(Resample, SimdMatchesScalarAndThreadsDoNotMatter) {
    const auto q = wobble<float>(150, 45, 6);
    for (Interp m : {Interp::slerp, Interp::squad, Interp::bezier}) {
        ResampleOptions o;
        o.method = m;
        o.exec.arch = Arch::scalar;
        o.exec.threads = 1;
        const auto ref = resample(q, 30, 44.1, o);
        for (Arch a : simd_archs) {
            if (!arch_supported(a)) {
                std::printf("[ SKIPPED  ] %s: not supported by this CPU\n", std::string(arch_name(a)).c_str());
                continue;
            }
            o.exec.arch = a;
            o.exec.threads = 1;
            const auto serial = resample(q, 30, 44.1, o);
            o.exec.threads = 2;
            const auto parallel = resample(q, 30, 44.1, o);
            double worst = 0;
            for (std::size_t k = 0; k < ref.frames(); ++k)
                for (std::size_t l = 0; l < 45; ++l)
                    worst = std::max(worst, rotation_distance(get(serial, k, l), get(ref, k, l)));
            EXPECT_LE(worst, 2e-6) << interp_name(m) << " " << arch_name(a);
            for (std::size_t p = 0; p < 4; ++p)
                EXPECT_EQ(std::memcmp(serial.plane(p), parallel.plane(p), sizeof(float) * serial.frames() * serial.stride()), 0);
        }
    }
}

TEST(Resample, AntipodalAndIdenticalNeighboursStayFinite) {
    QuatPlanes<float> q(6, 4);
    const Quat<double> a = axis_angle<double>(1, 2, 3, 0.7);
    for (std::size_t f = 0; f < 6; ++f)
        for (std::size_t l = 0; l < 4; ++l) put(q, f, l, (f + l) % 2 ? Quat<double>{-a.w, -a.x, -a.y, -a.z} : a);
    for (Interp m : {Interp::slerp, Interp::squad, Interp::bezier}) {
        ResampleOptions o;
        o.method = m;
        const auto r = resample(q, 30, 77, o);
        for (std::size_t k = 0; k < r.frames(); ++k)
            for (std::size_t l = 0; l < 4; ++l) EXPECT_LE(rotation_distance(testing::to_double(get(r, k, l)), a), 1e-6);
    }
}

TEST(ResampleLinear, InterpolatesRowsAtTheSamePoints) {
    const std::vector<double> rows = {0, 10, 1, 20, 3, 40};  // 3 frames x 2 values
    const auto r = resample_linear(rows.data(), 3, 2, 30, 60);
    const std::vector<double> want = {0, 10, 0.5, 15, 1, 20, 2, 30, 3, 40};
    ASSERT_EQ(r.size(), want.size());
    for (std::size_t i = 0; i < want.size(); ++i) EXPECT_DOUBLE_EQ(r[i], want[i]);
    EXPECT_EQ(resample_linear(rows.data(), 3, 2, 30, 30), rows);
}

// Values of opposite signs near the largest double, whose difference overflows: every point in
// between is still a finite double between its neighbours, the convex combination (1 - h) a + h b
// (computed here in long double) to rounding; never inf.
TEST(ResampleLinear, ValuesWhoseDifferenceOverflowsStayFinite) {
    const double big = 1.7e308, most = std::numeric_limits<double>::max();
    const std::vector<double> rows = {big, -big, -big, big, most, -most, -most, most};  // 4 frames x 2 values
    const auto r = resample_linear(rows.data(), 4, 2, 30, 120);
    ASSERT_EQ(r.size(), 13u * 2);
    for (std::size_t k = 0; k < 13; ++k)
        for (std::size_t c = 0; c < 2; ++c) {
            const std::size_t key = std::min<std::size_t>(k / 4, 2);
            const long double h = (long double)(k - 4 * key) / 4, a = rows[2 * key + c], b = rows[2 * (key + 1) + c];
            const double v = r[2 * k + c];
            ASSERT_TRUE(std::isfinite(v)) << k << ", " << c;
            EXPECT_NEAR(v, double((1 - h) * a + h * b), 1e-15 * most) << k << ", " << c;
            EXPECT_LE(v, std::max(a, b)) << k;
            EXPECT_GE(v, std::min(a, b)) << k;
        }
}

// 120 -> 30 -> 120 Hz on a real capture (CMU 131_03, 120 fps, 31 joints). Documented in
// docs/method.md ("Resampling"): the error is what 30 Hz cannot hold (motion above 15 Hz) plus the curve's own error.
TEST(Resample, RoundTripOfABundledCaptureStaysWithinTheDocumentedError) {
    const io::BvhMotion m = io::read_bvh(QLIFT_TEST_DATA_DIR "/cmu_131_03.bvh");
    const std::vector<double> rot = io::bvh_rotations(m);
    const std::size_t joints = rot.size() / (4 * m.frames);
    const auto q = QuatPlanes<float>::from_interleaved(std::vector<float>(rot.begin(), rot.end()).data(), m.frames, joints);
    const double rate = 1 / m.frame_time;
    // Smooth joints: no frame-to-frame step above 3 degrees (360 deg/s). Some of this capture's
    // joints (a wrist, the fingers) jump by up to 180 degrees between frames: no 30 Hz signal
    // holds those, so they are reported but not held to the bound.
    std::vector<bool> smooth(joints, true);
    for (std::size_t f = 1; f < m.frames; ++f)
        for (std::size_t l = 0; l < joints; ++l)
            if (rotation_distance(get(q, f, l), get(q, f - 1, l)) > 3 * M_PI / 180) smooth[l] = false;
    const auto n_smooth = std::count(smooth.begin(), smooth.end(), true);
    ASSERT_GE(n_smooth, 12);
    for (Interp meth : {Interp::slerp, Interp::squad, Interp::bezier}) {
        ResampleOptions o;
        o.method = meth;
        const auto down = resample(q, rate, 30, o);
        const auto back = resample(down, 30, rate, o);
        const std::size_t n = std::min(back.frames(), q.frames());
        ASSERT_GE(n, q.frames() - 4);
        double sum = 0, worst = 0, worst_all = 0;
        for (std::size_t f = 0; f < n; ++f)
            for (std::size_t l = 0; l < joints; ++l) {
                const double d = rotation_distance(get(back, f, l), get(q, f, l));
                worst_all = std::max(worst_all, d);
                if (!smooth[l]) continue;
                sum += d * d;
                worst = std::max(worst, d);
            }
        const double rms = std::sqrt(sum / double(n * n_smooth));
        std::printf("120->30->120 %s, %d smooth joints of %zu: rms %.3f deg, max %.3f deg (all joints: max %.1f deg)\n",
                    std::string(interp_name(meth)).c_str(), int(n_smooth), joints, rms * 180 / M_PI, worst * 180 / M_PI,
                    worst_all * 180 / M_PI);
        EXPECT_LE(rms, 0.1 * M_PI / 180) << interp_name(meth);
        EXPECT_LE(worst, 1.0 * M_PI / 180) << interp_name(meth);
    }
}

}  // namespace
}  // namespace qlift
