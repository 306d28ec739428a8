// qlift export writes its set of BVH files whole or not at all: a real SIGINT sent to a running
// export of many clips leaves no OUTDIR and no staging folder, and the rerun needs no --force.
// The archive is made in the test by `qlift import` from the bundled tests/data files.

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "io/atomic_file.hpp"

namespace fs = std::filesystem;

namespace {

const std::string data_dir = QLIFT_TEST_DATA_DIR;

/// QLIFT_CLI_PATH, or $QLIFT_TEST_CLI (another build, e.g. to see the test fail before a fix).
std::string cli() {
    const char* other = std::getenv("QLIFT_TEST_CLI");
    return other != nullptr && *other != '\0' ? other : QLIFT_CLI_PATH;
}

std::string slurp(const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
}

std::size_t count_files(const fs::path& dir) {
    std::size_t n = 0;
    std::error_code ec;
    for (auto it = fs::directory_iterator(dir, ec); !ec && it != fs::directory_iterator(); it.increment(ec)) ++n;
    return n;
}

class ExportAtomic : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() / ("qlift_export_atomic_" + std::to_string(::getpid()) + "_" +
                                            ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }

    fs::path path(const std::string& name) const { return dir_ / name; }

    int qlift(const std::string& args) const {
        const std::string cmd = "cd '" + dir_.string() + "' && " + cli() + " " + args + " >/dev/null 2>" +
                                (dir_ / ".stderr").string();
        const int rc = std::system(cmd.c_str());
        return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    }

    /// Entries of the test folder other than the named ones.
    std::vector<std::string> strays(std::initializer_list<std::string> expected) const {
        std::vector<std::string> s;
        for (const auto& e : fs::directory_iterator(dir_)) {
            const std::string n = e.path().filename().string();
            if (n != ".stderr" && std::find(expected.begin(), expected.end(), n) == expected.end()) s.push_back(n);
        }
        return s;
    }

    /// An archive of `clips` clips: the first 200 frames of tests/data/cmu_131_03.bvh, imported
    /// under as many names (links to one file).
    void make_archive(int clips) {
        const std::string text = slurp(data_dir + "/cmu_131_03.bvh");
        const std::size_t frames_at = text.find("Frames:");
        ASSERT_NE(frames_at, std::string::npos);
        const std::size_t time_at = text.find("Frame Time:", frames_at);
        std::size_t end = text.find('\n', time_at) + 1;
        for (int f = 0; f < 200; ++f) end = text.find('\n', end) + 1;
        std::ofstream(path("short.bvh"), std::ios::binary)
            << text.substr(0, frames_at) << "Frames: 200\n" << text.substr(time_at, end - time_at);
        fs::create_directories(path("many"));
        for (int i = 0; i < clips; ++i)
            fs::create_symlink(path("short.bvh"), path("many/take" + std::to_string(i) + ".bvh"));
        ASSERT_EQ(qlift("import many m.h5"), 0) << slurp(path(".stderr"));
    }

    fs::path dir_;
};

TEST_F(ExportAtomic, SigintMidExportLeavesNothingAndTheRerunNeedsNoForce) {
    const int clips = 300;
    make_archive(clips);
    const std::string exe = cli(), in = path("m.h5").string(), out = path("out").string();
    const char* argv[] = {exe.c_str(), "export", in.c_str(), out.c_str(), nullptr};
    posix_spawn_file_actions_t quiet;
    posix_spawn_file_actions_init(&quiet);
    posix_spawn_file_actions_addopen(&quiet, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&quiet, 2, "/dev/null", O_WRONLY, 0);
    posix_spawnattr_t attr;  // SIGINT as a terminal would deliver it, even if ctest ignores it
    posix_spawnattr_init(&attr);
    sigset_t defaults;
    sigemptyset(&defaults);
    sigaddset(&defaults, SIGINT);
    posix_spawnattr_setsigdefault(&attr, &defaults);
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGDEF);
    pid_t pid = 0;
    ASSERT_EQ(posix_spawn(&pid, argv[0], &quiet, &attr, const_cast<char* const*>(argv), environ), 0);
    posix_spawn_file_actions_destroy(&quiet);
    posix_spawnattr_destroy(&attr);

    // Wait until at least 20 files are written (wherever this build writes them: the staging
    // folder, or out/ itself before the fix), then interrupt.
    std::size_t written = 0;
    for (int i = 0; i < 20000 && written < 20; ++i) {
        written = 0;
        std::error_code ec;
        for (auto it = fs::directory_iterator(dir_, ec); !ec && it != fs::directory_iterator(); it.increment(ec)) {
            const std::string n = it->path().filename().string();
            if (n == "out" || n.rfind(".out.", 0) == 0) written += count_files(it->path());
        }
        if (written < 20) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    ASSERT_GE(written, 20u) << "the export never started writing";
    ASSERT_EQ(::kill(pid, SIGINT), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGINT)
        << "status " << status << " (did the export finish before the signal?)";
    EXPECT_FALSE(fs::exists(path("out"))) << count_files(path("out")) << " files left in out/";
    EXPECT_EQ(strays({"short.bvh", "many", "m.h5"}), std::vector<std::string>{});

    // The rerun needs no --force and writes the whole set.
    ASSERT_EQ(qlift("export m.h5 out"), 0) << slurp(path(".stderr"));
    EXPECT_EQ(count_files(path("out")), std::size_t(clips));
    EXPECT_EQ(strays({"short.bvh", "many", "m.h5", "out"}), std::vector<std::string>{});
}

TEST_F(ExportAtomic, IntoAnExistingFolderWithForceLeavesNoStagingFolder) {
    make_archive(3);
    fs::create_directories(path("out"));
    std::ofstream(path("out/keep.txt")) << "mine";
    ASSERT_EQ(qlift("export m.h5 out"), 0) << slurp(path(".stderr"));
    EXPECT_EQ(qlift("export m.h5 out"), 1);  // every file exists
    EXPECT_NE(slurp(path(".stderr")).find("take0.bvh: exists (use --force to overwrite)"), std::string::npos);
    std::ofstream(path("out/take1.bvh")) << "old";
    ASSERT_EQ(qlift("export m.h5 out --force"), 0) << slurp(path(".stderr"));
    EXPECT_EQ(count_files(path("out")), 4u);  // take0..2 and keep.txt, no staging folder
    EXPECT_EQ(slurp(path("out/keep.txt")), "mine");
    EXPECT_EQ(slurp(path("out/take1.bvh")).rfind("HIERARCHY\n", 0), 0u);
}

// The set itself, without the executable.
TEST(ExportAtomicSet, UncommittedSetLeavesNothingCommittedSetAppearsWhole) {
    const fs::path base = fs::temp_directory_path() / ("qlift_bvh_set_" + std::to_string(::getpid()));
    fs::remove_all(base);
    fs::create_directories(base);
    {
        qlift::io::AtomicFolder set(base / "a" / "out", false);
        std::ofstream(set.staging() / "x.bvh") << "x";
        EXPECT_FALSE(fs::exists(base / "a" / "out"));
    }  // not committed: as after an exception
    EXPECT_TRUE(fs::exists(base / "a"));  // parents are created (and stay)
    EXPECT_EQ(count_files(base / "a"), 0u);
    {
        qlift::io::AtomicFolder set(base / "a" / "out", false);
        std::ofstream(set.staging() / "x.bvh") << "x";
        std::ofstream(set.staging() / "y.bvh") << "y";
        set.commit();
    }
    EXPECT_EQ(count_files(base / "a"), 1u);
    EXPECT_EQ(slurp(base / "a" / "out" / "x.bvh"), "x");
    EXPECT_EQ(slurp(base / "a" / "out" / "y.bvh"), "y");
    {
        // An existing folder: without overwrite a file that exists there is refused, before
        // anything changes.
        qlift::io::AtomicFolder set(base / "a" / "out", false);
        std::ofstream(set.staging() / "x.bvh") << "new";
        EXPECT_THROW(set.commit(), qlift::OutputExists);
    }
    EXPECT_EQ(slurp(base / "a" / "out" / "x.bvh"), "x");
    EXPECT_EQ(count_files(base / "a" / "out"), 2u);
    fs::remove_all(base);
}

TEST(ExportAtomicSet, StaleStagingFoldersOfDeadProcessesAreRemoved) {
    const fs::path base = fs::temp_directory_path() / ("qlift_bvh_stale_" + std::to_string(::getpid()));
    fs::remove_all(base);
    fs::create_directories(base);
    const pid_t dead = ::fork();  // a pid that surely has no process after the wait
    if (dead == 0) ::_exit(0);
    ASSERT_GT(dead, 0);
    ASSERT_EQ(::waitpid(dead, nullptr, 0), dead);
    const fs::path stale = base / (".out.tmp-" + std::to_string(dead) + "-1f2e");
    const fs::path live = base / (".out.tmp-" + std::to_string(::getppid()) + "-3a4b");
    const fs::path other = base / ".outside.tmp-1-ab";  // another OUTDIR's
    for (const auto& d : {stale, live, other}) {
        fs::create_directories(d);
        std::ofstream(d / "x.bvh") << "x";
    }
    {
        qlift::io::AtomicFolder set(base / "out", false);
        set.commit();
    }
    EXPECT_FALSE(fs::exists(stale));
    EXPECT_TRUE(fs::exists(live / "x.bvh"));
    EXPECT_TRUE(fs::exists(other / "x.bvh"));
    EXPECT_TRUE(fs::is_directory(base / "out"));
    fs::remove_all(base);
}

// Committing into an existing folder is one exchange: the new files and the folder's others
// appear together (hard links, the same inodes), the old versions of replaced files go, and a
// reader holding the old folder open sees the old set whole.
TEST(ExportAtomicSet, ExistingFolderIsExchangedWhole) {
    const fs::path base = fs::temp_directory_path() / ("qlift_bvh_exchange_" + std::to_string(::getpid()));
    fs::remove_all(base);
    fs::create_directories(base / "out");
    std::ofstream(base / "out" / "keep.txt") << "mine";
    std::ofstream(base / "out" / "x.bvh") << "old x";
    fs::create_symlink("keep.txt", base / "out" / "link.txt");
    fs::permissions(base / "out", fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec);
    struct stat kept_before {};
    ASSERT_EQ(::stat((base / "out" / "keep.txt").c_str(), &kept_before), 0);
    const int old_fd = ::open((base / "out").c_str(), O_RDONLY | O_DIRECTORY);
    ASSERT_GE(old_fd, 0);
    {
        qlift::io::AtomicFolder set(base / "out", true);
        std::ofstream(set.staging() / "x.bvh") << "new x";
        std::ofstream(set.staging() / "y.bvh") << "new y";
        EXPECT_FALSE(fs::exists(base / "out" / "y.bvh"));
        set.commit();
        EXPECT_TRUE(set.committed_in_one_step());
    }
    EXPECT_EQ(slurp(base / "out" / "x.bvh"), "new x");
    EXPECT_EQ(slurp(base / "out" / "y.bvh"), "new y");
    EXPECT_EQ(slurp(base / "out" / "keep.txt"), "mine");
    EXPECT_EQ(fs::read_symlink(base / "out" / "link.txt"), fs::path("keep.txt"));
    struct stat kept_after {};
    ASSERT_EQ(::stat((base / "out" / "keep.txt").c_str(), &kept_after), 0);
    EXPECT_EQ(kept_after.st_ino, kept_before.st_ino);  // the same file, not a copy
    EXPECT_EQ(fs::status(base / "out").permissions() & fs::perms::all,
              fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec);
    EXPECT_EQ(count_files(base), 1u);  // no staging folder, no old folder left beside
    // The descriptor opened before the commit is the old folder, now emptied and gone.
    struct stat old_st {};
    ASSERT_EQ(::fstat(old_fd, &old_st), 0);
    EXPECT_EQ(old_st.st_nlink, 0u);
    ::close(old_fd);
    fs::remove_all(base);
}

// A folder inside the existing OUTDIR cannot be carried by hard links: the files move in one by
// one, and the folder with its contents stays.
TEST(ExportAtomicSet, ExistingFolderWithSubfoldersTakesTheFilesOneByOne) {
    const fs::path base = fs::temp_directory_path() / ("qlift_bvh_subdir_" + std::to_string(::getpid()));
    fs::remove_all(base);
    fs::create_directories(base / "out" / "sub");
    std::ofstream(base / "out" / "sub" / "a.txt") << "a";
    {
        qlift::io::AtomicFolder set(base / "out", false);
        std::ofstream(set.staging() / "x.bvh") << "x";
        set.commit();
        EXPECT_FALSE(set.committed_in_one_step());
    }
    EXPECT_EQ(slurp(base / "out" / "x.bvh"), "x");
    EXPECT_EQ(slurp(base / "out" / "sub" / "a.txt"), "a");
    EXPECT_EQ(count_files(base), 1u);
    fs::remove_all(base);
}

// Several sets at once (no process-wide one-set limit), each committed whole.
TEST(ExportAtomicSet, SeveralSetsAtOnce) {
    const fs::path base = fs::temp_directory_path() / ("qlift_bvh_sets_" + std::to_string(::getpid()));
    fs::remove_all(base);
    fs::create_directories(base);
    {
        qlift::io::AtomicFolder a(base / "a", false), b(base / "b", false);
        std::ofstream(a.staging() / "x.bvh") << "a";
        std::ofstream(b.staging() / "x.bvh") << "b";
        b.commit();
        a.commit();
    }
    EXPECT_EQ(slurp(base / "a" / "x.bvh"), "a");
    EXPECT_EQ(slurp(base / "b" / "x.bvh"), "b");
    fs::remove_all(base);
}

}  // namespace
