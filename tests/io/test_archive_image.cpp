// ArchiveReader::from_image (io/archive.hpp): an archive opened from bytes in memory through
// HDF5's core driver reads as the same file opened from disk, and touches no file. The archive is
// built here with the HDF5 C API.

#include "tests/fixtures/temp_dir.hpp"
#include "io/archive.hpp"
#include "io/hdf5_handle.hpp"

#include <gtest/gtest.h>
#include <hdf5.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace qlift::io;
using qlift::io::h5::Handle;

namespace {

struct TempDir : qlift::testing::TempDir {
    TempDir() : qlift::testing::TempDir("archive-image") {}
};

/// /clips/c: frame_rate 50, rotations [3, 1, 4] float64 = the given values; format attributes
/// only if `qlift`.
void make(const fs::path& p, const std::vector<double>& rot, bool qlift = true) {
    Handle f(H5Fcreate(p.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
    Handle sc(H5Screate(H5S_SCALAR));
    if (qlift) {
        Handle t(H5Tcopy(H5T_C_S1));
        H5Tset_size(t.get(), H5T_VARIABLE);
        Handle a(H5Acreate2(f.get(), "format", t.get(), sc.get(), H5P_DEFAULT, H5P_DEFAULT));
        const char* v = "qlift";
        ASSERT_GE(H5Awrite(a.get(), t.get(), &v), 0);
        const std::int32_t one = 1;
        Handle b(H5Acreate2(f.get(), "format_version", H5T_STD_I32LE, sc.get(), H5P_DEFAULT, H5P_DEFAULT));
        ASSERT_GE(H5Awrite(b.get(), H5T_NATIVE_INT32, &one), 0);
    }
    Handle lcpl(H5Pcreate(H5P_LINK_CREATE));
    H5Pset_create_intermediate_group(lcpl.get(), 1);
    Handle g(H5Gcreate2(f.get(), "clips/c", lcpl.get(), H5P_DEFAULT, H5P_DEFAULT));
    const double rate = 50;
    Handle r(H5Acreate2(g.get(), "frame_rate", H5T_IEEE_F64LE, sc.get(), H5P_DEFAULT, H5P_DEFAULT));
    ASSERT_GE(H5Awrite(r.get(), H5T_NATIVE_DOUBLE, &rate), 0);
    const hsize_t dims[3] = {3, 1, 4};
    Handle s(H5Screate_simple(3, dims, nullptr));
    Handle d(H5Dcreate2(g.get(), "rotations", H5T_IEEE_F64LE, s.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    ASSERT_GE(H5Dwrite(d.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, rot.data()), 0);
}

std::string error_of(const std::function<void()>& fn) {
    try {
        fn();
    } catch (const ArchiveError& e) {
        return e.what();
    }
    ADD_FAILURE() << "expected ArchiveError";
    return {};
}

TEST(ArchiveImage, ReadsAsTheFileDoesAndTouchesNoFile) {
    TempDir dir;
    const std::vector<double> rot{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0.6, 0.8};
    make(dir / "a.h5", rot);
    const std::string bytes = qlift::testing::slurp(dir / "a.h5");
    const fs::path name = dir / "never.h5";  // only a name: no such file is made
    {
        const ArchiveReader r = ArchiveReader::from_image(bytes.data(), bytes.size(), name.string());
        EXPECT_EQ(r.path(), name);
        EXPECT_EQ(r.clips(), std::vector<std::string>{"c"});
        const ClipInfo info = r.info("c");
        EXPECT_EQ(info.frames, 3u);
        EXPECT_EQ(info.precision, Precision::f64);
        EXPECT_EQ(info.frame_rate, 50.0);
        EXPECT_EQ(r.rotations<double>("c").data, rot);
        EXPECT_EQ(r.rotation_frames<double>("c", 1, 2).data, std::vector<double>(rot.begin() + 4, rot.end()));
        EXPECT_EQ(error_of([&] { (void)r.info("x"); }), name.string() + ": clip 'x': no such clip (the archive has: c)");
    }
    EXPECT_FALSE(fs::exists(name));
    EXPECT_EQ(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL), 0);
}

TEST(ArchiveImage, RefusesWhatThePathConstructorRefuses) {
    TempDir dir;
    make(dir / "plain.h5", {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0}, /*qlift=*/false);
    const std::string plain = qlift::testing::slurp(dir / "plain.h5");
    EXPECT_EQ(error_of([&] { (void)ArchiveReader::from_image(plain.data(), plain.size(), "p.h5"); }),
              "p.h5: not a qlift archive (root attribute format = \"qlift\" missing)");
    const std::string text = "not an HDF5 file at all";
    EXPECT_EQ(error_of([&] { (void)ArchiveReader::from_image(text.data(), text.size(), "t.h5"); }).rfind(
                  "t.h5: not an HDF5 file", 0),
              0u);
    EXPECT_EQ(error_of([&] { (void)ArchiveReader::from_image(nullptr, 0, "e.h5"); }), "e.h5: not an HDF5 file (no bytes)");
    EXPECT_EQ(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL), 0);
}

}  // namespace
