// qlift resample and qlift features end to end: outputs (frame_rate, translations, carried and
// dropped members) and usage and input errors (exit 64 / 1, one line, no output left).

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "io/archive.hpp"
#include "tests/fixtures/cli_testing.hpp"

namespace fs = std::filesystem;
namespace {

using Result = qlift::testing::CliResult;
using qlift::testing::slurp;

class AnalysisCli : public qlift::testing::CliFixture {
protected:
    std::string imported() {
        const fs::path p = path("in.h5");
        if (!fs::exists(p)) {
            EXPECT_EQ(qlift("import " + std::string(QLIFT_TEST_DATA_DIR) + "/cmu_131_03.bvh " + p.string()).status, 0);
        }
        return p.string();
    }
    static int lines(const std::string& s) { return int(std::count(s.begin(), s.end(), '\n')); }

};

TEST_F(AnalysisCli, ResampleUpdatesRateTranslationsAndDropsAStaleWavelet) {
    const std::string in = imported();
    ASSERT_EQ(qlift("decompose " + in + " " + path("dec.h5").string() + " --levels 3").status, 0);
    const Result r = qlift("resample " + path("dec.h5").string() + " " + path("out.h5").string() + " --rate 30");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("wavelet group(s) dropped"), std::string::npos) << r.out;
    const qlift::io::ArchiveReader a(path("out.h5"));
    const qlift::io::ClipInfo i = a.info("cmu_131_03");
    EXPECT_EQ(i.frames, 276u);
    EXPECT_DOUBLE_EQ(i.frame_rate, 30);
    EXPECT_FALSE(i.wavelet.has_value());
    std::vector<std::size_t> shape;
    const auto t = a.read_dataset<double>("cmu_131_03", "translations", &shape);
    ASSERT_EQ(shape, (std::vector<std::size_t>{276, 31, 3}));
    // Frame 1 at 1/30 s is input frame 4.00002 (120.00048 Hz): its root translation, linearly.
    const qlift::io::ArchiveReader src(in);
    const auto t0 = src.read_dataset<double>("cmu_131_03", "translations", &shape);
    const double h = 1 / 30.0 * (1 / 0.0083333) - 4;
    for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(t[31 * 3 + c], t0[4 * 93 + c] + h * (t0[5 * 93 + c] - t0[4 * 93 + c]), 1e-9);
    // Carried through: the hierarchy, so the result exports as BVH.
    EXPECT_EQ(a.read_strings("cmu_131_03", "joint_names"), src.read_strings("cmu_131_03", "joint_names"));
    EXPECT_EQ(qlift("export " + path("out.h5").string() + " " + path("bvh").string()).status, 0);
}

TEST_F(AnalysisCli, ResampleToTheSameRateCopiesTheClip) {
    const std::string in = imported();
    const qlift::io::ArchiveReader src(in);
    const double rate = src.info("cmu_131_03").frame_rate;
    char arg[64];
    std::snprintf(arg, sizeof arg, "%.17g", rate);
    ASSERT_EQ(qlift("resample " + in + " " + path("same.h5").string() + " --rate " + arg).status, 0);
    const qlift::io::ArchiveReader a(path("same.h5"));
    EXPECT_EQ(a.rotations<float>("cmu_131_03").data, src.rotations<float>("cmu_131_03").data);
}

TEST_F(AnalysisCli, UsageErrorsExit64WithOneLineAndNoOutput) {
    const std::string in = imported();
    const std::string out = path("o.h5").string();
    for (const std::string& args : {"resample " + in + " " + out + " --rate 0", "resample " + in + " " + out + " --rate -5",
                                   "resample " + in + " " + out + " --rate abc", "resample " + in + " " + out + " --rate nan",
                                   "resample " + in + " " + out, "resample " + in + " " + out + " --rate 30 --method cubic",
                                   "resample " + in + " " + out + " --rate 30 --bogus", "features " + in + " " + out + " --rate 0",
                                   "features " + in + " " + out + " --window 0", "features " + in + " " + out + " --hop 1",
                                   "features " + in + " " + out + " --levels 0", "features " + in + " " + out + " --frame world",
                                   "features " + in + " " + out + " --unknown"}) {
        const Result r = qlift(args);
        EXPECT_EQ(r.status, 64) << args << ": " << r.err;
        EXPECT_EQ(lines(r.err), 1) << args << ": " << r.err;
        EXPECT_FALSE(fs::exists(out)) << args;
    }
}

TEST_F(AnalysisCli, InputErrorsExit1WithOneLineAndNoOutput) {
    const std::string in = imported();
    const std::string out = path("o.csv").string();
    Result r = qlift("features " + in + " " + out + " --window 10");
    EXPECT_EQ(r.status, 1);
    EXPECT_EQ(lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find("longer than the clip"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
    // Two skeletons in one archive (CMU's 31 joints and louise.bvh's): refused, naming the clip.
    ASSERT_EQ(qlift("import " + std::string(QLIFT_TEST_DATA_DIR) + "/cmu_131_03.bvh " + std::string(QLIFT_TEST_DATA_DIR) +
                    "/louise.bvh " + path("mixed.h5").string())
                  .status,
              0);
    r = qlift("features " + path("mixed.h5").string() + " " + out);
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.err.find("skeleton"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
    // One skeleton of the two selected: fine.
    EXPECT_EQ(qlift("features " + path("mixed.h5").string() + " " + out + " --clip louise").status, 0);
    r = qlift("features " + path("missing.h5").string() + " " + path("x.csv").string());
    EXPECT_EQ(r.status, 1);
    EXPECT_FALSE(fs::exists(path("x.csv")));
    // An existing output is kept without --force.
    r = qlift("features " + in + " " + out + " --clip cmu_131_03");
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.err.find("--force"), std::string::npos) << r.err;
}

// A feature table replaces only a feature table, even with --force: a user's CSV, a text file
// or a FIFO named as OUT is refused with one line and left as it was.
TEST_F(AnalysisCli, FeaturesForceReplacesOnlyAFeatureTable) {
    const std::string in = imported();
    for (const char* name : {"notes.csv", "notes.h5"}) {
        std::ofstream(path(name)) << "hi\n";
        const Result r = qlift("features " + in + " " + path(name).string() + " --force");
        EXPECT_EQ(r.status, 1) << name << ": " << r.err;
        EXPECT_EQ(lines(r.err), 1) << r.err;
        EXPECT_NE(r.err.find("is not a feature table"), std::string::npos) << r.err;
        EXPECT_EQ(slurp(path(name)), "hi\n") << name;
    }
    ASSERT_EQ(::mkfifo(path("pipe.csv").c_str(), 0600), 0);
    Result r = qlift("features " + in + " " + path("pipe.csv").string() + " --force");
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_TRUE(fs::is_fifo(path("pipe.csv")));
    // An HDF5 file that is not a feature table (an archive) is refused too.
    r = qlift("features " + in + " " + in + " --force");
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_NE(r.err.find("is not a feature table"), std::string::npos) << r.err;
    // A feature table of either kind is replaced with --force.
    for (const char* name : {"t.csv", "t.h5"}) {
        ASSERT_EQ(qlift("features " + in + " " + path(name).string()).status, 0) << name;
        r = qlift("features " + in + " " + path(name).string() + " --force --levels 2");
        EXPECT_EQ(r.status, 0) << name << ": " << r.err;
    }
}

// The CSV's comment lines hold one line each whatever their values hold (an input path with a
// newline): every line before the header is a "# " comment.
TEST_F(AnalysisCli, FeaturesCsvCommentsStayOneLine) {
    const std::string in = imported();
    const fs::path odd = path("two\nlines.h5");
    fs::copy_file(in, odd);
    const Result r = qlift("features '" + odd.string() + "' " + path("f.csv").string());
    ASSERT_EQ(r.status, 0) << r.err;
    std::istringstream text(slurp(path("f.csv")));
    std::string line;
    while (std::getline(text, line) && line.rfind("clip,", 0) != 0) EXPECT_EQ(line.rfind("# ", 0), 0u) << line;
    EXPECT_EQ(line.rfind("clip,start_frame,end_frame", 0), 0u);
}

// A clip at a tiny frame rate (Frame Time: 1e8 s) would need trillions of frames at the common
// rate: refused before any work with one line naming the clip, not walked for hours.
TEST_F(AnalysisCli, FeaturesOfATinyRateClipAreRefusedAtOnce) {
    std::string text = slurp(fs::path(QLIFT_TEST_DATA_DIR) / "cmu_131_03.bvh");
    const std::size_t at = text.find("Frame Time:");
    ASSERT_NE(at, std::string::npos);
    text.replace(at, text.find('\n', at) - at, "Frame Time: 1e8");
    std::ofstream(path("slow.bvh"), std::ios::binary) << text;
    ASSERT_EQ(qlift("import " + path("slow.bvh").string() + " " + path("slow.h5").string()).status, 0);
    const Result r = qlift("features " + path("slow.h5").string() + " " + path("f.csv").string());
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_EQ(lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find("clip 'slow'"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("more than the 4294967296 a clip may have"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(path("f.csv")));
}

TEST_F(AnalysisCli, HelpHasAnExample) {
    for (const char* c : {"resample", "features"}) {
        const Result r = qlift(std::string(c) + " --help");
        EXPECT_EQ(r.status, 0);
        EXPECT_NE(r.out.find("Example:"), std::string::npos) << c;
    }
}

}  // namespace
