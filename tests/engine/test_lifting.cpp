// Multi-level Haar and linear lifting (engine/transform/transform.hpp): perfect reconstruction, the
// paper's properties, and coefficients against a direct, slow implementation of the paper's
// formulas written here with its own slerp and power (sin-weighted slerp, axis-angle power),
// independent of base/quat.hpp.

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "engine/transform/planes.hpp"
#include "engine/transform/transform.hpp"
#include "io/bvh.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace qlift {
namespace {

using testing::axis_angle;
using testing::random_rotation;
using testing::rotation_distance;
using Q = Quat<double>;
using Signal = std::vector<Q>;  // one lane over time

// ---- The reference: the paper's formulas, evaluated directly --------------------------------
Q ref_mul(const Q& a, const Q& b) {
    return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
            a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}
Q ref_conj(const Q& q) { return {q.w, -q.x, -q.y, -q.z}; }
// slerp by the sin-weighted form (sin((1-t)W) a + sin(tW) b) / sin W on the shortest arc.
Q ref_slerp(const Q& a, Q b, double t) {
    double c = a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z;
    if (c < 0) b = {-b.w, -b.x, -b.y, -b.z}, c = -c;
    const double omega = std::acos(std::min(1.0, c));
    if (omega < 1e-9) return a;
    const double ka = std::sin((1 - t) * omega) / std::sin(omega), kb = std::sin(t * omega) / std::sin(omega);
    return {ka * a.w + kb * b.w, ka * a.x + kb * b.x, ka * a.y + kb * b.y, ka * a.z + kb * b.z};
}
// q^t through axis and angle, on the representative with w >= 0.
Q ref_pow(Q q, double t) {
    if (q.w < 0) q = {-q.w, -q.x, -q.y, -q.z};
    const double s = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z);
    if (s == 0) return {1, 0, 0, 0};
    const double half = std::atan2(s, q.w);
    const double k = std::sin(t * half) / s;
    return {std::cos(t * half), q.x * k, q.y * k, q.z * k};
}

struct RefLevel {
    Signal coarse, detail;
};
RefLevel ref_level(const Signal& x, Scheme scheme) {
    const std::size_t n_even = (x.size() + 1) / 2, n_odd = x.size() / 2;
    auto e = [&](std::size_t i) { return x[2 * i]; };
    auto o = [&](std::size_t i) { return x[2 * i + 1]; };
    RefLevel r;
    if (scheme == Scheme::haar) {
        for (std::size_t i = 0; i < n_odd; ++i) {
            const Q d = ref_mul(o(i), ref_conj(ref_slerp(e(i), o(i), 0.5)));  // o · slerp(e, o, 1/2)^-1
            r.detail.push_back(d);
            r.coarse.push_back(ref_mul(d, e(i)));                            // d · e
        }
        if (n_even > n_odd) r.coarse.push_back(e(n_even - 1));
        return r;
    }
    for (std::size_t i = 0; i < n_odd; ++i) {
        const Q next = i + 1 < n_even ? e(i + 1) : e(i);
        r.detail.push_back(ref_mul(ref_conj(ref_slerp(e(i), next, 0.5)), o(i)));
    }
    for (std::size_t i = 0; i < n_even; ++i) {
        const Q d0 = r.detail[i > 0 ? i - 1 : 0], d1 = r.detail[i < n_odd ? i : i - 1];
        r.coarse.push_back(ref_mul(e(i), ref_pow(ref_slerp(d0, d1, 0.5), 0.5)));
    }
    return r;
}

// ---- Signals --------------------------------------------------------------------------------
std::vector<Signal> white_noise(std::size_t frames, std::size_t lanes, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::vector<Signal> s(lanes);
    for (auto& lane : s)
        for (std::size_t f = 0; f < frames; ++f) lane.push_back(random_rotation<double>(rng));
    return s;
}

std::vector<Signal> smooth(std::size_t frames, std::size_t lanes) {
    std::vector<Signal> s(lanes);
    for (std::size_t l = 0; l < lanes; ++l)
        for (std::size_t f = 0; f < frames; ++f) {
            const double t = double(f) / 100;
            s[l].push_back(axis_angle<double>(std::cos(t + l), std::sin(0.5 * t), 1 + 0.1 * l, 1.5 * std::sin(t * (1 + 0.2 * l))));
        }
    return s;
}

std::vector<Signal> real_capture(std::size_t frames) {
    const io::BvhMotion m = io::read_bvh(std::string(QLIFT_TEST_DATA_DIR) + "/louise.bvh");
    const std::vector<double> rot = io::bvh_rotations(m);
    const std::size_t joints = m.joints.size();
    std::vector<Signal> s(joints);
    for (std::size_t j = 0; j < joints; ++j)
        for (std::size_t f = 0; f < frames; ++f) {
            const double* q = &rot[(f % m.frames * joints + j) * 4];
            s[j].push_back({q[0], q[1], q[2], q[3]});
        }
    return s;
}

template <class T>
QuatPlanes<T> to_planes(const std::vector<Signal>& s) {
    const std::size_t lanes = s.size(), frames = s[0].size();
    std::vector<T> interleaved(frames * lanes * 4);
    for (std::size_t f = 0; f < frames; ++f)
        for (std::size_t l = 0; l < lanes; ++l) {
            T* q = &interleaved[(f * lanes + l) * 4];
            q[0] = T(s[l][f].w), q[1] = T(s[l][f].x), q[2] = T(s[l][f].y), q[3] = T(s[l][f].z);
        }
    return QuatPlanes<T>::from_interleaved(interleaved.data(), frames, lanes);
}

template <class T>
Q at(const QuatPlanes<T>& p, std::size_t row, std::size_t lane) {
    const std::size_t i = row * p.stride() + lane;
    return {double(p.plane(0)[i]), double(p.plane(1)[i]), double(p.plane(2)[i]), double(p.plane(3)[i])};
}

// Largest rotation distance between a's and b's quaternions (all rows, all lanes).
template <class T>
double max_distance(const QuatPlanes<T>& a, const QuatPlanes<T>& b) {
    double worst = 0;
    for (std::size_t r = 0; r < a.frames(); ++r)
        for (std::size_t l = 0; l < a.lanes(); ++l) worst = std::max(worst, rotation_distance(at(a, r, l), at(b, r, l)));
    return worst;
}

template <class T>
double reconstruction_tolerance() {
    return sizeof(T) == 8 ? 1e-12 : 2e-5;
}

// ---- Perfect reconstruction ---------------------------------------------------------------
struct Case {
    Scheme scheme;
    std::size_t frames;
};

class Reconstruction : public ::testing::TestWithParam<Case> {};

template <class T>
void expect_perfect_reconstruction(const std::vector<Signal>& signal, Scheme scheme, const char* what) {
    const QuatPlanes<T> original = to_planes<T>(signal);
    for (int levels = 1; levels <= max_levels(original.frames()); ++levels) {
        QuatPlanes<T> q = original.clone();
        forward(q, scheme, levels);
        inverse(q, scheme, levels);
        EXPECT_LE(max_distance(q, original), reconstruction_tolerance<T>())
            << what << ", " << scheme_name(scheme) << ", " << original.frames() << " frames, " << levels << " levels";
    }
}

TEST_P(Reconstruction, WhiteNoiseSmoothAndRealSignals) {
    const auto [scheme, frames] = GetParam();
    const auto noise = white_noise(frames, 5, frames), wave = smooth(frames, 3), real = real_capture(frames);
    expect_perfect_reconstruction<double>(noise, scheme, "white noise");
    expect_perfect_reconstruction<float>(noise, scheme, "white noise");
    expect_perfect_reconstruction<double>(wave, scheme, "smooth");
    expect_perfect_reconstruction<float>(wave, scheme, "smooth");
    expect_perfect_reconstruction<double>(real, scheme, "louise.bvh");
    expect_perfect_reconstruction<float>(real, scheme, "louise.bvh");
}

std::vector<Case> cases() {
    std::vector<Case> c;
    for (Scheme s : {Scheme::haar, Scheme::linear})
        for (std::size_t n : {2, 3, 5, 1000, 1001, 1024}) c.push_back({s, n});
    return c;
}
INSTANTIATE_TEST_SUITE_P(Lengths, Reconstruction, ::testing::ValuesIn(cases()), [](const auto& info) {
    return std::string(scheme_name(info.param.scheme)) + "_" + std::to_string(info.param.frames);
});

TEST(Reconstruction, IsExactAsVectorsNotOnlyAsRotations) {
    // The inverse restores each quaternion's sign too (a signal flipping hemispheres is legal input).
    auto s = white_noise(257, 3, 7);
    for (auto& lane : s)
        for (std::size_t f = 0; f < lane.size(); f += 3) lane[f] = {-lane[f].w, -lane[f].x, -lane[f].y, -lane[f].z};
    for (Scheme scheme : {Scheme::haar, Scheme::linear}) {
        const QuatPlanes<double> original = to_planes<double>(s);
        QuatPlanes<double> q = original.clone();
        forward(q, scheme, max_levels(q.frames()));
        inverse(q, scheme, max_levels(q.frames()));
        double worst = 0;
        for (std::size_t r = 0; r < q.frames(); ++r)
            for (std::size_t l = 0; l < q.lanes(); ++l)
                worst = std::max(worst, testing::component_distance(at(q, r, l), at(original, r, l)));
        EXPECT_LE(worst, 1e-13) << scheme_name(scheme);
    }
}

TEST(Reconstruction, NonUnitInputReconstructsAfterRenormalize) {
    auto s = white_noise(100, 4, 11);
    for (auto& lane : s)
        for (std::size_t f = 0; f < lane.size(); ++f) {
            const double k = 1 + 1e-3 * std::sin(double(f));
            lane[f] = {lane[f].w * k, lane[f].x * k, lane[f].y * k, lane[f].z * k};
        }
    const QuatPlanes<double> original = to_planes<double>(s);
    for (Scheme scheme : {Scheme::haar, Scheme::linear}) {
        QuatPlanes<double> q = original.clone();
        renormalize(q);
        for (std::size_t r = 0; r < q.frames(); ++r) EXPECT_NEAR(norm(at(q, r, 2)), 1.0, 1e-15);
        forward(q, scheme, 6);
        inverse(q, scheme, 6);
        EXPECT_LE(max_distance(q, original), 1e-12) << scheme_name(scheme);
    }
}

// ---- Coefficients against the direct formulas --------------------------------------------
template <class T>
void expect_coefficients_match_reference(const std::vector<Signal>& signal, Scheme scheme, int levels, double tol) {
    QuatPlanes<T> q = to_planes<T>(signal);
    const std::size_t frames = q.frames();
    forward(q, scheme, levels);
    for (std::size_t lane = 0; lane < signal.size(); ++lane) {
        Signal x = signal[lane];
        for (int j = 1; j <= levels; ++j) {
            const RefLevel ref = ref_level(x, scheme);
            const Band b = detail_band(frames, j);
            ASSERT_EQ(b.count, ref.detail.size());
            for (std::size_t k = 0; k < b.count; ++k)
                ASSERT_LE(rotation_distance(at(q, b.first + k * b.step, lane), ref.detail[k]), tol)
                    << scheme_name(scheme) << " detail_" << j << "[" << k << "] lane " << lane;
            x = ref.coarse;
        }
        const Band c = coarse_band(frames, levels);
        ASSERT_EQ(c.count, x.size());
        for (std::size_t k = 0; k < c.count; ++k)
            ASSERT_LE(rotation_distance(at(q, c.first + k * c.step, lane), x[k]), tol)
                << scheme_name(scheme) << " coarse[" << k << "] lane " << lane;
    }
}

TEST(Coefficients, MatchTheDirectFormulas) {
    for (Scheme scheme : {Scheme::haar, Scheme::linear})
        for (std::size_t frames : {2, 3, 5, 6, 7, 64, 101}) {
            for (int levels = 1; levels <= max_levels(frames); ++levels) {
                expect_coefficients_match_reference<double>(smooth(frames, 3), scheme, levels, 1e-12);
                expect_coefficients_match_reference<double>(white_noise(frames, 3, frames), scheme, levels, 1e-12);
                expect_coefficients_match_reference<float>(smooth(frames, 3), scheme, levels, 2e-5);
            }
        }
    expect_coefficients_match_reference<double>(real_capture(300), Scheme::linear, 5, 1e-12);
    expect_coefficients_match_reference<double>(real_capture(300), Scheme::haar, 5, 1e-12);
}

TEST(Coefficients, HaarCoarseAreTheGeodesicMidpoints) {
    const auto s = white_noise(40, 3, 5);
    QuatPlanes<double> q = to_planes<double>(s);
    forward(q, Scheme::haar, 1);
    for (std::size_t l = 0; l < 3; ++l)
        for (std::size_t i = 0; i < 20; ++i) {
            const Q mid = ref_slerp(s[l][2 * i], s[l][2 * i + 1], 0.5);
            EXPECT_LE(rotation_distance(at(q, 2 * i, l), mid), 1e-14);
            // A midpoint is equidistant from its two samples.
            EXPECT_NEAR(rotation_distance(at(q, 2 * i, l), s[l][2 * i]), rotation_distance(at(q, 2 * i, l), s[l][2 * i + 1]), 1e-13);
        }
}

TEST(Coefficients, DetailsOfAConstantSignalAreTheIdentity) {
    const Q c = axis_angle<double>(1, -2, 0.5, 2.5);
    for (Scheme scheme : {Scheme::haar, Scheme::linear})
        for (std::size_t frames : {2, 9, 64}) {
            std::vector<Signal> s(2, Signal(frames, c));
            QuatPlanes<double> q = to_planes<double>(s);
            const int levels = max_levels(frames);
            forward(q, scheme, levels);
            for (int j = 1; j <= levels; ++j) {
                const Band b = detail_band(frames, j);
                for (std::size_t k = 0; k < b.count; ++k)
                    EXPECT_LE(rotation_distance(at(q, b.first + k * b.step, 0), identity<double>()), 1e-15);
            }
            const Band cb = coarse_band(frames, levels);
            for (std::size_t k = 0; k < cb.count; ++k) EXPECT_LE(rotation_distance(at(q, cb.first + k * cb.step, 1), c), 1e-15);
        }
}

TEST(Levels, CountsAndBands) {
    EXPECT_EQ(max_levels(0), 0);
    EXPECT_EQ(max_levels(1), 0);
    EXPECT_EQ(max_levels(2), 1);
    EXPECT_EQ(max_levels(3), 2);  // 3 -> 2 -> 1
    EXPECT_EQ(max_levels(5), 3);  // 5 -> 3 -> 2 -> 1
    EXPECT_EQ(max_levels(1024), 10);
    EXPECT_EQ(max_levels(1025), 11);
    // 1001 -> 501 -> 251: detail_1 has 500 rows at 1, 3, ...; detail_2 250 at 2, 6, ...
    EXPECT_EQ(detail_band(1001, 1).count, 500u);
    EXPECT_EQ(detail_band(1001, 2).first, 2u);
    EXPECT_EQ(detail_band(1001, 2).step, 4u);
    EXPECT_EQ(detail_band(1001, 2).count, 250u);
    EXPECT_EQ(coarse_band(1001, 2).count, 251u);
    EXPECT_EQ(coarse_band(1001, 2).step, 4u);
}

TEST(Levels, TooManyOrTooFewAreErrors) {
    QuatPlanes<double> q(5, 1);
    EXPECT_THROW(forward(q, Scheme::haar, 4), TransformError);
    EXPECT_THROW(forward(q, Scheme::linear, 0), TransformError);
    EXPECT_THROW(inverse(q, Scheme::linear, 4), TransformError);
    QuatPlanes<double> one(1, 1);
    EXPECT_THROW(forward(one, Scheme::haar, 1), TransformError);
    try {
        forward(q, Scheme::haar, 9);
        FAIL() << "expected a TransformError";
    } catch (const TransformError& e) {
        EXPECT_NE(std::string(e.what()).find("allowed 1 to 3"), std::string::npos) << e.what();
    }
}

// ---- Denoising (section VI) ---------------------------------------------------------------
TEST(Denoise, ZeroLevelsReturnsTheInput) {
    for (Scheme scheme : {Scheme::haar, Scheme::linear}) {
        const QuatPlanes<double> original = to_planes<double>(real_capture(500));
        QuatPlanes<double> q = original.clone();
        denoise(q, scheme, 4, 0);
        EXPECT_LE(max_distance(q, original), 1e-12);
    }
}

TEST(Denoise, ResetsTheFinestDetailsToTheIdentity) {
    QuatPlanes<double> q = to_planes<double>(white_noise(64, 2, 3));
    forward(q, Scheme::linear, 4);
    const QuatPlanes<double> before = q.clone();
    reset_details(q, 2);
    for (int j = 1; j <= 4; ++j) {
        const Band b = detail_band(64, j);
        for (std::size_t k = 0; k < b.count; ++k) {
            const Q got = at(q, b.first + k * b.step, 1);
            const Q expected = j <= 2 ? identity<double>() : at(before, b.first + k * b.step, 1);
            EXPECT_EQ(testing::component_distance(got, expected), 0.0) << "detail_" << j;
        }
    }
    const Band c = coarse_band(64, 4);
    EXPECT_EQ(testing::component_distance(at(q, c.first, 0), at(before, c.first, 0)), 0.0);
}

TEST(Denoise, RemovesWhiteNoiseFromASmoothMotion) {
    // A smooth motion plus small random rotations: zeroing the finest details brings it closer
    // to the clean motion (the paper's Figure 11, linear better than Haar).
    const std::size_t frames = 1024;
    const auto clean = smooth(frames, 4);
    auto noisy = clean;
    std::mt19937_64 rng(99);
    std::normal_distribution<double> n(0, 0.02);
    for (auto& lane : noisy)
        for (auto& q : lane) q = ref_mul(q, axis_angle<double>(n(rng), n(rng), n(rng) + 1e-12, std::abs(n(rng)) * 3));
    const QuatPlanes<double> clean_p = to_planes<double>(clean), noisy_p = to_planes<double>(noisy);
    auto rms = [&](const QuatPlanes<double>& a) {
        double s = 0;
        for (std::size_t r = 0; r < frames; ++r)
            for (std::size_t l = 0; l < 4; ++l) s += std::pow(rotation_distance(at(a, r, l), at(clean_p, r, l)), 2);
        return std::sqrt(s / double(frames * 4));
    };
    const double before = rms(noisy_p);
    double after[2];
    for (Scheme scheme : {Scheme::haar, Scheme::linear}) {
        QuatPlanes<double> q = noisy_p.clone();
        denoise(q, scheme, 3, 2);
        after[int(scheme)] = rms(q);
    }
    EXPECT_LT(after[int(Scheme::linear)], 0.6 * before);
    EXPECT_LT(after[int(Scheme::linear)], after[int(Scheme::haar)]);
}

TEST(Denoise, RejectsMoreZeroedLevelsThanLevels) {
    QuatPlanes<double> q(64, 1);
    EXPECT_THROW(denoise(q, Scheme::haar, 3, 4), TransformError);
    EXPECT_THROW(denoise(q, Scheme::haar, 3, -1), TransformError);
}

}  // namespace
}  // namespace qlift
