// Tests of the atomic output file (io/atomic_file.hpp) and of ArchiveWriter's use of it: no
// clobbering of a file that appears before commit, no replacing of a non-archive even with
// overwrite, stale temporaries of dead processes removed and those of live ones kept. Files are
// made here with plain POSIX / HDF5 C calls.

#include "tests/fixtures/temp_dir.hpp"
#include "io/archive.hpp"
#include "io/atomic_file.hpp"
#include "io/hdf5_handle.hpp"

#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace qlift::io;
using qlift::io::h5::Handle;
using qlift::testing::entries;
using qlift::testing::slurp;

namespace {

struct TempDir : qlift::testing::TempDir {
    TempDir() : qlift::testing::TempDir("archive-atomic") {}
};

void write_text(const fs::path& p, const std::string& text) {
    std::ofstream out(p, std::ios::binary);
    out << text;
}

/// Runs fn, expects an exception of type E whose one-line message contains every phrase.
template <class E = qlift::OutputExists>
std::string expect_error(const std::function<void()>& fn, const std::vector<std::string>& phrases) {
    try {
        fn();
    } catch (const E& e) {
        const std::string msg = e.what();
        EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
        for (const auto& p : phrases) EXPECT_NE(msg.find(p), std::string::npos) << "missing '" << p << "' in: " << msg;
        return msg;
    } catch (const std::exception& e) {
        ADD_FAILURE() << "expected another exception type, got: " << e.what();
        return {};
    }
    ADD_FAILURE() << "nothing was thrown";
    return {};
}

/// A small archive written by ArchiveWriter with one clip "c".
void small_archive(ArchiveWriter& w) {
    w.create_clip("c", 30);
    QuatArray<float> q;
    q.frames = 2;
    q.joints = 1;
    q.data = {1, 0, 0, 0, 1, 0, 0, 0};
    w.write_rotations("c", q, Precision::f32);
}

/// An HDF5 file made with the C API, optionally with a root attribute format = `format`.
void raw_hdf5(const fs::path& p, const char* format) {
    Handle f(H5Fcreate(p.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
    ASSERT_TRUE(f.valid());
    if (format != nullptr) {
        Handle t(H5Tcopy(H5T_C_S1));
        H5Tset_size(t.get(), H5T_VARIABLE);
        Handle s(H5Screate(H5S_SCALAR));
        Handle a(H5Acreate2(f.get(), "format", t.get(), s.get(), H5P_DEFAULT, H5P_DEFAULT));
        ASSERT_GE(H5Awrite(a.get(), t.get(), &format), 0);
    }
}

/// A pid that no process has: a child that has exited and been reaped.
pid_t dead_pid() {
    const pid_t pid = ::fork();
    if (pid == 0) ::_exit(0);
    int status = 0;
    ::waitpid(pid, &status, 0);
    return pid;
}

// ---- no clobbering -----------------------------------------------------------------------

TEST(ArchiveAtomic, DestinationCreatedBeforeCommitSurvivesAndCommitFails) {
    TempDir dir;
    const fs::path p = dir / "out.h5";
    {
        ArchiveWriter w(p, false);
        small_archive(w);
        write_text(p, "made meanwhile");  // after the writer checked, before it commits
        const std::string msg = expect_error([&] { w.commit(); }, {p.string(), "was created by another program", "left untouched"});
        EXPECT_EQ(msg.find("(HDF5"), std::string::npos) << msg;
        EXPECT_EQ(slurp(p), "made meanwhile");
    }
    EXPECT_EQ(slurp(p), "made meanwhile");
    EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"out.h5"});
}

TEST(ArchiveAtomic, FileWrittenThroughADescriptor) {
    TempDir dir;
    const fs::path p = dir / "motion.bvh";
    {
        AtomicFile out(p, false);
        EXPECT_TRUE(out.temp().empty());
        const int fd = out.create();
        ASSERT_GE(fd, 0);
        EXPECT_EQ(out.temp().parent_path(), dir.path());
        EXPECT_EQ(out.temp().filename().string().rfind(".motion.bvh.tmp-" + std::to_string(::getpid()) + "-", 0), 0u)
            << out.temp();
        ASSERT_EQ(::write(fd, "HIERARCHY\n", 10), 10);
        out.commit();
        EXPECT_TRUE(out.committed());
    }
    EXPECT_EQ(slurp(p), "HIERARCHY\n");
    EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"motion.bvh"});

    // Without overwrite, a file that appears meanwhile wins; with overwrite, it is replaced.
    {
        AtomicFile out(dir / "b.bvh", false);
        ASSERT_EQ(::write(out.create(), "new", 3), 3);
        write_text(dir / "b.bvh", "theirs");
        expect_error<qlift::OutputExists>([&] { out.commit(); }, {"b.bvh", "was created by another program"});
    }
    EXPECT_EQ(slurp(dir / "b.bvh"), "theirs");
    {
        AtomicFile out(dir / "b.bvh", true);
        ASSERT_EQ(::write(out.create(), "new", 3), 3);
        out.commit();
    }
    EXPECT_EQ(slurp(dir / "b.bvh"), "new");
    expect_error<qlift::OutputExists>([&] { AtomicFile out(dir / "b.bvh", false); }, {"b.bvh", ": exists"});
    EXPECT_EQ(entries(dir.path()), (std::vector<std::string>{"b.bvh", "motion.bvh"}));
}

// ---- overwrite safety --------------------------------------------------------------------

TEST(ArchiveAtomic, NonArchiveIsNeverReplacedEvenWithOverwrite) {
    TempDir dir;
    const fs::path text = dir / "notes.h5", plain = dir / "plain.h5", other = dir / "other.h5";
    write_text(text, "precious");
    raw_hdf5(plain, nullptr);
    raw_hdf5(other, "something else");
    const std::string plain_bytes = slurp(plain), other_bytes = slurp(other);
    for (bool overwrite : {false, true}) {
        expect_error([&] { ArchiveWriter w(text, overwrite); }, {text.string(), "exists (is not a qlift archive"});
        expect_error([&] { ArchiveWriter w(plain, overwrite); }, {plain.string(), "exists (is not a qlift archive"});
        expect_error([&] { ArchiveWriter w(other, overwrite); }, {other.string(), "exists (is not a qlift archive"});
    }
    EXPECT_EQ(slurp(text), "precious");
    EXPECT_TRUE(slurp(plain) == plain_bytes);
    EXPECT_TRUE(slurp(other) == other_bytes);
    EXPECT_EQ(entries(dir.path()), (std::vector<std::string>{"notes.h5", "other.h5", "plain.h5"}));
}

TEST(ArchiveAtomic, ArchiveIsReplacedOnlyWithOverwriteAndNotIfItBecameANonArchive) {
    TempDir dir;
    const fs::path p = dir / "out.h5";
    {
        ArchiveWriter w(p, false);
        small_archive(w);
        w.commit();
    }
    expect_error([&] { ArchiveWriter w(p, false); }, {p.string() + ": exists"});
    {
        ArchiveWriter w(p, true);
        small_archive(w);
        w.create_clip("second", 60);
        w.commit();
    }
    EXPECT_EQ(ArchiveReader(p).clips(), (std::vector<std::string>{"c", "second"}));
    {
        ArchiveWriter w(p, true);
        small_archive(w);
        write_text(p, "replaced by a text meanwhile");
        expect_error([&] { w.commit(); }, {p.string(), "exists (is not a qlift archive"});
    }
    EXPECT_EQ(slurp(p), "replaced by a text meanwhile");
    EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"out.h5"});
}

// ---- stale temporaries -------------------------------------------------------------------

TEST(ArchiveAtomic, StaleTemporaryOfADeadProcessIsRemovedALiveOneKept) {
    TempDir dir;
    const pid_t dead = dead_pid();
    ASSERT_GT(dead, 0);
    const std::string stale = ".out.h5.tmp-" + std::to_string(dead) + "-1f2e3d";
    const std::string live = ".out.h5.tmp-" + std::to_string(::getppid()) + "-4c5b6a";
    const std::string other_dest = ".other.h5.tmp-" + std::to_string(dead) + "-1f2e3d";
    const std::string not_a_pid = ".out.h5.tmp-abc-1f2e3d";
    const std::string no_random = ".out.h5.tmp-" + std::to_string(dead);
    for (const auto& n : {stale, live, other_dest, not_a_pid, no_random}) write_text(dir / n, "x");
    {
        ArchiveWriter w(dir / "out.h5", false);
        small_archive(w);
        const auto during = entries(dir.path());
        EXPECT_EQ(std::count(during.begin(), during.end(), stale), 0);
        EXPECT_EQ(std::count(during.begin(), during.end(), live), 1);
        w.commit();
    }
    std::vector<std::string> want{other_dest, live, not_a_pid, no_random, "out.h5"};
    std::sort(want.begin(), want.end());
    EXPECT_EQ(entries(dir.path()), want);
}

}  // namespace
