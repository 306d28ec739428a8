// Features (engine/analysis/features.hpp) against hand-computed values of a synthetic signal with known
// detail angles; absent levels; rate independence on a bundled capture; and the features job
// (engine/jobs/feature_archive.hpp): deterministic across thread counts, windows, refusals.

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <hdf5.h>

#include "base/levels.hpp"
#include "engine/analysis/features.hpp"
#include "engine/jobs/common.hpp"
#include "engine/jobs/feature_archive.hpp"
#include "engine/analysis/resample.hpp"
#include "io/archive.hpp"
#include "io/bvh.hpp"
#include "tests/fixtures/quat_testing.hpp"
#include "tests/fixtures/temp_dir.hpp"

namespace qlift {
namespace {

using testing::axis_angle;

using testing::put;  // tests/fixtures/quat_testing.hpp

std::size_t column(const std::vector<std::string>& cols, const std::string& name) {
    const auto it = std::find(cols.begin(), cols.end(), name);
    EXPECT_NE(it, cols.end()) << name;
    return std::size_t(it - cols.begin());
}

// Haar, one level: even frames the identity, odd frame 2i+1 a turn of t_i about x. The midpoint
// of (identity, turn t) is the turn t/2, and the detail o m^-1 the turn t/2 as well: detail
// angles t_i / 2; the coarse signal is the turns t_i / 2 about x.
TEST(Features, HandComputedValuesOfAKnownSignal) {
    const double t[4] = {0.1, 0.2, 0.3, 0.4};
    QuatPlanes<double> q(8, 1);
    for (int i = 0; i < 4; ++i) {
        put(q, 2 * i, 0, {1, 0, 0, 0});
        put(q, 2 * i + 1, 0, axis_angle<double>(1, 0, 0, t[i]));
    }
    FeatureOptions o;
    o.scheme = Scheme::haar;
    o.levels = 1;
    o.rate = 30;
    const auto cols = feature_columns({"j"}, 1);
    ASSERT_EQ(cols.size(), columns_per_joint(1));
    std::vector<float> f(cols.size());
    window_features(q, 0, 8, o, f.data());
    // Detail angles 0.05, 0.1, 0.15, 0.2.
    const double e = (0.05 * 0.05 + 0.1 * 0.1 + 0.15 * 0.15 + 0.2 * 0.2) / 4;  // 0.01875
    EXPECT_NEAR(f[column(cols, "j/1/log_energy")], std::log(e + 1e-10), 1e-5);
    EXPECT_NEAR(f[column(cols, "j/1/mean")], 0.125, 1e-6);
    EXPECT_NEAR(f[column(cols, "j/1/std")], std::sqrt(e - 0.125 * 0.125), 1e-6);  // 0.0559
    EXPECT_NEAR(f[column(cols, "j/1/p90")], 0.2, 1e-6);                           // ceil(3.6) = 4th smallest
    // Coarse: turns 0.05, 0.1, 0.15, 0.2 about x. Their normalized quaternion sum is the turn
    // whose half-angle is the mean direction: atan2(sum sin(a/2), sum cos(a/2)) * 2.
    double ss = 0, sc = 0;
    for (double a : {0.05, 0.1, 0.15, 0.2}) ss += std::sin(a / 2), sc += std::cos(a / 2);
    const double mu = 2 * std::atan2(ss, sc);  // ~0.125
    EXPECT_NEAR(f[column(cols, "j/coarse/mean_x")], mu, 1e-6);
    EXPECT_NEAR(f[column(cols, "j/coarse/mean_y")], 0, 1e-7);
    EXPECT_NEAR(f[column(cols, "j/coarse/mean_z")], 0, 1e-7);
    double a2 = 0, amax = 0;
    for (double a : {0.05, 0.1, 0.15, 0.2}) a2 += (a - mu) * (a - mu), amax = std::max(amax, std::abs(a - mu));
    EXPECT_NEAR(f[column(cols, "j/coarse/spread")], std::sqrt(a2 / 4), 1e-6);
    EXPECT_NEAR(f[column(cols, "j/coarse/spread_x")], std::sqrt(a2 / 4), 1e-6);
    EXPECT_NEAR(f[column(cols, "j/coarse/spread_y")], 0, 1e-7);
    EXPECT_NEAR(f[column(cols, "j/coarse/range")], amax, 1e-6);
    // Consecutive coarse samples 0.05 rad apart, one per 2 frames at 30 Hz: 0.75 rad/s.
    EXPECT_NEAR(f[column(cols, "j/coarse/speed_mean")], 0.75, 1e-5);
    EXPECT_NEAR(f[column(cols, "j/coarse/speed_p90")], 0.75, 1e-5);
}

TEST(Features, AbsentLevelsGiveIdentityDetailsAndTheColumnsStay) {
    QuatPlanes<float> q(3, 2);  // 3 frames allow 2 levels
    std::mt19937_64 rng(1);
    for (std::size_t f = 0; f < 3; ++f)
        for (std::size_t l = 0; l < 2; ++l) put(q, f, l, testing::random_rotation<double>(rng));
    FeatureOptions o;
    o.levels = 4;
    const auto cols = feature_columns({"a", "b"}, 4);
    std::vector<float> f(cols.size(), -99);
    window_features(q, 0, 3, o, f.data());
    for (const char* lane : {"a", "b"}) {
        for (int level : {3, 4}) {
            const std::string p = std::string(lane) + "/" + std::to_string(level) + "/";
            EXPECT_FLOAT_EQ(f[column(cols, p + "log_energy")], float(std::log(1e-10)));
            EXPECT_EQ(f[column(cols, p + "mean")], 0.0f);
            EXPECT_EQ(f[column(cols, p + "std")], 0.0f);
            EXPECT_EQ(f[column(cols, p + "p90")], 0.0f);
        }
        EXPECT_GT(f[column(cols, std::string(lane) + "/1/mean")], 0.0f);
        // One coarse sample after 2 levels: no speed, no spread.
        EXPECT_EQ(f[column(cols, std::string(lane) + "/coarse/speed_mean")], 0.0f);
        EXPECT_NEAR(f[column(cols, std::string(lane) + "/coarse/spread")], 0.0f, 1e-6);
    }
    std::vector<float> one(cols.size());
    window_features(q, 1, 1, o, one.data());  // a single frame: no level at all
    EXPECT_FLOAT_EQ(one[column(cols, "a/1/log_energy")], float(std::log(1e-10)));
    for (float v : one) EXPECT_TRUE(std::isfinite(v));
}

TEST(Features, RootLanesAreTheChainProducts) {
    // Joint 0 root, 1 child of 0, 2 child of 1: lane 2@root is q1 q2, 1@root is q1.
    QuatPlanes<double> q(1, 3);
    const Quat<double> a = axis_angle<double>(1, 0, 0, 0.3), b = axis_angle<double>(0, 1, 0, 0.5),
                       c = axis_angle<double>(0, 0, 1, 0.7);
    put(q, 0, 0, a), put(q, 0, 1, b), put(q, 0, 2, c);
    const auto lanes = feature_lanes(q, {-1, 0, 1}, JointFrame::both);
    ASSERT_EQ(lanes.lanes(), 5u);
    EXPECT_EQ(feature_lane_names({"r", "u", "v"}, {-1, 0, 1}, JointFrame::both),
              (std::vector<std::string>{"r", "u", "v", "u@root", "v@root"}));
    auto get = [&](std::size_t l) { return Quat<double>{lanes.plane(0)[l], lanes.plane(1)[l], lanes.plane(2)[l], lanes.plane(3)[l]}; };
    // b c written out: (cos .25, 0, sin .25, 0)(cos .35, 0, 0, sin .35).
    const double cb = std::cos(0.25), sb = std::sin(0.25), cc = std::cos(0.35), sc = std::sin(0.35);
    const Quat<double> bc{cb * cc, sb * sc, sb * cc, cb * sc};
    EXPECT_TRUE(testing::same_rotation(get(3), b, 1e-12));
    EXPECT_TRUE(testing::same_rotation(get(4), bc, 1e-12));
    EXPECT_TRUE(testing::same_rotation(get(0), a, 0));
    EXPECT_THROW(feature_lanes(q, {-1, 2, 1}, JointFrame::root), std::invalid_argument);
}

// The same motion at 60 and at 120 fps: features at the common 30 Hz agree within the
// documented tolerance (docs/method.md "Recognition features").
TEST(Features, RateIndependentOnABundledCapture) {
    const io::BvhMotion m = io::read_bvh(QLIFT_TEST_DATA_DIR "/cmu_131_03.bvh");
    const std::vector<double> rot = io::bvh_rotations(m);
    const std::size_t joints = rot.size() / (4 * m.frames);
    const auto q120 = QuatPlanes<double>::from_interleaved(rot.data(), m.frames, joints);
    const double rate = 1 / m.frame_time;
    FeatureOptions o;
    o.frame = JointFrame::local;
    const auto cols = feature_columns(std::vector<std::string>(joints, "j"), o.levels);
    std::vector<float> f120(cols.size()), other(cols.size());
    const auto a = resample(q120, rate, 30);
    window_features(a, 0, a.frames(), o, f120.data());
    // Joints whose every frame-to-frame step is under 3 degrees (as in tests/engine/test_resample.cpp:
    // some of this capture's joints jump by up to 180 degrees between frames, and a 50 Hz copy
    // cannot hold such a jump, so their features differ: reported, not held to the tolerance).
    std::vector<bool> smooth(joints, true);
    for (std::size_t f = 1; f < m.frames; ++f)
        for (std::size_t l = 0; l < joints; ++l) {
            const std::size_t i = f * q120.stride() + l, j = i - q120.stride();
            const Quat<double> x{q120.plane(0)[i], q120.plane(1)[i], q120.plane(2)[i], q120.plane(3)[i]};
            const Quat<double> y{q120.plane(0)[j], q120.plane(1)[j], q120.plane(2)[j], q120.plane(3)[j]};
            if (testing::rotation_distance(x, y) > 3 * M_PI / 180) smooth[l] = false;
        }
    // 60 fps (the brief's case; its frames fall near the 30 Hz ones) and 50 fps (they do not).
    for (double r : {60.0, 50.0}) {
        const auto b = resample(resample(q120, rate, r), r, 30);
        ASSERT_NEAR(double(a.frames()), double(b.frames()), 1);
        window_features(b, 0, std::min(a.frames(), b.frames()), o, other.data());
        // Angles (rad) and speeds (rad/s) within 0.02 + 5 %; log energies within 0.3 (a factor 1.35).
        std::size_t off = 0;
        double worst_log = 0, worst_rel = 0;
        for (std::size_t c = 0; c < cols.size(); ++c) {
            const double x = f120[c], y = other[c];
            const std::size_t k = c % columns_per_joint(o.levels);
            if (!smooth[c / columns_per_joint(o.levels)]) continue;
            if (k < std::size_t(o.levels) * 4 && k % 4 == 0) {
                worst_log = std::max(worst_log, std::abs(x - y));
                off += std::abs(x - y) > 0.3;
            } else {
                const double tol = 0.02 + 0.05 * std::max(std::abs(x), std::abs(y));
                worst_rel = std::max(worst_rel, std::abs(x - y) / tol);
                off += std::abs(x - y) > tol;
            }
        }
        std::printf("%g vs 120 fps: worst log-energy difference %.3f, worst other difference %.2f of its tolerance\n", r,
                    worst_log, worst_rel);
        EXPECT_EQ(off, 0u) << r << " fps";
    }
}

// Length independence: a periodic motion (period 32 frames at 30 Hz) described over 4 and over 8
// periods gives the same features (means over samples, never sums) up to the ends' effect.
TEST(Features, LengthIndependentOnAPeriodicMotion) {
    const std::size_t lanes = 5, period = 32;
    QuatPlanes<double> q(8 * period, lanes);
    for (std::size_t f = 0; f < q.frames(); ++f)
        for (std::size_t l = 0; l < lanes; ++l) {
            const double t = 2 * M_PI * double(f) / double(period);
            const Quat<double> a = axis_angle<double>(1, 0.3 * double(l), 0.1, 0.6 * std::sin(t + double(l)));
            const Quat<double> b = axis_angle<double>(0, 1, 0.2, 0.2 * std::cos(3 * t));
            put(q, f, l, {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
                          a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w});
        }
    FeatureOptions o;
    const auto cols = feature_columns(std::vector<std::string>(lanes, "j"), o.levels);
    std::vector<float> shorter(cols.size()), longer(cols.size());
    window_features(q, 0, 4 * period, o, shorter.data());
    window_features(q, 0, 8 * period, o, longer.data());
    for (std::size_t c = 0; c < cols.size(); ++c) {
        const std::size_t k = c % columns_per_joint(o.levels);
        const double tol = k < std::size_t(o.levels) * 4 && k % 4 == 0 ? 0.05 : 0.01 + 0.03 * std::abs(double(longer[c]));
        EXPECT_NEAR(shorter[c], longer[c], tol) << cols[c] << " column " << c;
    }
}

class FeatureJob : public ::testing::Test {
protected:
    testing::TempDir dir{"qlift_features"};
    std::filesystem::path archive() {
        const auto p = dir / "in.h5";
        if (!std::filesystem::exists(p)) {
            const std::string cmd = std::string(QLIFT_CLI_PATH) + " import " + QLIFT_TEST_DATA_DIR "/cmu_131_03.bvh " +
                                    p.string() + " > /dev/null";
            EXPECT_EQ(std::system(cmd.c_str()), 0);
        }
        return p;
    }
};


TEST_F(FeatureJob, DeterministicAcrossThreadsAndWindowed) {
    jobs::FeatureRequest r;
    r.in = archive();
    r.window = 2;
    r.hop = 1;
    r.out = dir / "one.csv";
    r.exec.threads = 1;
    const auto a = jobs::features_archive(r);
    r.out = dir / "two.csv";
    r.exec.threads = 2;
    r.options.exec.threads = 2;
    const auto b = jobs::features_archive(r);
    EXPECT_EQ(a.rows, 8u);  // 276 frames at 30 Hz, windows of 60 every 30: starts 0 .. 210
    EXPECT_EQ(a.rows, b.rows);
    std::ifstream fa(dir / "one.csv"), fb(dir / "two.csv");
    std::stringstream sa, sb;
    sa << fa.rdbuf(), sb << fb.rdbuf();
    EXPECT_EQ(sa.str(), sb.str());
    EXPECT_NE(sa.str().find("cmu_131_03,840,1077,"), std::string::npos);  // the last window, in 120 Hz frames
}

TEST_F(FeatureJob, RefusesAWindowLongerThanAClipAndLeavesNothing) {
    jobs::FeatureRequest r;
    r.in = archive();
    r.out = dir / "f.h5";
    r.window = 10;  // the clip is 9.18 s
    EXPECT_THROW(jobs::features_archive(r), InputError);
    EXPECT_FALSE(std::filesystem::exists(r.out));
}

// joint_names that do not name every joint (too few or too many) are refused with one line that
// names the file, clip, dataset and both lengths: the columns are never renamed joint0, joint1, ...
TEST_F(FeatureJob, RefusesJointNamesOfAnotherLength) {
    for (const std::size_t names : {std::size_t(30), std::size_t(32)}) {
        const auto in = dir / ("names_" + std::to_string(names) + ".h5");
        std::filesystem::copy_file(archive(), in);
        {
            const hid_t f = H5Fopen(in.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
            ASSERT_GE(f, 0);
            ASSERT_GE(H5Ldelete(f, "clips/cmu_131_03/joint_names", H5P_DEFAULT), 0);
            std::vector<std::string> text;
            for (std::size_t j = 0; j < names; ++j) text.push_back(std::string(1, 'n').append(std::to_string(j)));
            std::vector<const char*> ptrs;
            for (const auto& t : text) ptrs.push_back(t.c_str());
            const hsize_t dims[1] = {names};
            const hid_t space = H5Screate_simple(1, dims, nullptr);
            const hid_t type = H5Tcopy(H5T_C_S1);
            H5Tset_size(type, H5T_VARIABLE);
            H5Tset_cset(type, H5T_CSET_UTF8);
            const hid_t ds = H5Dcreate2(f, "clips/cmu_131_03/joint_names", type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
            ASSERT_GE(ds, 0);
            ASSERT_GE(H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, ptrs.data()), 0);
            H5Dclose(ds), H5Tclose(type), H5Sclose(space), H5Fclose(f);
        }
        jobs::FeatureRequest r;
        r.in = in;
        r.out = dir / "f.csv";
        try {
            jobs::features_archive(r);
            ADD_FAILURE() << names << " names: accepted";
        } catch (const FileError& e) {
            EXPECT_EQ(std::string(e.what()), in.string() + ": clip 'cmu_131_03': dataset 'joint_names' has " +
                                                 std::to_string(names) + " names; the rotations have 31 joints");
        }
        EXPECT_FALSE(std::filesystem::exists(r.out));
    }
}

}  // namespace
}  // namespace qlift
