// Raw rows (io/raw_rows.hpp): values written with pwrite at the chunk offsets HDF5 allocated
// must read back through HDF5 exactly as written, and values read with pread must be what
// HDF5 reads; layouts that cannot be moved raw (filtered, in-memory images) are refused, so
// that the jobs fall back to HDF5.

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "io/archive.hpp"
#include "io/chunks.hpp"
#include "io/compression.hpp"
#include "io/raw_rows.hpp"
#include "tests/fixtures/quat_testing.hpp"
#include "tests/fixtures/temp_dir.hpp"

namespace fs = std::filesystem;
using namespace qlift::io;

namespace {

template <class T>
QuatArray<T> random_unit(std::size_t frames, std::size_t joints, unsigned seed) {
    return qlift::testing::random_unit_array<T>(frames, joints, seed);  // tests/fixtures/quat_testing.hpp
}

template <class T>
QuatArray<T> rows_of(const QuatArray<T>& q, std::size_t first, std::size_t count) {
    const std::size_t n = q.joints * 4;
    return {count, q.joints, std::vector<T>(q.data.begin() + long(first * n), q.data.begin() + long((first + count) * n))};
}

template <class T>
constexpr Precision precision_of() {
    return sizeof(T) == 4 ? Precision::f32 : Precision::f64;
}

// An archive with one clip "c" of `q` stored with `c`.
template <class T>
void make_archive(const fs::path& path, const QuatArray<T>& q, Compression c) {
    ArchiveWriter w(path, true);
    w.set_quaternion_compression(c);
    w.create_clip("c", 100);
    w.write_rotations("c", q, precision_of<T>());
    w.commit();
}

template <class T>
class RawRowsTest : public ::testing::Test {};
using Precisions = ::testing::Types<float, double>;
TYPED_TEST_SUITE(RawRowsTest, Precisions);

TYPED_TEST(RawRowsTest, ReadsWhatHdf5Reads) {
    using T = TypeParam;
    const qlift::testing::TempDir dir("raw_rows");
    // 5000 frames x 7 joints: several chunks and a partial edge chunk.
    const QuatArray<T> q = random_unit<T>(5000, 7, 1);
    make_archive(dir.path() / "a.h5", q, Compression{-1});
    const ArchiveReader a(dir.path() / "a.h5");
    const RawRows raw = a.raw_rotations("c");
    ASSERT_TRUE(raw.valid());
    EXPECT_GT(raw.chunk_offsets.size(), 1u);
    EXPECT_EQ(raw.rows, 5000u);
    // Ranges inside one chunk, across chunk boundaries, the edge, the whole clip.
    for (const auto& [first, count] : std::vector<std::pair<std::size_t, std::size_t>>{
             {0, 1}, {3, 10}, {raw.chunk_rows - 2, 5}, {1000, 2500}, {4990, 10}, {0, 5000}}) {
        const QuatArray<T> got = read_raw_rows<T>(raw, first, count);
        const QuatArray<T> want = a.rotation_frames<T>("c", first, count);
        ASSERT_EQ(got.frames, count);
        EXPECT_EQ(got.data, want.data) << "rows " << first << " + " << count;
        EXPECT_EQ(got.data, rows_of(q, first, count).data);
    }
}

TYPED_TEST(RawRowsTest, WrittenRowsReadBackThroughHdf5) {
    using T = TypeParam;
    const qlift::testing::TempDir dir("raw_rows");
    const QuatArray<T> q = random_unit<T>(5000, 7, 2), fresh = random_unit<T>(5000, 7, 3);
    make_archive(dir.path() / "a.h5", q, Compression{-1});
    const ArchiveReader a(dir.path() / "a.h5");
    {
        ArchiveWriter w(dir.path() / "b.h5", true);
        w.set_raw_allocation(true);
        w.copy_clip(a, "c", true, true);
        w.create_rotations_like(a, "c", Compression{-1}, a.rotations_layout("c").chunk_rows);
        const RawRows raw = w.raw_rows("c", "rotations");
        ASSERT_TRUE(raw.valid());
        // Uneven pieces from two threads at once, out of order.
        std::thread t([&] {
            write_raw_rows(raw, 4000, rows_of(fresh, 4000, 1000));
            write_raw_rows(raw, 0, rows_of(fresh, 0, 7));
        });
        write_raw_rows(raw, 7, rows_of(fresh, 7, 1993));
        write_raw_rows(raw, 2000, fresh.data.data() + 2000 * 7 * 4, 2000);
        t.join();
        w.commit();
    }
    const ArchiveReader b(dir.path() / "b.h5");
    EXPECT_EQ(b.rotations<T>("c").data, fresh.data);
    const ChunkLayout l = b.rotations_layout("c");
    EXPECT_TRUE(l.direct);
    EXPECT_FALSE(l.shuffle);
    EXPECT_EQ(l.deflate_level, -1);
}

TYPED_TEST(RawRowsTest, WaveletPartsWrittenRaw) {
    using T = TypeParam;
    const qlift::testing::TempDir dir("raw_rows");
    const QuatArray<T> q = random_unit<T>(3000, 5, 4);
    make_archive(dir.path() / "a.h5", q, Compression{-1});
    const ArchiveReader a(dir.path() / "a.h5");
    const WaveletMeta meta{qlift::Scheme::linear, 2, 3000};
    // The parts' values: any unit quaternions of their shapes (rows 750 coarse, 1500, 750 details).
    const QuatArray<T> coarse = random_unit<T>(750, 5, 5), d1 = random_unit<T>(1500, 5, 6), d2 = random_unit<T>(750, 5, 7);
    {
        ArchiveWriter w(dir.path() / "w.h5", true);
        w.set_raw_allocation(true);
        w.copy_clip(a, "c", true);
        w.create_wavelet("c", meta, 5, precision_of<T>());
        const RawRows rc = w.raw_rows("c", "wavelet/coarse"), r1 = w.raw_rows("c", "wavelet/detail_1"),
                      r2 = w.raw_rows("c", "wavelet/detail_2");
        ASSERT_TRUE(rc.valid() && r1.valid() && r2.valid());
        write_raw_rows(rc, 0, coarse);
        write_raw_rows(r1, 0, rows_of(d1, 0, 700));
        write_raw_rows(r1, 700, rows_of(d1, 700, 800));
        write_raw_rows(r2, 0, d2);
        w.commit();
    }
    const WaveletArrays<T> got = ArchiveReader(dir.path() / "w.h5").wavelet<T>("c");
    EXPECT_EQ(got.coarse.data, coarse.data);
    ASSERT_EQ(got.details.size(), 2u);
    EXPECT_EQ(got.details[0].data, d1.data);
    EXPECT_EQ(got.details[1].data, d2.data);
}

TEST(RawRows, FilteredOrUnallocatedLayoutsAreNotRaw) {
    const qlift::testing::TempDir dir("raw_rows");
    const QuatArray<double> q = random_unit<double>(3000, 5, 8);
    make_archive(dir.path() / "d.h5", q, Compression{1});
    make_archive(dir.path() / "n.h5", q, Compression{-1});
    const ArchiveReader d(dir.path() / "d.h5");
    EXPECT_FALSE(d.raw_rotations("c").valid());  // shuffle + deflate: decoded by read_rotation_chunks
    {
        ArchiveWriter w(dir.path() / "x.h5", true);
        w.copy_clip(d, "c", true, true);
        w.create_rotations_like(d, "c", Compression{1}, 0);
        EXPECT_FALSE(w.raw_rows("c", "rotations").valid());  // deflated: written through HDF5
    }
    {
        // Raw allocation off: the chunks of a new unfiltered dataset are not allocated yet.
        ArchiveWriter w(dir.path() / "y.h5", true);
        const ArchiveReader n(dir.path() / "n.h5");
        w.copy_clip(n, "c", true, true);
        w.create_rotations_like(n, "c", Compression{-1}, 0);
        EXPECT_FALSE(w.raw_rows("c", "rotations").valid());
    }
    // An archive opened from an image in memory has no file to read raw from.
    std::ifstream f(dir.path() / "n.h5", std::ios::binary);
    const std::vector<char> bytes{std::istreambuf_iterator<char>(f), {}};
    const ArchiveReader image = ArchiveReader::from_image(bytes.data(), bytes.size(), (dir.path() / "image.h5").string());
    EXPECT_FALSE(image.raw_rotations("c").valid());
}

}  // namespace
