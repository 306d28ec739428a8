// --compression (io/compression.hpp): what each writing command stores, read back with raw HDF5
// calls (filters and levels of the datasets' creation properties), that the stored values do not
// depend on it, that a rewritten archive keeps its input's storage unless told otherwise, and
// that a bad value is a usage error naming the option.
#include <hdf5.h>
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

#include "io/archive.hpp"
#include "io/compression.hpp"

namespace fs = std::filesystem;
using qlift::io::Compression;

namespace {

const std::string data_dir = QLIFT_TEST_DATA_DIR;

// -1: no filter; else the deflate level, which must come after shuffle.
int stored_deflate(const fs::path& file, const std::string& dataset) {
    const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    EXPECT_GE(f, 0) << file;
    const hid_t d = H5Dopen2(f, dataset.c_str(), H5P_DEFAULT);
    EXPECT_GE(d, 0) << dataset;
    const hid_t dcpl = H5Dget_create_plist(d);
    int level = -1;
    bool shuffle = false;
    for (int i = 0; i < H5Pget_nfilters(dcpl); ++i) {
        unsigned flags = 0, cd[4] = {};
        size_t ncd = 4;
        const H5Z_filter_t id = H5Pget_filter2(dcpl, unsigned(i), &flags, &ncd, cd, 0, nullptr, nullptr);
        if (id == H5Z_FILTER_SHUFFLE) shuffle = true;
        else if (id == H5Z_FILTER_DEFLATE) {
            EXPECT_TRUE(shuffle) << dataset << ": shuffle must come before deflate";
            level = int(cd[0]);
        } else if (id == H5Z_FILTER_FLETCHER32) {
            EXPECT_EQ(i + 1, H5Pget_nfilters(dcpl)) << dataset << ": the checksum must come last";
        } else {
            ADD_FAILURE() << dataset << ": unexpected filter " << id;
        }
    }
    H5Pclose(dcpl);
    H5Dclose(d);
    H5Fclose(f);
    return level;
}

class Compress : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() / ("qlift_compression_" + std::to_string(::getpid()) + "_" +
                                            ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }
    std::string path(const std::string& name) const { return (dir_ / name).string(); }
    int qlift(const std::string& args, std::string* err = nullptr) const {
        const std::string e = path(".stderr");
        const int rc = std::system((std::string(QLIFT_CLI_PATH) + " " + args + " >/dev/null 2>" + e).c_str());
        if (err) {
            std::ifstream f(e);
            std::stringstream s;
            s << f.rdbuf();
            *err = s.str();
        }
        return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    }
    fs::path dir_;
};

}  // namespace

TEST(CompressionParse, AcceptsNoneDeflateAndLevelsOneToNine) {
    EXPECT_EQ(Compression::parse("none"), Compression{-1});
    EXPECT_EQ(Compression::parse("deflate"), Compression{1});
    for (int l = 1; l <= 9; ++l) EXPECT_EQ(Compression::parse("deflate:" + std::to_string(l)), Compression{l});
    for (const char* bad : {"", "deflate:0", "deflate:10", "deflate:", "gzip", "Deflate", "none:1", "deflate:1x", "lzf"})
        EXPECT_FALSE(Compression::parse(bad)) << bad;
    EXPECT_EQ(Compression{-1}.name(), "none");
    EXPECT_EQ(Compression{4}.name(), "deflate:4");
}

TEST_F(Compress, ImportStoresRotationsAsAskedTranslationsAlwaysDeflated) {
    const std::string bvh = data_dir + "/cmu_131_03.bvh";
    ASSERT_EQ(qlift("import " + bvh + " " + path("none.h5") + " --precision double"), 0);
    ASSERT_EQ(qlift("import " + bvh + " " + path("d3.h5") + " --precision double --compression deflate:3"), 0);
    EXPECT_EQ(stored_deflate(path("none.h5"), "/clips/cmu_131_03/rotations"), -1) << "the default is none";
    EXPECT_EQ(stored_deflate(path("d3.h5"), "/clips/cmu_131_03/rotations"), 3);
    EXPECT_EQ(stored_deflate(path("none.h5"), "/clips/cmu_131_03/translations"), 1);
    EXPECT_EQ(stored_deflate(path("d3.h5"), "/clips/cmu_131_03/translations"), 1);
    const qlift::io::ArchiveReader a(path("none.h5")), b(path("d3.h5"));
    EXPECT_EQ(a.rotations<double>("cmu_131_03").data, b.rotations<double>("cmu_131_03").data);
    EXPECT_LT(fs::file_size(path("d3.h5")), fs::file_size(path("none.h5")));
}

TEST_F(Compress, RewrittenArchivesKeepTheInputsStorageUnlessToldOtherwise) {
    const std::string bvh = data_dir + "/louise.bvh";
    ASSERT_EQ(qlift("import " + bvh + " " + path("d2.h5") + " --compression deflate:2"), 0);
    const std::string opts = " --scheme linear --levels 3";
    ASSERT_EQ(qlift("denoise " + path("d2.h5") + " " + path("kept.h5") + opts + " --zero 1"), 0);
    ASSERT_EQ(qlift("denoise " + path("d2.h5") + " " + path("none.h5") + opts + " --zero 1 --compression none"), 0);
    ASSERT_EQ(qlift("denoise " + path("d2.h5") + " " + path("d6.h5") + opts + " --zero 1 --compression deflate:6"), 0);
    const std::string rot = "/clips/louise/rotations";
    EXPECT_EQ(stored_deflate(path("kept.h5"), rot), 2);
    EXPECT_EQ(stored_deflate(path("none.h5"), rot), -1);
    EXPECT_EQ(stored_deflate(path("d6.h5"), rot), 6);
    const auto kept = qlift::io::ArchiveReader(path("kept.h5")).rotations<float>("louise").data;
    EXPECT_EQ(qlift::io::ArchiveReader(path("none.h5")).rotations<float>("louise").data, kept);
    EXPECT_EQ(qlift::io::ArchiveReader(path("d6.h5")).rotations<float>("louise").data, kept);
    // Everything else of the clip is carried through.
    for (const char* d : {"translations", "offsets", "joint_names", "channels", "parents"})
        EXPECT_TRUE(qlift::io::ArchiveReader(path("none.h5")).has_dataset("louise", d)) << d;

    ASSERT_EQ(qlift("decompose " + path("d2.h5") + " " + path("w_kept.h5") + opts), 0);
    ASSERT_EQ(qlift("decompose " + path("d2.h5") + " " + path("w_none.h5") + opts + " --compression none"), 0);
    for (const char* part : {"coarse", "detail_1", "detail_3"}) {
        EXPECT_EQ(stored_deflate(path("w_kept.h5"), std::string("/clips/louise/wavelet/") + part), 2) << part;
        EXPECT_EQ(stored_deflate(path("w_none.h5"), std::string("/clips/louise/wavelet/") + part), -1) << part;
    }
    EXPECT_EQ(stored_deflate(path("w_none.h5"), rot), 2) << "decompose copies the rotations as they are";
    ASSERT_EQ(qlift("reconstruct " + path("w_none.h5") + " " + path("back.h5")), 0);
    ASSERT_EQ(qlift("reconstruct " + path("w_none.h5") + " " + path("back1.h5") + " --compression deflate"), 0);
    EXPECT_EQ(stored_deflate(path("back.h5"), rot), 2) << "kept from the input's rotations";
    EXPECT_EQ(stored_deflate(path("back1.h5"), rot), 1);
    EXPECT_EQ(qlift::io::ArchiveReader(path("back.h5")).rotations<float>("louise").data,
              qlift::io::ArchiveReader(path("back1.h5")).rotations<float>("louise").data);
}

TEST_F(Compress, ABadValueIsAUsageErrorNamingTheOption) {
    const std::string bvh = data_dir + "/cmu_131_03.bvh";
    for (const std::string& cmd : std::vector<std::string>{"import " + bvh + " " + path("x.h5"), "denoise " + path("in.h5") + " " + path("x.h5") +
                                                                          " --levels 2 --zero 1"}) {
        std::string err;
        EXPECT_EQ(qlift(cmd + " --compression deflate:0", &err), 64) << cmd;
        EXPECT_NE(err.find("--compression"), std::string::npos) << err;
        EXPECT_NE(err.find("deflate:1 to deflate:9"), std::string::npos) << err;
        EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
        EXPECT_FALSE(fs::exists(path("x.h5")));
    }
}
