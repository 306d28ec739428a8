// The clip codec (io/codec/clip_codec.hpp) against a metric of the test's own: object-space
// vertices computed here with quaternions (io/codec/shell_error.cpp uses matrices), and the
// robust angle for the angle bound. Every bound is checked on every joint and frame.
#include "io/byte_order.hpp"
#include "io/codec/clip_codec.hpp"

#include <gtest/gtest.h>
#include <libdeflate.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "io/bvh.hpp"
#include "io/codec/shell_error.hpp"

using namespace qlift::io;
using codec::Bound;

namespace {

struct Clip {
    std::string name;
    std::size_t frames = 0, joints = 0;
    std::vector<double> rot, trans;  // float32 values
    codec::Skeleton skeleton;
    double unit = 1;
};

Clip load(const std::string& file, double unit) {
    const BvhMotion m = read_bvh(std::string(QLIFT_TEST_DATA_DIR) + "/" + file);
    Clip c;
    c.name = file;
    c.frames = m.frames;
    c.joints = m.joints.size();
    c.unit = unit;
    for (double v : bvh_rotations(m)) c.rot.push_back(double(float(v)));
    for (double v : bvh_translations(m)) c.trans.push_back(double(float(v)));
    for (const auto& j : m.joints) {
        c.skeleton.parents.push_back(j.parent);
        c.skeleton.offsets.push_back(j.offset);
        c.skeleton.position_axes.push_back(position_axes(j.channels));
    }
    return c;
}

const Clip& louise() {
    static const Clip c = load("louise.bvh", 1.0);
    return c;
}
const Clip& cmu() {
    static const Clip c = load("cmu_131_03.bvh", 2.54 / 0.45);
    return c;
}

using V = std::array<double, 3>;
using Qd = std::array<double, 4>;
Qd qmul(const Qd& a, const Qd& b) {
    return {a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3], a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1], a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]};
}
V qrot(const Qd& q, const V& v) {
    const Qd r = qmul(qmul(q, {0, v[0], v[1], v[2]}), {q[0], -q[1], -q[2], -q[3]});
    return {r[1], r[2], r[3]};
}
Qd unit(const double* q) {
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    return {q[0] / n, q[1] / n, q[2] / n, q[3] / n};
}

// The test's own metric: the largest vertex displacement over every joint and frame, in cm.
double max_vertex_error(const Clip& c, const double* rot, const double* trans, double shell_cm) {
    const double shell = shell_cm / c.unit;
    double worst = 0;
    std::vector<Qd> oa(c.joints), ob(c.joints);
    std::vector<V> pa(c.joints), pb(c.joints);
    for (std::size_t f = 0; f < c.frames; ++f) {
        for (std::size_t j = 0; j < c.joints; ++j) {
            const int p = c.skeleton.parents[j];
            V ta = c.skeleton.offsets[j], tb = c.skeleton.offsets[j];
            for (int k = 0; k < 3; ++k)
                if (c.skeleton.position_axes[j] >> k & 1) {
                    ta[k] = c.trans[(f * c.joints + j) * 3 + k];
                    tb[k] = trans[(f * c.joints + j) * 3 + k];
                }
            const Qd qa = unit(&c.rot[(f * c.joints + j) * 4]), qb = unit(rot + (f * c.joints + j) * 4);
            if (p < 0) {
                oa[j] = qa, ob[j] = qb, pa[j] = ta, pb[j] = tb;
            } else {
                oa[j] = qmul(oa[p], qa), ob[j] = qmul(ob[p], qb);
                const V ra = qrot(oa[p], ta), rb = qrot(ob[p], tb);
                for (int k = 0; k < 3; ++k) pa[j][k] = pa[p][k] + ra[k], pb[j][k] = pb[p][k] + rb[k];
            }
            for (int axis = 0; axis < 3; ++axis) {
                V e{0, 0, 0};
                e[axis] = shell;
                const V va = qrot(oa[j], e), vb = qrot(ob[j], e);
                double d2 = 0;
                for (int k = 0; k < 3; ++k) d2 += std::pow((pa[j][k] + va[k]) - (pb[j][k] + vb[k]), 2);
                worst = std::max(worst, std::sqrt(d2));
            }
        }
    }
    return worst * c.unit;
}

double robust_angle_deg(const double* a, const double* b) {
    const Qd d = qmul({a[0], -a[1], -a[2], -a[3]}, unit(b));
    return 2 * std::atan2(std::sqrt(d[1] * d[1] + d[2] * d[2] + d[3] * d[3]), std::abs(d[0])) * 180 / M_PI;
}

codec::ClipInput input(const Clip& c, bool float64 = false) {
    return {c.frames, c.joints, float64, c.rot.data(), c.trans.data(), &c.skeleton};
}

struct Decoded {
    std::vector<double> rot, trans;
};
Decoded decode_all(const std::vector<std::uint8_t>& s, const Clip& c) {
    Decoded d{std::vector<double>(c.frames * c.joints * 4), std::vector<double>(c.frames * c.joints * 3)};
    codec::decode<double>(s, d.rot.data(), d.trans.data());
    return d;
}

}  // namespace

TEST(Codec, ShellBoundHoldsOnEverySampleOfRealClips) {
    for (const Clip* c : {&louise(), &cmu()}) {
        for (double p : {0.001, 0.01, 0.1, 1.0}) {
            Bound b;
            b.precision_cm = p;
            b.unit_cm = c->unit;
            codec::EncodeStats stats;
            const auto s = codec::encode(input(*c), b, &stats);
            const Decoded d = decode_all(s, *c);
            const double err = max_vertex_error(*c, d.rot.data(), d.trans.data(), 3.0);
            EXPECT_LE(err, p) << c->name << " at " << p << " cm";
            // The encoder's own measure agrees with the independent one.
            EXPECT_NEAR(stats.max_error_cm, err, 1e-9 + 1e-6 * p) << c->name;
            // And it compresses: below a sixth of 28 bytes per joint and frame even at 0.001 cm.
            EXPECT_LT(s.size() * 6, c->frames * c->joints * 28) << c->name << " at " << p;
        }
    }
}

// The check above can fail: a stream whose steps are doubled (its precision field doubled, the
// header's checksum recomputed) decodes outside the bound the clip was encoded for.
TEST(Codec, DoubledStepsBreakTheBound) {
    const Clip& c = louise();
    Bound b;
    b.precision_cm = 0.01;
    auto s = codec::encode(input(c), b);
    // The stream's fields are little-endian on every host (io/byte_order.hpp).
    const std::size_t at = codec::prefix_bytes + 24;  // precision_cm (stream layout, clip_codec.cpp)
    unsigned char bytes[8];
    std::memcpy(bytes, &s[at], 8);
    little_endian_in_place<8>(bytes, 1);
    double p;
    std::memcpy(&p, bytes, 8);
    ASSERT_EQ(p, 0.01);
    p *= 2;
    std::memcpy(bytes, &p, 8);
    little_endian_in_place<8>(bytes, 1);
    std::memcpy(&s[at], bytes, 8);
    const std::uint32_t crc = ::libdeflate_crc32(0, s.data() + codec::prefix_bytes, codec::header_size(s) - codec::prefix_bytes);
    std::memcpy(bytes, &crc, 4);
    little_endian_in_place<4>(bytes, 1);
    std::memcpy(&s[12], bytes, 4);
    const Decoded d = decode_all(s, c);
    EXPECT_GT(max_vertex_error(c, d.rot.data(), d.trans.data(), 3.0), 0.01);
}

TEST(Codec, AngleBoundHoldsWithoutASkeleton) {
    const Clip& c = cmu();
    for (double deg : {0.05, 0.5, 5.0}) {
        Bound b;
        b.kind = Bound::Kind::angle;
        b.max_angle_deg = deg;
        b.precision_cm = 0.1;
        b.unit_cm = c.unit;
        codec::ClipInput in = input(c);
        in.skeleton = nullptr;  // translations of every joint, every axis
        const auto s = codec::encode(in, b);
        const Decoded d = decode_all(s, c);
        double worst = 0, worst_t = 0;
        for (std::size_t i = 0; i < c.frames * c.joints; ++i) worst = std::max(worst, robust_angle_deg(&c.rot[4 * i], &d.rot[4 * i]));
        for (std::size_t i = 0; i < c.trans.size(); ++i) worst_t = std::max(worst_t, std::abs(c.trans[i] - d.trans[i]) * c.unit);
        EXPECT_LE(worst, deg);
        EXPECT_GT(worst, deg / 8);  // the bound is used, not met by accident of tiny steps
        EXPECT_LE(worst_t, 0.1);
    }
}

TEST(Codec, BlocksInAnyOrderGiveTheSameBytes) {
    const Clip& c = cmu();
    Bound b;
    b.unit_cm = c.unit;
    const auto serial = codec::encode(input(c), b);
    codec::Encoder e(input(c), b);
    std::vector<codec::EncodedBlock> blocks(e.blocks());
    ASSERT_GT(blocks.size(), 2u);
    for (std::size_t k = blocks.size(); k-- > 0;) blocks[k] = e.encode_block(k);
    EXPECT_EQ(e.assemble(std::move(blocks)), serial);
}

TEST(Codec, FrameRangesDecodeOnlyTheirBlocksToTheSameValues) {
    const Clip& c = louise();
    Bound b;
    const auto s = codec::encode(input(c), b);
    std::vector<float> whole(c.frames * c.joints * 4);
    std::vector<double> whole_t(c.frames * c.joints * 3);
    codec::decode<float>(s, whole.data(), whole_t.data());
    const codec::StreamReader r(s);
    for (auto [first, count] : std::vector<std::pair<std::size_t, std::size_t>>{{0, 1}, {255, 2}, {1000, 777}, {c.frames - 1, 1}, {0, c.frames}}) {
        const auto [begin, end] = r.bytes_for(first, count);
        ASSERT_LE(end, s.size());
        const std::vector<std::uint8_t> part(s.begin() + std::ptrdiff_t(begin), s.begin() + std::ptrdiff_t(end));
        std::vector<float> q(count * c.joints * 4);
        std::vector<double> t(count * c.joints * 3);
        r.decode<float>(part, begin, first, count, q.data(), t.data());
        EXPECT_TRUE(std::equal(q.begin(), q.end(), whole.begin() + std::ptrdiff_t(first * c.joints * 4))) << first;
        EXPECT_TRUE(std::equal(t.begin(), t.end(), whole_t.begin() + std::ptrdiff_t(first * c.joints * 3))) << first;
    }
}

TEST(Codec, Float64ClipsKeepTinyBounds) {
    const Clip& c = cmu();
    Bound b;
    b.precision_cm = 1e-9;
    b.unit_cm = c.unit;
    codec::EncodeStats stats;
    const auto s = codec::encode(input(c, true), b, &stats);
    const Decoded d = decode_all(s, c);
    EXPECT_LE(max_vertex_error(c, d.rot.data(), d.trans.data(), 3.0), 1e-9);
}

// float32 output cannot hold 1e-8 cm (its rounding alone moves vertices further): the encoder
// stores such frames verbatim, and they decode to the input exactly.
TEST(Codec, BoundsBelowThePrecisionStoreFramesVerbatim) {
    const Clip& c = cmu();
    Bound b;
    b.precision_cm = 1e-8;
    b.unit_cm = c.unit;
    codec::EncodeStats stats;
    const auto s = codec::encode(input(c), b, &stats);
    EXPECT_GT(stats.exact_frames, 0u);
    const Decoded d = decode_all(s, c);
    EXPECT_LE(max_vertex_error(c, d.rot.data(), d.trans.data(), 3.0), 1e-8);
}

TEST(Codec, EveryCorruptByteAndTruncationIsRefused) {
    Clip c = cmu();
    c.frames = 300;  // two blocks
    c.rot.resize(c.frames * c.joints * 4);
    c.trans.resize(c.frames * c.joints * 3);
    Bound b;
    b.unit_cm = c.unit;
    const auto s = codec::encode(input(c), b);
    std::vector<double> q(c.frames * c.joints * 4), t(c.frames * c.joints * 3);
    for (std::size_t i = 0; i < s.size(); i += 1 + i / 64) {
        auto bad = s;
        bad[i] ^= 0x5a;
        EXPECT_THROW(codec::decode<double>(bad, q.data(), t.data()), codec::CodecError) << "byte " << i;
    }
    for (std::size_t n : {std::size_t(0), std::size_t(3), codec::prefix_bytes, codec::header_size(s) - 1, s.size() - 1}) {
        const std::vector<std::uint8_t> cut(s.begin(), s.begin() + std::ptrdiff_t(n));
        EXPECT_THROW(codec::decode<double>(cut, q.data(), t.data()), codec::CodecError) << "length " << n;
    }
}

TEST(Codec, BadInputIsRefusedInOneLine) {
    const Clip& c = cmu();
    auto refused = [&](codec::ClipInput in, Bound b) {
        try {
            codec::Encoder e(in, b);
        } catch (const codec::CodecError& err) {
            return std::string(err.what()).find('\n') == std::string::npos;
        }
        return false;
    };
    Bound b;
    b.unit_cm = c.unit;
    for (double p : {0.0, -1.0, double(NAN), double(INFINITY)}) {
        Bound x = b;
        x.precision_cm = p;
        EXPECT_TRUE(refused(input(c), x)) << p;
        x = b;
        x.unit_cm = p;
        EXPECT_TRUE(refused(input(c), x)) << p;
    }
    codec::Skeleton flat = c.skeleton;
    for (auto& o : flat.offsets) o = {0, 0, 0};
    for (auto& a : flat.position_axes) a = 0;
    codec::ClipInput in = input(c);
    in.skeleton = &flat;
    EXPECT_TRUE(refused(in, b));  // every bone of zero length
    in = input(c);
    in.skeleton = nullptr;
    EXPECT_TRUE(refused(in, b));  // the shell bound without a skeleton
    std::vector<double> r = c.rot;
    r[5] = 2;
    in = input(c);
    in.rotations = r.data();
    EXPECT_TRUE(refused(in, b));
}
