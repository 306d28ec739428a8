// Soft and external links in an input archive (io/archive_writer.cpp, io/hdf5_checked.cpp): they
// are followed for reading, what they point to is written into OUT as data, the file an external
// link points into is never written, and a link that dangles or loops is refused with one line.
// The files are built here with the HDF5 C API; the commands run through the built qlift.

#include "tests/fixtures/raw_hdf5.hpp"
#include "tests/fixtures/temp_dir.hpp"
#include "io/archive.hpp"
#include "io/hdf5_handle.hpp"

#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace fs = std::filesystem;
using namespace qlift::io;
using qlift::io::h5::Handle;
using qlift::testing::slurp;

namespace {

struct TempDir : qlift::testing::TempDir {
    TempDir() : qlift::testing::TempDir("archive-links") {}
};

using qlift::testing::write_num_attr;
using qlift::testing::write_string_attr;

/// [rows, joints, 4] float32 unit quaternions (a slow turn about z), chunked + deflated if asked.
void quats(hid_t loc, const char* name, std::size_t rows, std::size_t joints, bool chunked = false) {
    const hsize_t dims[3] = {rows, joints, 4};
    std::vector<float> v(rows * joints * 4);
    for (std::size_t i = 0; i < rows * joints; ++i) {
        const double a = 0.001 * double(i);
        v[i * 4 + 0] = float(std::cos(a));
        v[i * 4 + 3] = float(std::sin(a));
    }
    Handle s(H5Screate_simple(3, dims, nullptr));
    Handle dcpl(H5Pcreate(H5P_DATASET_CREATE));
    if (chunked) {
        const hsize_t chunk[3] = {256, joints, 4};
        H5Pset_chunk(dcpl.get(), 3, chunk);
        H5Pset_shuffle(dcpl.get());
        H5Pset_deflate(dcpl.get(), 1);
    }
    Handle d(H5Dcreate2(loc, name, H5T_IEEE_F32LE, s.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT));
    ASSERT_TRUE(d.valid());
    ASSERT_GE(H5Dwrite(d.get(), H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0);
}

/// A qlift archive root (format attributes, /clips) in a new file.
Handle new_archive(const fs::path& p) {
    Handle f(H5Fcreate(p.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
    EXPECT_TRUE(f.valid());
    write_string_attr(f.get(), "format", "qlift");
    write_num_attr<std::int32_t>(f.get(), "format_version", H5T_STD_I32LE, H5T_NATIVE_INT32, 1);
    Handle(H5Gcreate2(f.get(), "clips", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    return f;
}

Handle new_clip(hid_t f, const char* name) {
    Handle g(H5Gcreate2(f, (std::string("clips/") + name).c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    write_num_attr<double>(g.get(), "frame_rate", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 120.0);
    return g;
}

constexpr std::size_t kFrames = 1102, kJoints = 2;

/// other.h5: /x (contiguous), /xk (chunked) and /wavelet (a 2-level haar group of identity
/// coefficients for kFrames frames), all reached from in.h5 through links only.
void make_linked(const fs::path& dir) {
    {
        Handle o(H5Fcreate((dir / "other.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
        quats(o.get(), "x", kFrames, kJoints);
        quats(o.get(), "xk", kFrames, kJoints, true);
        Handle w(H5Gcreate2(o.get(), "wavelet", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
        write_string_attr(w.get(), "scheme", "haar");
        write_num_attr<std::int32_t>(w.get(), "levels", H5T_STD_I32LE, H5T_NATIVE_INT32, 2);
        write_num_attr<std::int64_t>(w.get(), "frames", H5T_STD_I64LE, H5T_NATIVE_INT64, std::int64_t(kFrames));
        // n0 = 1102, n1 = 551, n2 = 276: detail_1 551 rows, detail_2 275, coarse 276.
        for (auto [name, rows] : {std::pair{"detail_1", 551}, {"detail_2", 275}, {"coarse", 276}}) {
            const hsize_t dims[3] = {hsize_t(rows), kJoints, 4};
            std::vector<float> v(std::size_t(rows) * kJoints * 4, 0.f);
            for (std::size_t i = 0; i < v.size(); i += 4) v[i] = 1.f;
            Handle s(H5Screate_simple(3, dims, nullptr));
            Handle d(H5Dcreate2(w.get(), name, H5T_IEEE_F32LE, s.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
            ASSERT_GE(H5Dwrite(d.get(), H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0);
        }
    }
    Handle f = new_archive(dir / "in.h5");
    {
        Handle c = new_clip(f.get(), "c");  // contiguous rotations in other.h5
        ASSERT_GE(H5Lcreate_external("other.h5", "/x", c.get(), "rotations", H5P_DEFAULT, H5P_DEFAULT), 0);
    }
    {
        Handle k = new_clip(f.get(), "k");  // chunked rotations in other.h5 (the raw-chunk path)
        ASSERT_GE(H5Lcreate_external("other.h5", "/xk", k.get(), "rotations", H5P_DEFAULT, H5P_DEFAULT), 0);
    }
    {
        Handle s = new_clip(f.get(), "s");  // a soft link to data outside /clips, and an extra one
        Handle data(H5Gcreate2(f.get(), "data", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
        quats(data.get(), "rot", kFrames, kJoints);
        ASSERT_GE(H5Lcreate_soft("/data/rot", s.get(), "rotations", H5P_DEFAULT, H5P_DEFAULT), 0);
        ASSERT_GE(H5Lcreate_soft("/data/rot", s.get(), "also", H5P_DEFAULT, H5P_DEFAULT), 0);
    }
    {
        Handle w = new_clip(f.get(), "w");  // a wavelet group in other.h5
        ASSERT_GE(H5Lcreate_external("other.h5", "/x", w.get(), "rotations", H5P_DEFAULT, H5P_DEFAULT), 0);
        ASSERT_GE(H5Lcreate_external("other.h5", "/wavelet", w.get(), "wavelet", H5P_DEFAULT, H5P_DEFAULT), 0);
    }
}

/// Runs `args` through the built qlift in `dir`; returns (exit status, stderr).
std::pair<int, std::string> run_cli(const fs::path& dir, const std::string& args) {
    const std::string cmd = "cd '" + dir.string() + "' && " + QLIFT_CLI_PATH + " " + args + " 2>&1 >/dev/null";
    FILE* pipe = ::popen(cmd.c_str(), "r");
    if (pipe == nullptr) return {-1, "popen failed"};
    std::string text;
    char buf[4096];
    for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, pipe)) > 0;) text.append(buf, n);
    const int status = ::pclose(pipe);
    return {WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status), text};
}

/// Every link in the file, as "path type" for the soft and external ones.
std::vector<std::string> non_hard_links(const fs::path& p) {
    Handle f(H5Fopen(p.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
    EXPECT_TRUE(f.valid()) << p;
    std::vector<std::string> out;
    auto cb = [](hid_t, const char* name, const H5L_info_t* info, void* data) -> herr_t {
        if (info->type != H5L_TYPE_HARD)
            static_cast<std::vector<std::string>*>(data)->push_back(std::string(name) +
                                                                     (info->type == H5L_TYPE_SOFT ? " soft" : " external"));
        return 0;
    };
    H5Lvisit(f.get(), H5_INDEX_NAME, H5_ITER_INC, cb, &out);
    return out;
}

TEST(ArchiveLinks, LinkedDataIsReadAndWrittenIntoOutOnlyNeverIntoTheLinkedFile) {
    TempDir dir;
    make_linked(dir.path());
    const std::string other_before = slurp(dir / "other.h5"), in_before = slurp(dir / "in.h5");
    {
        ArchiveReader r(dir / "in.h5");
        EXPECT_EQ(r.info("c").frames, kFrames);
        EXPECT_EQ(r.info("w").wavelet->levels, 2);
    }
    const std::vector<std::pair<std::string, std::string>> commands = {
        {"den.h5", "denoise in.h5 den.h5 --levels 2 --zero 1"},
        {"den_blocks.h5", "denoise in.h5 den_blocks.h5 --levels 2 --zero 1 --block-frames 256"},
        {"dec.h5", "decompose in.h5 dec.h5 --levels 2 --scheme linear"},
        {"rec.h5", "reconstruct in.h5 rec.h5 --clip w"},
        {"rec_blocks.h5", "reconstruct in.h5 rec_blocks.h5 --clip w --block-frames 256"},
    };
    for (const auto& [name, cmd] : commands) {
        SCOPED_TRACE(cmd);
        const auto [status, err] = run_cli(dir.path(), cmd);
        ASSERT_EQ(status, 0) << err;
        const fs::path out = dir / name;
        EXPECT_TRUE(fs::exists(out)) << out;
        EXPECT_EQ(non_hard_links(out), std::vector<std::string>{}) << out;  // real datasets only
        EXPECT_TRUE(slurp(dir / "other.h5") == other_before) << "other.h5 was written";
        EXPECT_TRUE(slurp(dir / "in.h5") == in_before);
    }
    // OUT stands alone: it reads without other.h5 and holds the new values.
    fs::rename(dir / "other.h5", dir / "gone.h5");
    ArchiveReader den(dir / "den.h5");
    for (const char* c : {"c", "k", "s"}) EXPECT_EQ(den.rotations<float>(c).frames, kFrames) << c;
    EXPECT_TRUE(den.has_dataset("s", "also"));
    EXPECT_EQ(ArchiveReader(dir / "dec.h5").wavelet<float>("k").meta.levels, 2);
    EXPECT_EQ(ArchiveReader(dir / "rec.h5").rotations<float>("w").frames, kFrames);
}

TEST(ArchiveLinks, DanglingAndLoopingLinksAreRefusedWithOneLine) {
    TempDir dir;
    {
        Handle o(H5Fcreate((dir / "other.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
        quats(o.get(), "x", 8, 1);
    }
    struct Case {
        std::function<void(hid_t clip)> make;
        std::string line;  ///< after "qlift: error: in.h5: clip 'c': "
    };
    const std::vector<Case> cases = {
        {[](hid_t c) { H5Lcreate_external("other.h5", "/nope", c, "rotations", H5P_DEFAULT, H5P_DEFAULT); },
         "link 'rotations' (external link to '/nope' in 'other.h5') dangles: it leads to nothing"},
        {[](hid_t c) { H5Lcreate_external("missing.h5", "/x", c, "rotations", H5P_DEFAULT, H5P_DEFAULT); },
         "link 'rotations' (external link to '/x' in 'missing.h5') dangles: it leads to nothing"},
        {[](hid_t c) { H5Lcreate_soft("/clips/c/none", c, "rotations", H5P_DEFAULT, H5P_DEFAULT); },
         "link 'rotations' (soft link to '/clips/c/none') dangles: it leads to nothing"},
        {[](hid_t c) {
             H5Lcreate_soft("/clips/c/loop", c, "rotations", H5P_DEFAULT, H5P_DEFAULT);
             H5Lcreate_soft("/clips/c/rotations", c, "loop", H5P_DEFAULT, H5P_DEFAULT);
         },
         "link 'rotations' (soft link to '/clips/c/loop') loops (HDF5 gave up after following 16 links)"},
        {[](hid_t c) {
             H5Lcreate_external("other.h5", "/x", c, "rotations", H5P_DEFAULT, H5P_DEFAULT);
             H5Lcreate_soft("/nothing/here", c, "extra", H5P_DEFAULT, H5P_DEFAULT);
         },
         "link 'extra' (soft link to '/nothing/here') dangles: it leads to nothing"},
    };
    int i = 0;
    for (const Case& c : cases) {
        SCOPED_TRACE(c.line);
        const fs::path sub = dir / ("case" + std::to_string(i++));
        fs::create_directories(sub);
        fs::copy_file(dir / "other.h5", sub / "other.h5");
        {
            Handle f = new_archive(sub / "in.h5");
            Handle clip = new_clip(f.get(), "c");
            c.make(clip.get());
        }
        const std::string other_before = slurp(sub / "other.h5");
        for (const char* cmd : {"denoise in.h5 out.h5 --levels 1 --zero 1", "decompose in.h5 out.h5 --levels 1"}) {
            SCOPED_TRACE(cmd);
            const auto [status, err] = run_cli(sub, cmd);
            EXPECT_EQ(status, 1) << err;
            ASSERT_FALSE(err.empty());
            EXPECT_EQ(err.find('\n'), err.size() - 1) << err;  // one line
            const std::string want = "qlift: error: in.h5: clip 'c': " + c.line;
            EXPECT_EQ(err.compare(0, want.size(), want), 0) << err;
            EXPECT_FALSE(fs::exists(sub / "out.h5"));
            EXPECT_TRUE(slurp(sub / "other.h5") == other_before);
        }
    }
}

// The writer level: once the reader is gone (other.h5 closed), an external link copied as a link
// would let overwrite_rotations open other.h5 for writing through OUT.
TEST(ArchiveLinks, WriterNeverWritesThroughACopiedLink) {
    TempDir dir;
    make_linked(dir.path());
    const std::string other_before = slurp(dir / "other.h5");
    QuatArray<float> q;
    q.frames = kFrames;
    q.joints = kJoints;
    q.data.assign(kFrames * kJoints * 4, 0.f);
    for (std::size_t i = 0; i < q.data.size(); i += 4) q.data[i + 1] = 1.f;  // (0, 1, 0, 0)
    {
        ArchiveWriter w(dir / "out.h5", false);
        {
            ArchiveReader r(dir / "in.h5");
            w.copy_clip(r, "c", true);
            w.copy_clip(r, "w", false);
        }
        w.overwrite_rotations("c", q);
        w.overwrite_rotations("w", q);
        w.commit();
    }
    EXPECT_TRUE(slurp(dir / "other.h5") == other_before);
    EXPECT_EQ(non_hard_links(dir / "out.h5"), std::vector<std::string>{});
    const ArchiveReader out(dir / "out.h5");
    EXPECT_EQ(out.rotations<float>("c").data, q.data);
    EXPECT_EQ(out.rotations<float>("w").data, q.data);
    EXPECT_EQ(out.wavelet<float>("w").coarse.frames, 276u);
}

// Datasets whose storage is a mapping (a virtual dataset onto another file, external raw storage)
// and datasets of object and region references, carried in a clip: OUT holds the values and
// referenced objects themselves, and reads the same once the mapped files are gone.
namespace mapped {

constexpr std::size_t kRows = 100, kExt = 50;

double m_value(std::size_t i) { return 0.5 * double(i) - 7.0; }

void make(const fs::path& dir) {
    {
        Handle o(H5Fcreate((dir / "other.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
        const hsize_t dims[2] = {kRows, 3};
        std::vector<double> v(kRows * 3);
        for (std::size_t i = 0; i < v.size(); ++i) v[i] = m_value(i);
        Handle s(H5Screate_simple(2, dims, nullptr));
        Handle d(H5Dcreate2(o.get(), "m", H5T_IEEE_F64LE, s.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
        ASSERT_GE(H5Dwrite(d.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0);
    }
    Handle f = new_archive(dir / "in.h5");
    for (const char* name : {"v", "v2"}) {
        Handle c = new_clip(f.get(), name);
        quats(c.get(), "rotations", 64, kJoints);
        auto vds = [&](hid_t loc, const char* dname) {
            const hsize_t dims[2] = {kRows, 3};
            Handle space(H5Screate_simple(2, dims, nullptr));
            Handle dcpl(H5Pcreate(H5P_DATASET_CREATE));
            ASSERT_GE(H5Pset_virtual(dcpl.get(), space.get(), "other.h5", "/m", space.get()), 0);
            Handle d(H5Dcreate2(loc, dname, H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT));
            ASSERT_TRUE(d.valid());
        };
        vds(c.get(), "markers");
        Handle extra(H5Gcreate2(c.get(), "extra", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
        vds(extra.get(), "deep");
        {
            const hsize_t dims[1] = {kExt};
            Handle space(H5Screate_simple(1, dims, nullptr));
            Handle dcpl(H5Pcreate(H5P_DATASET_CREATE));
            const std::string raw = std::string("raw_") + name + ".bin";
            ASSERT_GE(H5Pset_external(dcpl.get(), raw.c_str(), 0, kExt * 4), 0);
            Handle d(H5Dcreate2(c.get(), "ext", H5T_STD_I32LE, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT));
            ASSERT_TRUE(d.valid());
            std::vector<std::int32_t> v(kExt);
            for (std::size_t i = 0; i < kExt; ++i) v[i] = std::int32_t(i * i) - 100;
            ASSERT_GE(H5Dwrite(d.get(), H5T_NATIVE_INT32, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0);
        }
        {
            const hsize_t dims[1] = {10};
            Handle space(H5Screate_simple(1, dims, nullptr));
            Handle d(H5Dcreate2(c.get(), "plain", H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
            const double v[10] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9};
            ASSERT_GE(H5Dwrite(d.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v), 0);
            hobj_ref_t obj{};
            ASSERT_GE(H5Rcreate(&obj, c.get(), "plain", H5R_OBJECT, -1), 0);
            const hsize_t one[1] = {1};
            Handle s1(H5Screate_simple(1, one, nullptr));
            Handle r(H5Dcreate2(c.get(), "refs", H5T_STD_REF_OBJ, s1.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
            ASSERT_GE(H5Dwrite(r.get(), H5T_STD_REF_OBJ, H5S_ALL, H5S_ALL, H5P_DEFAULT, &obj), 0);
            const hsize_t start[1] = {2}, count[1] = {4};
            Handle sel(H5Dget_space(d.get()));
            ASSERT_GE(H5Sselect_hyperslab(sel.get(), H5S_SELECT_SET, start, nullptr, count, nullptr), 0);
            hdset_reg_ref_t region{};
            ASSERT_GE(H5Rcreate(&region, c.get(), "plain", H5R_DATASET_REGION, sel.get()), 0);
            Handle rr(H5Dcreate2(c.get(), "regions", H5T_STD_REF_DSETREG, s1.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
            ASSERT_GE(H5Dwrite(rr.get(), H5T_STD_REF_DSETREG, H5S_ALL, H5S_ALL, H5P_DEFAULT, &region), 0);
        }
    }
}

/// Checks clip `clip` of `file` (opened with the mapped files gone).
void check_clip(const fs::path& file, const char* clip) {
    SCOPED_TRACE(file.string() + " clip " + clip);
    Handle f(H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
    ASSERT_TRUE(f.valid());
    Handle c(H5Gopen2(f.get(), (std::string("clips/") + clip).c_str(), H5P_DEFAULT));
    ASSERT_TRUE(c.valid());
    for (const char* name : {"markers", "extra/deep", "ext"}) {
        SCOPED_TRACE(name);
        Handle d(H5Dopen2(c.get(), name, H5P_DEFAULT));
        ASSERT_TRUE(d.valid());
        Handle dcpl(H5Dget_create_plist(d.get()));
        EXPECT_NE(H5Pget_layout(dcpl.get()), H5D_VIRTUAL);
        EXPECT_EQ(H5Pget_external_count(dcpl.get()), 0);
        if (std::string(name) == "ext") {
            std::vector<std::int32_t> v(kExt, 0);
            ASSERT_GE(H5Dread(d.get(), H5T_NATIVE_INT32, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0);
            for (std::size_t i = 0; i < kExt; ++i) ASSERT_EQ(v[i], std::int32_t(i * i) - 100) << i;
        } else {
            std::vector<double> v(kRows * 3, 0.0);
            ASSERT_GE(H5Dread(d.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0);
            for (std::size_t i = 0; i < v.size(); ++i) ASSERT_EQ(v[i], m_value(i)) << i;
        }
    }
    // The object reference leads to a dataset holding plain's values; the region reference to
    // elements 2..5 of one.
    {
        Handle r(H5Dopen2(c.get(), "refs", H5P_DEFAULT));
        hobj_ref_t obj{};
        ASSERT_GE(H5Dread(r.get(), H5T_STD_REF_OBJ, H5S_ALL, H5S_ALL, H5P_DEFAULT, &obj), 0);
        Handle target(H5Rdereference2(r.get(), H5P_DEFAULT, H5R_OBJECT, &obj));
        ASSERT_TRUE(target.valid()) << "a null object reference";
        double v[10] = {};
        ASSERT_GE(H5Dread(target.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v), 0);
        for (int i = 0; i < 10; ++i) EXPECT_EQ(v[i], double(i));
    }
    {
        Handle r(H5Dopen2(c.get(), "regions", H5P_DEFAULT));
        hdset_reg_ref_t region{};
        ASSERT_GE(H5Dread(r.get(), H5T_STD_REF_DSETREG, H5S_ALL, H5S_ALL, H5P_DEFAULT, &region), 0);
        Handle target(H5Rdereference2(r.get(), H5P_DEFAULT, H5R_DATASET_REGION, &region));
        ASSERT_TRUE(target.valid()) << "a null region reference";
        Handle sel(H5Rget_region(r.get(), H5R_DATASET_REGION, &region));
        ASSERT_TRUE(sel.valid());
        ASSERT_EQ(H5Sget_select_npoints(sel.get()), 4);
        const hsize_t four[1] = {4};
        Handle mem(H5Screate_simple(1, four, nullptr));
        double v[4] = {};
        ASSERT_GE(H5Dread(target.get(), H5T_NATIVE_DOUBLE, mem.get(), sel.get(), H5P_DEFAULT, v), 0);
        for (int i = 0; i < 4; ++i) EXPECT_EQ(v[i], double(i + 2));
    }
}

}  // namespace mapped

TEST(ArchiveLinks, MappedStorageAndReferencesAreCarriedAsData) {
    TempDir dir;
    // Everything runs in dir: HDF5 resolves external raw storage's file names from the working
    // directory.
    struct InDir {
        fs::path before = fs::current_path();
        explicit InDir(const fs::path& d) { fs::current_path(d); }
        ~InDir() { fs::current_path(before); }
    } in_dir(dir.path());
    mapped::make(dir.path());
    // The member-by-member copy (the job rewrites the rotations) through the command, and the
    // whole-clip copy through the writer.
    const auto [status, err] = run_cli(dir.path(), "denoise in.h5 den.h5 --levels 1 --zero 1");
    ASSERT_EQ(status, 0) << err;
    {
        ArchiveWriter w(dir / "whole.h5", false);
        {
            ArchiveReader r(dir / "in.h5");
            w.copy_clip(r, "v", false);
            w.copy_clip(r, "v2", false);
        }
        w.commit();
    }
    for (const char* gone : {"other.h5", "raw_v.bin", "raw_v2.bin"}) fs::rename(dir / gone, dir / (std::string(gone) + ".gone"));
    for (const char* out : {"den.h5", "whole.h5"})
        for (const char* clip : {"v", "v2"}) mapped::check_clip(dir / out, clip);
    // A virtual dataset whose source is missing would read as fill values: refused, naming it.
    for (const char* back : {"raw_v.bin", "raw_v2.bin"}) fs::rename(dir / (std::string(back) + ".gone"), dir / back);
    const auto [status2, err2] = run_cli(dir.path(), "denoise in.h5 den2.h5 --levels 1 --zero 1");
    EXPECT_EQ(status2, 1) << err2;
    EXPECT_EQ(err2, "qlift: error: in.h5: clip 'v', dataset 'extra/deep': is a virtual dataset whose source '/m' in "
                    "'other.h5' cannot be found (HDF5 would read fill values in its place)\n");
    EXPECT_FALSE(fs::exists(dir / "den2.h5"));
}

}  // namespace
