// Raw rows (io/raw_rows.hpp): values written with pwrite at the chunk offsets HDF5 allocated
// must read back through HDF5 exactly as written, and values read with pread must be what
// HDF5 reads; layouts that cannot be moved raw (filtered, in-memory images) are refused, so
// that the jobs fall back to HDF5. The reader and writers of io/rotation_io.hpp choose among
// these paths and HDF5's: each storage kind against HDF5's own reads. The archives are written
// without checksums (ArchiveWriter::set_checksums), as before checksums: the raw path is theirs.

#include <cmath>
#include <cstdint>
#include <cstring>
#include <exception>
#include <mutex>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <hdf5.h>

#include "io/archive.hpp"
#include "io/chunks.hpp"
#include "io/compression.hpp"
#include "io/raw_rows.hpp"
#include "io/rotation_io.hpp"
#include "tests/fixtures/raw_hdf5.hpp"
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
    w.set_checksums(false);  // the raw path is that of archives without checksums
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
        w.set_checksums(false);  // the raw path is that of archives without checksums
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
        w.set_checksums(false);  // the raw path is that of archives without checksums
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
        w.set_checksums(false);  // the raw path is that of archives without checksums
        w.copy_clip(d, "c", true, true);
        w.create_rotations_like(d, "c", Compression{1}, 0);
        EXPECT_FALSE(w.raw_rows("c", "rotations").valid());  // deflated: written through HDF5
    }
    {
        // Raw allocation off: the chunks of a new unfiltered dataset are not allocated yet.
        ArchiveWriter w(dir.path() / "y.h5", true);
        w.set_checksums(false);  // the raw path is that of archives without checksums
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


// ---- the reader and writers of io/rotation_io.hpp ------------------------------------------
// Every storage kind the reader or a writer can choose, against HDF5's own reads (the C library
// directly, not the code under test): the reader must give what H5Dread gives, and what a
// writer stores must read back through H5Dread bit for bit.

namespace seam {

using qlift::io::h5::Handle;

enum class Stored { contiguous, chunked, shuffled, deflated, shuffled_deflated, fletcher32 };
const char* stored_name(Stored s) {
    switch (s) {
    case Stored::contiguous: return "contiguous";
    case Stored::chunked: return "chunked";
    case Stored::shuffled: return "shuffled";
    case Stored::deflated: return "deflated";
    case Stored::shuffled_deflated: return "shuffled+deflated";
    case Stored::fletcher32: return "fletcher32";
    }
    return "?";
}
constexpr Stored kAllStored[] = {Stored::contiguous, Stored::chunked,           Stored::shuffled,
                                 Stored::deflated,   Stored::shuffled_deflated, Stored::fletcher32};
constexpr std::size_t kFrames = 1000, kJoints = 3, kChunkRows = 64;  // 1000 % 64: an edge chunk

template <class T>
hid_t native() {
    return sizeof(T) == 4 ? H5T_NATIVE_FLOAT : H5T_NATIVE_DOUBLE;
}

// A qlift archive made with the HDF5 C library: clip "c", rotations `q` stored as `s`.
template <class S>
void write_stored(const fs::path& path, const QuatArray<S>& q, Stored s) {
    Handle f(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
    ASSERT_TRUE(f.valid());
    qlift::testing::write_string_attr(f.get(), "format", "qlift");
    qlift::testing::write_num_attr<std::int32_t>(f.get(), "format_version", H5T_STD_I32LE, H5T_NATIVE_INT32, 1);
    Handle clips(H5Gcreate2(f.get(), "clips", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    Handle g(H5Gcreate2(clips.get(), "c", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    qlift::testing::write_num_attr<double>(g.get(), "frame_rate", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 100.0);
    const hsize_t dims[3] = {q.frames, q.joints, 4}, chunk[3] = {kChunkRows, q.joints, 4};
    Handle dcpl(H5Pcreate(H5P_DATASET_CREATE));
    if (s != Stored::contiguous) { ASSERT_GE(H5Pset_chunk(dcpl.get(), 3, chunk), 0); }
    if (s == Stored::shuffled || s == Stored::shuffled_deflated) { ASSERT_GE(H5Pset_shuffle(dcpl.get()), 0); }
    if (s == Stored::deflated || s == Stored::shuffled_deflated) { ASSERT_GE(H5Pset_deflate(dcpl.get(), 4), 0); }
    if (s == Stored::fletcher32) { ASSERT_GE(H5Pset_fletcher32(dcpl.get()), 0); }
    Handle space(H5Screate_simple(3, dims, nullptr));
    Handle ds(H5Dcreate2(g.get(), "rotations", sizeof(S) == 4 ? H5T_IEEE_F32LE : H5T_IEEE_F64LE, space.get(),
                         H5P_DEFAULT, dcpl.get(), H5P_DEFAULT));
    ASSERT_TRUE(ds.valid());
    ASSERT_GE(H5Dwrite(ds.get(), native<S>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, q.data.data()), 0);
}

// Rows [first, first + count) of /clips/c/<name>, converted to T by H5Dread.
template <class T>
std::vector<T> hdf5_rows(const fs::path& path, const std::string& name, std::size_t first, std::size_t count) {
    Handle f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
    Handle ds(H5Dopen2(f.get(), ("clips/c/" + name).c_str(), H5P_DEFAULT));
    Handle space(H5Dget_space(ds.get()));
    hsize_t dims[3] = {};
    H5Sget_simple_extent_dims(space.get(), dims, nullptr);
    const hsize_t start[3] = {first, 0, 0}, n[3] = {count, dims[1], dims[2]};
    H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start, nullptr, n, nullptr);
    Handle mem(H5Screate_simple(3, n, nullptr));
    std::vector<T> out(count * dims[1] * dims[2]);
    if (H5Dread(ds.get(), native<T>(), mem.get(), space.get(), H5P_DEFAULT, out.data()) < 0) out.clear();
    return out;
}

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

// The path the reader must choose: raw or chunks only for chunks qlift can move in T's precision.
template <class T, class S>
typename RotationReader<T>::Kind expected_kind(Stored s, bool raw_reads) {
    using K = typename RotationReader<T>::Kind;
    // Chunks with only HDF5's Fletcher-32 qlift decodes and checks itself (io/fletcher32.hpp).
    if (sizeof(S) != sizeof(T) || s == Stored::contiguous) return K::hdf5;
    if (s == Stored::chunked && raw_reads) return K::raw;
    return K::chunks;
}

template <class T, class S>
void reader_gives_hdf5s_values(const fs::path& dir) {
    const QuatArray<S> q = random_unit<S>(kFrames, kJoints, 21);
    for (const Stored s : kAllStored) {
        const fs::path path = dir / (std::string(stored_name(s)) + (sizeof(S) == 4 ? "_f32.h5" : "_f64.h5"));
        write_stored(path, q, s);
        const ArchiveReader a(path);
        for (const bool raw_reads : {true, false}) {
            SCOPED_TRACE(std::string(stored_name(s)) + ", stored " + (sizeof(S) == 4 ? "float32" : "float64") +
                         ", read as " + (sizeof(T) == 4 ? "float" : "double") + (raw_reads ? ", raw reads" : ""));
            const RotationReader<T> r(a, "c", StorageOptions{raw_reads, true});
            EXPECT_EQ(r.kind(), (expected_kind<T, S>(s, raw_reads)));
            // Inside one chunk, across chunk boundaries, the edge chunk, the whole clip.
            for (const auto& [first, count] : std::vector<std::pair<std::size_t, std::size_t>>{
                     {0, 1}, {3, 10}, {kChunkRows - 2, 5}, {100, 300}, {990, 10}, {0, kFrames}}) {
                FetchedRotations<T> f = r.fetch(first, count);
                EXPECT_EQ(f.first(), first);
                EXPECT_EQ(f.count(), count);
                // Decoded on another thread, as the jobs do.
                QuatArray<T> got;
                std::exception_ptr failed;
                // (Copied into the lambda: clang 14 cannot capture a structured binding.)
                std::thread([&, first = first, count = count] {
                    try {
                        got = f.decode(first, count);
                    } catch (...) {
                        failed = std::current_exception();
                    }
                }).join();
                if (failed) std::rethrow_exception(failed);
                EXPECT_EQ(got.frames, count);
                EXPECT_EQ(got.joints, kJoints);
                EXPECT_TRUE(same_bits(got.data, hdf5_rows<T>(path, "rotations", first, count)))
                    << "frames " << first << " + " << count;
            }
        }
    }
}

}  // namespace seam

TYPED_TEST(RawRowsTest, RotationReaderGivesWhatHdf5ReadsForEveryStorage) {
    const qlift::testing::TempDir dir("rotation_reader");
    seam::reader_gives_hdf5s_values<TypeParam, float>(dir.path());
    seam::reader_gives_hdf5s_values<TypeParam, double>(dir.path());
}

// decode() checks the frames it is given (a block's own), not the context around them, as
// ArchiveReader::check_rotations does, on every path.
TYPED_TEST(RawRowsTest, RotationReaderChecksTheBlocksOwnFrames) {
    using T = TypeParam;
    const qlift::testing::TempDir dir("rotation_reader");
    QuatArray<T> q = random_unit<T>(seam::kFrames, seam::kJoints, 22);
    for (int c = 0; c < 4; ++c) q.data[(500 * seam::kJoints + 2) * 4 + std::size_t(c)] *= T(1.01);  // frame 500, joint 2
    for (const seam::Stored s : {seam::Stored::contiguous, seam::Stored::chunked, seam::Stored::shuffled_deflated}) {
        SCOPED_TRACE(seam::stored_name(s));
        const fs::path path = dir.path() / (std::string(seam::stored_name(s)) + ".h5");
        seam::write_stored(path, q, s);
        const ArchiveReader a(path);
        const RotationReader<T> r(a, "c");
        // The window [400, 600) of the block [450, 550): frame 500 is the block's own.
        try {
            (void)r.fetch(400, 200).decode(450, 100);
            ADD_FAILURE() << "an off-unit quaternion was accepted";
        } catch (const ArchiveError& e) {
            const std::string m = e.what();
            EXPECT_NE(m.find(path.string() + ": clip 'c', dataset 'rotations'"), std::string::npos) << m;
            EXPECT_NE(m.find("frame 500, joint 2"), std::string::npos) << m;
        }
        // The block [400, 450) of the same window: frame 500 is context, not checked.
        EXPECT_EQ(r.fetch(400, 200).decode(400, 50).frames, 200u);
        // Accepted and counted (once) when the caller renormalizes.
        std::size_t off_unit = 0;
        EXPECT_EQ(r.fetch(400, 200).decode(450, 100, &off_unit).frames, 200u);
        EXPECT_EQ(off_unit, 1u);
    }
}

namespace seam {

template <class T>
using WKind = typename RowsWriter<T>::Kind;

// Rows of `q` handed to `rw` in uneven pieces, as frame blocks hand them: whole chunks, rows that
// share a chunk with the next piece (one of them a chunk's length, not on a chunk's start), and
// whole chunks to the dataset's end; prepared on another thread, written on this one.
template <class T>
void write_in_pieces(const RowsWriter<T>& rw, const QuatArray<T>& q) {
    for (const auto& [first, count] : std::vector<std::pair<std::size_t, std::size_t>>{
             {0, 2 * kChunkRows}, {2 * kChunkRows, 72}, {200, kChunkRows}, {264, 56}, {5 * kChunkRows, kFrames - 5 * kChunkRows}}) {
        PendingRows<T> p;
        std::thread([&, first = first, count = count] { p = rw.prepare(first, rows_of(q, first, count)); }).join();
        EXPECT_EQ(p.first(), first);
        rw.write(std::move(p));
    }
}

}  // namespace seam

TYPED_TEST(RawRowsTest, RotationWriterStoresWhatHdf5ReadsBack) {
    using T = TypeParam;
    using K = seam::WKind<T>;
    const qlift::testing::TempDir dir("rotation_writer");
    const QuatArray<T> q = random_unit<T>(seam::kFrames, seam::kJoints, 23), fresh = random_unit<T>(seam::kFrames, seam::kJoints, 24);
    seam::write_stored(dir.path() / "in.h5", q, seam::Stored::chunked);
    const ArchiveReader a(dir.path() / "in.h5");
    std::mutex lock;
    for (const int level : {-1, 1, 6})
        for (const std::size_t chunk_rows : {std::size_t(0), seam::kChunkRows})
            for (const bool raw_writes : {true, false}) {
                SCOPED_TRACE("deflate " + std::to_string(level) + ", chunk rows " + std::to_string(chunk_rows) +
                             (raw_writes ? ", raw writes" : ""));
                const fs::path out = dir.path() / "out.h5";
                {
                    ArchiveWriter w(out, true);
                    w.set_checksums(false);  // the raw path is that of archives without checksums
                    w.copy_clip(a, "c", true, true);
                    const RowsWriter<T> rw = create_rotations<T>(w, a, "c", Compression{level}, chunk_rows,
                                                                 StorageOptions{true, raw_writes}, &lock);
                    const K want = chunk_rows == 0 ? K::hdf5 : level < 0 && raw_writes ? K::raw : K::chunks;
                    EXPECT_EQ(rw.kind(), want);
                    EXPECT_TRUE(rw.wants_rows());
                    EXPECT_EQ(rw.layout().deflate_level, level);
                    if (chunk_rows) { EXPECT_EQ(rw.layout().chunk_rows, chunk_rows); }
                    seam::write_in_pieces(rw, fresh);
                    w.commit();
                }
                EXPECT_TRUE(seam::same_bits(seam::hdf5_rows<T>(out, "rotations", 0, seam::kFrames), fresh.data));
            }
}

TYPED_TEST(RawRowsTest, CopiedRotationsAreRewrittenRawOrCopiedByHdf5) {
    using T = TypeParam;
    using K = seam::WKind<T>;
    const qlift::testing::TempDir dir("rotation_writer");
    const QuatArray<T> q = random_unit<T>(seam::kFrames, seam::kJoints, 25);
    for (const seam::Stored s : {seam::Stored::chunked, seam::Stored::shuffled_deflated, seam::Stored::contiguous})
        for (const bool raw_writes : {true, false}) {
            SCOPED_TRACE(std::string(seam::stored_name(s)) + (raw_writes ? ", raw writes" : ""));
            const fs::path in = dir.path() / "in.h5", out = dir.path() / "out.h5";
            seam::write_stored(in, q, s);
            const ArchiveReader a(in);
            {
                ArchiveWriter w(out, true);
                w.set_checksums(false);  // the raw path is that of archives without checksums
                const RowsWriter<T> rw =
                    copy_clip_for_rows<T>(w, a, "c", a.rotations_layout("c"), StorageOptions{true, raw_writes});
                EXPECT_EQ(rw.kind(), s == seam::Stored::chunked && raw_writes ? K::raw : K::none);
                EXPECT_EQ(rw.wants_rows(), rw.kind() != K::none);
                // The values read for the transform, block by block (a pointer into each window).
                for (std::size_t first = 0; first < seam::kFrames; first += 300) {
                    const std::size_t n = std::min<std::size_t>(300, seam::kFrames - first);
                    rw.write(first, q.data.data() + first * seam::kJoints * 4, n);
                }
                w.commit();
            }
            EXPECT_TRUE(seam::same_bits(seam::hdf5_rows<T>(out, "rotations", 0, seam::kFrames), q.data));
        }
}

TYPED_TEST(RawRowsTest, WaveletBandWritersStoreWhatHdf5ReadsBack) {
    using T = TypeParam;
    using K = seam::WKind<T>;
    const qlift::testing::TempDir dir("band_writer");
    const QuatArray<T> q = random_unit<T>(3000, 5, 26);
    make_archive(dir.path() / "a.h5", q, Compression{-1});
    const ArchiveReader a(dir.path() / "a.h5");
    const WaveletMeta meta{qlift::Scheme::haar, 2, 3000};
    const QuatArray<T> coarse = random_unit<T>(750, 5, 27), d1 = random_unit<T>(1500, 5, 28), d2 = random_unit<T>(750, 5, 29);
    std::mutex lock;
    for (const int level : {-1, 3})
        for (const bool raw_writes : {true, false}) {
            SCOPED_TRACE("deflate " + std::to_string(level) + (raw_writes ? ", raw writes" : ""));
            const fs::path out = dir.path() / "w.h5";
            {
                ArchiveWriter w(out, true);
                w.set_checksums(false);  // the raw path is that of archives without checksums
                w.copy_clip(a, "c", true);
                const auto bands = create_wavelet_bands<T>(w, "c", meta, 5, precision_of<T>(), Compression{level},
                                                           StorageOptions{true, raw_writes}, &lock);
                ASSERT_EQ(bands.size(), 3u);
                for (const auto& b : bands) EXPECT_EQ(b.kind(), level < 0 && raw_writes ? K::raw : K::hdf5);
                bands[0].write(0, coarse.data.data(), 750);
                bands[1].write(700, rows_of(d1, 700, 800));
                bands[1].write(0, rows_of(d1, 0, 700));
                bands[2].write(bands[2].prepare(0, QuatArray<T>(d2)));
                w.commit();
            }
            EXPECT_TRUE(seam::same_bits(seam::hdf5_rows<T>(out, "wavelet/coarse", 0, 750), coarse.data));
            EXPECT_TRUE(seam::same_bits(seam::hdf5_rows<T>(out, "wavelet/detail_1", 0, 1500), d1.data));
            EXPECT_TRUE(seam::same_bits(seam::hdf5_rows<T>(out, "wavelet/detail_2", 0, 750), d2.data));
            const WaveletArrays<T> got = ArchiveReader(out).wavelet<T>("c");
            EXPECT_EQ(got.meta.scheme, qlift::Scheme::haar);
        }
}

}  // namespace
