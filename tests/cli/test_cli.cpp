// The qlift executable end to end: the main commands on real data, and every bad input
// giving a non-zero exit, one clear line, and no output file. Fixtures with broken contents
// are written with raw HDF5 calls, independently of io/archive.cpp.

#include <fcntl.h>
#include <hdf5.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "io/archive.hpp"
#include "tests/fixtures/arch_names.hpp"
#include "tests/fixtures/cli_testing.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace fs = std::filesystem;

namespace {

const std::string data_dir = QLIFT_TEST_DATA_DIR;

using Result = qlift::testing::CliResult;
using qlift::testing::slurp;

class Cli : public qlift::testing::CliFixture {
protected:
    // qlift (QLIFT_CLI_PATH) with `args` under a resource limit (CliFixture::limited).
    Result qlift_limited(const std::string& args, int resource, rlim_t limit, bool ignore_xfsz = false) const {
        return limited(std::string(QLIFT_CLI_PATH) + " " + args, resource, limit, ignore_xfsz, QLIFT_CLI_EMULATED);
    }

    // An archive with one clip 'c' of `frames` identity rotations of `joints` joints, float32,
    // chunked (1024 frames) with shuffle + deflate as qlift writes them: every chunk is the first
    // one's bytes, written raw, so that a clip of gigabytes takes a few megabytes and no time.
    void identity_archive(const fs::path& p, hsize_t frames, hsize_t joints) {
        raw_archive(p, {}, H5T_IEEE_F32LE, {});
        const hid_t f = H5Fopen(p.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
        const hid_t c = H5Gopen2(f, "clips/c", H5P_DEFAULT);
        const hsize_t dims[3] = {frames, joints, 4}, chunk[3] = {1024, joints, 4};
        const hid_t sp = H5Screate_simple(3, dims, nullptr);
        const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
        H5Pset_chunk(dcpl, 3, chunk);
        H5Pset_shuffle(dcpl);
        H5Pset_deflate(dcpl, 1);
        const hid_t d = H5Dcreate2(c, "rotations", H5T_IEEE_F32LE, sp, H5P_DEFAULT, dcpl, H5P_DEFAULT);
        const std::vector<double> one = identities(std::size_t(1024 * joints));
        const hid_t mem = H5Screate_simple(3, chunk, nullptr);
        const hsize_t start[3] = {0, 0, 0};
        H5Sselect_hyperslab(sp, H5S_SELECT_SET, start, nullptr, chunk, nullptr);
        H5Dwrite(d, H5T_NATIVE_DOUBLE, mem, sp, H5P_DEFAULT, one.data());
        H5Sclose(mem);
        hsize_t size = 0;
        H5Dget_chunk_storage_size(d, start, &size);
        std::vector<unsigned char> bytes(size);
        uint32_t mask = 0;
        H5Dread_chunk(d, H5P_DEFAULT, start, &mask, bytes.data());
        for (hsize_t first = 1024; first < frames; first += 1024) {
            const hsize_t at[3] = {first, 0, 0};
            H5Dwrite_chunk(d, H5P_DEFAULT, mask, at, bytes.size(), bytes.data());
        }
        H5Dclose(d);
        H5Pclose(dcpl);
        H5Sclose(sp);
        H5Gclose(c);
        H5Fclose(f);
    }

    std::string imported(const std::string& bvh = "louise.bvh", const std::string& extra = "") {
        const std::string out = path(fs::path(bvh).stem().string() + ".h5").string();
        const Result r = qlift("import " + data_dir + "/" + bvh + " " + out + " " + extra);
        EXPECT_EQ(r.status, 0) << r.err;
        return out;
    }

    // A hand-built archive: /clips/c with `rotations` of the given shape, type and values.
    void raw_archive(const fs::path& p, const std::vector<hsize_t>& dims, hid_t type, const std::vector<double>& values,
                     bool format = true, bool frame_rate = true) {
        const hid_t f = H5Fcreate(p.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
        if (format) {
            const hid_t st = H5Tcopy(H5T_C_S1);
            H5Tset_size(st, 5);
            const hid_t sp = H5Screate(H5S_SCALAR);
            const hid_t a = H5Acreate2(f, "format", st, sp, H5P_DEFAULT, H5P_DEFAULT);
            H5Awrite(a, st, "qlift");
            H5Aclose(a);
            const int version = 1;
            const hid_t v = H5Acreate2(f, "format_version", H5T_STD_I32LE, sp, H5P_DEFAULT, H5P_DEFAULT);
            H5Awrite(v, H5T_NATIVE_INT, &version);
            H5Aclose(v);
            H5Sclose(sp);
            H5Tclose(st);
        }
        const hid_t clips = H5Gcreate2(f, "clips", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        const hid_t c = H5Gcreate2(clips, "c", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        if (frame_rate) {
            const double rate = 100;
            const hid_t sp = H5Screate(H5S_SCALAR);
            const hid_t a = H5Acreate2(c, "frame_rate", H5T_IEEE_F64LE, sp, H5P_DEFAULT, H5P_DEFAULT);
            H5Awrite(a, H5T_NATIVE_DOUBLE, &rate);
            H5Aclose(a);
            H5Sclose(sp);
        }
        if (!dims.empty()) {
            const hid_t sp = H5Screate_simple(int(dims.size()), dims.data(), nullptr);
            const hid_t d = H5Dcreate2(c, "rotations", type, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
            H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
            H5Dclose(d);
            H5Sclose(sp);
        }
        H5Gclose(c);
        H5Gclose(clips);
        H5Fclose(f);
    }

    static std::vector<double> identities(std::size_t n) {
        std::vector<double> v(n * 4, 0.0);
        for (std::size_t i = 0; i < n; ++i) v[4 * i] = 1;
        return v;
    }

    // Runs a failing command: non-zero exit, one line on stderr containing every phrase, no OUT.
    void expect_refused(const std::string& args, const fs::path& out, std::initializer_list<std::string> phrases) {
        const Result r = qlift(args);
        EXPECT_NE(r.status, 0) << args;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
        for (const auto& p : phrases) EXPECT_NE(r.err.find(p), std::string::npos) << "missing '" << p << "' in: " << r.err;
        EXPECT_FALSE(fs::exists(out)) << out;
    }

};

TEST_F(Cli, ImportDenoiseInfoOnRealData) {
    const std::string a = imported();
    const Result info = qlift("info " + a);
    ASSERT_EQ(info.status, 0) << info.err;
    EXPECT_NE(info.out.find("louise"), std::string::npos);
    EXPECT_NE(info.out.find("2998"), std::string::npos);
    EXPECT_NE(info.out.find("float32"), std::string::npos);

    const Result d = qlift("denoise " + a + " " + path("clean.h5").string() + " --scheme linear --levels 4 --zero 2");
    ASSERT_EQ(d.status, 0) << d.err;
    EXPECT_EQ(strays({"louise.h5", "clean.h5"}), std::vector<std::string>{});
    const qlift::io::ArchiveReader in(a), out(path("clean.h5"));
    const auto before = in.rotations<float>("louise"), after = out.rotations<float>("louise");
    ASSERT_EQ(after.data.size(), before.data.size());
    // Denoising changes the motion a little, and not at all where K = 0.
    double worst = 0, mean = 0;
    for (std::size_t i = 0; i < before.data.size(); i += 4) {
        const qlift::Quat<double> p{before.data[i], before.data[i + 1], before.data[i + 2], before.data[i + 3]},
            q{after.data[i], after.data[i + 1], after.data[i + 2], after.data[i + 3]};
        const double d = qlift::testing::rotation_distance(p, q);
        worst = std::max(worst, d);
        mean += d / double(before.data.size() / 4);
    }
    EXPECT_GT(worst, 1e-3);
    EXPECT_LT(mean, 0.02);  // about a degree: small on average, as smoothing should be
    // Everything else of the clip is carried through.
    EXPECT_EQ(out.info("louise").frame_rate, in.info("louise").frame_rate);
}

TEST_F(Cli, DecomposeReconstructRoundTripInBothPrecisions) {
    for (const std::string precision : {"float", "double"}) {
        const std::string a = path("cmu_" + precision + ".h5").string();
        ASSERT_EQ(qlift("import " + data_dir + "/cmu_131_03.bvh " + a + " --precision " + precision).status, 0);
        for (const std::string scheme : {"haar", "linear"}) {
            const std::string w = path("w.h5").string(), r = path("r.h5").string();
            Result run = qlift("decompose " + a + " " + w + " --scheme " + scheme + " --levels 6 --force");
            ASSERT_EQ(run.status, 0) << run.err;
            const Result info = qlift("info " + w);
            EXPECT_NE(info.out.find(scheme + ", 6 levels"), std::string::npos) << info.out;
            run = qlift("reconstruct " + w + " " + r + " --force");
            ASSERT_EQ(run.status, 0) << run.err;
            const qlift::io::ArchiveReader in(a), out(r);
            EXPECT_FALSE(out.info("cmu_131_03").wavelet);
            const auto p = in.rotations<double>("cmu_131_03"), q = out.rotations<double>("cmu_131_03");
            double worst = 0;
            for (std::size_t i = 0; i < p.data.size(); i += 4)
                worst = std::max(worst, qlift::testing::rotation_distance(
                                            qlift::Quat<double>{p.data[i], p.data[i + 1], p.data[i + 2], p.data[i + 3]},
                                            qlift::Quat<double>{q.data[i], q.data[i + 1], q.data[i + 2], q.data[i + 3]}));
            EXPECT_LE(worst, precision == "float" ? 2e-5 : 1e-12) << precision << " " << scheme;
        }
    }
}

TEST_F(Cli, DenoiseWithZeroLevelsReturnsTheInput) {
    const std::string a = imported("cmu_131_03.bvh", "--precision double");
    ASSERT_EQ(qlift("denoise " + a + " " + path("same.h5").string() + " --levels 5 --zero 0").status, 0);
    const auto p = qlift::io::ArchiveReader(a).rotations<double>("cmu_131_03");
    const auto q = qlift::io::ArchiveReader(path("same.h5")).rotations<double>("cmu_131_03");
    for (std::size_t i = 0; i < p.data.size(); ++i) ASSERT_NEAR(p.data[i], q.data[i], 1e-13);
}

TEST_F(Cli, ThreadsDoNotChangeTheBitsAndArchIsSelectable) {
    const std::string a = imported("cmu_131_03.bvh");
    const std::string one = path("one.h5").string(), two = path("two.h5").string(), ref = path("ref.h5").string();
    ASSERT_EQ(qlift("denoise " + a + " " + one + " --levels 5 --zero 2 --threads 1").status, 0);
    ASSERT_EQ(qlift("denoise " + a + " " + two + " --levels 5 --zero 2 --threads 2").status, 0);
    ASSERT_EQ(qlift("denoise " + a + " " + ref + " --levels 5 --zero 2 --arch scalar").status, 0);
    const auto p = qlift::io::ArchiveReader(one).rotations<float>("cmu_131_03");
    const auto q = qlift::io::ArchiveReader(two).rotations<float>("cmu_131_03");
    const auto r = qlift::io::ArchiveReader(ref).rotations<float>("cmu_131_03");
    EXPECT_EQ(p.data, q.data);
    double worst = 0;
    for (std::size_t i = 0; i < p.data.size(); ++i) worst = std::max(worst, std::abs(double(p.data[i]) - r.data[i]));
    EXPECT_LE(worst, 1e-5);  // the SIMD path against the scalar reference, float, 5 levels
    expect_refused("denoise " + a + " " + path("o.h5").string() + " --levels 2 --zero 1 --arch sve", path("o.h5"),
                   {"unknown --arch 'sve'"});
}

TEST_F(Cli, ImportExportImportReproducesRotationsAndPositions) {
    const std::string a = path("both.h5").string();
    ASSERT_EQ(qlift("import --precision double " + data_dir + "/louise.bvh " + data_dir + "/cmu_131_03.bvh " + a).status, 0);
    const Result e = qlift("export " + a + " " + path("out").string());
    ASSERT_EQ(e.status, 0) << e.err;
    EXPECT_TRUE(fs::exists(path("out/louise.bvh")) && fs::exists(path("out/cmu_131_03.bvh")));
    const std::string b = path("again.h5").string();
    ASSERT_EQ(qlift("import --precision double " + path("out").string() + " " + b).status, 0);
    const qlift::io::ArchiveReader first(a), second(b);
    for (const std::string clip : {"louise", "cmu_131_03"}) {
        const auto p = first.rotations<double>(clip), q = second.rotations<double>(clip);
        ASSERT_EQ(p.data.size(), q.data.size());
        double worst = 0;
        for (std::size_t i = 0; i < p.data.size(); i += 4)
            worst = std::max(worst, qlift::testing::rotation_distance(
                                        qlift::Quat<double>{p.data[i], p.data[i + 1], p.data[i + 2], p.data[i + 3]},
                                        qlift::Quat<double>{q.data[i], q.data[i + 1], q.data[i + 2], q.data[i + 3]}));
        EXPECT_LE(worst, 1e-6) << clip;
        EXPECT_EQ(first.read_dataset<double>(clip, "translations"), second.read_dataset<double>(clip, "translations")) << clip;
        EXPECT_EQ(first.read_strings(clip, "channels"), second.read_strings(clip, "channels")) << clip;
    }
    // Existing files are kept without --force.
    expect_refused("export " + a + " " + path("out").string(), path("none"), {"cmu_131_03.bvh", "exists (use --force"});
}

TEST_F(Cli, HelpTeaches) {
    const Result r = qlift("--help");
    EXPECT_EQ(r.status, 0);
    for (const char* word : {"import", "info", "decompose", "reconstruct", "denoise", "export", "resample", "features",
                             "--force", "COMMAND --help", "Exit status", "64 a usage error"})
        EXPECT_NE(r.out.find(word), std::string::npos) << word;
    // Each command's help ends with an example of it, and shows the defaults of its options.
    for (const std::string command :
         {"import", "info", "decompose", "reconstruct", "denoise", "export", "resample", "features"}) {
        const Result h = qlift(command + " --help");
        EXPECT_EQ(h.status, 0) << command;
        EXPECT_NE(h.out.find("Example:\n  qlift " + command + " "), std::string::npos) << h.out;
    }
    const Result d = qlift("denoise --help");
    // (denoise's --levels is required only with --zero: thresholds pick their own levels)
    for (const char* shown : {"--scheme TEXT=linear", "--threads INT:0..1024=0", "--levels INT:1..64", "IN TEXT REQUIRED"})
        EXPECT_NE(d.out.find(shown), std::string::npos) << shown << " in:\n" << d.out;
    EXPECT_NE(qlift("decompose --help").out.find("--levels INT:1..64 REQUIRED"), std::string::npos);
    EXPECT_NE(d.out.find("--block-frames"), std::string::npos);
    EXPECT_NE(d.out.find("=0"), std::string::npos);
}

TEST_F(Cli, MissingInputFile) {
    expect_refused("denoise " + path("nope.h5").string() + " " + path("o.h5").string() + " --levels 2 --zero 1", path("o.h5"),
                   {"nope.h5", "no such file"});
}

TEST_F(Cli, NotAnArchive) {
    std::ofstream(path("text.h5")) << "hello\n";
    expect_refused("info " + path("text.h5").string(), path("none"), {"text.h5", "not an HDF5 file"});
    raw_archive(path("plain.h5"), {4, 1, 4}, H5T_IEEE_F64LE, identities(4), /*format=*/false);
    expect_refused("decompose " + path("plain.h5").string() + " " + path("o.h5").string() + " --levels 1", path("o.h5"),
                   {"plain.h5", "not a qlift archive"});
}

TEST_F(Cli, MissingOrMisshapedRotations) {
    raw_archive(path("none.h5"), {}, H5T_IEEE_F64LE, {});
    expect_refused("denoise " + path("none.h5").string() + " " + path("o.h5").string() + " --levels 1 --zero 1", path("o.h5"),
                   {"none.h5", "clip 'c'", "rotations"});
    raw_archive(path("three.h5"), {4, 1, 3}, H5T_IEEE_F64LE, std::vector<double>(12, 0.5));
    expect_refused("decompose " + path("three.h5").string() + " " + path("o.h5").string() + " --levels 1", path("o.h5"),
                   {"three.h5", "clip 'c'", "rotations", "[4, 1, 3]"});
    raw_archive(path("ints.h5"), {4, 1, 4}, H5T_STD_I32LE, identities(4));
    expect_refused("decompose " + path("ints.h5").string() + " " + path("o.h5").string() + " --levels 1", path("o.h5"),
                   {"ints.h5", "clip 'c'", "rotations"});
    raw_archive(path("norate.h5"), {4, 1, 4}, H5T_IEEE_F64LE, identities(4), true, /*frame_rate=*/false);
    expect_refused("decompose " + path("norate.h5").string() + " " + path("o.h5").string() + " --levels 1", path("o.h5"),
                   {"norate.h5", "clip 'c'", "frame_rate"});
}

TEST_F(Cli, NonFiniteOrNonUnitQuaternions) {
    auto v = identities(8);
    v[4 * 5 + 2] = std::nan("");
    raw_archive(path("nan.h5"), {8, 1, 4}, H5T_IEEE_F64LE, v);
    expect_refused("denoise " + path("nan.h5").string() + " " + path("o.h5").string() + " --levels 2 --zero 1", path("o.h5"),
                   {"nan.h5", "clip 'c'", "rotations", "frame 5"});
    v = identities(8);
    v[4 * 3] = 1.25;
    raw_archive(path("big.h5"), {8, 1, 4}, H5T_IEEE_F32LE, v);
    expect_refused("decompose " + path("big.h5").string() + " " + path("o.h5").string() + " --levels 2", path("o.h5"),
                   {"big.h5", "clip 'c'", "rotations", "frame 3", "norm"});
    // --renormalize accepts it, counts it, and the output is unit.
    const Result r = qlift("denoise " + path("big.h5").string() + " " + path("o.h5").string() + " --levels 2 --zero 1 --renormalize");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("1 off-unit quaternions renormalized"), std::string::npos) << r.out;
    const auto q = qlift::io::ArchiveReader(path("o.h5")).rotations<float>("c");
    for (std::size_t i = 0; i < q.data.size(); i += 4)
        EXPECT_NEAR(std::sqrt(q.data[i] * q.data[i] + q.data[i + 1] * q.data[i + 1] + q.data[i + 2] * q.data[i + 2] +
                              q.data[i + 3] * q.data[i + 3]),
                    1.0, 1e-6);
}

// Long clips in frame blocks (--block-frames): bitwise what one piece gives, for every command,
// both schemes and any thread count; the blocks are reported as they are done.
TEST_F(Cli, LongClipsInFrameBlocksGiveTheSameBits) {
    const std::string a = path("both.h5").string();
    ASSERT_EQ(qlift("import " + data_dir + "/louise.bvh " + data_dir + "/cmu_131_03.bvh " + a + " --precision double").status, 0);
    const qlift::io::ArchiveReader in(a);
    for (const std::string scheme : {"haar", "linear"}) {
        SCOPED_TRACE(scheme);
        const std::string whole = path("whole.h5").string(), parts = path("parts.h5").string();
        const std::string opts = " --scheme " + scheme + " --levels 5 --force";
        ASSERT_EQ(qlift("denoise " + a + " " + whole + opts + " --zero 3").status, 0);
        for (const std::string threads : {"1", "2"}) {
            const Result r = qlift("denoise " + a + " " + parts + opts + " --zero 3 --block-frames 200 --threads " + threads);
            ASSERT_EQ(r.status, 0) << r.err;
            EXPECT_NE(r.err.find("cmu_131_03: frames 0 to 224"), std::string::npos) << r.err;  // 200 rounded up to 2^5
            const qlift::io::ArchiveReader w(whole), p(parts);
            for (const std::string clip : {"louise", "cmu_131_03"})
                EXPECT_EQ(w.rotations<double>(clip).data, p.rotations<double>(clip).data) << clip << ", threads " << threads;
        }
        ASSERT_EQ(qlift("decompose " + a + " " + whole + opts).status, 0);
        ASSERT_EQ(qlift("decompose " + a + " " + parts + opts + " --block-frames 100").status, 0);
        {
            const qlift::io::ArchiveReader w(whole), p(parts);
            for (const std::string clip : {"louise", "cmu_131_03"}) {
                const auto x = w.wavelet<double>(clip), y = p.wavelet<double>(clip);
                EXPECT_EQ(qlift::scheme_name(y.meta.scheme), scheme);
                EXPECT_EQ(y.meta.levels, 5);
                EXPECT_EQ(y.meta.frames, in.info(clip).frames);
                EXPECT_EQ(x.coarse.data, y.coarse.data) << clip;
                ASSERT_EQ(y.details.size(), 5u);
                for (std::size_t j = 0; j < 5; ++j) EXPECT_EQ(x.details[j].data, y.details[j].data) << clip << " level " << j + 1;
            }
        }
        const std::string back_whole = path("back_whole.h5").string(), back_parts = path("back_parts.h5").string();
        ASSERT_EQ(qlift("reconstruct " + whole + " " + back_whole + " --force").status, 0);
        ASSERT_EQ(qlift("reconstruct " + whole + " " + back_parts + " --force --block-frames 64").status, 0);
        const qlift::io::ArchiveReader w(back_whole), p(back_parts);
        for (const std::string clip : {"louise", "cmu_131_03"}) {
            EXPECT_EQ(w.rotations<double>(clip).data, p.rotations<double>(clip).data) << clip;
            EXPECT_FALSE(p.info(clip).wavelet);
        }
    }
}

// Blocks that hold whole stored chunks (cmu_131_03 in double: chunks of 384 frames) are encoded
// by qlift on the compute threads, the others by HDF5: both give the bits of one piece.
TEST_F(Cli, FrameBlocksOfWholeChunksGiveTheSameBits) {
    const std::string a = imported("cmu_131_03.bvh", "--precision double");
    for (const std::string scheme : {"haar", "linear"}) {
        const std::string opts = " --scheme " + scheme + " --levels 4 --force";
        ASSERT_EQ(qlift("denoise " + a + " " + path("whole.h5").string() + opts + " --zero 2").status, 0);
        for (const std::string block : {"384", "300"}) {  // 300 < one chunk: blocks of 304 frames, through HDF5
            const Result r = qlift("denoise " + a + " " + path("parts.h5").string() + opts + " --zero 2 --block-frames " + block);
            ASSERT_EQ(r.status, 0) << r.err;
            EXPECT_NE(r.err.find("cmu_131_03: frames 0 to " + std::string(block == "384" ? "384" : "304")), std::string::npos) << r.err;
            EXPECT_EQ(qlift::io::ArchiveReader(path("whole.h5")).rotations<double>("cmu_131_03").data,
                      qlift::io::ArchiveReader(path("parts.h5")).rotations<double>("cmu_131_03").data)
                << scheme << ", block " << block;
        }
        ASSERT_EQ(qlift("decompose " + a + " " + path("w.h5").string() + opts).status, 0);
        ASSERT_EQ(qlift("reconstruct " + path("w.h5").string() + " " + path("r1.h5").string() + " --force").status, 0);
        ASSERT_EQ(qlift("reconstruct " + path("w.h5").string() + " " + path("r2.h5").string() + " --force --block-frames 528").status, 0);
        EXPECT_EQ(qlift::io::ArchiveReader(path("r1.h5")).rotations<double>("cmu_131_03").data,
                  qlift::io::ArchiveReader(path("r2.h5")).rotations<double>("cmu_131_03").data)
            << scheme;
    }
}

// In blocks, a bad value is reported at its frame in the clip, and off-unit quaternions in the
// context frames that two blocks share are counted once.
TEST_F(Cli, FrameBlocksReportClipFramesAndCountOnce) {
    std::vector<double> v = identities(1000);
    for (std::size_t f : {10u, 63u, 64u, 65u, 500u}) v[4 * f] = 1.01;  // around the block edge at 64
    raw_archive(path("off.h5"), {1000, 1, 4}, H5T_IEEE_F64LE, v);
    const Result r = qlift("denoise " + path("off.h5").string() + " " + path("o.h5").string() +
                           " --scheme linear --levels 3 --zero 1 --renormalize --block-frames 64");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("; 5 off-unit quaternions renormalized"), std::string::npos) << r.out;
    v[4 * 700 + 1] = std::nan("");
    raw_archive(path("nan.h5"), {1000, 1, 4}, H5T_IEEE_F64LE, v);
    // The blocks done before it are reported first: the error is the last line.
    const Result bad = qlift("denoise " + path("nan.h5").string() + " " + path("n.h5").string() +
                             " --levels 3 --zero 1 --renormalize --block-frames 64");
    EXPECT_NE(bad.status, 0);
    const std::string last = bad.err.substr(bad.err.rfind('\n', bad.err.size() - 2) + 1);
    EXPECT_EQ(last.rfind("qlift: error: " + path("nan.h5").string() + ": clip 'c', dataset 'rotations': non-finite value at frame 700, joint 0", 0), 0u) << bad.err;
    EXPECT_FALSE(fs::exists(path("n.h5")));
    EXPECT_EQ(strays({"off.h5", "o.h5", "nan.h5"}), std::vector<std::string>{});
}

// Files that crash Debian's HDF5 1.10 or loop it forever (found by fuzz_archive): every one
// ends with one line naming the file, status 1 and no output, within seconds. Not in a
// sanitizer build, where the sanitizer reports the fault instead (cli/main.cpp).
TEST_F(Cli, FilesThatBreakHdf5EndWithOneLineNotACrashOrAHang) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "sanitizer build: faults are the sanitizer's to report";
#else
    ::setenv("QLIFT_HDF5_STALL_SECONDS", "1", 1);
    const fs::path known = fs::path(data_dir).parent_path() / "fuzz" / "hdf5-known";
    int files = 0;
    for (const auto& e : fs::directory_iterator(known)) {
        if (e.path().extension() != ".h5") continue;
        ++files;
        const std::string f = e.path().string();
        for (const std::string& command : {"info " + f, "denoise " + f + " " + path("o.h5").string() + " --levels 2 --zero 1"}) {
            const auto start = std::chrono::steady_clock::now();
            const Result r = qlift(command);
            const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            EXPECT_EQ(r.status, 1) << command << "\n" << r.err;
            EXPECT_EQ(r.err.rfind("qlift: error: " + f + ": ", 0), 0u) << r.err;
            EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
            // A hang, not a slow run: under qemu-user (QLIFT_CLI_EMULATED) qlift runs many times slower.
            EXPECT_LT(seconds, QLIFT_CLI_EMULATED ? 200 : 20) << command;
            EXPECT_EQ(strays({}), std::vector<std::string>{}) << command;
        }
    }
    EXPECT_EQ(files, 9);
    ::unsetenv("QLIFT_HDF5_STALL_SECONDS");
#endif
}

// A long clip exported in blocks of frames (Euler angles continued across each block's edge) is
// the same file byte for byte.
TEST_F(Cli, ExportInFrameBlocksWritesTheSameFile) {
    const std::string a = path("both.h5").string();
    ASSERT_EQ(qlift("import " + data_dir + "/louise.bvh " + data_dir + "/cmu_131_03.bvh " + a).status, 0);
    ASSERT_EQ(qlift("export " + a + " " + path("whole").string()).status, 0);
    const Result r = qlift("export " + a + " " + path("blocks").string() + " --block-frames 250");
    ASSERT_EQ(r.status, 0) << r.err;
    for (const std::string clip : {"louise", "cmu_131_03"}) {
        const std::string whole = slurp(path("whole") / (clip + ".bvh")), blocks = slurp(path("blocks") / (clip + ".bvh"));
        EXPECT_GT(whole.size(), 100000u);
        EXPECT_TRUE(whole == blocks) << clip;
    }
    EXPECT_EQ(strays({"both.h5", "whole", "blocks"}), std::vector<std::string>{});
}

// Not enough room for the output: refused before any work, from the input's size (a sparse
// copy of an archive that claims 15 TB), with the output's folder and both sizes named.
TEST_F(Cli, AnOutputThatCannotFitIsRefusedBeforeStarting) {
    const std::string a = imported();
    const fs::path big = path("big.h5");
    fs::copy_file(a, big);
    fs::resize_file(big, std::uintmax_t(15) << 40);  // a hole: no disk used
    expect_refused("denoise " + big.string() + " " + path("o.h5").string() + " --levels 2 --zero 1", path("o.h5"),
                   {path("o.h5").string() + ": its folder has", "GB free, and this output needs about", "GB"});
    EXPECT_EQ(strays({"louise.h5", "big.h5"}), std::vector<std::string>{});
}

// A write that fails midway (here: a file-size limit, as a full disk would) can crash Debian's
// HDF5 inside H5Ocopy: the run still ends with status 1, an error as its last line naming the
// output, and neither the output nor a temporary (a file, or export's staging folder) left behind. With SIGXFSZ at its default
// disposition (what `ulimit -f` gives a process) the signal ends the run; ignored, the write
// fails with EFBIG and HDF5 sees the error.
TEST_F(Cli, AWriteThatFailsMidwayLeavesNothingBehind) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "sanitizer build: faults are the sanitizer's to report";
#else
    const std::string a = imported("cmu_131_03.bvh", "--precision double");
    for (const bool ignore_xfsz : {false, true})
        for (const std::string& command : {"denoise " + a + " " + path("o.h5").string() + " --levels 3 --zero 1",
                                          "decompose " + a + " " + path("o.h5").string() + " --levels 3",
                                          "export " + a + " " + path("o.h5").string()}) {  // a folder of BVH files
            SCOPED_TRACE(command + (ignore_xfsz ? ", SIGXFSZ ignored" : ", SIGXFSZ default"));
            const Result r = qlift_limited(command, RLIMIT_FSIZE, 64 * 1024, ignore_xfsz);
            EXPECT_EQ(r.status, 1) << r.err;
            const std::string last = r.err.substr(r.err.rfind('\n', r.err.size() - 2) + 1);
            EXPECT_EQ(last.rfind("qlift: error: ", 0), 0u) << r.err;
            EXPECT_NE(last.find("o.h5"), std::string::npos) << r.err;
            if (!ignore_xfsz) {
                EXPECT_NE(last.find("file-size limit"), std::string::npos) << r.err;
            }
            EXPECT_EQ(strays({"cmu_131_03.h5"}), std::vector<std::string>{});
        }
#endif
}

TEST_F(Cli, AbsurdSizeInAHeaderIsRefusedNotAllocated) {
    // A chunked dataset declaring 10^11 frames with no chunk written: a few KB on disk.
    raw_archive(path("huge.h5"), {}, H5T_IEEE_F32LE, {});
    const hid_t f = H5Fopen(path("huge.h5").c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    const hid_t c = H5Gopen2(f, "clips/c", H5P_DEFAULT);
    const hsize_t dims[3] = {100000000000ull, 31, 4}, chunk[3] = {1024, 31, 4};
    const hid_t sp = H5Screate_simple(3, dims, nullptr);
    const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(dcpl, 3, chunk);
    H5Dclose(H5Dcreate2(c, "rotations", H5T_IEEE_F32LE, sp, H5P_DEFAULT, dcpl, H5P_DEFAULT));
    H5Pclose(dcpl);
    H5Sclose(sp);
    H5Gclose(c);
    H5Fclose(f);
    // Such a clip would be processed in frame blocks, so its size alone is no reason to refuse it:
    // the chunks it lacks are, before anything is read, by every command.
    expect_refused("denoise " + path("huge.h5").string() + " " + path("o.h5").string() + " --levels 2 --zero 1", path("o.h5"),
                   {"huge.h5", "clip 'c'", "rotations", "only 0 of its 97656250 chunks are written"});
    const Result info = qlift("info " + path("huge.h5").string());
    EXPECT_EQ(info.status, 1);
    EXPECT_NE(info.err.find("only 0 of its 97656250 chunks are written"), std::string::npos) << info.err;
}

// A float type of the right size but not IEEE 754 (another exponent position; made by fuzzing):
// HDF5 converts it differently for a whole read and a range read, so it is refused.
TEST_F(Cli, NonIeeeFloatRotationsAreRefused) {
    const hid_t t = H5Tcopy(H5T_IEEE_F64LE);
    H5Tset_fields(t, 63, 56, 7, 0, 56);
    raw_archive(path("odd.h5"), {8, 1, 4}, t, identities(8));
    H5Tclose(t);
    expect_refused("info " + path("odd.h5").string(), path("o.h5"),
                   {"odd.h5", "clip 'c', dataset 'rotations'", "expected IEEE 754 float32 or float64, found a 64-bit float"});
}

TEST_F(Cli, ChunkedRotationsWithUnwrittenChunksAreRefused) {
    // [5000, 2, 4] in chunks of 1000 frames, only the first chunk written: the header declares
    // more than the file holds.
    raw_archive(path("sparse.h5"), {}, H5T_IEEE_F32LE, {});
    const hid_t f = H5Fopen(path("sparse.h5").c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    const hid_t c = H5Gopen2(f, "clips/c", H5P_DEFAULT);
    const hsize_t dims[3] = {5000, 2, 4}, chunk[3] = {1000, 2, 4}, start[3] = {0, 0, 0};
    const hid_t sp = H5Screate_simple(3, dims, nullptr);
    const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(dcpl, 3, chunk);
    const hid_t d = H5Dcreate2(c, "rotations", H5T_IEEE_F32LE, sp, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    const std::vector<double> first = identities(1000 * 2);
    const hid_t mem = H5Screate_simple(3, chunk, nullptr);
    H5Sselect_hyperslab(sp, H5S_SELECT_SET, start, nullptr, chunk, nullptr);
    H5Dwrite(d, H5T_NATIVE_DOUBLE, mem, sp, H5P_DEFAULT, first.data());
    H5Sclose(mem);
    H5Dclose(d);
    H5Pclose(dcpl);
    H5Sclose(sp);
    H5Gclose(c);
    H5Fclose(f);
    const qlift::io::ArchiveReader a(path("sparse.h5"));
    try {
        (void)a.rotations<float>("c");
        FAIL() << "expected an ArchiveError";
    } catch (const qlift::io::ArchiveError& e) {
        EXPECT_NE(std::string(e.what()).find("only 1 of its 5 chunks are written"), std::string::npos) << e.what();
    }
    expect_refused("denoise " + path("sparse.h5").string() + " " + path("o.h5").string() + " --levels 2 --zero 1", path("o.h5"),
                   {"sparse.h5", "clip 'c'", "rotations", "only 1 of its 5 chunks are written"});
}

TEST_F(Cli, TooManyLevelsUnknownSchemeUnknownClip) {
    const std::string a = imported();
    expect_refused("decompose " + a + " " + path("o.h5").string() + " --levels 13", path("o.h5"),
                   {"louise.h5", "clip 'louise'", "allowed 1 to 12"});
    expect_refused("denoise " + a + " " + path("o.h5").string() + " --levels 3 --zero 4", path("o.h5"),
                   {"--zero 4 must be between 0 and --levels 3"});  // known before any clip is read
    expect_refused("decompose " + a + " " + path("o.h5").string() + " --levels 2 --scheme cubic", path("o.h5"),
                   {"unknown scheme 'cubic'", "haar or linear"});
    expect_refused("decompose " + a + " " + path("o.h5").string() + " --levels 2 --clip walk", path("o.h5"),
                   {"louise.h5", "no clip 'walk'", "louise"});
    expect_refused("reconstruct " + a + " " + path("o.h5").string(), path("o.h5"), {"louise.h5", "clip 'louise'", "no wavelet"});
}

// Memory running out is reported like any other error: one line naming what ran out (the
// operation, the clip, the file, the blocks' shape) and what to change, status 1, no output.
// The clip is 1,000,000 frames x 31 joints (496 MB of float rotations) in one block, under a
// 512 MB address-space limit, which is plenty for a small clip.
TEST_F(Cli, OutOfMemoryNamesTheClipAndWhatToChange) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
    GTEST_SKIP() << "sanitizer build: the sanitizer's shadow memory does not fit an address-space limit";
#else
    const rlim_t limit = rlim_t(512) << 20;
    const std::string small = imported();
    const Result fine = qlift_limited("denoise " + small + " " + path("small.h5").string() + " --levels 3 --zero 1", RLIMIT_AS, limit);
    ASSERT_EQ(fine.status, 0) << fine.err;
    identity_archive(path("big.h5"), 1000000, 31);
    const std::string big = path("big.h5").string(), out = path("o.h5").string();
    for (const std::string op : {"denoise", "decompose"}) {
        const std::string verb = op == "denoise" ? "denoising" : "decomposing";
        const Result r = qlift_limited(op + " " + big + " " + out + " --levels 3" + (op == "denoise" ? " --zero 1" : "") +
                                           " --block-frames 1000000",
                                       RLIMIT_AS, limit);
        EXPECT_EQ(r.status, 1) << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
        EXPECT_EQ(r.err.rfind("qlift: error: out of memory while " + verb + " clip 'c' of " + big +
                                  " (blocks of 1000000 frames x 31 joints); try a smaller --block-frames or --threads 1\n",
                              0),
                  0u)
            << r.err;
        EXPECT_EQ(strays({"louise.h5", "small.h5", "big.h5"}), std::vector<std::string>{}) << op;
    }
    // resample and features read and compute a clip whole: the line names the file, the clip and
    // its size; fewer threads are suggested only where other clips' work could be in flight.
    for (const std::string op : {"resample", "features"}) {
        const std::string verb = op == "resample" ? "resampling" : "computing the features of";
        const std::string args = op == "resample" ? " " + out + " --rate 30" : " " + path("f.csv").string() + " --frame local";
        Result r = qlift_limited(op + " " + big + args + " --threads 2", RLIMIT_AS, limit);
        EXPECT_EQ(r.status, 1) << r.err;
        EXPECT_EQ(r.err, "qlift: error: out of memory while " + verb + " " + big + ": clip 'c' (1000000 frames x 31 joints)\n");
        EXPECT_EQ(strays({"louise.h5", "small.h5", "big.h5"}), std::vector<std::string>{}) << op;
    }
    {  // two clips on two threads: both may be in memory at once
        const hid_t f = H5Fopen(big.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
        ASSERT_GE(H5Ocopy(f, "clips/c", f, "clips/d", H5P_DEFAULT, H5P_DEFAULT), 0);
        H5Fclose(f);
        const Result r = qlift_limited("resample " + big + " " + out + " --rate 30 --threads 2", RLIMIT_AS, limit);
        EXPECT_EQ(r.status, 1) << r.err;
        EXPECT_EQ(r.err.rfind("qlift: error: out of memory while resampling " + big + ": clip '", 0), 0u) << r.err;
        EXPECT_NE(r.err.find(" (1000000 frames x 31 joints); try --threads 1\n"), std::string::npos) << r.err;
        EXPECT_EQ(strays({"louise.h5", "small.h5", "big.h5"}), std::vector<std::string>{});
    }
#endif
}

// A clip's name is hostile input too: one with a newline, terminal escapes and 10,000 characters
// reaches every command's progress lines, summaries, info's table and error lines escaped and
// cut, each line one line of printable text shorter than 1 kB.
TEST_F(Cli, HostileClipNamesAreEscapedAndCut) {
    const std::string a = imported("cmu_131_03.bvh");
    const std::string name = "a\nb\x1b]0;owned\x07\x1b[2J" + std::string(10000, 'n');
    {
        const hid_t f = H5Fopen(a.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
        ASSERT_GE(f, 0);
        ASSERT_GE(H5Lmove(f, "clips/cmu_131_03", f, ("clips/" + name).c_str(), H5P_DEFAULT, H5P_DEFAULT), 0);
        H5Fclose(f);
    }
    const std::string o = path("o.h5").string();
    ASSERT_EQ(qlift("decompose " + a + " " + path("dec.h5").string() + " --levels 2").status, 0);
    struct Case {
        std::string args;
        int status;
    };
    for (const Case& c : std::vector<Case>{
             {"info " + a, 0},
             {"decompose " + a + " " + o + " --force --levels 2", 0},
             {"decompose " + a + " " + o + " --force --levels 2 --block-frames 300", 0},
             {"reconstruct " + path("dec.h5").string() + " " + o + " --force", 0},
             {"denoise " + a + " " + o + " --force", 0},
             {"denoise " + a + " " + o + " --force --levels 20 --zero 1", 1},
             {"resample " + a + " " + o + " --force --rate 30", 0},
             {"features " + a + " " + path("f.csv").string() + " --force", 0},
             {"features " + a + " " + path("f.csv").string() + " --force --window 100", 1},
             {"export " + a + " " + path("bvh").string(), 1},
             {"reconstruct " + a + " " + o + " --force", 1},
         }) {
        const Result r = qlift(c.args);
        EXPECT_EQ(r.status, c.status) << c.args << "\n" << r.err.substr(0, 2000);
        for (const std::string* text : {&r.out, &r.err}) {
            EXPECT_EQ(text->find("a\nb"), std::string::npos) << c.args;
            EXPECT_EQ(text->find('\x1b'), std::string::npos) << c.args;
            EXPECT_EQ(text->find('\x07'), std::string::npos) << c.args;
            std::istringstream lines(*text);
            for (std::string line; std::getline(lines, line);) EXPECT_LT(line.size(), 1024u) << c.args << ": " << line.substr(0, 200);
        }
        if (c.status != 0) {
            EXPECT_NE(r.err.find("a\\nb\\x1b]0;owned\\x07"), std::string::npos) << c.args << ": " << r.err.substr(0, 300);
        }
    }
}

// A frame rate so small that BVH's Frame Time (1 / rate) is infinite: export refuses the clip
// with one line naming the file, the clip and the rate, and writes nothing.
TEST_F(Cli, ExportOfASubnormalRateNamesFileAndClip) {
    const std::string a = imported();
    {
        const hid_t f = H5Fopen(a.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
        const hid_t g = H5Gopen2(f, "clips/louise", H5P_DEFAULT);
        const hid_t attr = H5Aopen(g, "frame_rate", H5P_DEFAULT);
        ASSERT_GE(attr, 0);
        const double rate = 1e-310;
        ASSERT_GE(H5Awrite(attr, H5T_NATIVE_DOUBLE, &rate), 0);
        H5Aclose(attr), H5Gclose(g), H5Fclose(f);
    }
    const Result r = qlift("export " + a + " " + path("bvh").string());
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_EQ(r.err, "qlift: error: " + a + ": clip 'louise': frame_rate 1e-310 Hz has no finite BVH Frame Time (1 / rate)\n");
    EXPECT_FALSE(fs::exists(path("bvh")));
}

// Mistakes on the command line are refused before any work, in one line that names the option,
// what was given and what is expected, with one exit status for all of them (64, EX_USAGE).
TEST_F(Cli, UsageErrorsSayWhatIsExpected) {
    const std::string a = imported(), o = path("o.h5").string();
    struct Case {
        std::string args, expected;
    };
    for (const Case& c : std::vector<Case>{
             {"decompose " + a + " " + o + " --levels 0", "--levels: 0 is out of range; expected 1 to 64"},
             {"decompose " + a + " " + o + " --levels 65", "--levels: 65 is out of range; expected 1 to 64"},
             {"decompose " + a + " " + o + " --levels two", "--levels: 'two' is not a whole number; expected 1 to 64"},
             {"denoise " + a + " " + o + " --levels 3 --zero -1", "--zero: -1 is out of range; expected 0 to 64"},
             {"denoise " + a + " " + o + " --levels 3 --zero 1 --threads -2", "--threads: -2 is out of range; expected 0 to 1024"},
             {"denoise " + a + " " + o + " --levels 3 --zero 1 --block-frames -5", "--block-frames: -5 is out of range; expected 0 or more"},
             {"export " + a + " " + path("x").string() + " --block-frames 1.5", "--block-frames: '1.5' is not a whole number; expected 0 or more"},
             {"import " + data_dir + "/louise.bvh " + o + " --threads 100000", "--threads: 100000 is out of range; expected 0 to 1024"},
             {"decompose " + a + " " + o + " --levels 2 --clip louise --clip louise", "--clip louise: given twice"},
             {"info " + a + " --clip louise --clip louise", "--clip louise: given twice"},
             {"resample " + a + " " + o + " --rate 30 --clip louise --clip louise", "--clip louise: given twice"},
             {"denoise " + a + " " + o + " --levels 2 --zero 3", "--zero 3 must be between 0 and --levels 2"},
             {"denoise " + a + " " + o + " --levels 1 --shifts 3", "--shifts 3 must be between 1 and 2^levels = 2"},
             {"denoise " + a + " " + o + " --arch sve", std::string("unknown --arch 'sve' (expected ") + qlift::testing::arch_choices_text + ")"},
             {"decompose " + a + " " + o + " --levels 2 --arch sve", "unknown --arch 'sve'"},
             {"resample " + a + " " + o + " --rate 30 --arch sve", "unknown --arch 'sve'"},
             {"features " + a + " " + path("f.csv").string() + " --arch sve", "unknown --arch 'sve'"},
             {"denoise " + a + " " + o + " --tau nan", "--tau: 'nan' is not a number; expected degrees >= 0"},
             {"denoise " + a + " " + o + " --tau inf", "--tau: 'inf' is not a number; expected degrees >= 0"},
             {"denoise " + a + " " + o + " --tau -1", "--tau: -1 is out of range; expected degrees >= 0"},
             {"features " + a + " " + path("f.csv").string() + " --clip louise --clip louise", "--clip louise: given twice"},
             {"export " + a + " " + path("x").string() + " --clip louise --clip louise", "--clip louise: given twice"},
             {"decompose " + a + " " + o, "--levels is required"},
             {"denose " + a + " " + o, "unknown command 'denose'; expected import, info, decompose, reconstruct, denoise, edit, export, resample, features, compress, decompress, repack or verify"},
             {"denoise " + a + " " + o + " --levels 2 --zero 1 --frobnicate", "--frobnicate"},
         }) {
        const Result r = qlift(c.args);
        EXPECT_EQ(r.status, 64) << c.args << "\n" << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
        EXPECT_EQ(r.err.rfind("qlift: error: ", 0), 0u) << r.err;
        EXPECT_NE(r.err.find(c.expected), std::string::npos) << "missing '" << c.expected << "' in: " << r.err;
        EXPECT_LT(r.err.size(), 220u) << r.err;  // the longest: the unknown command, with the 13 there are
        EXPECT_EQ(strays({"louise.h5"}), std::vector<std::string>{}) << c.args;
    }
    // --help is not an error.
    EXPECT_EQ(qlift("denoise --help").status, 0);
}

TEST_F(Cli, ExistingOutputIsKeptWithoutForce) {
    const std::string a = imported();
    std::ofstream(path("keep.h5")) << "precious";
    const Result r = qlift("denoise " + a + " " + path("keep.h5").string() + " --levels 2 --zero 1");
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.err.find("--force"), std::string::npos) << r.err;
    EXPECT_EQ(slurp(path("keep.h5")), "precious");
    EXPECT_EQ(qlift("denoise " + a + " " + path("keep.h5").string() + " --levels 2 --zero 1 --force").status, 1);
    EXPECT_EQ(slurp(path("keep.h5")), "precious");  // not an archive: never replaced, even with --force
    EXPECT_EQ(strays({"louise.h5", "keep.h5"}), std::vector<std::string>{});
}

TEST_F(Cli, MalformedBvhIsRefusedWithLineAndNoArchiveUnderStrict) {
    std::string text = slurp(data_dir + "/louise.bvh");
    // Truncate the motion section mid-way: the file promises 2998 frames.
    text.resize(text.size() / 2);
    text.resize(text.rfind('\n') + 1);
    std::ofstream(path("cut.bvh"), std::ios::binary) << text;
    const Result r = qlift("import --strict " + data_dir + "/cmu_131_03.bvh " + path("cut.bvh").string() + " " + path("o.h5").string());
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.err.find("cut.bvh:"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(path("o.h5")));
    EXPECT_EQ(strays({"cut.bvh"}), std::vector<std::string>{});
}

TEST_F(Cli, BatchImportOfFoldersSkipsABadFileAndSaysSo) {
    // captures/a/walk.bvh, captures/b/walk.bvh (same stem, two subjects), captures/b/bad.bvh.
    fs::create_directories(path("captures/a"));
    fs::create_directories(path("captures/b"));
    fs::copy_file(data_dir + "/cmu_131_03.bvh", path("captures/a/walk.bvh"));
    fs::copy_file(data_dir + "/louise.bvh", path("captures/b/walk.BVH"));
    std::string text = slurp(data_dir + "/cmu_131_03.bvh");
    const std::size_t at = text.find("Zrotation");
    text.replace(at, 9, "Qrotation");
    std::ofstream(path("captures/b/bad.bvh"), std::ios::binary) << text;
    std::ofstream(path("captures/notes.txt")) << "not a capture";
    const Result r = qlift("import " + path("captures").string() + " " + path("all.h5").string());
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("bad.bvh:"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("unknown channel 'Qrotation'"), std::string::npos) << r.err;
    EXPECT_NE(r.out.find("imported 2 clips"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("skipped 1 bad file"), std::string::npos) << r.out;
    const qlift::io::ArchiveReader a(path("all.h5"));
    EXPECT_EQ(a.clips(), (std::vector<std::string>{"a_walk", "b_walk"}));
    EXPECT_EQ(a.info("a_walk").frames, 1102u);
    EXPECT_EQ(a.info("b_walk").frames, 2998u);
    // Every file bad: nothing to write, status 1, no archive.
    const Result none = qlift("import " + path("captures/b/bad.bvh").string() + " " + path("none.h5").string());
    EXPECT_EQ(none.status, 1);
    EXPECT_FALSE(fs::exists(path("none.h5")));
}

TEST_F(Cli, ImportIsTheSameForAnyThreadCount) {
    const std::string files = data_dir + "/cmu_131_03.bvh " + data_dir + "/louise.bvh ";
    ASSERT_EQ(qlift("import --threads 1 " + files + path("one.h5").string()).status, 0);
    ASSERT_EQ(qlift("import --threads 2 " + files + path("two.h5").string()).status, 0);
    const qlift::io::ArchiveReader one(path("one.h5")), two(path("two.h5"));
    ASSERT_EQ(one.clips(), two.clips());
    for (const auto& c : one.clips()) EXPECT_EQ(one.rotations<float>(c).data, two.rotations<float>(c).data) << c;
}

TEST_F(Cli, InterruptedRunLeavesTheDestinationAsItWasAndNoTemporary) {
    // A folder of 400 captures (links to one file) keeps the import busy for a few seconds.
    fs::create_directories(path("many"));
    for (int i = 0; i < 400; ++i) fs::create_symlink(data_dir + "/cmu_131_03.bvh", path("many/take" + std::to_string(i) + ".bvh"));
    for (int sig : {SIGINT, SIGTERM}) {
        raw_archive(path("dest.h5"), {1, 1, 4}, H5T_IEEE_F64LE, {1, 0, 0, 0});  // --force replaces only archives
        const pid_t pid = spawn_quietly({"import", path("many").string(), path("dest.h5").string(), "--force"});
        ASSERT_GT(pid, 0);
        // Wait until the temporary exists and has grown: the process is mid-write.
        const bool writing = wait_for_temporary("dest.h5", 1000000, 2000);
        ASSERT_TRUE(writing) << "the import never started writing";
        ASSERT_EQ(::kill(pid, sig), 0);
        int status = 0;
        ASSERT_EQ(::waitpid(pid, &status, 0), pid);
        EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == sig) << "status " << status;
        EXPECT_EQ(qlift::io::ArchiveReader(path("dest.h5")).clips(), std::vector<std::string>{"c"});
        EXPECT_EQ(strays({"dest.h5", "many"}), std::vector<std::string>{}) << "signal " << sig;
    }
}

}  // namespace
