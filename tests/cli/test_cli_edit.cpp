// qlift edit end to end: gains of 1 give the input bit for bit, gain 0 is `denoise --zero` bit for
// bit, the same bits (and clamp count) for any thread count and --block-frames (with a coarse gain
// too), --joint leaves the other joints as they were, and bad options are refused (one line,
// nothing written).

#include <cstring>
#include <filesystem>
#include <regex>
#include <string>

#include <gtest/gtest.h>

#include "io/archive.hpp"
#include "tests/fixtures/cli_testing.hpp"

namespace fs = std::filesystem;

namespace {

const std::string data_dir = QLIFT_TEST_DATA_DIR;
using Result = qlift::testing::CliResult;

class CliEdit : public qlift::testing::CliFixture {
protected:
    std::string path(const std::string& name) const { return (dir_ / name).string(); }
    std::string imported() const {
        const std::string a = path("in.h5");
        if (!fs::exists(a)) {
            EXPECT_EQ(qlift("import " + data_dir + "/cmu_131_03.bvh " + data_dir + "/louise.bvh " + a).status, 0);
        }
        return a;
    }
    // Whether clip c's rotations in a and b are the same bits (joint j only, if j >= 0).
    static bool same(const std::string& a, const std::string& b, const std::string& c, int j = -1) {
        const qlift::io::ArchiveReader x(a), y(b);
        const auto p = x.rotations<float>(c), q = y.rotations<float>(c);
        if (p.data.size() != q.data.size()) return false;
        if (j < 0) return std::memcmp(p.data.data(), q.data.data(), p.data.size() * sizeof(float)) == 0;
        for (std::size_t f = 0; f < p.frames; ++f)
            if (std::memcmp(&p.data[(f * p.joints + std::size_t(j)) * 4], &q.data[(f * q.joints + std::size_t(j)) * 4],
                            4 * sizeof(float)) != 0)
                return false;
        return true;
    }
    static std::string clamped(const std::string& summary) {
        std::smatch m;
        return std::regex_search(summary, m, std::regex("(\\d+) details? clamped")) ? m[1].str() : "?";
    }
};

TEST_F(CliEdit, GainsOfOneGiveTheInputBitForBit) {
    const std::string a = imported(), o = path("o.h5");
    const Result r = qlift("edit " + a + " " + o + " --gain 1=1,2=1 --levels 3");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("gains all 1"), std::string::npos) << r.out;
    for (const char* c : {"cmu_131_03", "louise"}) EXPECT_TRUE(same(a, o, c)) << c;
}

TEST_F(CliEdit, GainZeroIsTheZeroDenoiserBitForBit) {
    const std::string a = imported(), e = path("e.h5"), z = path("z.h5");
    for (const char* scheme : {"haar", "linear"}) {
        ASSERT_EQ(qlift("edit " + a + " " + e + " --force --gain 1=0,2=0 --levels 4 --scheme " + scheme).status, 0);
        ASSERT_EQ(qlift("denoise " + a + " " + z + " --force --zero 2 --levels 4 --scheme " + scheme).status, 0);
        for (const char* c : {"cmu_131_03", "louise"}) EXPECT_TRUE(same(e, z, c)) << scheme << " " << c;
    }
}

TEST_F(CliEdit, BitwiseForAnyThreadCountAndBlocks) {
    const std::string a = imported(), one = path("t1.h5");
    const std::string gains = " --gain 1=1.8,2=0.4,3=6 ";
    const Result r1 = qlift("edit " + a + " " + one + gains + "--threads 1");
    ASSERT_EQ(r1.status, 0) << r1.err;
    EXPECT_NE(clamped(r1.out), "0") << r1.out;  // 6x the third level turns some details past 180 degrees
    EXPECT_FALSE(same(a, one, "louise"));
    for (const std::string opts : {"--threads 2", "--threads 3", "--threads 3 --block-frames 200"}) {
        const std::string o = path("t.h5");
        const Result r = qlift("edit " + a + " " + o + " --force" + gains + opts);
        ASSERT_EQ(r.status, 0) << r.err;
        EXPECT_EQ(clamped(r.out), clamped(r1.out)) << opts;
        for (const char* c : {"cmu_131_03", "louise"}) EXPECT_TRUE(same(one, o, c)) << opts << " " << c;
    }
}

TEST_F(CliEdit, JointSelectionLeavesTheOtherJoints) {
    const std::string a = imported(), o = path("o.h5");
    const Result r = qlift("edit " + a + " " + o + " --clip louise --gain 1=2 --joint Hips");
    ASSERT_EQ(r.status, 0) << r.err;
    const qlift::io::ArchiveReader in(a);
    const auto names = in.read_strings("louise", "joint_names");
    ASSERT_EQ(names.at(0), "Hips");
    EXPECT_FALSE(same(a, o, "louise", 0));
    for (int j = 1; j < int(names.size()); ++j) EXPECT_TRUE(same(a, o, "louise", j)) << names[std::size_t(j)];
}

TEST_F(CliEdit, CoarseGainOneIsTheInputAndCoarseEditsAreBitwiseForAnyThreadsAndBlocks) {
    const std::string a = imported(), o = path("c1.h5"), one = path("c.h5");
    const Result same_r = qlift("edit " + a + " " + o + " --levels 3 --coarse-gain 1");
    ASSERT_EQ(same_r.status, 0) << same_r.err;
    for (const char* c : {"cmu_131_03", "louise"}) EXPECT_TRUE(same(a, o, c)) << c;
    // The mean orientation of a clip in blocks is found by a pass over the blocks first: the same
    // bits as the clip in one piece.
    const std::string opts = " --levels 3 --coarse-gain 1.6 --gain 1=0.5 ";
    const Result r1 = qlift("edit " + a + " " + one + opts + "--threads 1");
    ASSERT_EQ(r1.status, 0) << r1.err;
    EXPECT_NE(r1.out.find("gains 1=0.5, coarse 1.6"), std::string::npos) << r1.out;
    EXPECT_FALSE(same(a, one, "louise"));
    for (const std::string more : {"--threads 3", "--threads 2 --block-frames 200"}) {
        const Result r = qlift("edit " + a + " " + o + " --force" + opts + more);
        ASSERT_EQ(r.status, 0) << r.err;
        EXPECT_EQ(clamped(r.out), clamped(r1.out)) << more;
        for (const char* c : {"cmu_131_03", "louise"}) EXPECT_TRUE(same(one, o, c)) << more << " " << c;
    }
}

TEST_F(CliEdit, BadOptionsAreRefusedAndNothingIsWritten) {
    const std::string a = imported(), o = path("o.h5");
    for (const std::string opts : {"--gain 1=-1", "--gain 1", "--gain 0=2", "--gain 1=x", "--gain 1=2,1=3",
                                   "--gain 5=2 --levels 3", "--gain 1=nan"}) {
        const Result r = qlift("edit " + a + " " + o + " " + opts);
        EXPECT_EQ(r.status, 64) << opts << ": " << r.err;
        EXPECT_NE(r.err.find("--gain"), std::string::npos) << r.err;
        EXPECT_FALSE(fs::exists(o)) << opts;
    }
    for (const std::string opts : {"--levels 2 --coarse-gain -1", "--levels 2 --coarse-gain inf", "--coarse-gain 0.5"}) {
        const Result r = qlift("edit " + a + " " + o + " " + opts);
        EXPECT_EQ(r.status, 64) << opts << ": " << r.err;
        EXPECT_NE(r.err.find(opts == "--coarse-gain 0.5" ? "--coarse-gain 0.5 needs --levels" : "--coarse-gain"), std::string::npos) << r.err;
        EXPECT_FALSE(fs::exists(o)) << opts;
    }
    EXPECT_EQ(qlift("edit " + a + " " + o).status, 64);  // neither --gain nor --coarse-gain
    EXPECT_FALSE(fs::exists(o));
    const Result r = qlift("edit " + a + " " + o + " --gain 1=2 --joint NoSuchJoint");
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_NE(r.err.find("--joint 'NoSuchJoint'"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(o));
    // Levels beyond the clip's: refused per clip, naming it.
    const Result t = qlift("edit " + a + " " + o + " --gain 12=2");
    EXPECT_EQ(t.status, 1) << t.err;
    EXPECT_FALSE(fs::exists(o));
}

}  // namespace
