// Tests of BVH export (io/bvh_write.hpp) and of the generic dataset readers it uses
// (ArchiveReader::has_dataset / read_dataset / read_strings).
//
// Honesty rules: Euler angles are checked by rebuilding the quaternion with an axis-by-axis
// Hamilton product written here, never with the code under test; round trips compare against
// what the reader (io/bvh.cpp) parses from the original files; expected texts are written by
// hand.

#include "tests/fixtures/temp_dir.hpp"
#include "io/archive.hpp"
#include "io/bvh.hpp"
#include "io/bvh_checks.hpp"
#include "io/bvh_write.hpp"

#include <gtest/gtest.h>
#include <hdf5.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <numbers>
#include <optional>
#include <random>
#include <span>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace qlift::io;

namespace {

using C = BvhChannel;
using Q = std::array<double, 4>;  // (w, x, y, z)
using A3 = std::array<double, 3>;

const std::string data_dir = QLIFT_TEST_DATA_DIR;

// ---- independent quaternion helpers -------------------------------------------------------

Q mul(const Q& a, const Q& b) {
    return {a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
            a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
            a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]};
}

/// Rotation by `degrees` about the X, Y or Z axis of a rotation channel.
Q axis_rotation(C axis, double degrees) {
    const double h = degrees * std::numbers::pi / 360.0;
    Q q{std::cos(h), 0, 0, 0};
    switch (axis) {
        case C::Xrotation: q[1] = std::sin(h); break;
        case C::Yrotation: q[2] = std::sin(h); break;
        case C::Zrotation: q[3] = std::sin(h); break;
        default: ADD_FAILURE() << "not a rotation axis";
    }
    return q;
}

/// R_axes[0](angles[0]) * R_axes[1](angles[1]) * ... (intrinsic, BVH order).
Q compose(const std::vector<C>& axes, const A3& angles) {
    Q q{1, 0, 0, 0};
    for (std::size_t i = 0; i < axes.size(); ++i) q = mul(q, axis_rotation(axes[i], angles[i]));
    return q;
}

/// Angle between two rotations: 2 atan2(|vec(a* b)|, |w(a* b)|); q and -q are the same; a and b
/// need not be normalized.
double rotation_distance(const Q& a, const Q& b) {
    const Q ac{a[0], -a[1], -a[2], -a[3]};
    const Q r = mul(ac, b);
    return 2 * std::atan2(std::sqrt(r[1] * r[1] + r[2] * r[2] + r[3] * r[3]), std::abs(r[0]));
}

Q random_unit(std::mt19937_64& rng) {
    std::normal_distribution<double> n;
    Q q{n(rng), n(rng), n(rng), n(rng)};
    const double s = 1 / std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (double& c : q) c *= s;
    return q;
}

Q negated(const Q& q) { return {-q[0], -q[1], -q[2], -q[3]}; }

const std::vector<std::vector<C>>& all_orders() {
    static const std::vector<std::vector<C>> orders{
        {C::Xrotation, C::Yrotation, C::Zrotation}, {C::Xrotation, C::Zrotation, C::Yrotation},
        {C::Yrotation, C::Xrotation, C::Zrotation}, {C::Yrotation, C::Zrotation, C::Xrotation},
        {C::Zrotation, C::Xrotation, C::Yrotation}, {C::Zrotation, C::Yrotation, C::Xrotation}};
    return orders;
}

std::string order_name(const std::vector<C>& axes) {
    std::string s;
    for (C c : axes) s += std::string(channel_name(c)).substr(0, 1);
    return s.empty() ? "(none)" : s;
}

/// Adversarial rotations for the order `axes`: gimbal lock exactly and nearly, half turns,
/// sign flips, tiny w, unnormalized inputs.
std::vector<Q> adversarial(const std::vector<C>& axes, std::mt19937_64& rng) {
    std::uniform_real_distribution<double> outer(-180.0, 180.0);
    std::vector<Q> out{{1, 0, 0, 0}, {-1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1},
                       {0, -1, 0, 0}, {0, 0, -1, 0}, {0, 0, 0, -1}};
    for (C c : {C::Xrotation, C::Yrotation, C::Zrotation}) {
        out.push_back(axis_rotation(c, 180));
        out.push_back(axis_rotation(c, -180));
        out.push_back(axis_rotation(c, 90));
        out.push_back(axis_rotation(c, -90));
        out.push_back(axis_rotation(c, 179.9999999));
        out.push_back(mul(axis_rotation(c, 180), axis_rotation(C::Yrotation, 90)));
    }
    // 180 degrees about diagonal axes: w exactly 0.
    const double r = 1 / std::sqrt(3.0);
    out.push_back({0, r, r, r});
    out.push_back({0, r, -r, r});
    out.push_back({0, std::sqrt(0.5), std::sqrt(0.5), 0});
    const std::vector<double> middles{90.0, -90.0, 89.9999, -89.9999, 90.0001, -90.0001, 90 - 1e-7, -90 + 1e-7,
                                      90 - 1e-10, 90 + 1e-12, -90 - 1e-13, 89.0, 0.0, 180.0, -180.0, 179.9999};
    for (double mid : middles) {
        for (int k = 0; k < 6; ++k) {
            const A3 angles{k == 0 ? 0.0 : outer(rng), mid, k == 1 ? 0.0 : outer(rng)};
            out.push_back(compose(axes, angles));
        }
        out.push_back(compose(axes, {30.0, mid, -30.0}));
        out.push_back(compose(axes, {30.0, mid, 30.0}));
        out.push_back(compose(axes, {180.0, mid, 180.0}));
    }
    // Near-antipodal: a rotation, its negation, and nearly-equal neighbours with w ~ 0 of
    // either sign.
    for (int k = 0; k < 20; ++k) {
        Q q = random_unit(rng);
        q[0] = (k % 2 ? 1 : -1) * 1e-17 * k;
        const double s = 1 / std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        for (double& c : q) c *= s;
        out.push_back(q);
        out.push_back(negated(q));
    }
    // Not normalized: the conversion must normalize.
    Q big = compose(axes, {10, 20, 30});
    for (double& c : big) c *= 3.5;
    out.push_back(big);
    Q small = compose(axes, {-100, 70, 5});
    for (double& c : small) c *= 1e-3;
    out.push_back(small);
    return out;
}

bool all_finite(const A3& a) { return std::isfinite(a[0]) && std::isfinite(a[1]) && std::isfinite(a[2]); }

// ---- Euler conversion -----------------------------------------------------------------------

TEST(EulerFromQuat, EveryOrderRandomAndAdversarialRebuildTheSameRotation) {
    std::mt19937_64 rng(12345);
    double worst = 0;
    for (const auto& axes : all_orders()) {
        std::vector<Q> cases = adversarial(axes, rng);
        for (int k = 0; k < 5000; ++k) cases.push_back(random_unit(rng));
        for (std::size_t k = 0; k < 200; ++k) cases.push_back(negated(cases[k]));
        for (std::size_t n = 0; n < cases.size(); ++n) {
            const Q& q = cases[n];
            const A3 a = euler_from_quat(q, axes);
            ASSERT_TRUE(all_finite(a)) << order_name(axes) << " case " << n;
            const double d = rotation_distance(q, compose(axes, a));
            worst = std::max(worst, d);
            EXPECT_LE(d, 1e-9) << order_name(axes) << " case " << n << ": angles " << a[0] << " " << a[1] << " "
                               << a[2];
            // Principal ranges without a previous frame.
            EXPECT_LE(std::abs(a[1]), 90.0 + 1e-9) << order_name(axes) << " case " << n;
            EXPECT_LE(std::abs(a[0]), 180.0 + 1e-9) << order_name(axes) << " case " << n;
            EXPECT_LE(std::abs(a[2]), 180.0 + 1e-9) << order_name(axes) << " case " << n;
        }
    }
    std::printf("euler_from_quat, 3 axes: worst rebuild error %.3g rad\n", worst);
}

TEST(EulerFromQuat, GimbalLockConvention) {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> outer(-170.0, 170.0);
    for (const auto& axes : all_orders()) {
        for (double mid : {90.0, -90.0}) {
            for (int k = 0; k < 50; ++k) {
                const Q q = compose(axes, {outer(rng), mid, outer(rng)});
                const A3 a = euler_from_quat(q, axes);
                // Without history: all of the rotation in the first angle, the last one 0.
                EXPECT_EQ(a[2], 0.0) << order_name(axes);
                EXPECT_NEAR(a[1], mid, 1e-9) << order_name(axes);
                EXPECT_LE(rotation_distance(q, compose(axes, a)), 1e-9) << order_name(axes);
                // With history: the last angle stays where it was, still the same rotation.
                const A3 prev{outer(rng), mid, outer(rng)};
                const A3 b = euler_from_quat(q, axes, &prev);
                ASSERT_TRUE(all_finite(b));
                EXPECT_NEAR(b[2], prev[2], 1e-9) << order_name(axes);
                EXPECT_LE(rotation_distance(q, compose(axes, b)), 1e-9) << order_name(axes);
            }
        }
    }
}

TEST(EulerFromQuat, PreviousFrameGivesCloseAnglesOfTheSameRotation) {
    std::mt19937_64 rng(99);
    std::uniform_real_distribution<double> any(-1000.0, 1000.0);
    for (const auto& axes : all_orders()) {
        for (int k = 0; k < 3000; ++k) {
            const Q q = random_unit(rng);
            const A3 prev{any(rng), any(rng), any(rng)};
            const A3 a = euler_from_quat(q, axes, &prev);
            ASSERT_TRUE(all_finite(a));
            EXPECT_LE(rotation_distance(q, compose(axes, a)), 1e-9) << order_name(axes);
            for (int i = 0; i < 3; ++i) EXPECT_LE(std::abs(a[i] - prev[i]), 180.0 + 1e-9) << order_name(axes) << i;
        }
    }
}

// A smooth curve (spinning past 360 degrees, middle angle beyond 90 for a while) is tracked
// exactly, not folded into principal ranges: frame-to-frame continuity recovers the original.
TEST(EulerFromQuat, SmoothCurvesAreTrackedWithoutJumps) {
    for (const auto& axes : all_orders()) {
        A3 prev{};
        const int n = 2000;
        for (int f = 0; f < n; ++f) {
            const double t = double(f) / n;
            // Frame 0 is (0, 0, 50), in the principal ranges; the middle angle then swings to
            // +-120 degrees, through (never exactly onto) gimbal lock and beyond it.
            const A3 truth{720.0 * t, 120.0 * std::sin(2 * std::numbers::pi * t),
                           50.0 + 30.0 * std::cos(6 * std::numbers::pi * t) - 30.0 - 400.0 * t};
            const Q q = compose(axes, truth);
            const A3 a = euler_from_quat(q, axes, f > 0 ? &prev : nullptr);
            for (int i = 0; i < 3; ++i)
                ASSERT_NEAR(a[i], truth[i], 1e-7) << order_name(axes) << " frame " << f << " angle " << i;
            prev = a;
        }
    }
}

TEST(EulerFromQuat, TwoAxesExactForRotationsAboutThoseAxes) {
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> any(-180.0, 180.0);
    const std::vector<C> rot{C::Xrotation, C::Yrotation, C::Zrotation};
    double worst = 0;
    for (C a : rot) {
        for (C b : rot) {
            if (a == b) continue;
            const std::vector<C> axes{a, b};
            std::vector<A3> angles{{0, 0, 0}, {0, 90, 0}, {0, -90, 0}, {37, 90, 0}, {-120, -90, 0}, {180, 0, 0},
                                   {0, 180, 0}, {180, 180, 0}, {12, 89.9999, 0}, {12, 90 - 1e-9, 0}, {-5, 179.9999, 0}};
            for (int k = 0; k < 2000; ++k) angles.push_back({any(rng), any(rng), 0});
            A3 prev{};
            for (std::size_t k = 0; k < angles.size(); ++k) {
                const Q q = compose(axes, angles[k]);
                for (const bool with_prev : {false, true}) {
                    const A3 e = euler_from_quat(with_prev ? negated(q) : q, axes, with_prev ? &prev : nullptr);
                    ASSERT_TRUE(all_finite(e));
                    EXPECT_EQ(e[2], 0.0);
                    const double d = rotation_distance(q, compose(axes, e));
                    worst = std::max(worst, d);
                    EXPECT_LE(d, 1e-9) << order_name(axes) << " " << angles[k][0] << " " << angles[k][1];
                    prev = e;
                }
            }
        }
    }
    std::printf("euler_from_quat, 2 axes: worst rebuild error %.3g rad\n", worst);
}

TEST(EulerFromQuat, OneAxisAndNone) {
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> any(-180.0, 180.0);
    for (C c : {C::Xrotation, C::Yrotation, C::Zrotation}) {
        const std::vector<C> axes{c};
        std::vector<double> angles{0, 180, -180, 90, -90, 179.9999999, 1e-9};
        for (int k = 0; k < 1000; ++k) angles.push_back(any(rng));
        for (double deg : angles) {
            const Q q = axis_rotation(c, deg);
            for (const Q& v : {q, negated(q)}) {
                const A3 e = euler_from_quat(v, axes);
                ASSERT_TRUE(all_finite(e));
                EXPECT_EQ(e[1], 0.0);
                EXPECT_EQ(e[2], 0.0);
                EXPECT_LE(std::abs(e[0]), 180.0 + 1e-9);
                EXPECT_LE(rotation_distance(q, compose(axes, e)), 1e-9) << order_name(axes) << " " << deg;
            }
        }
        const A3 prev{350, 0, 0};
        const A3 e = euler_from_quat(axis_rotation(c, -5), axes, &prev);
        EXPECT_NEAR(e[0], 355.0, 1e-9);
    }
    const A3 none = euler_from_quat({0.5, 0.5, 0.5, 0.5}, std::vector<C>{});
    EXPECT_EQ(none, (A3{0, 0, 0}));
}

TEST(EulerFromQuat, RejectsBadArguments) {
    const Q id{1, 0, 0, 0};
    EXPECT_THROW(euler_from_quat(id, std::vector<C>{C::Xrotation, C::Xrotation}), std::invalid_argument);
    EXPECT_THROW(euler_from_quat(id, std::vector<C>{C::Xposition}), std::invalid_argument);
    EXPECT_THROW(euler_from_quat(id, std::vector<C>{C::Xrotation, C::Yrotation, C::Zrotation, C::Xrotation}),
                 std::invalid_argument);
    const std::vector<C> xyz{C::Xrotation, C::Yrotation, C::Zrotation};
    EXPECT_THROW(euler_from_quat({0, 0, 0, 0}, xyz), std::invalid_argument);
    EXPECT_THROW(euler_from_quat({std::nan(""), 0, 0, 1}, xyz), std::invalid_argument);
    EXPECT_THROW(euler_from_quat({std::numeric_limits<double>::infinity(), 0, 0, 1}, xyz), std::invalid_argument);
    const A3 bad_prev{0, std::nan(""), 0};
    EXPECT_THROW(euler_from_quat(id, xyz, &bad_prev), std::invalid_argument);
}

// ---- text format ----------------------------------------------------------------------------

BvhJoint joint(std::string name, int parent, A3 offset, std::vector<C> channels,
               std::optional<A3> end_site = std::nullopt) {
    BvhJoint j;
    j.name = std::move(name);
    j.parent = parent;
    j.offset = offset;
    j.channels = std::move(channels);
    j.end_site = end_site;
    return j;
}

BvhMotion small_motion() {
    BvhMotion m;
    m.joints.push_back(joint("Hips", -1, {0, 0.5, -0.000001},
                             {C::Xposition, C::Yposition, C::Zposition, C::Zrotation, C::Xrotation, C::Yrotation}));
    m.joints.push_back(joint("Left Leg", 0, {1.25, -2, 0}, {C::Xrotation}, A3{0, -3.5, 1e-7}));
    m.joints.push_back(joint("Tail", 0, {0, 0, -1}, {}));
    m.joints.push_back(joint("Tip", 2, {0, 0, -0.1}, {C::Yrotation, C::Zrotation}, A3{0, 0, -0.05}));
    m.frames = 2;
    m.frame_time = 0.04;
    m.values = {1.5, 90.25, -3, 10, -20.1234567, 0.0000004, 45, 1, 2,
                0.1, 1e-7, -0.0, -0.0000004, 179.9999996, -180, -45.5, 0, 123.456};
    return m;
}

TEST(FormatBvh, HandWrittenExpectedText) {
    const std::string expected =
        "HIERARCHY\n"
        "ROOT Hips\n"
        "{\n"
        "\tOFFSET 0 0.5 -0.000001\n"
        "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
        "\tJOINT Left Leg\n"
        "\t{\n"
        "\t\tOFFSET 1.25 -2 0\n"
        "\t\tCHANNELS 1 Xrotation\n"
        "\t\tEnd Site\n"
        "\t\t{\n"
        "\t\t\tOFFSET 0 -3.5 0.0000001\n"
        "\t\t}\n"
        "\t}\n"
        "\tJOINT Tail\n"
        "\t{\n"
        "\t\tOFFSET 0 0 -1\n"
        "\t\tCHANNELS 0\n"
        "\t\tJOINT Tip\n"
        "\t\t{\n"
        "\t\t\tOFFSET 0 0 -0.1\n"
        "\t\t\tCHANNELS 2 Yrotation Zrotation\n"
        "\t\t\tEnd Site\n"
        "\t\t\t{\n"
        "\t\t\t\tOFFSET 0 0 -0.05\n"
        "\t\t\t}\n"
        "\t\t}\n"
        "\t}\n"
        "}\n"
        "MOTION\n"
        "Frames: 2\n"
        "Frame Time: 0.040000\n"
        "1.5 90.25 -3 10.000000 -20.123457 0.000000 45.000000 1.000000 2.000000\n"
        "0.1 0.0000001 -0 0.000000 180.000000 -180.000000 -45.500000 0.000000 123.456000\n";
    EXPECT_EQ(format_bvh(small_motion()), expected);
}

TEST(FormatBvh, ReadsBackAsTheSameMotion) {
    const BvhMotion m = small_motion();
    const BvhMotion back = parse_bvh(format_bvh(m), "small");
    ASSERT_EQ(back.joints.size(), m.joints.size());
    for (std::size_t j = 0; j < m.joints.size(); ++j) {
        EXPECT_EQ(back.joints[j].name, m.joints[j].name);
        EXPECT_EQ(back.joints[j].parent, m.joints[j].parent);
        EXPECT_EQ(back.joints[j].offset, m.joints[j].offset);
        EXPECT_EQ(back.joints[j].channels, m.joints[j].channels);
        EXPECT_EQ(back.joints[j].end_site, m.joints[j].end_site);
    }
    EXPECT_EQ(back.frames, 2u);
    EXPECT_EQ(back.frame_time, 0.04);
}

TEST(FormatBvh, SeveralRootsAndNoFrames) {
    BvhMotion m;
    m.joints.push_back(joint("A", -1, {0, 0, 0}, {C::Zrotation}));
    m.joints.push_back(joint("B", 0, {0, 1, 0}, {}, A3{0, 1, 0}));
    m.joints.push_back(joint("C", -1, {5, 0, 0}, {C::Xposition}));
    m.frames = 0;
    m.frame_time = 1.0 / 120;
    const std::string text = format_bvh(m);
    EXPECT_EQ(text,
              "HIERARCHY\nROOT A\n{\n\tOFFSET 0 0 0\n\tCHANNELS 1 Zrotation\n\tJOINT B\n\t{\n\t\tOFFSET 0 1 0\n"
              "\t\tCHANNELS 0\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 1 0\n\t\t}\n\t}\n}\n"
              "ROOT C\n{\n\tOFFSET 5 0 0\n\tCHANNELS 1 Xposition\n}\nMOTION\nFrames: 0\n"
              "Frame Time: 0.008333333333333333\n");
    const BvhMotion back = parse_bvh(text, "roots");
    ASSERT_EQ(back.joints.size(), 3u);
    EXPECT_EQ(back.joints[2].parent, -1);
    EXPECT_EQ(back.frame_time, 1.0 / 120);
}

/// A chain of `depth` joints J0 (root) ... J<depth-1>, no channels, no frames, an End Site last.
BvhMotion chain(std::size_t depth) {
    BvhMotion m;
    m.frame_time = 0.01;
    for (std::size_t i = 0; i < depth; ++i) {
        BvhJoint j;
        j.name = std::to_string(i);
        j.name.insert(0, 1, 'J');  // not "J" + ...: a false -Wrestrict in GCC 12
        j.parent = static_cast<int>(i) - 1;
        j.offset = {0, 1, 0};
        m.joints.push_back(j);
    }
    m.joints.back().end_site = std::array<double, 3>{0, 1, 0};
    return m;
}

/// The lines, each after `tabs` tabs and ending in '\n'. (Appended piecewise: "\n" +
/// std::string(n, c) trips a false -Wrestrict in GCC 12.)
std::string tabbed(std::size_t tabs, std::initializer_list<const char*> lines) {
    std::string out;
    for (const char* line : lines) {
        out.append(tabs, '\t');
        out += line;
        out += '\n';
    }
    return out;
}

TEST(FormatBvh, IndentationStopsAt32Tabs) {
    const std::string text = format_bvh(chain(40));
    // One tab per level up to 32: J31 sits at depth 31, J32 and everything deeper at 32.
    EXPECT_NE(text.find(tabbed(30, {"JOINT J30", "{"}) + tabbed(31, {"OFFSET 0 1 0", "CHANNELS 0", "JOINT J31", "{"}) +
                        tabbed(32, {"OFFSET 0 1 0", "CHANNELS 0", "JOINT J32", "{", "OFFSET 0 1 0"})),
              std::string::npos);
    EXPECT_NE(text.find(tabbed(32, {"JOINT J39", "{", "OFFSET 0 1 0", "CHANNELS 0", "End Site", "{", "OFFSET 0 1 0",
                                    "}", "}", "}"})),
              std::string::npos);
    EXPECT_EQ(text.find(std::string(33, '\t')), std::string::npos);
    EXPECT_EQ(parse_bvh(text, "chain.bvh").joints.size(), 40u);
}

TEST(FormatBvh, DeepHierarchyTextIsLinearInTheJoints) {
    // 10,000 joints, 5 lines each (name, '{', OFFSET, CHANNELS, '}'): at most 32 tabs and about
    // 16 other characters a line. Indentation by depth would be 250 MB.
    const std::size_t depth = 10000;
    const std::string text = format_bvh(chain(depth));
    EXPECT_LT(text.size(), depth * 5 * (32 + 16));
}

TEST(FormatBvh, FrameTimeDigits) {
    BvhMotion m;
    m.joints.push_back(joint("R", -1, {0, 0, 0}, {C::Xrotation}));
    auto line = [&](double t) {
        m.frame_time = t;
        const std::string s = format_bvh(m);
        const auto at = s.find("Frame Time: ");
        return s.substr(at + 12, s.find('\n', at) - at - 12);
    };
    EXPECT_EQ(line(0.0083333), "0.0083333");
    EXPECT_EQ(line(1.0 / (1.0 / 0.0083333)), "0.0083333");
    EXPECT_EQ(line(0.01), "0.010000");
    EXPECT_EQ(line(1.0 / (1.0 / 0.01)), "0.010000");
    EXPECT_EQ(line(0.5), "0.500000");
    // No short decimal is within an ulp of these: all the digits needed to read back exactly.
    EXPECT_EQ(line(1.0 / 30), "0.03333333333333333");
    EXPECT_EQ(line(1.0 / 120), "0.008333333333333333");
    EXPECT_EQ(line(1.0 / 60), "0.016666666666666666");
}

TEST(FormatBvh, RejectsWhatCannotBeReadBack) {
    auto expect_rejected = [](BvhMotion m, const std::string& fragment) {
        try {
            (void)format_bvh(m);
            ADD_FAILURE() << "accepted; expected an error containing '" << fragment << "'";
        } catch (const std::invalid_argument& e) {
            EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
            EXPECT_EQ(std::string(e.what()).rfind("format_bvh: ", 0), 0u) << e.what();
        }
    };
    expect_rejected(BvhMotion{}, "no joints");
    for (const std::string bad : {"", " Hips", "Hips ", "Left  Leg", "Hip{s", "Hips}", "Hi\tps", "Hi\nps",
                                  "My JOINT", "End", "OFFSET", "A CHANNELS b", "ROOT", "MOTION"}) {
        BvhMotion m = small_motion();
        m.joints[1].name = bad;
        expect_rejected(m, "joint");
    }
    {
        BvhMotion m = small_motion();
        m.values.pop_back();
        expect_rejected(m, "values has 17 entries");
    }
    {
        BvhMotion m = small_motion();
        m.values[3] = std::nan("");
        expect_rejected(m, "non-finite value in frame 1, channel 4");
    }
    {
        BvhMotion m = small_motion();
        m.joints[2].offset[1] = std::numeric_limits<double>::infinity();
        expect_rejected(m, "non-finite OFFSET");
    }
    {
        BvhMotion m = small_motion();
        m.joints[1].end_site = A3{0, std::nan(""), 0};
        expect_rejected(m, "End Site");
    }
    for (double t : {0.0, -0.01, std::nan(""), std::numeric_limits<double>::infinity()}) {
        BvhMotion m = small_motion();
        m.frame_time = t;
        expect_rejected(m, "frame_time");
    }
    {
        BvhMotion m = small_motion();
        m.joints[0].channels[1] = C::Xposition;
        expect_rejected(m, "twice");
    }
    {
        BvhMotion m = small_motion();
        m.joints[0].parent = 0;
        expect_rejected(m, "parent");
    }
    {
        // Tip (child of Tail) moved under Hips' first child after Tail: not depth-first.
        BvhMotion m = small_motion();
        m.joints[3].parent = 1;
        expect_rejected(m, "depth-first");
    }
    {
        BvhMotion m = small_motion();
        m.joints[2].parent = 3;
        expect_rejected(m, "earlier joint");
    }
    {
        BvhMotion m;
        m.joints.push_back(joint("R", -1, {0, 0, 0}, {}));
        m.frames = 3;
        m.frame_time = 0.1;
        expect_rejected(m, "no joint has channels");
    }
}

// ---- round trips on the bundled files -------------------------------------------------------------

struct RoundTripStats {
    double max_rotation_error = 0;  ///< rad
    std::size_t positions_compared = 0;
    std::size_t positions_different = 0;
};

/// Everything of `back` against `orig`, both parsed by io/bvh.cpp.
RoundTripStats compare_motions(const BvhMotion& orig, const BvhMotion& back, double rotation_tolerance) {
    RoundTripStats s;
    EXPECT_EQ(back.joints.size(), orig.joints.size());
    if (back.joints.size() != orig.joints.size()) return s;
    for (std::size_t j = 0; j < orig.joints.size(); ++j) {
        const BvhJoint& a = orig.joints[j];
        const BvhJoint& b = back.joints[j];
        EXPECT_EQ(b.name, a.name) << j;
        EXPECT_EQ(b.parent, a.parent) << a.name;
        EXPECT_EQ(b.offset, a.offset) << a.name;
        EXPECT_EQ(b.channels, a.channels) << a.name;
        EXPECT_EQ(b.end_site, a.end_site) << a.name;
    }
    EXPECT_EQ(back.frames, orig.frames);
    EXPECT_NEAR(back.frame_time, orig.frame_time, 1e-7 * orig.frame_time);
    if (back.frames != orig.frames || back.channel_count() != orig.channel_count()) return s;

    // Positions: the numbers read from both files are the same doubles.
    const std::size_t channels = orig.channel_count();
    for (std::size_t f = 0; f < orig.frames; ++f) {
        std::size_t k = 0;
        for (const BvhJoint& jn : orig.joints)
            for (const C c : jn.channels) {
                if (c == C::Xposition || c == C::Yposition || c == C::Zposition) {
                    ++s.positions_compared;
                    const double a = orig.values[f * channels + k], b = back.values[f * channels + k];
                    if (a != b) {
                        if (++s.positions_different <= 5)
                            ADD_FAILURE() << "position differs at frame " << f << ", joint " << jn.name << ": " << a
                                          << " vs " << b;
                    }
                }
                ++k;
            }
    }
    // Rotations: through the reader's own Euler-to-quaternion conversion.
    const std::vector<double> qa = bvh_rotations(orig), qb = bvh_rotations(back);
    const std::size_t joints = orig.joints.size();
    std::size_t reported = 0;
    for (std::size_t f = 0; f < orig.frames; ++f)
        for (std::size_t j = 0; j < joints; ++j) {
            const double* a = &qa[(f * joints + j) * 4];
            const double* b = &qb[(f * joints + j) * 4];
            const double d = rotation_distance({a[0], a[1], a[2], a[3]}, {b[0], b[1], b[2], b[3]});
            s.max_rotation_error = std::max(s.max_rotation_error, d);
            if (!(d <= rotation_tolerance) && ++reported <= 5)
                ADD_FAILURE() << "rotation differs by " << d << " rad at frame " << f << ", joint "
                              << orig.joints[j].name;
        }
    EXPECT_EQ(reported, 0u);
    return s;
}

using qlift::testing::entries;
using qlift::testing::slurp;
struct TempDir : qlift::testing::TempDir {
    TempDir() : qlift::testing::TempDir("bvh-write") {}
};


class BvhRoundTrip : public ::testing::TestWithParam<std::string> {};

// parse -> quaternions and translations (the reader's) -> Euler -> text -> parse.
TEST_P(BvhRoundTrip, FromReaderQuaternions) {
    const BvhMotion orig = read_bvh(data_dir + "/" + GetParam());
    BvhMotion m = orig;
    m.values.clear();
    set_motion_values(m, bvh_rotations(orig), bvh_translations(orig));
    const std::string text = format_bvh(m);
    EXPECT_EQ(text.find('\r'), std::string::npos);
    ASSERT_FALSE(text.empty());
    EXPECT_EQ(text.back(), '\n');
    EXPECT_EQ(text.rfind("HIERARCHY\nROOT ", 0), 0u);
    const BvhMotion back = parse_bvh(text, "exported " + GetParam());
    const RoundTripStats s = compare_motions(orig, back, 1e-6);
    EXPECT_EQ(back.frame_time, orig.frame_time);  // the same decimal is printed
    EXPECT_GT(s.positions_compared, 0u);
    EXPECT_EQ(s.positions_different, 0u);
    std::printf("%s via reader quaternions: max rotation error %.3g rad, %zu of %zu positions differ\n",
                GetParam().c_str(), s.max_rotation_error, s.positions_different, s.positions_compared);
}

// parse -> archive (as qlift import writes it) -> motion_from_clip -> write_bvh -> read_bvh.
TEST_P(BvhRoundTrip, ThroughAnImportedArchive) {
    const BvhMotion orig = read_bvh(data_dir + "/" + GetParam());
    for (const Precision precision : {Precision::f64, Precision::f32}) {
        TempDir dir;
        {
            ArchiveWriter w(dir / "clips.h5", false);
            write_bvh_clip(w, "clip", orig, precision);
            w.commit();
        }
        const ArchiveReader in(dir / "clips.h5");
        const BvhMotion m = motion_from_clip(in, "clip");
        write_bvh(dir / "out.bvh", m);
        EXPECT_EQ(entries(dir.path()), (std::vector<std::string>{"clips.h5", "out.bvh"}));
        const std::string text = slurp(dir / "out.bvh");
        EXPECT_EQ(text, format_bvh(m));
        const BvhMotion back = read_bvh(dir / "out.bvh");
        const RoundTripStats s = compare_motions(orig, back, 1e-6);
        EXPECT_EQ(s.positions_different, 0u);
        std::printf("%s via archive (%s rotations): max rotation error %.3g rad, %zu of %zu positions differ, "
                    "frame time %.17g vs %.17g\n",
                    GetParam().c_str(), std::string(precision_name(precision)).c_str(), s.max_rotation_error,
                    s.positions_different, s.positions_compared, back.frame_time, orig.frame_time);
    }
}

// Converted and written in blocks of frames (signs continued across each block's edge), the
// clip holds bitwise the whole-file conversion.
TEST_P(BvhRoundTrip, ImportInBlocksIsTheWholeConversion) {
    const BvhMotion orig = read_bvh(data_dir + "/" + GetParam());
    const std::vector<double> rotations = bvh_rotations(orig), translations = bvh_translations(orig);
    for (const std::size_t block : {std::size_t(97), std::size_t(1000), orig.frames}) {
        TempDir dir;
        {
            ArchiveWriter w(dir / "clips.h5", false);
            write_bvh_clip(w, "clip", orig, Precision::f64, block);
            w.commit();
        }
        const ArchiveReader in(dir / "clips.h5");
        EXPECT_EQ(in.rotations<double>("clip").data, rotations) << "block " << block;
        EXPECT_EQ(in.read_dataset<double>("clip", "translations"), translations) << "block " << block;
    }
    std::vector<double> part(5 * orig.joints.size() * 4);
    const std::size_t row = orig.joints.size() * 4;
    bvh_rotations(orig, 100, 5, rotations.data() + 99 * row, part.data());
    EXPECT_TRUE(std::equal(part.begin(), part.end(), rotations.begin() + 100 * std::ptrdiff_t(row)));
    EXPECT_THROW(bvh_rotations(orig, orig.frames - 4, 5, nullptr, part.data()), std::invalid_argument);
}

INSTANTIATE_TEST_SUITE_P(Files, BvhRoundTrip, ::testing::Values("louise.bvh", "cmu_131_03.bvh"),
                         [](const auto& info) {
                             std::string s = info.param;
                             for (char& c : s)
                                 if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                             return s;
                         });

// The exported Euler curves of a real clip are continuous: no channel steps more than 180
// degrees between frames (a +-360 wrap would), and the curves are, all together, no more
// jagged than the original file's (total variation, summed over rotation channels). The
// originals do jump (wraps at +-180, gimbal lock of the thumbs and the knees), so a plain
// bound on the step would not be honest.
TEST(BvhRoundTripContinuity, ExportedCurvesAreContinuous) {
    for (const std::string name : {"louise.bvh", "cmu_131_03.bvh"}) {
        const BvhMotion orig = read_bvh(data_dir + "/" + name);
        BvhMotion m = orig;
        set_motion_values(m, bvh_rotations(orig), bvh_translations(orig));
        const std::size_t channels = m.channel_count();
        std::size_t k = 0;
        double worst_step = 0, variation = 0, original_variation = 0;
        for (const BvhJoint& j : m.joints)
            for (const C c : j.channels) {
                if (c == C::Xrotation || c == C::Yrotation || c == C::Zrotation)
                    for (std::size_t f = 1; f < m.frames; ++f) {
                        const double step = std::abs(m.values[f * channels + k] - m.values[(f - 1) * channels + k]);
                        worst_step = std::max(worst_step, step);
                        variation += step;
                        original_variation +=
                            std::abs(orig.values[f * channels + k] - orig.values[(f - 1) * channels + k]);
                    }
                ++k;
            }
        EXPECT_LE(worst_step, 180.0 + 1e-9) << name;
        EXPECT_LE(variation, original_variation) << name;
        std::printf("%s: exported rotation curves: largest step %.3f deg, total variation %.0f deg "
                    "(original file %.0f deg)\n",
                    name.c_str(), worst_step, variation, original_variation);
    }
}

// Rotations that are not short decimals (random, and at gimbal lock) lose only the 6-decimal
// rounding of the text: at most 3 x 0.5e-6 degree = 2.62e-8 rad per joint.
TEST(BvhRoundTripRandom, RotationsSurviveSixDecimals) {
    std::mt19937_64 rng(2024);
    std::uniform_real_distribution<double> any(-180.0, 180.0);
    BvhMotion m;
    for (std::size_t o = 0; o < all_orders().size(); ++o) {
        std::string name = "J";  // not "J" + ...: a false -Wrestrict in GCC 12
        name += std::to_string(o);
        m.joints.push_back(joint(name, o == 0 ? -1 : 0, {0, 1, 0}, all_orders()[o]));
    }
    m.joints.push_back(joint("Two", 0, {0, 1, 0}, {C::Yrotation, C::Xrotation}));
    m.joints.push_back(joint("One", 0, {0, 1, 0}, {C::Zrotation}));
    m.frames = 600;
    m.frame_time = 1.0 / 60;
    const std::size_t joints = m.joints.size();
    std::vector<double> rotations;
    for (std::size_t f = 0; f < m.frames; ++f)
        for (std::size_t j = 0; j < joints; ++j) {
            Q q;
            if (j < 6)
                q = f % 3 == 0 ? compose(m.joints[j].channels, {any(rng), f % 2 ? 90.0 : -90.0, any(rng)})
                               : random_unit(rng);
            else if (j == 6)
                q = compose(m.joints[j].channels, {any(rng), f % 5 == 0 ? 90.0 : any(rng), 0});
            else
                q = compose(m.joints[j].channels, {any(rng), 0, 0});
            rotations.insert(rotations.end(), q.begin(), q.end());
        }
    set_motion_values(m, rotations, {});
    const BvhMotion back = parse_bvh(format_bvh(m), "random");
    const std::vector<double> q = bvh_rotations(back);
    double worst = 0;
    for (std::size_t i = 0; i < m.frames * joints; ++i) {
        const double d = rotation_distance({rotations[i * 4], rotations[i * 4 + 1], rotations[i * 4 + 2], rotations[i * 4 + 3]},
                                           {q[i * 4], q[i * 4 + 1], q[i * 4 + 2], q[i * 4 + 3]});
        worst = std::max(worst, d);
        ASSERT_LE(d, 2.7e-8) << "frame " << i / joints << ", joint " << m.joints[i % joints].name;
    }
    std::printf("random rotations through the text: max rotation error %.3g rad\n", worst);
}

TEST(SetMotionValues, SizeMismatchesAreRejected) {
    BvhMotion m = small_motion();
    const std::size_t n = m.frames * m.joints.size();
    std::vector<double> rot(n * 4, 0.0), tr(n * 3, 0.0);
    for (std::size_t i = 0; i < n; ++i) rot[i * 4] = 1;
    EXPECT_NO_THROW(set_motion_values(m, rot, tr));
    EXPECT_THROW(set_motion_values(m, std::span(rot).first(rot.size() - 4), tr), std::invalid_argument);
    EXPECT_THROW(set_motion_values(m, rot, {}), std::invalid_argument);  // Hips has positions
    BvhMotion rot_only;
    rot_only.joints.push_back(joint("R", -1, {0, 0, 0}, {C::Yrotation}));
    rot_only.frames = 1;
    rot_only.frame_time = 0.1;
    const std::vector<double> q{std::cos(0.25), 0, std::sin(0.25), 0};
    set_motion_values(rot_only, q, {});
    ASSERT_EQ(rot_only.values.size(), 1u);
    EXPECT_NEAR(rot_only.values[0], 0.5 * 180 / std::numbers::pi, 1e-12);
}

// ---- write_bvh ------------------------------------------------------------------------------------

TEST(WriteBvh, MissingFolderFailsAndCreatesNothing) {
    TempDir dir;
    const fs::path dest = dir / "no-such-folder" / "out.bvh";
    try {
        write_bvh(dest, small_motion());
        ADD_FAILURE() << "no error";
    } catch (const BvhWriteError& e) {
        EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos) << e.what();
        EXPECT_EQ(std::string(e.what()).rfind(dest.string() + ": ", 0), 0u) << e.what();
    }
    EXPECT_FALSE(fs::exists(dir / "no-such-folder"));
    EXPECT_TRUE(entries(dir.path()).empty());
}

TEST(WriteBvh, WritesTheFormattedTextAndNothingElse) {
    TempDir dir;
    write_bvh(dir / "a.bvh", small_motion());
    EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"a.bvh"});
    EXPECT_EQ(slurp(dir / "a.bvh"), format_bvh(small_motion()));
}

TEST(WriteBvh, ExistingFileKeptUnlessOverwrite) {
    TempDir dir;
    {
        std::ofstream(dir / "a.bvh") << "precious";
    }
    EXPECT_THROW(write_bvh(dir / "a.bvh", small_motion()), qlift::OutputExists);
    EXPECT_EQ(slurp(dir / "a.bvh"), "precious");
    EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"a.bvh"});
    write_bvh(dir / "a.bvh", small_motion(), /*overwrite=*/true);
    EXPECT_EQ(slurp(dir / "a.bvh"), format_bvh(small_motion()));
    EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"a.bvh"});
}

TEST(WriteBvh, DirectoryDestinationAndInvalidMotionTouchNothing) {
    TempDir dir;
    fs::create_directory(dir / "sub");
    EXPECT_THROW(write_bvh(dir / "sub", small_motion(), true), BvhWriteError);
    BvhMotion bad = small_motion();
    bad.frame_time = 0;
    EXPECT_THROW(write_bvh(dir / "b.bvh", bad), std::invalid_argument);
    EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"sub"});
    EXPECT_TRUE(entries(dir / "sub").empty());
}

// A failure after the temporary exists (the write itself fails: file size limit) removes it.
TEST(WriteBvh, FailedWriteRemovesTheTemporary) {
    TempDir dir;
    BvhMotion m = read_bvh(data_dir + "/cmu_131_03.bvh");  // several hundred KB of text
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        ::signal(SIGXFSZ, SIG_IGN);
        rlimit lim{4096, 4096};
        ::setrlimit(RLIMIT_FSIZE, &lim);
        int code = 3;
        try {
            write_bvh(dir / "big.bvh", m);
            code = 1;  // no error
        } catch (const BvhWriteError& e) {
            code = std::string(e.what()).find("cannot write the temporary") != std::string::npos ? 0 : 2;
        } catch (...) {
            code = 4;
        }
        ::_exit(code);
    }
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0) << "1: no error, 2: other message, 3/4: other exception";
    EXPECT_TRUE(entries(dir.path()).empty());
}

// ---- motion_from_clip errors and the archive additions --------------------------------------------

TEST(MotionFromClip, ArchiveWithoutBvhDatasetsNamesTheMissingOne) {
    TempDir dir;
    const BvhMotion orig = read_bvh(data_dir + "/cmu_131_03.bvh");
    {
        ArchiveWriter w(dir / "bare.h5", false);
        w.create_clip("bare", 120);
        w.write_rotations("bare", QuatArray<double>{orig.frames, orig.joints.size(), bvh_rotations(orig)},
                          Precision::f32);
        w.commit();
    }
    const ArchiveReader in(dir / "bare.h5");
    try {
        (void)motion_from_clip(in, "bare");
        ADD_FAILURE() << "no error";
    } catch (const ArchiveError& e) {
        EXPECT_EQ(std::string(e.what()), (dir / "bare.h5").string() +
                                             ": clip 'bare': dataset 'joint_names' missing: export needs a clip "
                                             "imported from BVH");
    }
    EXPECT_THROW((void)motion_from_clip(in, "nope"), ArchiveError);
}

TEST(MotionFromClip, ClipNameIsEscapedInMessages) {
    TempDir dir;
    const BvhMotion orig = read_bvh(data_dir + "/cmu_131_03.bvh");
    const std::string name = "x\x1b]0;t\x07y";
    {
        ArchiveWriter w(dir / "esc.h5", false);
        w.create_clip(name, 120);
        w.write_rotations(name, QuatArray<double>{orig.frames, orig.joints.size(), bvh_rotations(orig)}, Precision::f32);
        w.commit();
    }
    const ArchiveReader in(dir / "esc.h5");
    try {
        (void)motion_from_clip(in, name);
        ADD_FAILURE() << "no error";
    } catch (const ArchiveError& e) {
        EXPECT_EQ(std::string(e.what()), (dir / "esc.h5").string() +
                                             ": clip 'x\\x1b]0;t\\x07y': dataset 'joint_names' missing: export needs "
                                             "a clip imported from BVH");
    }
}

/// An archive of louise.bvh as `qlift import` writes it (float64), except that the datasets in
/// `skip` are left out and `add` may write replacements.
fs::path archive_with(const TempDir& dir, const std::vector<std::string>& skip,
                      const std::function<void(ArchiveWriter&)>& add) {
    const BvhMotion orig = read_bvh(data_dir + "/louise.bvh");
    TempDir scratch;
    {
        ArchiveWriter w(scratch / "full.h5", false);
        write_bvh_clip(w, "c", orig, Precision::f64);
        w.commit();
    }
    const ArchiveReader full(scratch / "full.h5");
    auto keep = [&](const std::string& name) { return std::find(skip.begin(), skip.end(), name) == skip.end(); };
    std::string tag;
    for (const auto& n : skip) tag += "-" + n;
    const fs::path out = dir / ("without" + tag + ".h5");
    ArchiveWriter w(out, true);
    w.create_clip("c", 100);
    w.write_rotations("c", full.rotations<double>("c"), Precision::f64);
    for (const std::string name : {"joint_names", "channels"})
        if (keep(name)) w.write_strings("c", name, full.read_strings("c", name));
    for (const std::string name : {"parents", "end_site_joints"})
        if (keep(name)) {
            std::vector<std::size_t> shape;
            const auto v = full.read_dataset<std::int32_t>("c", name, &shape);
            w.write_dataset("c", name, v.data(), shape);
        }
    for (const std::string name : {"offsets", "translations", "end_site_offsets"})
        if (keep(name)) {
            std::vector<std::size_t> shape;
            const auto v = full.read_dataset<double>("c", name, &shape);
            w.write_dataset("c", name, v.data(), shape);
        }
    add(w);
    w.commit();
    return out;
}

std::string export_error(const fs::path& archive) {
    const ArchiveReader in(archive);
    try {
        (void)motion_from_clip(in, "c");
    } catch (const ArchiveError& e) {
        return e.what();
    }
    return "(no error)";
}

TEST(MotionFromClip, MissingAndMalformedDatasets) {
    TempDir dir;
    auto nothing = [](ArchiveWriter&) {};
    for (const std::string name : {"joint_names", "parents", "offsets", "channels", "translations"}) {
        const fs::path a = archive_with(dir, {name}, nothing);
        EXPECT_EQ(export_error(a), a.string() + ": clip 'c': dataset '" + name +
                                       "' missing: export needs a clip imported from BVH");
    }
    for (const std::string name : {"end_site_joints", "end_site_offsets"}) {
        const fs::path a = archive_with(dir, {name}, nothing);
        EXPECT_EQ(export_error(a), a.string() + ": clip 'c': dataset '" + name +
                                       "' missing (end_site_joints and end_site_offsets go together)");
    }
    {
        const fs::path a = archive_with(dir, {"channels"}, [](ArchiveWriter& w) {
            std::vector<std::string> ch(18, "Zrotation Xrotation Yrotation");
            ch[3] = "Zrotation Wrotation";
            w.write_strings("c", "channels", ch);
        });
        EXPECT_NE(export_error(a).find("dataset 'channels': joint 'Head' (index 3): unknown channel 'Wrotation'"),
                  std::string::npos)
            << export_error(a);
    }
    {
        const fs::path a = archive_with(dir, {"parents"}, [](ArchiveWriter& w) {
            std::vector<std::int32_t> p{-1, 0, 1, 2, 1, 4, 5, 6, 1, 8, 9, 10, 0, 12, 13, 0, 15, 16};
            p[5] = 2;  // LeftShoulder under Neck, after Head's subtree closed... not depth-first
            w.write_dataset("c", "parents", p.data(), {p.size()});
        });
        EXPECT_NE(export_error(a).find("dataset 'parents': joint 'LeftShoulder' (index 5)"), std::string::npos)
            << export_error(a);
    }
    {
        const fs::path a = archive_with(dir, {"offsets"}, [](ArchiveWriter& w) {
            std::vector<double> o(18 * 2, 0.0);
            w.write_dataset("c", "offsets", o.data(), {18, 2});
        });
        EXPECT_NE(export_error(a).find("dataset 'offsets': expected shape [18, 3] (18 joints, as rotations), "
                                       "found [18, 2]"),
                  std::string::npos)
            << export_error(a);
    }
    {
        const fs::path a = archive_with(dir, {"joint_names"}, [](ArchiveWriter& w) {
            std::vector<std::string> n(18, "J");
            for (std::size_t i = 0; i < n.size(); ++i) n[i] += std::to_string(i);
            n[4] = "Bad{Name";
            w.write_strings("c", "joint_names", n);
        });
        EXPECT_NE(export_error(a).find("dataset 'joint_names': index 4: joint name 'Bad{Name' contains a brace"),
                  std::string::npos)
            << export_error(a);
    }
    // What import refuses, export never writes: a name that is not UTF-8 (h5py can store one; the
    // archive writer cannot), a name used twice.
    EXPECT_EQ(qlift::io::detail::joint_name_problem("Bad\xffName").value_or(""), "joint name 'Bad\\xffName' is not valid UTF-8");
    {
        const fs::path a = archive_with(dir, {"joint_names"}, [](ArchiveWriter& w) {
            std::vector<std::string> n(18, "J");
            for (std::size_t i = 0; i < n.size(); ++i) n[i] += std::to_string(i);
            n[4] = n[3];
            w.write_strings("c", "joint_names", n);
        });
        EXPECT_NE(export_error(a).find("the name is also joint 'J3' (index 3)'s"), std::string::npos) << export_error(a);
    }
}

TEST(MotionFromClip, WithoutEndSiteDatasetsExportsWithoutEndSites) {
    TempDir dir;
    const fs::path a = archive_with(dir, {"end_site_joints", "end_site_offsets"}, [](ArchiveWriter&) {});
    const ArchiveReader in(a);
    const BvhMotion m = motion_from_clip(in, "c");
    const BvhMotion orig = read_bvh(data_dir + "/louise.bvh");
    ASSERT_EQ(m.joints.size(), orig.joints.size());
    for (std::size_t j = 0; j < m.joints.size(); ++j) {
        EXPECT_FALSE(m.joints[j].end_site.has_value()) << j;
        EXPECT_EQ(m.joints[j].channels, orig.joints[j].channels) << j;
    }
    EXPECT_EQ(m.frame_time, 0.01);  // the clip was written with frame_rate 100
}

TEST(ArchiveGenericRead, DatasetsStringsShapesAndErrors) {
    TempDir dir;
    {
        ArchiveWriter w(dir / "g.h5", false);
        w.create_clip("c", 30);
        const std::vector<std::int32_t> i32{-1, 0, 7, 2147483647};
        w.write_dataset("c", "ints", i32.data(), {2, 2});
        const std::vector<std::int64_t> i64{1, 5000000000LL};
        w.write_dataset("c", "big", i64.data(), {2});
        const std::vector<double> f64{0.1, -2.5, 1e300};
        w.write_dataset("c", "reals", f64.data(), {3});
        const std::vector<float> f32{0.5f};
        w.write_dataset("c", "single", f32.data(), {1});
        w.write_dataset<double>("c", "empty", nullptr, {0, 3});
        w.write_strings("c", "names", {"Hips", "Left Leg", "", "Ünïcode"});
        w.write_strings("c", "no_names", {});
        w.commit();
    }
    const ArchiveReader in(dir / "g.h5");
    const std::string file = (dir / "g.h5").string();
    EXPECT_TRUE(in.has_dataset("c", "ints"));
    EXPECT_FALSE(in.has_dataset("c", "nope"));
    EXPECT_THROW((void)in.has_dataset("missing_clip", "ints"), ArchiveError);

    std::vector<std::size_t> shape;
    EXPECT_EQ(in.read_dataset<std::int32_t>("c", "ints", &shape), (std::vector<std::int32_t>{-1, 0, 7, 2147483647}));
    EXPECT_EQ(shape, (std::vector<std::size_t>{2, 2}));
    EXPECT_EQ(in.read_dataset<double>("c", "ints"), (std::vector<double>{-1, 0, 7, 2147483647}));
    EXPECT_EQ(in.read_dataset<std::int64_t>("c", "big"), (std::vector<std::int64_t>{1, 5000000000LL}));
    EXPECT_EQ(in.read_dataset<double>("c", "reals", &shape), (std::vector<double>{0.1, -2.5, 1e300}));
    EXPECT_EQ(shape, std::vector<std::size_t>{3});
    EXPECT_EQ(in.read_dataset<double>("c", "single"), std::vector<double>{0.5});
    EXPECT_TRUE(in.read_dataset<double>("c", "empty", &shape).empty());
    EXPECT_EQ(shape, (std::vector<std::size_t>{0, 3}));
    EXPECT_EQ(in.read_strings("c", "names"), (std::vector<std::string>{"Hips", "Left Leg", "", "Ünïcode"}));
    EXPECT_TRUE(in.read_strings("c", "no_names").empty());

    auto message = [](const auto& f) {
        try {
            f();
        } catch (const ArchiveError& e) {
            return std::string(e.what());
        }
        return std::string("(no error)");
    };
    EXPECT_EQ(message([&] { (void)in.read_dataset<double>("c", "nope"); }),
              file + ": clip 'c', dataset 'nope': missing");
    EXPECT_EQ(message([&] { (void)in.read_strings("c", "nope"); }), file + ": clip 'c', dataset 'nope': missing");
    EXPECT_EQ(message([&] { (void)in.read_dataset<std::int32_t>("c", "big"); }),
              file + ": clip 'c', dataset 'big': value 5000000000 at index 1 is out of the range of int32");
    EXPECT_EQ(message([&] { (void)in.read_dataset<std::int32_t>("c", "reals"); }),
              file + ": clip 'c', dataset 'reals': expected integers (to read as int32), found float64");
    EXPECT_EQ(message([&] { (void)in.read_dataset<double>("c", "names"); }),
              file + ": clip 'c', dataset 'names': expected numbers (to read as float64), found fixed-length string");
    EXPECT_EQ(message([&] { (void)in.read_strings("c", "ints"); }),
              file + ": clip 'c', dataset 'ints': expected strings, found int32");
    EXPECT_EQ(message([&] { (void)in.read_dataset<double>("c", "a/b"); }).find(file + ": clip 'c', dataset 'a/b': "),
              0u);
    EXPECT_NE(message([&] { (void)in.read_dataset<double>("nope", "ints"); }).find("no such clip"), std::string::npos);
}

// A header may declare any size (chunked storage need not back it): refused with one line,
// not by the allocator.
TEST(ArchiveGenericRead, HugeDeclaredSizeIsRefusedBeforeAllocating) {
    TempDir dir;
    const fs::path path = dir / "huge.h5";
    {
        ArchiveWriter w(path, false);
        w.create_clip("c", 30);
        w.commit();
    }
    {
        const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
        ASSERT_GE(f, 0);
        const hid_t g = H5Gopen2(f, "clips/c", H5P_DEFAULT);
        const hsize_t dims[3] = {100000000000ULL, 18, 3};
        const hsize_t chunk[3] = {1024, 18, 3};
        const hid_t space = H5Screate_simple(3, dims, nullptr);
        const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
        H5Pset_chunk(dcpl, 3, chunk);
        const hid_t ds = H5Dcreate2(g, "translations", H5T_IEEE_F64LE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
        EXPECT_GE(ds, 0);
        H5Dclose(ds);
        // Contiguous, 4 GB declared, never written (storage is allocated late): a file of KBs.
        const hsize_t offsets_dims[2] = {178956970, 3};
        const hid_t offsets_space = H5Screate_simple(2, offsets_dims, nullptr);
        H5Dclose(H5Dcreate2(g, "offsets", H5T_IEEE_F64LE, offsets_space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
        H5Sclose(offsets_space);
        H5Pclose(dcpl);
        H5Sclose(space);
        H5Gclose(g);
        H5Fclose(f);
    }
    const ArchiveReader in(path);
    try {
        (void)in.read_dataset<double>("c", "translations");
        ADD_FAILURE() << "no error";
    } catch (const ArchiveError& e) {
        const std::string msg = e.what();
        EXPECT_EQ(msg, path.string() + ": clip 'c', dataset 'translations': only 0 of its 97656250 chunks are written "
                                       "(the header declares more data than the file holds)");
    }
    try {
        (void)in.read_dataset<double>("c", "offsets");
        ADD_FAILURE() << "no error";
    } catch (const ArchiveError& e) {
        const std::string msg = e.what();
        EXPECT_EQ(msg.rfind(path.string() + ": clip 'c', dataset 'offsets': declares 4294.97 MB of data, more than a file of ", 0), 0u)
            << msg;
        EXPECT_NE(msg.find("MB can hold (a damaged header)"), std::string::npos) << msg;
    }
}

}  // namespace
