// Expected values here are either copied by hand from the data files or derived on paper;
// rotations are checked against 3x3 matrices built axis by axis, never against the parser's
// own quaternion code.

#include "io/bvh.hpp"

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <numbers>
#include <ostream>
#include <string>
#include <vector>

namespace qlift::io {
namespace {

using Mat3 = std::array<std::array<double, 3>, 3>;
using Vec3 = std::array<double, 3>;
using C = BvhChannel;

const std::string data_dir = QLIFT_TEST_DATA_DIR;

Mat3 mul(const Mat3& a, const Mat3& b) {
    Mat3 r{};
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            for (int k = 0; k < 3; ++k) r[i][j] += a[i][k] * b[k][j];
    return r;
}

Mat3 axis_matrix(C axis, double degrees) {
    const double a = degrees * std::numbers::pi / 180.0;
    const double c = std::cos(a), s = std::sin(a);
    switch (axis) {
    case C::Xrotation: return {{{1, 0, 0}, {0, c, -s}, {0, s, c}}};
    case C::Yrotation: return {{{c, 0, s}, {0, 1, 0}, {-s, 0, c}}};
    case C::Zrotation: return {{{c, -s, 0}, {s, c, 0}, {0, 0, 1}}};
    default: ADD_FAILURE() << "not a rotation channel"; return {};
    }
}

bool is_rotation_channel(C c) { return c == C::Xrotation || c == C::Yrotation || c == C::Zrotation; }

/// R = R_first * R_second * ... for the rotation channels in file order.
Mat3 euler_matrix(const std::vector<C>& channels, const double* values) {
    Mat3 r{{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
    for (std::size_t i = 0; i < channels.size(); ++i)
        if (is_rotation_channel(channels[i])) r = mul(r, axis_matrix(channels[i], values[i]));
    return r;
}

/// The standard rotation matrix of a unit quaternion (w, x, y, z); invariant under q -> -q.
Mat3 quat_matrix(const double* q) {
    const double w = q[0], x = q[1], y = q[2], z = q[3];
    return {{{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
             {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
             {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}}};
}

void expect_matrix_near(const Mat3& a, const Mat3& b, double tol, const std::string& what) {
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) EXPECT_NEAR(a[i][j], b[i][j], tol) << what << " [" << i << "][" << j << "]";
}

void expect_quat_near(const double* q, std::array<double, 4> expected, double tol, const std::string& what) {
    for (int k = 0; k < 4; ++k) EXPECT_NEAR(q[k], expected[k], tol) << what << " component " << k;
}

void expect_vec_near(const Vec3& a, const Vec3& b, double tol, const std::string& what) {
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(a[k], b[k], tol) << what << " component " << k;
}

/// Index of each joint's first value within a frame, from the channel lists.
std::vector<std::size_t> first_value_index(const BvhMotion& m) {
    std::vector<std::size_t> first;
    std::size_t n = 0;
    for (const BvhJoint& j : m.joints) {
        first.push_back(n);
        n += j.channels.size();
    }
    return first;
}

/// Compares every listed joint in every listed frame with the matrix composition.
void check_rotations_against_matrices(const BvhMotion& m, const std::vector<std::size_t>& frames) {
    const std::vector<double> q = bvh_rotations(m);
    const std::size_t joints = m.joints.size();
    ASSERT_EQ(q.size(), m.frames * joints * 4);
    const std::vector<std::size_t> first = first_value_index(m);
    const std::size_t channels = m.channel_count();
    for (const std::size_t f : frames) {
        for (std::size_t j = 0; j < joints; ++j) {
            const double* euler = m.values.data() + f * channels + first[j];
            expect_matrix_near(quat_matrix(&q[(f * joints + j) * 4]), euler_matrix(m.joints[j].channels, euler),
                               1e-12, "frame " + std::to_string(f) + " joint " + m.joints[j].name);
        }
    }
}

/// Unit norm everywhere, w >= 0 in frame 0, and no sign jump between consecutive frames.
void check_unit_and_continuous(const BvhMotion& m) {
    const std::vector<double> q = bvh_rotations(m);
    const std::size_t joints = m.joints.size();
    for (std::size_t f = 0; f < m.frames; ++f) {
        for (std::size_t j = 0; j < joints; ++j) {
            const double* a = &q[(f * joints + j) * 4];
            ASSERT_NEAR(a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + a[3] * a[3], 1.0, 1e-14) << f << " " << j;
            if (f == 0) {
                ASSERT_GE(a[0], 0.0) << "joint " << j;
            } else {
                const double* b = a - joints * 4;
                ASSERT_GE(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3], 0.0) << f << " " << j;
            }
        }
    }
}

std::vector<C> channel_list(std::initializer_list<C> list) { return list; }

// ---- real files -------------------------------------------------------------------------

TEST(BvhLouise, Hierarchy) {
    const BvhMotion m = read_bvh(data_dir + "/louise.bvh");
    ASSERT_EQ(m.joints.size(), 18u);
    EXPECT_EQ(m.frames, 2998u);
    EXPECT_DOUBLE_EQ(m.frame_time, 0.01);
    EXPECT_EQ(m.channel_count(), 6u + 17u * 3u);
    EXPECT_EQ(m.values.size(), 2998u * 57u);

    const std::vector<std::string> names{"Hips",        "Chest",         "Neck",       "Head",       "LeftCollar",
                                         "LeftShoulder", "LeftElbow",    "LeftWrist",  "RightCollar",
                                         "RightShoulder", "RightElbow",  "RightWrist", "LeftHip",    "LeftKnee",
                                         "LeftAnkle",   "RightHip",      "RightKnee",  "RightAnkle"};
    for (std::size_t i = 0; i < names.size(); ++i) EXPECT_EQ(m.joints[i].name, names[i]) << i;

    const std::vector<int> parents{-1, 0, 1, 2, 1, 4, 5, 6, 1, 8, 9, 10, 0, 12, 13, 0, 15, 16};
    for (std::size_t i = 0; i < parents.size(); ++i) EXPECT_EQ(m.joints[i].parent, parents[i]) << names[i];

    EXPECT_EQ(m.joints[0].channels, channel_list({C::Xposition, C::Yposition, C::Zposition, C::Zrotation, C::Xrotation,
                                              C::Yrotation}));
    for (std::size_t i = 1; i < 18; ++i)
        EXPECT_EQ(m.joints[i].channels, channel_list({C::Zrotation, C::Xrotation, C::Yrotation})) << names[i];

    expect_vec_near(m.joints[1].offset, {-0.0, 30.833075, -0.0}, 0, "Chest offset");
    expect_vec_near(m.joints[7].offset, {27.056377, 0, 0}, 0, "LeftWrist offset");
    expect_vec_near(m.joints[15].offset, {-11.2, 0, 0}, 0, "RightHip offset");

    // End Sites on exactly Head, both wrists and both ankles.
    for (std::size_t i = 0; i < 18; ++i) {
        const bool leaf = i == 3 || i == 7 || i == 11 || i == 14 || i == 17;
        EXPECT_EQ(m.joints[i].end_site.has_value(), leaf) << names[i];
    }
    expect_vec_near(*m.joints[3].end_site, {-0.0, 15.866669, 0}, 0, "Head end site");
    expect_vec_near(*m.joints[7].end_site, {0, -14.000002, 0}, 0, "LeftWrist end site");
    expect_vec_near(*m.joints[14].end_site, {-0.0, -4.666667, 15.866669}, 0, "LeftAnkle end site");
}

TEST(BvhLouise, Values) {
    const BvhMotion m = read_bvh(data_dir + "/louise.bvh");
    // First line of motion (file line 115), second line, and the end of the last line.
    const std::vector<double> first{12.629708, 91.979866, -4.717263, 4.440490, -1.427120,
                                    171.625992, 1.448789,  -5.302001, 1.912560};
    for (std::size_t i = 0; i < first.size(); ++i) EXPECT_EQ(m.values[i], first[i]) << i;
    EXPECT_EQ(m.values[57 + 0], 12.620619);
    EXPECT_EQ(m.values[57 + 9], 9.163543);
    EXPECT_EQ(m.values[2997 * 57 + 0], 32.234703);
    EXPECT_EQ(m.values[2998 * 57 - 1], -14.961430);
    EXPECT_EQ(m.values[2998 * 57 - 2], 3.606232);
}

TEST(BvhLouise, RotationsMatchMatrices) {
    const BvhMotion m = read_bvh(data_dir + "/louise.bvh");
    check_rotations_against_matrices(m, {0, 1, 2, 500, 1234, 2997});
    check_unit_and_continuous(m);
}

TEST(BvhLouise, RootTranslations) {
    const BvhMotion m = read_bvh(data_dir + "/louise.bvh");
    const std::vector<double> t = bvh_translations(m);
    ASSERT_EQ(t.size(), 2998u * 18u * 3u);
    expect_vec_near({t[0], t[1], t[2]}, {12.629708, 91.979866, -4.717263}, 0, "frame 0 root");
    const std::size_t last = 2997 * 18 * 3;
    expect_vec_near({t[last], t[last + 1], t[last + 2]}, {32.234703, 114.384995, 56.592823}, 0, "last root");
    for (std::size_t f : {0u, 2997u})
        for (std::size_t k = 3; k < 18 * 3; ++k) EXPECT_EQ(t[f * 18 * 3 + k], 0.0) << f << " " << k;
}

TEST(BvhCmu, Hierarchy) {
    const BvhMotion m = read_bvh(data_dir + "/cmu_131_03.bvh");
    ASSERT_EQ(m.joints.size(), 31u);
    EXPECT_EQ(m.frames, 1102u);
    EXPECT_DOUBLE_EQ(m.frame_time, 0.0083333);
    EXPECT_EQ(m.channel_count(), 96u);

    EXPECT_EQ(m.joints[0].name, "Hips");
    EXPECT_EQ(m.joints[0].channels, channel_list({C::Xposition, C::Yposition, C::Zposition, C::Zrotation, C::Yrotation,
                                              C::Xrotation}));
    // Legs and spine are Z Y X, the arms from the shoulders down Z X Y.
    EXPECT_EQ(m.joints[12].name, "Chest");
    EXPECT_EQ(m.joints[12].channels, channel_list({C::Zrotation, C::Yrotation, C::Xrotation}));
    EXPECT_EQ(m.joints[18].name, "LeftShoulder");
    EXPECT_EQ(m.joints[18].channels, channel_list({C::Zrotation, C::Xrotation, C::Yrotation}));
    EXPECT_EQ(m.joints[30].name, "RThumb");
    EXPECT_EQ(m.joints[30].channels, channel_list({C::Zrotation, C::Xrotation, C::Yrotation}));

    EXPECT_EQ(m.joints[5].name, "LeftToe");
    EXPECT_EQ(m.joints[5].parent, 4);
    EXPECT_EQ(m.joints[11].name, "lowerback");
    EXPECT_EQ(m.joints[11].parent, 0);
    EXPECT_EQ(m.joints[17].name, "LeftCollar");
    EXPECT_EQ(m.joints[17].parent, 13);  // Chest2
    EXPECT_EQ(m.joints[23].name, "LThumb");
    EXPECT_EQ(m.joints[23].parent, 20);  // LeftWrist
    EXPECT_EQ(m.joints[29].name, "RFingers");
    EXPECT_EQ(m.joints[29].parent, 28);  // rhand

    expect_vec_near(m.joints[5].offset, {0.14820, -0.40718, 2.21395}, 0, "LeftToe offset");
    expect_vec_near(m.joints[12].offset, {-0.02305, 1.98660, 0.00319}, 0, "Chest offset");
    expect_vec_near(m.joints[18].offset, {3.05381, 1.47088, -0.01697}, 0, "LeftShoulder offset");
    ASSERT_TRUE(m.joints[5].end_site);
    expect_vec_near(*m.joints[5].end_site, {0, -0.0, 1.13491}, 0, "LeftToe end site");
    ASSERT_TRUE(m.joints[23].end_site);
    expect_vec_near(*m.joints[23].end_site, {0, -0.538440, 0.538440}, 0, "LThumb end site");
    EXPECT_FALSE(m.joints[21].end_site);  // lhand has a child joint, no End Site

    int end_sites = 0;
    for (const BvhJoint& j : m.joints) end_sites += j.end_site.has_value();
    EXPECT_EQ(end_sites, 7);  // counted in the file: 7 "End Site" lines
}

TEST(BvhCmu, Values) {
    const BvhMotion m = read_bvh(data_dir + "/cmu_131_03.bvh");
    const std::vector<double> first{5.1723, 16.9371, -29.1264, -2.2661, 1.9474, 8.3808, 0.0, 0.0, 0.0, -19.2471};
    for (std::size_t i = 0; i < first.size(); ++i) EXPECT_EQ(m.values[i], first[i]) << i;
    EXPECT_EQ(m.values[1101 * 96 + 0], 2.9281);
    EXPECT_EQ(m.values[1101 * 96 + 2], 28.7282);
    EXPECT_EQ(m.values[1102 * 96 - 1], 13.7094);
    EXPECT_EQ(m.values[1102 * 96 - 2], 74.4051);
}

TEST(BvhCmu, RotationsMatchMatrices) {
    const BvhMotion m = read_bvh(data_dir + "/cmu_131_03.bvh");
    check_rotations_against_matrices(m, {0, 1, 333, 777, 1101});
    check_unit_and_continuous(m);
}

TEST(BvhReal, ParsesQuickly) {
    const auto start = std::chrono::steady_clock::now();
    const BvhMotion m = read_bvh(data_dir + "/louise.bvh");
    const auto elapsed = std::chrono::steady_clock::now() - start;
    EXPECT_EQ(m.frames, 2998u);
    // Generous so that Debug builds and loaded machines pass; Release takes a few ms.
    EXPECT_LT(std::chrono::duration<double>(elapsed).count(), 1.0);
}

// ---- hand-made file ---------------------------------------------------------------------

// Line numbers are referred to below; keep them in sync with the comments.
const std::string small_bvh =
    "HIERARCHY\n"                                                                       // 1
    "ROOT Hips\n"                                                                       // 2
    "{\n"                                                                               // 3
    "\tOFFSET 0 0 0\n"                                                                  // 4
    "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"        // 5
    "\tJOINT Spine\n"                                                                   // 6
    "\t{\n"                                                                             // 7
    "\t\tOFFSET 0 1e-05 .5\n"                                                           // 8
    "\t\tCHANNELS 3 Xrotation Yrotation Zrotation\n"                                    // 9
    "\t\tJOINT Neck {\n"                                                                // 10
    "\t\t\tOFFSET 0 2.5 0\n"                                                            // 11
    "\t\t\tCHANNELS 0\n"                                                                // 12
    "\t\t\tEnd Site\n"                                                                  // 13
    "\t\t\t{\n"                                                                         // 14
    "\t\t\t\tOFFSET 0 1 0\n"                                                            // 15
    "\t\t\t}\n"                                                                         // 16
    "\t\t}\n"                                                                           // 17
    "\t}\n"                                                                             // 18
    "\tJOINT Leg\n"                                                                     // 19
    "\t{\n"                                                                             // 20
    "\t\tOFFSET 1 -2 0\n"                                                               // 21
    "\t\tCHANNELS 6 Zposition Xposition Yposition Yrotation Zrotation Xrotation\n"      // 22
    "\t\tEnd Site { OFFSET 0 -3 0 }\n"                                                  // 23
    "\t}\n"                                                                             // 24
    "}\n"                                                                               // 25
    "MOTION\n"                                                                          // 26
    "Frames: 3\n"                                                                       // 27
    "Frame Time: .5\n"                                                                  // 28
    "1 2 3 90 90 0\t90 0 90\t7 8 9 0 0 270\n"                                           // 29
    "-1.5 +2 1e-05   180 0 0    0 0 0    .5 0 0 0 0 0\n"                                // 30
    "0 0 0 -170 0 0 0 -90 0 0 0 0 90 0 -0.000000  \t\n"                                 // 31
    "\n"                                                                                // 32
    "  \n";                                                                             // 33

std::string with_crlf(const std::string& s) {
    std::string out;
    for (const char c : s) {
        if (c == '\n') out += '\r';
        out += c;
    }
    return out;
}

/// `s` with the first occurrence of `from` replaced; fails the test if it is absent.
std::string replaced(std::string s, const std::string& from, const std::string& to) {
    const auto at = s.find(from);
    EXPECT_NE(at, std::string::npos) << "template lacks '" << from << "'";
    if (at != std::string::npos) s.replace(at, from.size(), to);
    return s;
}

const double c45 = std::sqrt(0.5);  // cos 45 deg = sin 45 deg

void check_small(const BvhMotion& m) {
    ASSERT_EQ(m.joints.size(), 4u);
    EXPECT_EQ(m.joints[0].name, "Hips");
    EXPECT_EQ(m.joints[1].name, "Spine");
    EXPECT_EQ(m.joints[2].name, "Neck");
    EXPECT_EQ(m.joints[3].name, "Leg");
    EXPECT_EQ(m.joints[0].parent, -1);
    EXPECT_EQ(m.joints[1].parent, 0);
    EXPECT_EQ(m.joints[2].parent, 1);
    EXPECT_EQ(m.joints[3].parent, 0);
    expect_vec_near(m.joints[1].offset, {0, 1e-05, 0.5}, 0, "Spine offset");
    expect_vec_near(m.joints[2].offset, {0, 2.5, 0}, 0, "Neck offset");
    expect_vec_near(m.joints[3].offset, {1, -2, 0}, 0, "Leg offset");
    EXPECT_FALSE(m.joints[0].end_site);
    EXPECT_FALSE(m.joints[1].end_site);
    ASSERT_TRUE(m.joints[2].end_site);
    expect_vec_near(*m.joints[2].end_site, {0, 1, 0}, 0, "Neck end site");
    ASSERT_TRUE(m.joints[3].end_site);
    expect_vec_near(*m.joints[3].end_site, {0, -3, 0}, 0, "Leg end site");
    EXPECT_EQ(m.joints[1].channels, channel_list({C::Xrotation, C::Yrotation, C::Zrotation}));
    EXPECT_TRUE(m.joints[2].channels.empty());
    EXPECT_EQ(m.joints[3].channels, channel_list({C::Zposition, C::Xposition, C::Yposition, C::Yrotation, C::Zrotation,
                                              C::Xrotation}));
    EXPECT_EQ(m.frames, 3u);
    EXPECT_EQ(m.frame_time, 0.5);
    ASSERT_EQ(m.channel_count(), 15u);
    const std::vector<double> values{1,    2, 3,     90,  90, 0, 90, 0, 90, 7,  8, 9, 0,  0, 270,   // frame 1
                                     -1.5, 2, 1e-05, 180, 0,  0, 0,  0, 0,  .5, 0, 0, 0,  0, 0,     // frame 2
                                     0,    0, 0,     -170, 0, 0, 0, -90, 0, 0, 0, 0, 90, 0, -0.0};  // frame 3
    EXPECT_EQ(m.values, values);
    EXPECT_TRUE(std::signbit(m.values.back()));

    const std::vector<double> t = bvh_translations(m);
    ASSERT_EQ(t.size(), 3u * 4u * 3u);
    const std::vector<double> expected_t{1,    2, 3,     0, 0, 0, 0, 0, 0, 8, 9, 7,     // Leg: Z X Y order
                                         -1.5, 2, 1e-05, 0, 0, 0, 0, 0, 0, 0, 0, 0.5,   //
                                         0,    0, 0,     0, 0, 0, 0, 0, 0, 0, 0, 0};
    EXPECT_EQ(t, expected_t);

    const std::vector<double> q = bvh_rotations(m);
    ASSERT_EQ(q.size(), 3u * 4u * 4u);
    const double tol = 1e-15;
    const double c85 = std::cos(85 * std::numbers::pi / 180), s85 = std::sin(85 * std::numbers::pi / 180);
    // Frame 1. Hips Rz(90)Rx(90) maps x->y, y->z, z->x: 120 deg about (1,1,1).
    expect_quat_near(&q[0], {0.5, 0.5, 0.5, 0.5}, tol, "f1 Hips");
    // Spine Rx(90)Rz(90) maps x->z, y->-x, z->-y: 120 deg about (1,-1,1).
    expect_quat_near(&q[4], {0.5, 0.5, -0.5, 0.5}, tol, "f1 Spine");
    expect_quat_near(&q[8], {1, 0, 0, 0}, 0, "f1 Neck");
    // Leg Rx(270) is (cos 135, sin 135, 0, 0), negated so that w >= 0 in the first frame.
    expect_quat_near(&q[12], {c45, -c45, 0, 0}, tol, "f1 Leg");
    // Frame 2. Hips Rz(180); dot with frame 1 is 0.5, kept.
    expect_quat_near(&q[16], {0, 0, 0, 1}, tol, "f2 Hips");
    expect_quat_near(&q[20], {1, 0, 0, 0}, 0, "f2 Spine");
    expect_quat_near(&q[24], {1, 0, 0, 0}, 0, "f2 Neck");
    expect_quat_near(&q[28], {1, 0, 0, 0}, 0, "f2 Leg");
    // Frame 3. Hips Rz(-170) = (cos 85, 0, 0, -sin 85) has dot -sin 85 with frame 2: flipped.
    expect_quat_near(&q[32], {-c85, 0, 0, s85}, tol, "f3 Hips");
    expect_quat_near(&q[36], {c45, 0, -c45, 0}, tol, "f3 Spine");  // Ry(-90)
    expect_quat_near(&q[40], {1, 0, 0, 0}, 0, "f3 Neck");
    expect_quat_near(&q[44], {c45, 0, c45, 0}, tol, "f3 Leg");  // Ry(90)

    check_rotations_against_matrices(m, {0, 1, 2});
    check_unit_and_continuous(m);
}

TEST(BvhSmall, HandComputed) { check_small(parse_bvh(small_bvh, "small.bvh")); }

TEST(BvhSmall, CrlfGivesIdenticalResults) {
    const BvhMotion lf = parse_bvh(small_bvh, "small.bvh");
    const BvhMotion crlf = parse_bvh(with_crlf(small_bvh), "small.bvh");
    check_small(crlf);
    EXPECT_EQ(crlf.values, lf.values);
    EXPECT_EQ(bvh_rotations(crlf), bvh_rotations(lf));
    EXPECT_EQ(bvh_translations(crlf), bvh_translations(lf));
}

TEST(BvhSmall, NoTrailingNewlineOrBlankLines) {
    const std::string trimmed = small_bvh.substr(0, small_bvh.find("\t\n\n") + 1);
    ASSERT_EQ(trimmed.back(), '\t');
    check_small(parse_bvh(trimmed, "small.bvh"));
}

TEST(BvhSmall, SeveralRootsAndJointWithoutChannels) {
    const std::string text =
        "HIERARCHY\n"
        "ROOT A {\n"
        "  OFFSET 1 2 3\n"
        "  CHANNELS 1 Yrotation\n"
        "  JOINT B { OFFSET 0 1 0 End Site { OFFSET 0 1 0 } }\n"
        "}\n"
        "ROOT C\n"
        "{\n"
        "  OFFSET -1 0 0\n"
        "  CHANNELS 2 Xposition Zrotation\n"
        "}\n"
        "MOTION\n"
        "Frames: 2\n"
        "Frame Time: 0.0333\n"
        "90 5 -90\n"
        "-100 -5 0\n";
    const BvhMotion m = parse_bvh(text, "roots.bvh");
    ASSERT_EQ(m.joints.size(), 3u);
    EXPECT_EQ(m.joints[0].name, "A");
    EXPECT_EQ(m.joints[1].name, "B");
    EXPECT_EQ(m.joints[2].name, "C");
    EXPECT_EQ(m.joints[0].parent, -1);
    EXPECT_EQ(m.joints[1].parent, 0);
    EXPECT_EQ(m.joints[2].parent, -1);
    EXPECT_TRUE(m.joints[1].channels.empty());
    expect_vec_near(*m.joints[1].end_site, {0, 1, 0}, 0, "B end site");
    expect_vec_near(m.joints[2].offset, {-1, 0, 0}, 0, "C offset");
    EXPECT_EQ(m.frame_time, 0.0333);

    const std::vector<double> q = bvh_rotations(m);
    ASSERT_EQ(q.size(), 2u * 3u * 4u);
    const double c50 = std::cos(50 * std::numbers::pi / 180), s50 = std::sin(50 * std::numbers::pi / 180);
    expect_quat_near(&q[0], {c45, 0, c45, 0}, 1e-15, "f1 A");
    expect_quat_near(&q[4], {1, 0, 0, 0}, 0, "f1 B");
    expect_quat_near(&q[8], {c45, 0, 0, -c45}, 1e-15, "f1 C");
    // Ry(-100) = (cos 50, 0, -sin 50, 0); its dot with frame 1 is cos 95 < 0, so flipped.
    expect_quat_near(&q[12], {-c50, 0, s50, 0}, 1e-15, "f2 A");
    expect_quat_near(&q[16], {1, 0, 0, 0}, 0, "f2 B");
    expect_quat_near(&q[20], {1, 0, 0, 0}, 1e-15, "f2 C");

    const std::vector<double> t = bvh_translations(m);
    EXPECT_EQ(t, (std::vector<double>{0, 0, 0, 0, 0, 0, 5, 0, 0, 0, 0, 0, 0, 0, 0, -5, 0, 0}));
}

TEST(BvhSmall, ZeroFrames) {
    std::string text = replaced(small_bvh, "Frames: 3\nFrame Time: .5\n", "Frames: 0\nFrame Time: 1\n");
    text.erase(text.find("1 2 3 90"));
    const BvhMotion m = parse_bvh(text, "empty.bvh");
    EXPECT_EQ(m.frames, 0u);
    EXPECT_EQ(m.joints.size(), 4u);
    EXPECT_TRUE(m.values.empty());
    EXPECT_TRUE(bvh_rotations(m).empty());
    EXPECT_TRUE(bvh_translations(m).empty());
}

TEST(BvhChannelNames, RoundTrip) {
    const std::vector<std::string> names{"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"};
    for (std::size_t i = 0; i < names.size(); ++i) {
        EXPECT_EQ(channel_name(static_cast<C>(i)), names[i]);
        EXPECT_EQ(parse_channel_name(names[i]), static_cast<C>(i));
    }
    EXPECT_FALSE(parse_channel_name("xrotation"));
    EXPECT_FALSE(parse_channel_name("Wrotation"));
    EXPECT_FALSE(parse_channel_name(""));
    EXPECT_FALSE(parse_channel_name("Xrotation "));
}

// ---- malformed input --------------------------------------------------------------------

struct Malformed {
    const char* what;
    std::string text;
    std::size_t line;
    std::string phrase;
};

void PrintTo(const Malformed& c, std::ostream* os) { *os << c.what; }

class BvhMalformed : public ::testing::TestWithParam<Malformed> {};

TEST_P(BvhMalformed, ThrowsWithLineAndReason) {
    const Malformed& c = GetParam();
    try {
        parse_bvh(c.text, "bad.bvh");
        FAIL() << "no error for: " << c.what;
    } catch (const BvhError& e) {
        EXPECT_EQ(e.file(), "bad.bvh");
        EXPECT_EQ(e.line(), c.line) << e.what();
        const std::string message = e.what();
        EXPECT_EQ(message.rfind("bad.bvh:" + std::to_string(c.line) + ": ", 0), 0u) << message;
        EXPECT_NE(message.find(c.phrase), std::string::npos) << "'" << c.phrase << "' not in: " << message;
    }
}

/// A chain ROOT J0 { JOINT J1 { ... } } of `depth` joints, each on four lines (name, brace,
/// OFFSET, CHANNELS), one frame of zeros.
std::string deep_chain(std::size_t depth) {
    std::string t = "HIERARCHY\n";
    for (std::size_t i = 0; i < depth; ++i)
        t += (i == 0 ? "ROOT J" : "JOINT J") + std::to_string(i) + "\n{\nOFFSET 0 1 0\nCHANNELS 1 Zrotation\n";
    for (std::size_t i = 0; i < depth; ++i) t += "}\n";
    t += "MOTION\nFrames: 1\nFrame Time: 0.01\n";
    for (std::size_t i = 0; i < depth; ++i) t += "0 ";
    return t + "\n";
}

std::vector<Malformed> malformed_cases() {
    const std::string& s = small_bvh;
    const std::string upto_frame_2 = s.substr(0, s.find("0 0 0 -170"));
    std::string without_channels = s;
    for (const char* list : {"CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
                             "CHANNELS 3 Xrotation Yrotation Zrotation",
                             "CHANNELS 6 Zposition Xposition Yposition Yrotation Zrotation Xrotation"})
        without_channels = replaced(without_channels, list, "CHANNELS 0");
    return {
        {"empty input", "", 1, "expected HIERARCHY, found end of file"},
        {"misspelt HIERARCHY", replaced(s, "HIERARCHY", "HIERARCHX"), 1, "expected HIERARCHY, found 'HIERARCHX'"},
        {"no ROOT", replaced(s, "ROOT Hips", "BONE Hips"), 2, "expected ROOT, found 'BONE'"},
        {"motion truncated", upto_frame_2, 30, "file ends after 2 of 3 frames"},
        {"more frames announced", replaced(s, "Frames: 3", "Frames: 5"), 33, "file ends after 3 of 5 frames"},
        {"absurd frame count", replaced(s, "Frames: 3", "Frames: 99999999999"), 33,
         "file ends after 3 of 99999999999 frames"},
        {"value missing", replaced(s, "-1.5 +2 1e-05", "-1.5 +2"), 30, "frame 2 has 14 values, expected 15"},
        {"value extra", replaced(s, "7 8 9 0 0 270", "7 8 9 0 0 270 4"), 29, "frame 1 has 16 values, expected 15"},
        {"frame wrapped over two lines", replaced(s, "\t7 8 9 0 0 270", "\n7 8 9 0 0 270"), 29,
         "frame 1 has 9 values, expected 15"},
        {"unknown channel", replaced(s, "3 Xrotation Yrotation", "3 Xrotation Wrotation"), 9,
         "unknown channel 'Wrotation' (expected Xposition|Yposition|Zposition|Xrotation|Yrotation|Zrotation)"},
        {"bad motion number", replaced(s, "180", "1.8.0"), 30, "bad number '1.8.0' in frame 2 (value 4 of 15)"},
        {"nan in motion", replaced(s, "-170", "nan"), 31, "bad number 'nan'"},
        {"double sign", replaced(s, "+2", "+-2"), 30, "bad number '+-2'"},
        {"bad offset number", replaced(s, "OFFSET 1 -2 0", "OFFSET 1 -2x 0"), 21, "bad number '-2x'"},
        {"short offset", replaced(s, "OFFSET 0 2.5 0", "OFFSET 0 2.5"), 11, "has 2 values, expected 3"},
        {"long offset", replaced(s, "OFFSET 0 2.5 0", "OFFSET 0 2.5 0 0"), 11, "has 4 values, expected 3"},
        {"CHANNELS count too high", replaced(s, "CHANNELS 6 Zposition", "CHANNELS 7 Zposition"), 22,
         "channel count 0..6"},
        {"CHANNELS count mismatch", replaced(s, "CHANNELS 6 Zposition", "CHANNELS 5 Zposition"), 22,
         "CHANNELS says 5 but 6 channel names follow in joint 'Leg'"},
        {"CHANNELS name missing", replaced(s, "Yrotation Zrotation\n", "Yrotation\n"), 9,
         "CHANNELS says 3 but 2 channel names follow"},
        {"CHANNELS count not a number", replaced(s, "CHANNELS 0", "CHANNELS none"), 12, "found 'none'"},
        {"duplicate channel", replaced(s, "Xrotation Yrotation Zrotation", "Xrotation Yrotation Xrotation"), 9,
         "duplicate channel 'Xrotation' in joint 'Spine'"},
        {"four rotations",
         replaced(s, "CHANNELS 3 Xrotation Yrotation Zrotation", "CHANNELS 4 Xrotation Yrotation Zrotation Yrotation"),
         9, "duplicate channel 'Yrotation'"},
        {"missing '{'", replaced(s, "\t{\n\t\tOFFSET 0 1e-05", "\n\t\tOFFSET 0 1e-05"), 8,
         "expected '{' after JOINT 'Spine', found 'OFFSET'"},
        {"missing last '}'", replaced(s, "}\nMOTION", "\nMOTION"), 26,
         "expected '}' closing joint 'Hips' (opened on line 3), found 'MOTION'"},
        {"hierarchy cut off", s.substr(0, s.find("\tJOINT Leg")), 18,
         "expected '}' closing joint 'Hips' (opened on line 3), found end of file"},
        {"stray word in joint", replaced(s, "\t\t\tCHANNELS 0\n", "\t\t\tCHANNEL 0\n"), 12,
         "expected OFFSET, CHANNELS, JOINT, End Site or '}' in joint 'Neck', found 'CHANNEL'"},
        {"no OFFSET", replaced(s, "\t\t\tOFFSET 0 2.5 0\n", "\n"), 17, "joint 'Neck' has no OFFSET"},
        {"End without Site", replaced(s, "End Site {", "End {"), 23, "expected 'Site' after 'End', found '{'"},
        {"second End Site",
         replaced(s, "End Site { OFFSET 0 -3 0 }", "End Site { OFFSET 0 -3 0 } End Site { OFFSET 0 0 1 }"), 23,
         "joint 'Leg' has a second End Site"},
        {"negative Frames", replaced(s, "Frames: 3", "Frames: -3"), 27,
         "non-negative integer after 'Frames:', found '-3'"},
        {"fractional Frames", replaced(s, "Frames: 3", "Frames: 2.5"), 27, "non-negative integer"},
        {"Frames missing", replaced(s, "Frames: 3\n", "\n"), 28, "expected 'Frames:' after MOTION, found 'Frame'"},
        {"Frame Time zero", replaced(s, "Frame Time: .5", "Frame Time: 0"), 28,
         "expected a finite Frame Time > 0, found '0'"},
        {"Frame Time negative", replaced(s, "Frame Time: .5", "Frame Time: -0.01"), 28, "Frame Time > 0"},
        {"Frame Time infinite", replaced(s, "Frame Time: .5", "Frame Time: inf"), 28, "Frame Time > 0"},
        {"Frame Time subnormal", replaced(s, "Frame Time: .5", "Frame Time: 1e-320"), 28,
         "Frame Time '1e-320' is too small: its rate, 1 / Frame Time, is not finite"},
        {"junk after Frame Time", replaced(s, "Frame Time: .5", "Frame Time: .5 s"), 28,
         "expected end of line after Frame Time, found 's'"},
        {"data after last frame", replaced(s, "\n  \n", "\n  9\n"), 33,
         "expected end of file after 3 frames, found '9'"},
        {"no channels but frames", without_channels, 27, "Frames: 3 but no joint has channels"},
        // Hostile input: each echoed token is one printable line, cut when long.
        {"UTF-16 with byte order mark", std::string("\xFF\xFEH\0I\0E\0", 8), 1, "UTF-16 is not supported"},
        {"UTF-16 big-endian mark", std::string("\xFE\xFF\0H\0I", 6), 1, "UTF-16 is not supported"},
        {"UTF-16 without mark", std::string("H\0I\0E\0R\0", 8), 1, "UTF-16 is not supported"},
        {"duplicate joint name", replaced(s, "JOINT Leg", "JOINT Spine"), 19,
         "joint name 'Spine' is already used on line 6"},
        {"escape sequence in a number", replaced(s, "180", "\x1b]0;owned\x07"), 30,
         "bad number '\\x1b]0;owned\\x07' in frame 2"},
        {"byte that is not UTF-8 in a number", replaced(s, "180", "1\xff"), 30, "bad number '1\\xff'"},
        {"C1 control in a number", replaced(s, "180", "1\xC2\x9B"), 30, "bad number '1\\u009b'"},
        {"escape sequence in a name", replaced(s, "JOINT Leg", "JOINT L\x1b]0;x\x07" "eg"), 19,
         "joint name 'L\\x1b]0;x\\x07eg' contains a control character"},
        {"name that is not UTF-8", replaced(s, "JOINT Leg", "JOINT L\xC3" "eg"), 19,
         "joint name 'L\\xc3eg' is not valid UTF-8"},
        {"long number cut", replaced(s, "180", std::string(100000, '9') + "x"), 30,
         "bad number '" + std::string(64, '9') + "'\xE2\x80\xA6(100001 bytes) in frame 2"},
        {"hierarchy deeper than 1000", deep_chain(1001), 4002, "the hierarchy is deeper than 1000 joints"},
    };
}

INSTANTIATE_TEST_SUITE_P(Cases, BvhMalformed, ::testing::ValuesIn(malformed_cases()),
                         [](const ::testing::TestParamInfo<Malformed>& info) {
                             std::string name;
                             for (const char ch : std::string(info.param.what))
                                 name += std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
                             return name;
                         });

TEST(BvhMalformedCrlf, SameLineNumbers) {
    try {
        parse_bvh(with_crlf(replaced(small_bvh, "180", "1.8.0")), "bad.bvh");
        FAIL() << "no error";
    } catch (const BvhError& e) {
        EXPECT_EQ(e.line(), 30u);
        EXPECT_NE(std::string(e.what()).find("bad number '1.8.0'"), std::string::npos) << e.what();
    }
}

TEST(BvhReadFile, MissingFileNamesPath) {
    const std::string path = data_dir + "/no_such_file.bvh";
    try {
        read_bvh(path);
        FAIL() << "no error";
    } catch (const BvhError& e) {
        EXPECT_EQ(e.file(), path);
        EXPECT_EQ(e.line(), 0u);
        const std::string message = e.what();
        EXPECT_NE(message.find(path), std::string::npos) << message;
        EXPECT_NE(message.find("cannot open file"), std::string::npos) << message;
    }
}

TEST(BvhReadFile, DirectoryIsNotReadable) {
    EXPECT_THROW(read_bvh(data_dir), BvhError);
}

TEST(BvhHostile, DeepestAllowedHierarchyParses) {
    const BvhMotion m = parse_bvh(deep_chain(1000), "deep.bvh");
    ASSERT_EQ(m.joints.size(), 1000u);
    EXPECT_EQ(m.joints[999].parent, 998);
}

TEST(BvhHostile, MessageIsOneLineWithoutRawControls) {
    // A 50 MB number, a terminal escape in it, a newline in the file name.
    const std::string text = replaced(small_bvh, "180", "\x1b]0;t\x07" + std::string(50'000'000, '7'));
    try {
        parse_bvh(text, "a\nb.bvh");
        FAIL() << "no error";
    } catch (const BvhError& e) {
        const std::string message = e.what();
        EXPECT_LT(message.size(), 300u) << message.substr(0, 300);
        EXPECT_EQ(message.find('\n'), std::string::npos);
        EXPECT_EQ(message.find('\x1b'), std::string::npos);
        EXPECT_EQ(message.find('\x07'), std::string::npos);
        EXPECT_EQ(message.rfind("a\\nb.bvh:30: bad number '\\x1b]0;t\\x07" + std::string(58, '7') +
                                    "'\xE2\x80\xA6(50000006 bytes)",
                                0),
                  0u)
            << message;
        EXPECT_EQ(e.file(), "a\nb.bvh");
    }
}

TEST(BvhHostile, Utf8ByteOrderMarkIsSkipped) {
    const BvhMotion m = parse_bvh("\xEF\xBB\xBF" + small_bvh, "bom.bvh");
    EXPECT_EQ(m.joints.size(), 4u);
    EXPECT_EQ(m.frames, 3u);
}

TEST(BvhHostile, WholeFileErrorsHaveNoLineZero) {
    const std::string path = data_dir + "/no_such_file.bvh";
    try {
        read_bvh(path);
        FAIL() << "no error";
    } catch (const BvhError& e) {
        EXPECT_EQ(std::string(e.what()).rfind(path + ": cannot open file (", 0), 0u) << e.what();
    }
}

TEST(BvhHostile, NotARegularFileIsRefusedAtOnce) {
    for (const char* device : {"/dev/zero", "/dev/null"}) {
        const auto start = std::chrono::steady_clock::now();
        try {
            read_bvh(device);
            FAIL() << "no error for " << device;
        } catch (const BvhError& e) {
            EXPECT_EQ(std::string(e.what()), std::string(device) + ": is a character device, not a regular file (a BVH "
                                                                   "file is read whole)");
        }
        EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
    }
    try {
        read_bvh(data_dir);
        FAIL() << "no error";
    } catch (const BvhError& e) {
        EXPECT_NE(std::string(e.what()).find("is a folder, not a regular file"), std::string::npos) << e.what();
    }
}

TEST(BvhHostile, FifoIsRefusedWithoutWaitingForAWriter) {
    const std::filesystem::path fifo =
        std::filesystem::temp_directory_path() / ("qlift-test-bvh-fifo-" + std::to_string(::getpid()));
    std::filesystem::remove(fifo);
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    try {
        read_bvh(fifo);
        ADD_FAILURE() << "no error";
    } catch (const BvhError& e) {
        EXPECT_NE(std::string(e.what()).find(": is a FIFO, not a regular file"), std::string::npos) << e.what();
    }
    std::filesystem::remove(fifo);
}

TEST(BvhHostile, SizeCapStatesTheLimitAndTheWayAround) {
    const std::string path = data_dir + "/louise.bvh";
    const auto size = std::filesystem::file_size(path);
    ASSERT_GT(size, std::uintmax_t(1) << 20);
    try {
        read_bvh(path, std::uint64_t(1) << 20);
        FAIL() << "no error";
    } catch (const BvhError& e) {
        // The option in the API's words; the command phrases it ("qlift import --max-bvh-mib N").
        EXPECT_EQ(std::string(e.what()), path + ": the file is " + std::to_string(size) +
                                             " bytes, more than the 1 MiB a BVH file may have (max_bvh_bytes "
                                             "raises the limit)");
        const auto* hint = dynamic_cast<const qlift::OptionHint*>(&e);
        ASSERT_NE(hint, nullptr);
        EXPECT_EQ(hint->line.phrased([](qlift::Option o) {
            return o == qlift::Option::max_bvh_bytes ? std::string("MAX") : std::string("?");
        }), path + ": the file is " + std::to_string(size) + " bytes, more than the 1 MiB a BVH file may have (MAX raises the limit)");
    }
    EXPECT_EQ(read_bvh(path, size).frames, 2998u);  // exactly at the limit is fine
}

}  // namespace
}  // namespace qlift::io
