// qlift denoise with thresholds end to end: the automatic default, --threshold/--rule/--tau/--shifts,
// the estimated noise in the summary, bitwise results for any thread count and --block-frames, and
// usage errors for bad values (one line, status 64, nothing written).

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "io/archive.hpp"
#include "tests/fixtures/cli_testing.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace fs = std::filesystem;

namespace {

const std::string data_dir = QLIFT_TEST_DATA_DIR;

using Result = qlift::testing::CliResult;
using qlift::testing::slurp;

class CliDenoise : public qlift::testing::CliFixture {
protected:
    std::string path(const std::string& name) const { return (dir_ / name).string(); }
    std::string imported() const {
        const std::string a = path("in.h5");
        if (!fs::exists(a)) {
            EXPECT_EQ(qlift("import " + data_dir + "/cmu_131_03.bvh " + a).status, 0);
        }
        return a;
    }
};

TEST_F(CliDenoise, DefaultRunsThresholdsAndReportsTheNoise) {
    const std::string a = imported(), o = path("o.h5");
    const Result r = qlift("denoise " + a + " " + o);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("automatic"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("estimated noise"), std::string::npos) << r.out;
    EXPECT_NE(r.err.find("noise"), std::string::npos) << r.err;  // per clip, in the progress lines
    const qlift::io::ArchiveReader in(a), out(o);
    const auto x = in.rotations<float>("cmu_131_03"), y = out.rotations<float>("cmu_131_03");
    ASSERT_EQ(x.data.size(), y.data.size());
    // A clean capture changes little: the denoiser removes noise it estimated, not the motion.
    double mean = 0;
    for (std::size_t i = 0; i < x.data.size(); i += 4) {
        const qlift::Quat<double> p{x.data[i], x.data[i + 1], x.data[i + 2], x.data[i + 3]},
            q{y.data[i], y.data[i + 1], y.data[i + 2], y.data[i + 3]};
        mean += qlift::testing::rotation_distance(p, q);
    }
    mean /= double(x.data.size() / 4);
    EXPECT_LT(mean, 0.2 * 3.14159 / 180);
}

TEST_F(CliDenoise, TauZeroKeepsTheInputAndOptionsAreAccepted) {
    const std::string a = imported(), o = path("o.h5");
    Result r = qlift("denoise " + a + " " + o + " --threshold soft --tau 0 --shifts 1 --levels 3 --scheme haar");
    ASSERT_EQ(r.status, 0) << r.err;
    {
        const qlift::io::ArchiveReader in(a), out(o);
        const auto x = in.rotations<float>("cmu_131_03"), y = out.rotations<float>("cmu_131_03");
        for (std::size_t i = 0; i < x.data.size(); i += 4) {
            const qlift::Quat<double> p{x.data[i], x.data[i + 1], x.data[i + 2], x.data[i + 3]},
                q{y.data[i], y.data[i + 1], y.data[i + 2], y.data[i + 3]};
            ASSERT_LT(qlift::testing::rotation_distance(p, q), 1e-5) << i / 4;
        }
    }
    for (const std::string opts : {"--threshold hard --rule universal", "--threshold soft --rule bayes --shifts 8",
                                   "--rule sure --shifts 2", "--tau 1.5"}) {
        r = qlift("denoise " + a + " " + o + " --force " + opts);
        EXPECT_EQ(r.status, 0) << opts << ": " << r.err;
    }
}

TEST_F(CliDenoise, BitwiseForAnyThreadCountAndBlockFrames) {
    const std::string a = imported(), one = path("one.h5"), other = path("other.h5");
    ASSERT_EQ(qlift("denoise " + a + " " + one + " --threads 1").status, 0);
    for (const std::string opts : {"--threads 2", "--threads 3 --block-frames 100"}) {
        ASSERT_EQ(qlift("denoise " + a + " " + other + " --force " + opts).status, 0) << opts;
        const qlift::io::ArchiveReader x(one), y(other);
        EXPECT_EQ(x.rotations<float>("cmu_131_03").data, y.rotations<float>("cmu_131_03").data) << opts;
    }
}

TEST_F(CliDenoise, BadValuesAreUsageErrors) {
    const std::string a = imported(), o = path("o.h5");
    struct Case {
        std::string args, expected;
    };
    for (const Case& c : std::vector<Case>{
             {"--threshold medium", "--threshold"},
             {"--rule magic", "--rule"},
             {"--tau -1", "--tau"},
             {"--tau abc", "--tau"},
             {"--shifts 0", "--shifts: 0 is out of range"},
             {"--shifts x", "--shifts: 'x' is not a whole number"},
             {"--zero 1", "--levels is required with --zero"},
             {"--levels 3 --zero 1 --threshold soft", "--zero and --threshold"},
             {"--levels 3 --zero 1 --shifts 2", "--shifts: not with --zero"},
             {"--tau 1 --rule sure", "--tau and --rule"},
         }) {
        const Result r = qlift("denoise " + a + " " + o + " " + c.args);
        EXPECT_EQ(r.status, 64) << c.args << "\n" << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
        EXPECT_NE(r.err.find(c.expected), std::string::npos) << "missing '" << c.expected << "' in: " << r.err;
        EXPECT_FALSE(fs::exists(o)) << c.args;
    }
    // More shifts than the given levels allow (2^L), or more levels zeroed than given, is known
    // before any clip is read: a usage error. Without --levels, each clip's levels decide (status 1).
    for (const std::string args : {"--levels 2 --shifts 5", "--levels 2 --zero 3"}) {
        const Result r = qlift("denoise " + a + " " + o + " " + args);
        EXPECT_EQ(r.status, 64) << r.err;
        EXPECT_NE(r.err.find(args.substr(11)), std::string::npos) << r.err;
        EXPECT_EQ(r.err.find("clip"), std::string::npos) << r.err;
        EXPECT_FALSE(fs::exists(o));
    }
}

}  // namespace
