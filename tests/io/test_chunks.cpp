// Direct chunk writing (io/chunks.hpp): chunks shuffled and deflated by qlift must read back
// through HDF5's own filters exactly as written, for both precisions and an edge chunk.

#include <unistd.h>

#include <cmath>
#include <algorithm>
#include <bit>
#include <cstdint>
#include <type_traits>
#include <vector>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "io/archive.hpp"
#include "io/chunks.hpp"
#include "io/compression.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace fs = std::filesystem;
using namespace qlift::io;

namespace {

template <class T>
QuatArray<T> random_unit(std::size_t frames, std::size_t joints, unsigned seed) {
    return qlift::testing::random_unit_array<T>(frames, joints, seed);  // tests/fixtures/quat_testing.hpp
}

template <class T>
class DirectChunks : public ::testing::Test {};
using Precisions = ::testing::Types<float, double>;
TYPED_TEST_SUITE(DirectChunks, Precisions);

TYPED_TEST(DirectChunks, ReadBackThroughHdf5Filters) {
    using T = TypeParam;
    const fs::path dir = fs::temp_directory_path() / ("qlift_chunks_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const Precision p = sizeof(T) == 4 ? Precision::f32 : Precision::f64;
    // 5000 frames x 7 joints: chunked and compressed by the writer, with a partial last chunk.
    const QuatArray<T> original = random_unit<T>(5000, 7, 1), replacement = random_unit<T>(5000, 7, 2);
    {
        ArchiveWriter w(dir / "a.h5", true);
        w.set_quaternion_compression(Compression{1});
        w.create_clip("c", 100);
        w.write_rotations("c", original, p);
        w.commit();
    }
    const ArchiveReader a(dir / "a.h5");
    const ChunkLayout layout = a.rotations_layout("c");
    ASSERT_TRUE(layout.direct);
    EXPECT_TRUE(layout.shuffle);
    EXPECT_EQ(layout.deflate_level, 1);
    EXPECT_EQ(layout.element_size, sizeof(T));
    EXPECT_NE(5000 % layout.chunk_rows, 0u) << "the test wants an edge chunk";
    // Chunks HDF5 compressed, decoded by qlift.
    EXPECT_EQ(decode_chunks<T>(layout, a.read_rotation_chunks("c")).data, original.data);
    const auto chunks = encode_chunks(layout, replacement);
    EXPECT_EQ(chunks.size(), (5000 + layout.chunk_rows - 1) / layout.chunk_rows);
    {
        ArchiveWriter w(dir / "b.h5", true);
        w.copy_clip(a, "c", false);
        w.write_chunks("c", "rotations", layout, chunks);
        w.commit();
    }
    // Chunks qlift compressed, decoded by HDF5 and by qlift.
    const ArchiveReader b(dir / "b.h5");
    EXPECT_EQ(b.rotations<T>("c").data, replacement.data);
    EXPECT_EQ(decode_chunks<T>(layout, b.read_rotation_chunks("c")).data, replacement.data);
    // A damaged chunk is an error, not garbage.
    auto damaged = b.read_rotation_chunks("c");
    damaged[1].bytes.resize(damaged[1].bytes.size() / 2);
    EXPECT_THROW(decode_chunks<T>(layout, damaged), std::runtime_error);
    fs::remove_all(dir);
}

// Frame blocks: a range of rows decodes from the chunks that hold it, and a block of whole
// chunks encodes to the very chunks the whole array encodes to.
TEST(DirectChunks, RangesOfRows) {
    const QuatArray<double> q = random_unit<double>(10, 3, 4);
    ChunkLayout l;
    l.direct = true, l.rows = 10, l.joints = 3, l.chunk_rows = 4, l.element_size = 8, l.shuffle = true, l.deflate_level = 1;
    const auto all = encode_chunks(l, q);
    const std::size_t row = 3 * 4;
    for (std::size_t first = 0; first <= 10; ++first)
        for (std::size_t count = 0; first + count <= 10; ++count) {
            const std::vector<EncodedChunk> some(all.begin() + std::ptrdiff_t(first / 4),
                                                 all.begin() + std::ptrdiff_t(count ? (first + count + 3) / 4 : first / 4));
            const QuatArray<double> part = decode_chunks<double>(l, some, first, count);
            ASSERT_EQ(part.frames, count);
            EXPECT_TRUE(std::equal(part.data.begin(), part.data.end(), q.data.begin() + std::ptrdiff_t(first * row)))
                << first << " + " << count;
        }
    EXPECT_THROW(decode_chunks<double>(l, {all[0]}, 2, 4), std::runtime_error);  // row 4 and 5 not covered
    EXPECT_THROW(decode_chunks<double>(l, all, 8, 3), std::runtime_error);       // beyond the dataset
    for (std::size_t first : {0u, 4u, 8u}) {
        const std::size_t count = first == 8 ? 2 : 4;
        QuatArray<double> block{count, 3, std::vector<double>(q.data.begin() + std::ptrdiff_t(first * row),
                                                              q.data.begin() + std::ptrdiff_t((first + count) * row))};
        const auto mine = encode_chunks(l, block, first);
        ASSERT_EQ(mine.size(), 1u);
        EXPECT_EQ(mine[0].first_row, first);
        EXPECT_EQ(mine[0].bytes, all[first / 4].bytes);
    }
}

// planned_rows_layout must be the layout create_rows_dataset then gives (write_chunks refuses
// any other), for rotations and translations, both precisions and storages, chunked or not;
// chunks encoded for it must read back through HDF5 as the values they were made from.
TEST(DirectChunks, PlannedLayoutIsTheCreatedOne) {
    const fs::path dir = fs::temp_directory_path() / ("qlift_planned_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> value(-100, 100);
    struct Case {
        std::size_t frames, joints;
        bool rotations_chunked, translations_chunked;  // split into chunks: 4096 values or more
    };
    for (const Case k : {Case{5000, 7, true, true}, Case{2998, 18, true, true}, Case{70, 16, true, false},
                         Case{10, 3, false, false}, Case{1, 1, false, false}})
        for (const Precision p : {Precision::f32, Precision::f64})
            for (const int level : {-1, 3}) {
                const std::string what = std::to_string(k.frames) + "x" + std::to_string(k.joints) +
                                         (p == Precision::f32 ? " f32" : " f64") + " level " + std::to_string(level);
                SCOPED_TRACE(what);
                std::vector<double> rot(k.frames * k.joints * 4), tr(k.frames * k.joints * 3);
                for (double& v : rot) v = value(rng);
                for (std::size_t i = 0; i < tr.size(); ++i) tr[i] = i % 5 == 0 ? value(rng) : 0.0;
                const std::vector<float> rot32(rot.begin(), rot.end());
                const fs::path file = dir / "p.h5";
                {
                    ArchiveWriter w(file, true);
                    w.set_quaternion_compression(Compression{level});
                    w.create_clip("c", 100);
                    const ChunkLayout lr = w.planned_rows_layout("rotations", k.frames, k.joints, 4, p);
                    const ChunkLayout lt = w.planned_rows_layout("translations", k.frames, k.joints, 3, Precision::f64);
                    // Every dataset is chunked, for its checksum; a small one is one chunk, not
                    // compressed (docs/archive-format.md#checksums).
                    ASSERT_TRUE(lr.direct);
                    ASSERT_TRUE(lt.direct);
                    EXPECT_TRUE(lr.fletcher32);
                    EXPECT_TRUE(lt.fletcher32);
                    if (!k.rotations_chunked) {
                        EXPECT_EQ(lr.chunk_rows, k.frames);
                    }
                    EXPECT_EQ(lr.deflate_level, k.rotations_chunked ? level : -1);
                    EXPECT_EQ(lr.shuffle, k.rotations_chunked && level >= 0);
                    // translations: shuffle + deflate 1 when split
                    EXPECT_EQ(lt.deflate_level, k.translations_chunked ? 1 : -1);
                    EXPECT_EQ(lt.shuffle, k.translations_chunked);
                    w.create_rows_dataset("c", "rotations", {k.frames, k.joints, 4}, p);
                    w.create_rows_dataset("c", "translations", {k.frames, k.joints, 3}, Precision::f64);
                    if (!lr.direct) w.write_rows("c", "rotations", 0, rot.data(), k.frames);
                    else if (p == Precision::f32) w.write_chunks("c", "rotations", lr, encode_chunks<float>(lr, rot32, 0));
                    else w.write_chunks("c", "rotations", lr, encode_chunks<double>(lr, rot, 0));
                    if (!lt.direct) w.write_rows("c", "translations", 0, tr.data(), k.frames);
                    else w.write_chunks("c", "translations", lt, encode_chunks<double>(lt, tr, 0));
                    // A layout that is not the dataset's is refused, not written.
                    ChunkLayout wrong = lt;
                    wrong.direct = true, wrong.chunk_rows = lt.chunk_rows + 64, wrong.shuffle = false;
                    EXPECT_THROW(w.write_chunks("c", "translations", wrong, {}), ArchiveError);
                    w.commit();
                }
                const ArchiveReader a(file);
                const std::vector<double> want_rot = p == Precision::f32 ? std::vector<double>(rot32.begin(), rot32.end()) : rot;
                EXPECT_EQ(a.read_rows<double>("c", "rotations", 0, k.frames), want_rot);
                EXPECT_EQ(a.read_rows<double>("c", "translations", 0, k.frames), tr);
            }
    fs::remove_all(dir);
}

// Byte k (least significant first) of v's IEEE bits: the file's little-endian order, on any host.
template <class T>
unsigned char le_byte(T v, std::size_t k) {
    using U = std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>;
    return static_cast<unsigned char>(std::bit_cast<U>(v) >> (8 * k));
}

TEST(DirectChunks, UnshuffledAndUncompressedLayoutsEncodeToo) {
    const QuatArray<float> q = random_unit<float>(10, 3, 3);
    ChunkLayout l;
    l.direct = true, l.rows = 10, l.joints = 3, l.chunk_rows = 4, l.element_size = 4;
    const auto raw = encode_chunks(l, q);
    ASSERT_EQ(raw.size(), 3u);
    ASSERT_EQ(raw[2].bytes.size(), 4u * 3 * 4 * 4);  // edge chunk stored full size
    for (std::size_t i = 0; i < 48; ++i)
        for (std::size_t k = 0; k < 4; ++k) ASSERT_EQ(raw[1].bytes[4 * i + k], le_byte(q.data[48 + i], k)) << i << " " << k;
    l.shuffle = true;
    const auto shuffled = encode_chunks(l, q);
    // Byte k of value i lands at k * (values per chunk) + i.
    EXPECT_EQ(shuffled[0].bytes[0 * 48 + 5], le_byte(q.data[5], 0));
    EXPECT_EQ(shuffled[0].bytes[3 * 48 + 7], le_byte(q.data[7], 3));
}

// The chunks qlift encodes and decodes itself hold little-endian values whatever the host's order
// (io/byte_order.hpp): every byte of every layout checked against the values' bits, and bytes
// built from the bits decode to the values. On a little-endian host this holds trivially; under
// qemu-s390x (scripts/cross-test s390x) it is the big-endian check.
TYPED_TEST(DirectChunks, StoredBytesAreLittleEndianOnAnyHost) {
    using T = TypeParam;
    const QuatArray<T> q = random_unit<T>(9, 2, 4);
    ChunkLayout l;
    l.direct = true, l.rows = 9, l.joints = 2, l.chunk_rows = 4, l.element_size = sizeof(T);
    const std::size_t chunk_values = 4 * 2 * 4;
    for (bool shuffle : {false, true}) {
        l.shuffle = shuffle;
        const auto chunks = encode_chunks(l, q);
        ASSERT_EQ(chunks.size(), 3u);
        std::vector<EncodedChunk> built;
        for (std::size_t c = 0; c < chunks.size(); ++c) {
            EncodedChunk e{c * 4, std::vector<unsigned char>(chunk_values * sizeof(T)), 0};
            for (std::size_t i = 0; i < chunk_values; ++i) {
                const std::size_t at = c * chunk_values + i;
                const T v = at < q.data.size() ? q.data[at] : T(0);  // zeros past the end
                for (std::size_t k = 0; k < sizeof(T); ++k)
                    e.bytes[shuffle ? k * chunk_values + i : i * sizeof(T) + k] = le_byte(v, k);
            }
            EXPECT_EQ(chunks[c].bytes, e.bytes) << "chunk " << c << (shuffle ? " shuffled" : "");
            built.push_back(std::move(e));
        }
        EXPECT_EQ(decode_chunks<T>(l, built).data, q.data) << (shuffle ? "shuffled" : "");
    }
}

}  // namespace
