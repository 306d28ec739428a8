// Checksums (docs/archive-format.md#checksums): every dataset qlift writes carries HDF5's
// Fletcher-32 checksum, the chunks qlift encodes itself included, and a damaged byte in any of
// them is one line naming the file, the clip and the dataset, status 1, no output, never a wrong
// result; `qlift verify` reports it per clip.
//
// The references are independent of qlift's code: HDF5's own Fletcher-32 filter (the chunks it
// writes, and its check on read) and the file's bytes located through HDF5's chunk index.

#include <hdf5.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "io/archive.hpp"
#include "io/chunks.hpp"
#include "io/fletcher32.hpp"
#include "tests/fixtures/cli_testing.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace fs = std::filesystem;
using qlift::testing::CliFixture;
using qlift::testing::CliResult;

namespace {

const std::string kData = QLIFT_TEST_DATA_DIR;

/// Where chunk `index` of /clips/<clip>/<dataset> is in the file, and its stored size.
struct ChunkPlace {
    haddr_t addr = HADDR_UNDEF;
    hsize_t size = 0;
};
ChunkPlace chunk_place(const fs::path& file, const std::string& object, hsize_t index = 0) {
    ChunkPlace p;
    const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0) return p;
    const hid_t ds = H5Dopen2(f, object.c_str(), H5P_DEFAULT);
    if (ds >= 0) {
        const hid_t space = H5Dget_space(ds);
        unsigned mask = 0;
        hsize_t offset[8] = {};
        if (H5Dget_chunk_info(ds, space, index, offset, &mask, &p.addr, &p.size) < 0) p.addr = HADDR_UNDEF;
        H5Sclose(space);
        H5Dclose(ds);
    }
    H5Fclose(f);
    return p;
}

/// True if the dataset's creation properties hold the Fletcher-32 filter.
bool has_fletcher32(const fs::path& file, const std::string& object) {
    const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    const hid_t ds = H5Dopen2(f, object.c_str(), H5P_DEFAULT);
    const hid_t dcpl = H5Dget_create_plist(ds);
    bool found = false;
    for (int i = 0, n = H5Pget_nfilters(dcpl); i < n; ++i) {
        unsigned flags = 0, cd[8] = {};
        std::size_t ncd = 8;
        if (H5Pget_filter2(dcpl, unsigned(i), &flags, &ncd, cd, 0, nullptr, nullptr) == H5Z_FILTER_FLETCHER32) found = true;
    }
    H5Pclose(dcpl);
    H5Dclose(ds);
    H5Fclose(f);
    return found;
}

void flip_byte(const fs::path& file, std::uint64_t at) {
    std::fstream io(file, std::ios::in | std::ios::out | std::ios::binary);
    io.seekg(std::streamoff(at));
    char c = 0;
    io.get(c);
    c = char(c ^ 0x10);
    io.seekp(std::streamoff(at));
    io.put(c);
}

/// The error lines of a run's stderr (progress lines aside).
std::size_t error_lines(const std::string& s) {
    std::size_t n = 0;
    for (std::size_t at = s.find("qlift: error:"); at != std::string::npos; at = s.find("qlift: error:", at + 1)) ++n;
    return n;
}

class Checksums : public CliFixture {
protected:
    // The archives of every kind of dataset: rotations unfiltered and deflated, translations and
    // the skeleton datasets (import), wavelet bands (decompose), a codec stream (compress). Two
    // clips, 'louise' (damaged) and 'other' (not), each the 16-frame capture, which keeps the test
    // short; the deflated archive's 'louise' is the whole capture (a clip that small is not split
    // into chunks, so not deflated).
    void make_archives() {
        const fs::path small = path("small"), big = path("big");
        fs::create_directories(small), fs::create_directories(big);
        const fs::path short_clip = fs::path(kData) / "portable" / "louise_16.bvh";
        fs::create_symlink(short_clip, small / "louise.bvh");
        fs::create_symlink(short_clip, small / "other.bvh");
        fs::create_symlink(fs::path(kData) / "louise.bvh", big / "louise.bvh");
        fs::create_symlink(short_clip, big / "other.bvh");
        ASSERT_EQ(qlift("import '" + small.string() + "' '" + path("none.h5").string() + "'").status, 0);
        ASSERT_EQ(qlift("import '" + big.string() + "' '" + path("deflate.h5").string() + "' --compression deflate").status, 0);
        ASSERT_EQ(qlift("decompose '" + path("none.h5").string() + "' '" + path("wavelet.h5").string() + "' --levels 2").status, 0);
        ASSERT_EQ(qlift("compress '" + path("none.h5").string() + "' '" + path("codec.h5").string() + "' --precision 0.05").status, 0);
    }
};

// qlift's Fletcher-32 is HDF5's: chunks HDF5's filter wrote end in what fletcher32() computes, for
// sizes even and odd, short and past the 360-word fold, and all-0xff bytes (where a remainder
// instead of HDF5's fold would differ).
TEST(Fletcher32, IsHdf5sFilter) {
    qlift::testing::TempDir dir("fletcher32");
    const fs::path file = dir / "f.h5";
    std::mt19937 rng(7);
    const std::vector<std::size_t> sizes = {1, 2, 3, 719, 720, 721, 722, 5000, 65537};
    for (int pattern = 0; pattern < 2; ++pattern) {
        for (std::size_t n : sizes) {
            std::vector<unsigned char> bytes(n);
            for (auto& b : bytes) b = pattern == 0 ? static_cast<unsigned char>(rng()) : 0xff;
            const hid_t f = H5Fcreate(file.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
            const hsize_t dims = n;
            const hid_t space = H5Screate_simple(1, &dims, nullptr);
            const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
            H5Pset_chunk(dcpl, 1, &dims);
            H5Pset_fletcher32(dcpl);
            const hid_t ds = H5Dcreate2(f, "d", H5T_NATIVE_UCHAR, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
            ASSERT_GE(H5Dwrite(ds, H5T_NATIVE_UCHAR, H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data()), 0);
            H5Dflush(ds);
            const hsize_t origin = 0;
            hsize_t stored = 0;
            ASSERT_GE(H5Dget_chunk_storage_size(ds, &origin, &stored), 0);
            ASSERT_EQ(stored, n + 4);
            std::vector<unsigned char> chunk(stored);
            std::uint32_t mask = 0;
            ASSERT_GE(H5Dread_chunk(ds, H5P_DEFAULT, &origin, &mask, chunk.data()), 0);
            std::uint32_t written = 0;
            for (int i = 0; i < 4; ++i) written |= std::uint32_t(chunk[n + std::size_t(i)]) << (8 * i);
            EXPECT_EQ(qlift::io::fletcher32(bytes.data(), n), written) << n << " bytes, pattern " << pattern;
            EXPECT_TRUE(qlift::io::chunk_checksum_ok(chunk.data(), chunk.size()));
            chunk[n / 2] ^= 1;
            EXPECT_FALSE(qlift::io::chunk_checksum_ok(chunk.data(), chunk.size()));
            H5Dclose(ds), H5Pclose(dcpl), H5Sclose(space), H5Fclose(f);
        }
    }
}

// Chunks qlift encodes itself carry the checksum HDF5 checks: they read back through HDF5's
// filters, in every layout, and one damaged byte fails both HDF5's read and qlift's decode.
TEST(Fletcher32, DirectChunksReadByHdf5AndCheckedByBoth) {
    using namespace qlift::io;
    qlift::testing::TempDir dir("fletcher32-direct");
    const QuatArray<float> q = qlift::testing::random_unit_array<float>(3000, 5, 3);
    for (int level : {-1, 1}) {
        const fs::path file = dir / ("c" + std::to_string(level) + ".h5");
        {
            ArchiveWriter w(file, false);
            w.set_quaternion_compression(Compression{level});
            w.create_clip("c", 30);
            // Rows written as qlift's own encoded chunks (write_chunks), as import writes them.
            const ChunkLayout l = w.planned_rows_layout("rotations", q.frames, q.joints, 4, Precision::f32);
            ASSERT_TRUE(l.direct);
            ASSERT_TRUE(l.fletcher32);
            w.create_rows_dataset("c", "rotations", {q.frames, q.joints, 4}, Precision::f32);
            w.write_chunks("c", "rotations", l, encode_chunks(l, q));
            w.commit();
        }
        ASSERT_TRUE(has_fletcher32(file, "/clips/c/rotations"));
        {
            const ArchiveReader r(file);
            EXPECT_EQ(r.rotations<float>("c").data, q.data) << "HDF5's filters read qlift's chunks, level " << level;
            const ChunkLayout l = r.rotations_layout("c");
            EXPECT_EQ(decode_chunks<float>(l, r.read_rotation_chunks("c")).data, q.data);
        }
        const ChunkPlace p = chunk_place(file, "/clips/c/rotations", 0);
        ASSERT_NE(p.addr, HADDR_UNDEF);
        flip_byte(file, p.addr + p.size / 2);
        const ArchiveReader r(file);
        try {
            (void)r.rotations<float>("c");
            ADD_FAILURE() << "HDF5 read a damaged chunk, level " << level;
        } catch (const ArchiveError& e) {
            EXPECT_NE(std::string(e.what()).find("checksum mismatch"), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find("dataset 'rotations'"), std::string::npos) << e.what();
        }
        try {
            (void)decode_chunks<float>(r.rotations_layout("c"), r.read_rotation_chunks("c"));
            ADD_FAILURE() << "qlift decoded a damaged chunk, level " << level;
        } catch (const std::runtime_error& e) {
            EXPECT_NE(std::string(e.what()).find("checksum mismatch"), std::string::npos) << e.what();
        }
    }
}

// Every kind of dataset qlift writes is checksummed, and a flipped byte in any of them is one
// line naming file, clip and dataset from `verify` (status 1) and from a command reading it
// (status 1, nothing written); the undamaged archive verifies "ok".
TEST_F(Checksums, AFlippedByteInAnyDatasetIsOneLineNamingIt) {
    make_archives();
    struct Case {
        const char* archive;
        const char* dataset;
        const char* reader;  // a command that reads the dataset: IN OUT appended
    };
    const Case cases[] = {
        {"none.h5", "rotations", "denoise"},        {"deflate.h5", "rotations", "denoise"},
        {"none.h5", "translations", "denoise"},     {"none.h5", "joint_names", "export"},
        {"none.h5", "channels", "export"},          {"none.h5", "offsets", "export"},
        {"none.h5", "parents", "export"},           {"wavelet.h5", "wavelet/coarse", "reconstruct"},
        {"wavelet.h5", "wavelet/detail_1", "reconstruct"}, {"codec.h5", "compressed", "decompress"},
        // carried into the output by HDF5's copy, which does not check checksums
        {"none.h5", "joint_names", "denoise"},      {"wavelet.h5", "offsets", "reconstruct"},
    };
    EXPECT_EQ(qlift::io::ArchiveReader(path("deflate.h5")).rotations_layout("louise").deflate_level, 1)
        << "the deflated case must have deflated chunks";
    for (const char* a : {"none.h5", "deflate.h5", "wavelet.h5", "codec.h5"}) {
        const CliResult ok = qlift("verify '" + path(a).string() + "' --require-checksums");
        EXPECT_EQ(ok.status, 0) << a << ": " << ok.out << ok.err;
        EXPECT_EQ(ok.out.find("no checksum"), std::string::npos) << ok.out;
    }
    for (const Case& c : cases) {
        const std::string object = std::string("/clips/louise/") + c.dataset;
        SCOPED_TRACE(std::string(c.archive) + " " + c.dataset);
        ASSERT_TRUE(has_fletcher32(path(c.archive), object));
        const fs::path damaged = path("damaged.h5");
        fs::copy_file(path(c.archive), damaged, fs::copy_options::overwrite_existing);
        const ChunkPlace p = chunk_place(damaged, object);
        ASSERT_NE(p.addr, HADDR_UNDEF);
        flip_byte(damaged, p.addr + p.size / 2);

        const CliResult v = qlift("verify '" + damaged.string() + "'");
        EXPECT_EQ(v.status, 1) << v.out << v.err;
        const std::string named = damaged.string() + ": clip 'louise', dataset '" + c.dataset + "': checksum mismatch";
        EXPECT_NE(v.out.find("FAILED       " + named), std::string::npos) << v.out;
        EXPECT_NE(v.out.find("ok           " + damaged.string() + ": clip other"), std::string::npos) << v.out;

        const fs::path out = path("out");
        const CliResult r = qlift(std::string(c.reader) + " '" + damaged.string() + "' '" + out.string() + "'");
        EXPECT_EQ(r.status, 1) << r.out << r.err;
        EXPECT_EQ(error_lines(r.err), 1u) << r.err;
        EXPECT_EQ(r.err.back(), '\n');
        EXPECT_NE(r.err.find(damaged.string() + ": clip 'louise', dataset '" + c.dataset + "'"), std::string::npos) << r.err;
        EXPECT_NE(r.err.find("checksum mismatch"), std::string::npos) << r.err;
        EXPECT_FALSE(fs::exists(out));
    }
}

// An archive written before checksums (tests/data/portable/: made by earlier builds) verifies
// as "no checksum", status 0, or 1 with --require-checksums; a file that is no archive FAILs.
TEST_F(Checksums, OlderArchivesSayNoChecksum) {
    const fs::path old = fs::path(kData) / "portable" / "x86_64" / "import.h5";
    ASSERT_TRUE(fs::exists(old)) << old;
    const CliResult v = qlift("verify '" + old.string() + "'");
    EXPECT_EQ(v.status, 0) << v.out << v.err;
    EXPECT_NE(v.out.find("no checksum  " + old.string() + ": clip "), std::string::npos) << v.out;
    EXPECT_EQ(v.out.find("FAILED"), std::string::npos) << v.out;
    const CliResult strict = qlift("verify '" + old.string() + "' --require-checksums");
    EXPECT_EQ(strict.status, 1) << strict.out;
    std::ofstream(path("text.h5")) << "not HDF5\n";
    const CliResult bad = qlift("verify '" + path("text.h5").string() + "'");
    EXPECT_EQ(bad.status, 1);
    EXPECT_NE(bad.out.find("FAILED       " + path("text.h5").string() + ": not an HDF5 file"), std::string::npos) << bad.out;
}

}  // namespace
