// qlift features writes its table as the rows are computed: the table is the one the whole-table
// writer it replaced wrote (digests of tables made by that writer), the same for any thread count,
// a write that fails (a file-size limit, as a full disk) fails after the first clips instead of
// after all of them, and a run that fails midway (a damaged clip, a signal) leaves nothing behind.
//
// The references are independent of the writer: the digests read the files with raw HDF5 calls
// (every root dataset's and attribute's type, shape and bytes) or as bytes (CSV), and the expected
// digests are those of the tables the qlift before streaming wrote (its binary on the same
// inputs; see kMainCsv below; they hold for an optimized x86-64 build). In every build, the CSV
// table is also checked against the HDF5 table formatted by this file's own CSV formatter.

#include <fcntl.h>
#include <hdf5.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "tests/fixtures/cli_testing.hpp"

namespace fs = std::filesystem;

namespace {

using Result = qlift::testing::CliResult;
using qlift::testing::slurp;
const std::string kData = QLIFT_TEST_DATA_DIR;

// FNV-1a, 64 bits.
struct Digest {
    std::uint64_t h = 1469598103934665603ull;
    void add(const void* p, std::size_t n) {
        const auto* b = static_cast<const unsigned char*>(p);
        for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
    }
    void add(const std::string& s) {
        const std::uint64_t n = s.size();
        add(&n, 8);
        add(s.data(), s.size());
    }
    void add_type(hid_t t) {
        const int c = int(H5Tget_class(t));
        const std::uint64_t size = H5Tis_variable_str(t) > 0 ? 0 : H5Tget_size(t);
        add(&c, sizeof c);
        add(&size, 8);
        if (c == H5T_STRING) {
            const int cset = int(H5Tget_cset(t)), pad = int(H5Tget_strpad(t));
            add(&cset, sizeof cset), add(&pad, sizeof pad);
        } else {
            const int order = int(H5Tget_order(t));
            add(&order, sizeof order);
        }
    }
    void add_shape(hid_t space) {
        hsize_t dims[8] = {};
        const int rank = H5Sget_simple_extent_dims(space, dims, nullptr);
        add(&rank, sizeof rank);
        add(dims, sizeof(hsize_t) * std::size_t(std::max(rank, 0)));
    }
};

// Every root dataset (name, type, shape, stored bytes) and root attribute (name, type, value) of
// an HDF5 file, in name order.
std::uint64_t h5_digest(const fs::path& file) {
    Digest d;
    const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0) return 0;
    std::vector<std::string> names;
    H5Literate(f, H5_INDEX_NAME, H5_ITER_INC, nullptr,
               [](hid_t, const char* name, const H5L_info_t*, void* op) -> herr_t {
                   static_cast<std::vector<std::string>*>(op)->push_back(name);
                   return 0;
               },
               &names);
    for (const auto& n : names) {
        const hid_t ds = H5Dopen2(f, n.c_str(), H5P_DEFAULT);
        const hid_t type = H5Dget_type(ds), space = H5Dget_space(ds);
        d.add(n);
        d.add_type(type);
        d.add_shape(space);
        std::vector<unsigned char> bytes(std::size_t(H5Sget_simple_extent_npoints(space)) * H5Tget_size(type));
        if (!bytes.empty()) H5Dread(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data());
        d.add(bytes.data(), bytes.size());
        H5Sclose(space), H5Tclose(type), H5Dclose(ds);
    }
    const hid_t root = H5Gopen2(f, "/", H5P_DEFAULT);
    const int attrs = H5Aget_num_attrs(root);
    d.add(&attrs, sizeof attrs);
    for (int i = 0; i < attrs; ++i) {
        const hid_t a = H5Aopen_by_idx(root, ".", H5_INDEX_NAME, H5_ITER_INC, hsize_t(i), H5P_DEFAULT, H5P_DEFAULT);
        char name[256] = {};
        H5Aget_name(a, sizeof name, name);
        d.add(name);
        const hid_t type = H5Aget_type(a);
        d.add_type(type);
        if (H5Tis_variable_str(type) > 0) {
            char* s = nullptr;
            H5Aread(a, type, &s);
            d.add(std::string(s ? s : ""));
            H5free_memory(s);
        } else {
            std::vector<unsigned char> bytes(H5Tget_size(type));
            H5Aread(a, type, bytes.data());
            d.add(bytes.data(), bytes.size());
        }
        H5Tclose(type), H5Aclose(a);
    }
    H5Gclose(root);
    H5Fclose(f);
    return d.h;
}

[[maybe_unused]] std::uint64_t file_digest(const fs::path& file) {  // unused where the digests do not hold
    Digest d;
    d.add(slurp(file));
    return d.h;
}

// Fixed-length strings of a 1-D dataset, NUL padding removed.
std::vector<std::string> fixed_strings(hid_t f, const char* name) {
    const hid_t ds = H5Dopen2(f, name, H5P_DEFAULT);
    const hid_t type = H5Dget_type(ds), space = H5Dget_space(ds);
    const std::size_t n = std::size_t(H5Sget_simple_extent_npoints(space)), size = H5Tget_size(type);
    std::vector<char> buf(n * size);
    if (n > 0) H5Dread(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data());
    std::vector<std::string> v;
    for (std::size_t i = 0; i < n; ++i) {
        std::string s(buf.data() + i * size, size);
        v.push_back(s.substr(0, s.find('\0')));
    }
    H5Sclose(space), H5Tclose(type), H5Dclose(ds);
    return v;
}

// The CSV that holds an HDF5 feature table, as docs/command-line.md describes it: "# name: value"
// lines for the parameters (the text ones, then the numbers as %.17g, in the order qlift states
// them), the header row, then one line per row (%.9g). No name here needs quoting.
std::string csv_of(const fs::path& file) {
    const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    std::string out;
    char buf[64];
    for (const char* k : {"qlift_features", "scheme", "resample_method", "frame", "source", "statistics"}) {
        const hid_t a = H5Aopen(f, k, H5P_DEFAULT);
        const hid_t type = H5Aget_type(a);
        std::string v;
        if (H5Tis_variable_str(type) > 0) {
            char* p = nullptr;
            H5Aread(a, type, &p);
            v = p ? p : "";
            H5free_memory(p);
        } else {
            std::vector<char> b(H5Tget_size(type));
            H5Aread(a, type, b.data());
            v.assign(b.data(), b.size());
            v = v.substr(0, v.find('\0'));
        }
        out += std::string("# ") + k + ": " + v + "\n";
        H5Tclose(type), H5Aclose(a);
    }
    for (const char* k : {"rate_hz", "levels", "window_seconds", "hop_seconds"}) {
        if (H5Aexists(f, k) <= 0) continue;
        double v = 0;
        const hid_t a = H5Aopen(f, k, H5P_DEFAULT);
        H5Aread(a, H5T_NATIVE_DOUBLE, &v);
        H5Aclose(a);
        std::snprintf(buf, sizeof buf, "%.17g", v);
        out += std::string("# ") + k + ": " + buf + "\n";
    }
    const std::vector<std::string> columns = fixed_strings(f, "columns"), clips = fixed_strings(f, "clip");
    out += "clip,start_frame,end_frame";
    for (const auto& c : columns) out += "," + c;
    out += "\n";
    const std::size_t rows = clips.size(), cols = columns.size();
    std::vector<float> values(rows * cols);
    std::vector<std::int64_t> start(rows), end(rows);
    const hid_t fd = H5Dopen2(f, "features", H5P_DEFAULT), sd = H5Dopen2(f, "start_frame", H5P_DEFAULT),
                ed = H5Dopen2(f, "end_frame", H5P_DEFAULT);
    H5Dread(fd, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
    H5Dread(sd, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, start.data());
    H5Dread(ed, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, end.data());
    H5Dclose(fd), H5Dclose(sd), H5Dclose(ed), H5Fclose(f);
    for (std::size_t r = 0; r < rows; ++r) {
        out += clips[r] + "," + std::to_string(start[r]) + "," + std::to_string(end[r]);
        for (std::size_t c = 0; c < cols; ++c) {
            std::snprintf(buf, sizeof buf, ",%.9g", double(values[r * cols + c]));
            out += buf;
        }
        out += "\n";
    }
    return out;
}

// The options of the tables below: windows of 6 frames every 2 at 120 Hz (548 rows for a clip of
// cmu_131_03's 1102 frames, crossing the writer's blocks of rows within a clip), local lanes, one
// level: 341 columns.
const std::string kOptions = " --rate 120 --window 0.05 --hop 0.0167 --frame local --levels 1";

class FeaturesStream : public qlift::testing::CliFixture {
protected:
    // in.h5 (made in the test's folder), clips in name order: 'a' (cmu_131_03: 548 rows),
    // 'a_short' (its first 40 frames: 17 rows, which a second thread finishes before 'a') and
    // cmu_131_03 again under a 250-byte name (the clip dataset's names then pass 256 KiB: split
    // into chunks).
    void three_clips() {
        const fs::path bvh = path("bvh");
        fs::create_directories(bvh);
        fs::create_symlink(kData + "/cmu_131_03.bvh", bvh / "a.bvh");
        fs::create_symlink(kData + "/cmu_131_03.bvh", bvh / (std::string(250, 'b') + ".bvh"));
        std::ifstream src(kData + "/cmu_131_03.bvh");
        std::ofstream out(bvh / "a_short.bvh");
        std::string line;
        int motion = -1;
        while (std::getline(src, line)) {
            if (motion < 0 && line.rfind("MOTION", 0) == 0) motion = 0;
            else if (motion == 0 && line.rfind("Frames:", 0) == 0) line = "Frames: 40";
            else if (motion == 0 && line.rfind("Frame Time:", 0) == 0) motion = 1;
            else if (motion >= 1 && motion++ > 40) break;
            out << line << '\n';
        }
        out.close();
        ASSERT_EQ(qlift("import '" + bvh.string() + "/a.bvh' '" + (bvh / (std::string(250, 'b') + ".bvh")).string() + "' '" +
                        (bvh / "a_short.bvh").string() + "' " + path("in.h5").string())
                      .status,
                  0);
    }
    // qlift features in.h5 OUT in the test's folder (the table's "source" parameter is "in.h5").
    Result features(const std::string& out, const std::string& extra, const std::string& options = kOptions) const {
        return qlift::testing::run_captured("cd '" + dir_.string() + "' && " + QLIFT_CLI_PATH + " features in.h5 " + out + options +
                                                " " + extra,
                                            dir_);
    }
    // `args` run from the test's folder under a file-size limit (`ulimit -f`), SIGXFSZ at its
    // default disposition or ignored.
    Result file_size_limited(const std::string& args, rlim_t bytes, bool ignore_xfsz) const {
        return limited("cd '" + dir_.string() + "' && " + QLIFT_CLI_PATH + " " + args, RLIMIT_FSIZE, bytes, ignore_xfsz);
    }
};

// The digests (these functions) of the tables the qlift before streaming wrote (the binary of
// commit 4ab673a, whose writer held the whole table and wrote it at the end; a Release build on
// x86-64) on in.h5 made as three_clips() makes it:
//   cd DIR && qlift features in.h5 f.csv|f.h5 <kOptions> --threads 1 --arch avx2
// The table spans several blocks of the writer's rows, within clips too, and its clip dataset
// (1,113 names of up to 250 bytes) is split into chunks.
[[maybe_unused]] constexpr std::uint64_t kMainCsv = 0xbc30d218eb54933aull, kMainH5 = 0xeb301945e84be534ull;

TEST_F(FeaturesStream, TheTableIsTheOneTheWholeTableWriterWrote) {
    // The features' values depend on the kernels' instruction set and on the compiler's
    // contraction of multiply-adds (an unoptimized build differs): the digests hold for an
    // optimized x86-64 build by GCC running the AVX2 kernels (the AVX-512 ones give the same
    // bits); clang compiles the architecture files without contraction (CMakeLists.txt).
#if !defined(NDEBUG) || !defined(__x86_64__) || defined(__SANITIZE_ADDRESS__) || defined(__clang__)
    GTEST_SKIP() << "the digests are of an optimized x86-64 GCC build's tables";
#else
    if (!__builtin_cpu_supports("avx2") || !__builtin_cpu_supports("fma")) GTEST_SKIP() << "no AVX2 on this CPU";
    three_clips();
    const Result c = features("f.csv", "--threads 1 --arch avx2"), h = features("f.h5", "--threads 1 --arch avx2");
    ASSERT_EQ(c.status, 0) << c.err;
    ASSERT_EQ(h.status, 0) << h.err;
    EXPECT_NE(c.out.find("1113 rows x 341 columns"), std::string::npos) << c.out;
    EXPECT_EQ(file_digest(path("f.csv")), kMainCsv);
    EXPECT_EQ(h5_digest(path("f.h5")), kMainH5);
#endif
}

// In any build: the CSV table is, byte for byte, the HDF5 table's rows and parameters formatted
// as the CSV format says (csv_of below, from raw HDF5 reads), with two threads.
TEST_F(FeaturesStream, TheCsvTableIsTheHdf5TableFormatted) {
    three_clips();
    ASSERT_EQ(features("f.csv", "--threads 2").status, 0);
    ASSERT_EQ(features("f.h5", "--threads 2").status, 0);
    const std::string expected = csv_of(path("f.h5"));
    EXPECT_GT(expected.size(), 1000000u);
    EXPECT_TRUE(slurp(path("f.csv")) == expected);
}

// Windows every 6 frames here (some 370 rows: still more than one block of rows), a third of the work.
TEST_F(FeaturesStream, OneThreadAndTwoWriteTheSameTable) {
    three_clips();
    const std::string options = " --rate 120 --window 0.05 --hop 0.05 --frame local --levels 1";
    for (const char* ext : {".csv", ".h5"}) {
        const std::string one = std::string("one") + ext, two = std::string("two") + ext;
        ASSERT_EQ(features(one, "--threads 1", options).status, 0);
        ASSERT_EQ(features(two, "--threads 2", options).status, 0);
        if (std::string(ext) == ".csv") EXPECT_TRUE(slurp(path(one)) == slurp(path(two)));
        else EXPECT_EQ(h5_digest(path(one)), h5_digest(path(two)));
    }
}

// 20 clips (a whole-table writer writes its first byte after all 20 are computed): under a 64 KiB
// file-size limit the run fails while the first clip's rows are written. Progress lines
// ("[k/20] clip: ...", one per clip whose rows went out) count how far it got.
TEST_F(FeaturesStream, AFullDiskIsFoundAfterTheFirstClips) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "sanitizer build: faults are the sanitizer's to report";
#else
    const fs::path bvh = path("bvh");
    fs::create_directories(bvh);
    for (int i = 0; i < 20; ++i) fs::create_symlink(kData + "/cmu_131_03.bvh", bvh / ("take" + std::to_string(i) + ".bvh"));
    ASSERT_EQ(qlift("import '" + bvh.string() + "' " + path("in.h5").string()).status, 0);
    for (const bool ignore_xfsz : {false, true})
        for (const char* out : {"f.csv", "f.h5"}) {
            SCOPED_TRACE(std::string(out) + (ignore_xfsz ? ", SIGXFSZ ignored" : ", SIGXFSZ default"));
            const Result r = file_size_limited("features in.h5 " + std::string(out) + kOptions + " --threads 2", 64 * 1024, ignore_xfsz);
            EXPECT_EQ(r.status, 1) << r.err;
            std::size_t done = 0;
            for (std::size_t at = r.err.find("/20] take"); at != std::string::npos; at = r.err.find("/20] take", at + 1)) ++done;
            EXPECT_LE(done, 2u) << r.err;
            const std::string last = r.err.substr(r.err.rfind('\n', r.err.size() - 2) + 1);
            EXPECT_EQ(last.rfind("qlift: error: ", 0), 0u) << r.err;
            EXPECT_NE(last.find(out), std::string::npos) << r.err;
            EXPECT_EQ(strays({"in.h5", "bvh"}), std::vector<std::string>{});
        }
#endif
}

// The last of four clips has a damaged chunk (its Fletcher-32 fails when it is read, after the
// first clips' rows went to the temporary): status 1, a line naming the clip, nothing left.
TEST_F(FeaturesStream, AClipThatFailsMidwayLeavesNothing) {
    const fs::path bvh = path("bvh");
    fs::create_directories(bvh);
    for (int i = 0; i < 4; ++i) fs::create_symlink(kData + "/cmu_131_03.bvh", bvh / ("take" + std::to_string(i) + ".bvh"));
    ASSERT_EQ(qlift("import '" + bvh.string() + "' " + path("in.h5").string()).status, 0);
    {
        const hid_t f = H5Fopen(path("in.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
        const hid_t ds = H5Dopen2(f, "clips/take3/rotations", H5P_DEFAULT);
        const hid_t space = H5Dget_space(ds);
        unsigned mask = 0;
        hsize_t offset[3] = {};
        haddr_t addr = HADDR_UNDEF;
        hsize_t size = 0;
        ASSERT_GE(H5Dget_chunk_info(ds, space, 0, offset, &mask, &addr, &size), 0);
        H5Sclose(space), H5Dclose(ds), H5Fclose(f);
        std::fstream io(path("in.h5"), std::ios::in | std::ios::out | std::ios::binary);
        io.seekg(std::streamoff(addr + size / 2));
        char c = 0;
        io.get(c);
        io.seekp(std::streamoff(addr + size / 2));
        io.put(char(c ^ 0x10));
    }
    for (const char* out : {"f.csv", "f.h5"}) {
        SCOPED_TRACE(out);
        const Result r = features(out, "--threads 1");
        EXPECT_EQ(r.status, 1) << r.err;
        EXPECT_NE(r.err.find("take3"), std::string::npos) << r.err;
        EXPECT_NE(r.err.find("/4] take2"), std::string::npos) << r.err;  // the rows before it were written
        EXPECT_EQ(strays({"in.h5", "bvh"}), std::vector<std::string>{});
    }
}

// A signal while the table is being written (its temporary holds rows already): the temporary is
// removed and the run ends with that signal.
TEST_F(FeaturesStream, AnInterruptedRunLeavesNothing) {
    const fs::path bvh = path("bvh");
    fs::create_directories(bvh);
    for (int i = 0; i < 20; ++i) fs::create_symlink(kData + "/cmu_131_03.bvh", bvh / ("take" + std::to_string(i) + ".bvh"));
    ASSERT_EQ(qlift("import '" + bvh.string() + "' " + path("in.h5").string()).status, 0);
    const pid_t pid = spawn_quietly({"features", path("in.h5").string(), path("f.csv").string(), "--rate", "120", "--window",
                                     "0.05", "--hop", "0.0167", "--frame", "local", "--levels", "1"});
    ASSERT_GT(pid, 0);
    // Wait until the temporary holds the rows of a few clips: the process is mid-write.
    const bool writing = wait_for_temporary("f.csv", 4000000, 4000);
    EXPECT_TRUE(writing) << "the temporary never held rows while the job ran";
    ASSERT_EQ(::kill(pid, SIGINT), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGINT) << "status " << status;
    EXPECT_EQ(strays({"in.h5", "bvh"}), std::vector<std::string>{});
}

}  // namespace
