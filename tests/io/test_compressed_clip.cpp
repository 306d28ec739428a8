// Compressed clips in the archive (io/archive.hpp, engine/jobs/compress_archive.hpp): the stream
// read transparently — whole clips, frame ranges, translations, the rotation reader's codec kind —
// equal to the decompressed twin; the round trip within the bound measured by the shell metric
// (io/codec/shell_error.hpp, its own code); the same bytes for any thread count; corrupt streams
// and attributes that disagree with the header refused in one line naming the clip.

#include <cmath>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <hdf5.h>

#include "engine/api/qlift.hpp"
#include "engine/jobs/compress_archive.hpp"
#include "io/archive.hpp"
#include "io/codec/shell_error.hpp"
#include "io/hdf5_handle.hpp"
#include "io/rotation_io.hpp"
#include "tests/fixtures/archive_compare.hpp"
#include "tests/fixtures/raw_hdf5.hpp"
#include "tests/fixtures/temp_dir.hpp"

namespace qlift {
namespace {

using io::h5::Handle;
namespace fs = std::filesystem;

const std::string data_dir = QLIFT_TEST_DATA_DIR;

// The bundled clips imported (float32, as import stores them by default).
void import_bundled(const fs::path& out, Precision p = Precision::f32) {
    ImportJob j;
    j.inputs = {data_dir + "/louise.bvh", data_dir + "/cmu_131_03.bvh"};
    j.out = out;
    j.precision = p;
    import_bvh(j);
}

void compress(const fs::path& in, const fs::path& out, double precision_cm = 0.01, int threads = 0,
              std::size_t block_frames = 0) {
    jobs::CompressRequest r;
    r.in = in, r.out = out;
    r.bound.precision_cm = precision_cm;
    r.threads = threads;
    r.block_frames = block_frames;
    r.overwrite = true;
    jobs::compress_archive(r);
}

void decompress(const fs::path& in, const fs::path& out) {
    jobs::DecompressRequest r;
    r.in = in, r.out = out;
    r.overwrite = true;
    jobs::decompress_archive(r);
}

class CompressedClip : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        dir = new testing::TempDir("compressed");
        import_bundled(*dir / "m.h5");
        compress(*dir / "m.h5", *dir / "c.h5", 0.01, 0, 128);  // short blocks: ranges cross several
        decompress(*dir / "c.h5", *dir / "d.h5");
    }
    static void TearDownTestSuite() { delete dir; }
    static fs::path file(const char* name) { return *dir / name; }
    static inline testing::TempDir* dir = nullptr;
};

TEST_F(CompressedClip, InfoComesFromTheStreamHeader) {
    const io::ArchiveReader c(file("c.h5")), m(file("m.h5"));
    for (const std::string& clip : c.clips()) {
        const io::ClipInfo i = c.info(clip), o = m.info(clip);
        ASSERT_TRUE(i.compressed.has_value()) << clip;
        EXPECT_EQ(i.frames, o.frames);
        EXPECT_EQ(i.joints, o.joints);
        EXPECT_EQ(i.precision, o.precision);
        EXPECT_EQ(i.frame_rate, o.frame_rate);
        EXPECT_FALSE(i.wavelet.has_value());
        EXPECT_EQ(i.compressed->bound.precision_cm, 0.01);
        EXPECT_TRUE(i.compressed->translations);
        EXPECT_EQ(i.compressed->stored_bytes, c.stream(clip)->info().stream_bytes);
        // In even chunks of at most 1 MiB, each with its 4-byte checksum: fewer bytes wasted than
        // there are chunks, besides the checksums.
        const std::size_t chunks = (i.compressed->stored_bytes + (1u << 20) - 1) >> 20;
        EXPECT_GE(c.storage_bytes(clip, "compressed"), i.compressed->stored_bytes + 4 * chunks);
        EXPECT_LT(c.storage_bytes(clip, "compressed"), i.compressed->stored_bytes + 5 * chunks);
        EXPECT_TRUE(c.has_dataset(clip, "rotations"));
        EXPECT_TRUE(c.has_dataset(clip, "translations"));
        EXPECT_TRUE(c.has_dataset(clip, "offsets"));
        EXPECT_FALSE(m.info(clip).compressed.has_value());
        EXPECT_EQ(m.stream(clip), nullptr);
        EXPECT_TRUE(c.rotations_layout(clip).codec);
        EXPECT_FALSE(c.rotations_layout(clip).direct);
        try {
            (void)c.wavelet<float>(clip);
            ADD_FAILURE() << "a compressed clip has no wavelet group";
        } catch (const io::ArchiveError& e) {
            EXPECT_NE(std::string(e.what()).find("compressed clip has no wavelet"), std::string::npos) << e.what();
        }
    }
    // format_version 2 with a compressed clip, 1 without (the decompressed twin, the import).
    for (const auto& [name, version] : {std::pair{"c.h5", 2}, {"d.h5", 1}, {"m.h5", 1}}) {
        Handle f(H5Fopen(file(name).c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
        Handle a(H5Aopen(f.get(), "format_version", H5P_DEFAULT));
        int v = 0;
        ASSERT_GE(H5Aread(a.get(), H5T_NATIVE_INT, &v), 0);
        EXPECT_EQ(v, version) << name;
    }
}

TEST_F(CompressedClip, ReadsEqualTheDecompressedTwin) {
    const io::ArchiveReader c(file("c.h5")), d(file("d.h5"));
    for (const std::string& clip : c.clips()) {
        EXPECT_EQ(c.rotations<float>(clip).data, d.rotations<float>(clip).data) << clip;
        EXPECT_EQ(c.rotations<double>(clip).data, d.rotations<double>(clip).data) << clip;
        std::vector<std::size_t> sc, sd;
        EXPECT_EQ(c.read_dataset<double>(clip, "translations", &sc), d.read_dataset<double>(clip, "translations", &sd));
        EXPECT_EQ(sc, sd);
        EXPECT_EQ(c.read_dataset<float>(clip, "rotations", &sc), d.read_dataset<float>(clip, "rotations", &sd));
        EXPECT_EQ(sc, sd);
        EXPECT_EQ(c.read_strings(clip, "channels"), d.read_strings(clip, "channels"));
    }
    // The twin is an ordinary archive: everything but the stream, with rotations and translations.
    EXPECT_EQ(testing::archive_difference(file("d.h5").string(), file("m.h5").string()).find("only in"),
              std::string::npos);
}

TEST_F(CompressedClip, FrameRangesEqualTheWholeDecode) {
    const io::ArchiveReader c(file("c.h5"));
    for (const std::string& clip : c.clips()) {
        const io::QuatArray<float> whole = c.rotations<float>(clip);
        const std::vector<double> trans = c.read_dataset<double>(clip, "translations");
        const std::size_t J = whole.joints, F = whole.frames;
        const io::RotationReader<float> reader(c, clip);
        EXPECT_EQ(reader.kind(), io::RotationReader<float>::Kind::codec);
        // Ranges in the middle, across block boundaries (blocks of 128), one frame, the last ones.
        for (const auto& [first, count] : {std::pair<std::size_t, std::size_t>{437, 321}, {127, 2}, {250, 1}, {F - 7, 7}}) {
            const std::vector<float> want(whole.data.begin() + long(first * J * 4),
                                          whole.data.begin() + long((first + count) * J * 4));
            EXPECT_EQ(c.rotation_frames<float>(clip, first, count).data, want) << clip << " " << first;
            EXPECT_EQ(reader.fetch(first, count).decode(first, count).data, want) << clip << " " << first;
            const std::vector<double> t(trans.begin() + long(first * J * 3), trans.begin() + long((first + count) * J * 3));
            EXPECT_EQ(c.read_rows<double>(clip, "translations", first, count), t) << clip << " " << first;
            // A range decodes only the bytes of its blocks.
            const auto [begin, end] = c.stream(clip)->bytes_for(first, count);
            EXPECT_LT(end - begin, c.stream(clip)->info().stream_bytes) << clip << " " << first;
        }
        EXPECT_THROW((void)c.rotation_frames<float>(clip, F - 1, 2), io::ArchiveError);
    }
}

// The bound on every joint and frame, by the metric's own code: the shell vertices of the
// decoded clip within precision of the original's. The check is shown able to fail: a decoded
// rotation turned by 0.01 rad is found beyond the bound.
TEST_F(CompressedClip, RoundTripWithinTheShellBound) {
    const io::ArchiveReader m(file("m.h5")), c(file("c.h5"));
    for (const std::string& clip : m.clips()) {
        const io::QuatArray<double> a = m.rotations<double>(clip), b = c.rotations<double>(clip);
        const std::vector<double> ta = m.read_dataset<double>(clip, "translations"),
                                  tb = c.read_dataset<double>(clip, "translations");
        io::codec::Skeleton s;
        for (std::int32_t p : m.read_dataset<std::int32_t>(clip, "parents")) s.parents.push_back(p);
        const std::vector<double> o = m.read_dataset<double>(clip, "offsets");
        for (std::size_t j = 0; j < a.joints; ++j) s.offsets.push_back({o[3 * j], o[3 * j + 1], o[3 * j + 2]});
        s.position_axes = c.stream(clip)->info().position_axes;
        std::vector<double> err(a.frames * a.joints);
        io::codec::shell_errors(s, 3.0, a.frames, a.data.data(), ta.data(), b.data.data(), tb.data(), err.data());
        double worst = 0;
        for (double e : err) worst = std::max(worst, e);
        EXPECT_LE(worst, 0.01) << clip;
        // The negative control: one joint of one frame turned by 0.01 rad about x.
        io::QuatArray<double> bad = b;
        const std::size_t at = (a.frames / 2 * a.joints + 1) * 4;
        const double h = 0.005, w = bad.data[at], x = bad.data[at + 1], y = bad.data[at + 2], z = bad.data[at + 3];
        bad.data[at] = std::cos(h) * w - std::sin(h) * x;
        bad.data[at + 1] = std::cos(h) * x + std::sin(h) * w;
        bad.data[at + 2] = std::cos(h) * y + std::sin(h) * z;
        bad.data[at + 3] = std::cos(h) * z - std::sin(h) * y;
        io::codec::shell_errors(s, 3.0, a.frames, a.data.data(), ta.data(), bad.data.data(), tb.data(), err.data());
        worst = 0;
        for (double e : err) worst = std::max(worst, e);
        EXPECT_GT(worst, 0.01) << clip << ": the check cannot see a breach";
    }
}

TEST(Compress, SameBytesForAnyThreadCount) {
    testing::TempDir dir("compress-threads");
    import_bundled(dir / "m.h5");
    for (int t : {1, 2, 7}) compress(dir / "m.h5", dir / ("c" + std::to_string(t) + ".h5"), 0.01, t, 64);
    const io::ArchiveReader one(dir / "c1.h5");
    for (int t : {2, 7}) {
        const io::ArchiveReader other(dir / ("c" + std::to_string(t) + ".h5"));
        for (const std::string& clip : one.clips()) {
            const std::size_t n = one.stream(clip)->info().stream_bytes;
            ASSERT_EQ(other.stream(clip)->info().stream_bytes, n) << clip << ", " << t << " threads";
            EXPECT_EQ(one.stream_bytes(clip, 0, n), other.stream_bytes(clip, 0, n)) << clip << ", " << t << " threads";
        }
        EXPECT_EQ(testing::archive_difference((dir / "c1.h5").string(), (dir / ("c" + std::to_string(t) + ".h5")).string()), "");
    }
}

// Rewrites bytes [at, at + n) of a clip's stream in place (as damage on disk would).
void damage_stream(const fs::path& file, const std::string& clip, std::size_t at, std::size_t n) {
    Handle f(H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT));
    Handle ds(H5Dopen2(f.get(), ("/clips/" + clip + "/compressed").c_str(), H5P_DEFAULT));
    Handle space(H5Dget_space(ds.get()));
    hsize_t size = 0;
    H5Sget_simple_extent_dims(space.get(), &size, nullptr);
    std::vector<unsigned char> bytes(size);
    ASSERT_GE(H5Dread(ds.get(), H5T_NATIVE_UCHAR, H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data()), 0);
    for (std::size_t i = at; i < at + n && i < size; ++i) bytes[i] ^= 0xA5;
    ASSERT_GE(H5Dwrite(ds.get(), H5T_NATIVE_UCHAR, H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data()), 0);
}

std::string error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const std::exception& e) {
        return e.what();
    }
    return "";
}

TEST(Compress, CorruptStreamIsOneLineNamingTheClip) {
    testing::TempDir dir("compress-corrupt");
    import_bundled(dir / "m.h5");
    compress(dir / "m.h5", dir / "c.h5");
    fs::copy_file(dir / "c.h5", dir / "body.h5");
    fs::copy_file(dir / "c.h5", dir / "head.h5");
    const std::size_t header = io::ArchiveReader(dir / "c.h5").stream("louise")->info().header_bytes;
    const std::size_t size = io::ArchiveReader(dir / "c.h5").stream("louise")->info().stream_bytes;
    damage_stream(dir / "body.h5", "louise", header + (size - header) / 2, 16);
    damage_stream(dir / "head.h5", "louise", 5, 1);
    {
        const io::ArchiveReader r(dir / "body.h5");
        const std::string e = error_of([&] { (void)r.rotations<float>("louise"); });
        EXPECT_NE(e.find("clip 'louise', dataset 'compressed'"), std::string::npos) << e;
        EXPECT_EQ(e.find('\n'), std::string::npos) << e;
        EXPECT_NO_THROW((void)r.rotations<float>("cmu_131_03"));  // the other clip is intact
        const std::string in_job = error_of([&] { decompress(dir / "body.h5", dir / "out.h5"); });
        EXPECT_NE(in_job.find("clip 'louise', dataset 'compressed'"), std::string::npos) << in_job;
        EXPECT_FALSE(fs::exists(dir / "out.h5"));
    }
    const io::ArchiveReader r(dir / "head.h5");
    const std::string e = error_of([&] { (void)r.info("louise"); });
    EXPECT_NE(e.find("clip 'louise', dataset 'compressed'"), std::string::npos) << e;
}

TEST(Compress, AttributeThatDisagreesWithTheHeaderIsNamed) {
    testing::TempDir dir("compress-attr");
    import_bundled(dir / "m.h5");
    compress(dir / "m.h5", dir / "c.h5");
    {
        Handle f(H5Fopen((dir / "c.h5").c_str(), H5F_ACC_RDWR, H5P_DEFAULT));
        Handle ds(H5Dopen2(f.get(), "/clips/louise/compressed", H5P_DEFAULT));
        ASSERT_GE(H5Adelete(ds.get(), "frames"), 0);
        testing::write_num_attr<std::int64_t>(ds.get(), "frames", H5T_STD_I64LE, H5T_NATIVE_INT64, 2999);
    }
    const io::ArchiveReader r(dir / "c.h5");
    const std::string e = error_of([&] { (void)r.info("louise"); });
    EXPECT_NE(e.find("clip 'louise', dataset 'compressed': attribute 'frames' is 2999"), std::string::npos) << e;
    EXPECT_NO_THROW((void)r.info("cmu_131_03"));
}

TEST(Compress, ClipHoldingWhatTheStreamStandsForIsRefused) {
    testing::TempDir dir("compress-shadow");
    import_bundled(dir / "m.h5");
    compress(dir / "m.h5", dir / "c.h5");
    for (const char* name : {"rotations", "translations", "wavelet"}) {
        const fs::path f = dir / (std::string(name) + ".h5");
        fs::copy_file(dir / "c.h5", f);
        {
            Handle h(H5Fopen(f.c_str(), H5F_ACC_RDWR, H5P_DEFAULT));
            Handle g(H5Gopen2(h.get(), "/clips/louise", H5P_DEFAULT));
            if (std::string(name) == "wavelet") {
                Handle w(H5Gcreate2(g.get(), name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
            } else {
                const hsize_t n = 4;
                Handle space(H5Screate_simple(1, &n, nullptr));
                Handle ds(H5Dcreate2(g.get(), name, H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
            }
        }
        const io::ArchiveReader r(f);
        const std::string e = error_of([&] { (void)r.info("louise"); });
        EXPECT_NE(e.find("clip 'louise', dataset 'compressed': the clip also holds '" + std::string(name) + "'"),
                  std::string::npos) << e;
        EXPECT_NO_THROW((void)r.info("cmu_131_03"));
    }
}

TEST(Compress, RefusesWhatItCannotBound) {
    testing::TempDir dir("compress-refuse");
    // A clip without a skeleton: refused under the shell bound (naming max_angle), fine under the angle bound.
    {
        ArchiveOutput out(dir / "bare.h5");
        std::vector<double> q(50 * 2 * 4, 0.0);
        for (std::size_t i = 0; i < q.size(); i += 4) q[i] = 1;
        out.add_clip<double>("bare", QuatView<const double>::contiguous(q.data(), 50, 2), 30.0, Precision::f32);
        out.commit();
    }
    jobs::CompressRequest r;
    r.in = dir / "bare.h5", r.out = dir / "c.h5";
    const std::string e = error_of([&] { jobs::compress_archive(r); });
    EXPECT_NE(e.find("clip 'bare': dataset 'parents' missing"), std::string::npos) << e;
    EXPECT_NE(e.find("max_angle"), std::string::npos) << e;
    EXPECT_FALSE(fs::exists(dir / "c.h5"));
    r.bound.kind = io::codec::Bound::Kind::angle;
    r.bound.max_angle_deg = 0.1;
    jobs::compress_archive(r);
    const io::ArchiveReader c(dir / "c.h5");
    EXPECT_FALSE(c.has_dataset("bare", "translations"));  // it had none: none decoded either
    EXPECT_EQ(c.info("bare").compressed->bound.kind, io::codec::Bound::Kind::angle);
    // Compressing a compressed clip again is refused (its bound would be against decoded values).
    r.in = dir / "c.h5", r.out = dir / "cc.h5";
    EXPECT_NE(error_of([&] { jobs::compress_archive(r); }).find("compressed already"), std::string::npos);
    // Bad bounds are OptionErrors naming the option.
    r.in = dir / "bare.h5";
    for (auto [field, option] : {std::pair{&io::codec::Bound::precision_cm, "precision"}, {&io::codec::Bound::unit_cm, "unit"},
                                 {&io::codec::Bound::shell_cm, "shell"}})
        for (double bad : {0.0, -1.0, std::nan("")}) {
            jobs::CompressRequest b = r;
            b.bound.*field = bad;
            try {
                jobs::compress_archive(b);
                ADD_FAILURE() << option << " " << bad;
            } catch (const OptionError& x) {
                EXPECT_STREQ(option_name(x.option), option);
            }
        }
}

TEST(Compress, CopiesOfCompressedClipsHoldTheirValuesDecoded) {
    testing::TempDir dir("compress-mixed");
    import_bundled(dir / "m.h5");
    jobs::CompressRequest r;
    r.in = dir / "m.h5", r.out = dir / "c.h5", r.clips = {"louise"};
    jobs::compress_archive(r);
    {
        io::ArchiveWriter w(dir / "copy.h5", false);
        const io::ArchiveReader c(dir / "c.h5");
        w.copy_clip_without(c, "louise", {});
        w.commit();
        const io::ArchiveReader copy(dir / "copy.h5");
        EXPECT_FALSE(copy.info("louise").compressed.has_value());
        EXPECT_FALSE(copy.has_dataset("louise", "compressed"));
        EXPECT_EQ(copy.rotations<float>("louise").data, c.rotations<float>("louise").data);
        EXPECT_EQ(copy.read_dataset<double>("louise", "translations"), c.read_dataset<double>("louise", "translations"));
    }
    // A mixed archive (an ordinary clip put beside the compressed one by hand): decompress decodes
    // the one and copies the other as it is.
    {
        Handle src(H5Fopen((dir / "m.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
        Handle dst(H5Fopen((dir / "c.h5").c_str(), H5F_ACC_RDWR, H5P_DEFAULT));
        ASSERT_GE(H5Ocopy(src.get(), "/clips/cmu_131_03", dst.get(), "/clips/cmu_131_03", H5P_DEFAULT, H5P_DEFAULT), 0);
    }
    jobs::DecompressRequest d;
    d.in = dir / "c.h5", d.out = dir / "d.h5";
    const jobs::DecompressResult res = jobs::decompress_archive(d);
    EXPECT_EQ(res.clips, 2u);
    EXPECT_EQ(res.decoded, 1u);
    const io::ArchiveReader m(dir / "m.h5"), out(dir / "d.h5");
    EXPECT_EQ(out.rotations<float>("cmu_131_03").data, m.rotations<float>("cmu_131_03").data);
    EXPECT_EQ(out.rotations_layout("cmu_131_03"), m.rotations_layout("cmu_131_03"));
}

}  // namespace
}  // namespace qlift
