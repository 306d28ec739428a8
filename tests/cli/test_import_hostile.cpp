// qlift import (and export) against hostile input, end to end through the executable: inputs
// that are not regular files, oversized files, folders with symlink loops and odd names, an
// output name that is not an archive's. Every BVH text here is written by hand.

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/fixtures/cli_testing.hpp"

namespace fs = std::filesystem;

namespace {

const std::string data_dir = QLIFT_TEST_DATA_DIR;

/// One joint, three rotation channels, one frame.
const std::string ok_bvh =
    "HIERARCHY\n"
    "ROOT A\n"
    "{\n"
    "  OFFSET 0 0 0\n"
    "  CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "  End Site { OFFSET 0 1 0 }\n"
    "}\n"
    "MOTION\n"
    "Frames: 1\n"
    "Frame Time: 0.01\n"
    "10 20 30\n";

/// The executable under test: QLIFT_CLI_PATH, or $QLIFT_TEST_CLI (to run these tests against
/// another build, e.g. to see them fail before a fix).
std::string cli() {
    const char* other = std::getenv("QLIFT_TEST_CLI");
    return other != nullptr && *other != '\0' ? other : QLIFT_CLI_PATH;
}

using Result = qlift::testing::CliResult;
using qlift::testing::slurp;

void write_file(const fs::path& p, const std::string& text) {
    std::ofstream f(p, std::ios::binary);
    f << text;
}

class ImportHostile : public qlift::testing::CliFixture {
protected:
    /// Runs qlift with `args` in the test's folder, killed after 60 s (a hang fails, not blocks),
    /// with at most 4 GB of address space (a runaway read fails, not swaps) — except under a
    /// sanitizer, whose shadow memory alone is larger than any such limit.
    Result qlift(const std::string& args) const {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
        const char* memory_limit = "";
#else
        const char* memory_limit = "ulimit -v 4000000 && ";
#endif
        return qlift::testing::run_captured(
            "cd '" + dir_.string() + "' && " + memory_limit + "timeout -s KILL 60 " + cli() + " " + args, dir_);
    }
};

TEST_F(ImportHostile, DevZeroAndFifoAreSkippedAtOnce) {
    write_file(path("ok.bvh"), ok_bvh);
    ASSERT_EQ(::mkfifo(path("pipe.bvh").c_str(), 0600), 0);
    const Result r = qlift("import /dev/zero pipe.bvh ok.bvh out.h5");
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("qlift: skipped /dev/zero: is a character device, not a regular file"), std::string::npos)
        << r.err;
    EXPECT_NE(r.err.find("qlift: skipped pipe.bvh: is a FIFO, not a regular file"), std::string::npos) << r.err;
    EXPECT_NE(r.out.find("imported 1 clip"), std::string::npos) << r.out;
}

TEST_F(ImportHostile, SizeCapNamesTheLimitAndTheOption) {
    write_file(path("ok.bvh"), ok_bvh);
    const Result r = qlift("import " + data_dir + "/louise.bvh ok.bvh out.h5 --max-bvh-mib 1");
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("louise.bvh: the file is 2261401 bytes, more than the 1 MiB a BVH file may have (qlift import "
                         "--max-bvh-mib N raises the limit)"),
              std::string::npos)
        << r.err;
    const Result all = qlift("import " + data_dir + "/louise.bvh ok.bvh all.h5 --max-bvh-mib 3");
    EXPECT_EQ(all.status, 0) << all.err;
}

TEST_F(ImportHostile, NoFramesHasNoLineZero) {
    std::string none = ok_bvh;
    none.replace(none.find("Frames: 1"), 9, "Frames: 0");
    none.erase(none.find("10 20 30"));
    write_file(path("none.bvh"), none);
    write_file(path("ok.bvh"), ok_bvh);
    const Result r = qlift("import none.bvh ok.bvh out.h5");
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("qlift: skipped none.bvh: the file has no frames"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find(":0:"), std::string::npos) << r.err;
}

// A folder with two good files and every kind of *.bvh entry that cannot be imported.
class ImportHostileFolder : public ImportHostile {
protected:
    void SetUp() override {
        ImportHostile::SetUp();
        fs::create_directories(path("in/sub"));
        write_file(path("in/good.bvh"), ok_bvh);
        write_file(path("in/sub/walk.bvh"), ok_bvh);
        write_file(path("in/.bvh"), ok_bvh);
        write_file(path("in/notes.txt"), "not BVH, not reported\n");
        fs::create_symlink("loop.bvh", path("in/loop.bvh"));  // a link to itself
        fs::create_symlink("b.bvh", path("in/a.bvh"));        // a -> b -> a
        fs::create_symlink("a.bvh", path("in/b.bvh"));
        fs::create_symlink("nowhere.bvh", path("in/dangling.bvh"));
    }
};

TEST_F(ImportHostileFolder, EachSkippedPathIsReportedAndTheRestImported) {
    const Result r = qlift("import in out.h5");
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.out.find("imported 2 clips"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("skipped 5 bad files"), std::string::npos) << r.out;
    for (const std::string line : {"qlift: skipped in/loop.bvh: a symbolic link loop",
                                   "qlift: skipped in/a.bvh: a symbolic link loop",
                                   "qlift: skipped in/b.bvh: a symbolic link loop",
                                   "qlift: skipped in/dangling.bvh: a symbolic link whose target does not exist",
                                   "qlift: skipped in/.bvh: the name '.bvh' has no stem to name a clip after"}) {
        const std::size_t at = r.err.find(line);
        EXPECT_NE(at, std::string::npos) << line << " not in:\n" << r.err;
        if (at != std::string::npos) {
            // One line each.
            EXPECT_TRUE(at == 0 || r.err[at - 1] == '\n') << r.err;
            const std::string whole = r.err.substr(at, r.err.find('\n', at) - at);
            EXPECT_EQ(whole.find("qlift:", 1), std::string::npos) << whole;
        }
    }
    std::size_t skip_lines = 0;
    std::istringstream lines(r.err);
    for (std::string line; std::getline(lines, line);) skip_lines += line.rfind("qlift: skipped ", 0) == 0;
    EXPECT_EQ(skip_lines, 5u) << r.err;
    EXPECT_EQ(r.err.find("notes.txt"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("filesystem error"), std::string::npos) << r.err;
    EXPECT_TRUE(fs::exists(path("out.h5")));
}

TEST_F(ImportHostileFolder, StrictFailsOnTheFirstSkippedPath) {
    const Result r = qlift("import in out.h5 --strict");
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_EQ(r.err,
              "qlift: error: in/.bvh: the name '.bvh' has no stem to name a clip after (rename the file) (--strict: "
              "nothing imported)\n");
    EXPECT_FALSE(fs::exists(path("out.h5")));
}

TEST_F(ImportHostile, OutputMustBeNamedLikeAnArchive) {
    write_file(path("a.bvh"), ok_bvh);
    write_file(path("b.bvh"), ok_bvh);
    const Result r = qlift("import a.bvh b.bvh --force");
    EXPECT_EQ(r.status, 1);
    EXPECT_EQ(r.err,
              "qlift: error: import: the last argument, 'b.bvh', is taken as the output archive but does not end in .h5 "
              "or .hdf5; did you forget OUT?\n");
    EXPECT_EQ(slurp(path("b.bvh")), ok_bvh);  // untouched
    EXPECT_EQ(qlift("import a.bvh b.bvh OUT.HDF5").status, 0);
    EXPECT_EQ(qlift("import a.bvh b.bvh c.h5").status, 0);
}

}  // namespace
