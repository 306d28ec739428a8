// qlift compress and qlift decompress from the command line, and every reading command on a
// compressed archive: bit for bit what it gives on the decompressed twin (denoise, decompose,
// resample, features, export), usage and data errors in one line with their exit statuses, a
// corrupt stream refused naming the clip with no output left, and info's line for a compressed clip.

#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <hdf5.h>

#include "engine/api/qlift.hpp"
#include "io/hdf5_handle.hpp"
#include "tests/fixtures/archive_compare.hpp"
#include "tests/fixtures/cli_testing.hpp"

namespace qlift {
namespace {

using testing::CliResult;
namespace fs = std::filesystem;

const std::string data_dir = QLIFT_TEST_DATA_DIR;

class CompressCli : public testing::CliFixture {
protected:
    // m.h5: the bundled clips; c.h5 compressed; d.h5 its decompressed twin.
    void make_archives(const std::string& precision = "float") {
        ASSERT_EQ(qlift("import " + data_dir + "/louise.bvh " + data_dir + "/cmu_131_03.bvh " + path("m.h5").string() +
                        " --precision " + precision).status, 0);
        const CliResult c = qlift("compress " + path("m.h5").string() + " " + path("c.h5").string() + " --precision 0.01");
        ASSERT_EQ(c.status, 0) << c.err;
        const CliResult d = qlift("decompress " + path("c.h5").string() + " " + path("d.h5").string());
        ASSERT_EQ(d.status, 0) << d.err;
    }
    std::string p(const char* name) const { return path(name).string(); }
};

TEST_F(CompressCli, EveryReadingCommandGivesWhatTheDecompressedTwinGives) {
    make_archives();
    const std::vector<std::string> commands = {"denoise", "denoise --block-frames 500", "denoise --zero 1 --levels 3",
                                               "decompose --levels 4", "resample --rate 30", "resample --rate 100",
                                               "features"};
    for (std::size_t i = 0; i < commands.size(); ++i) {
        const std::string oc = p(("oc" + std::to_string(i) + ".h5").c_str()), od = p(("od" + std::to_string(i) + ".h5").c_str());
        const std::string verb = commands[i].substr(0, commands[i].find(' '));
        const std::string rest = commands[i].size() > verb.size() ? commands[i].substr(verb.size()) : "";
        const std::string clip = verb == "features" ? " --clip louise" : "";
        const CliResult a = qlift(verb + " " + p("c.h5") + " " + oc + rest + clip);
        const CliResult b = qlift(verb + " " + p("d.h5") + " " + od + rest + clip);
        ASSERT_EQ(a.status, 0) << commands[i] << ": " << a.err;
        ASSERT_EQ(b.status, 0) << commands[i] << ": " << b.err;
        EXPECT_EQ(testing::archive_difference(oc, od), "") << commands[i];
        // The summary line names the input; otherwise the same.
        std::string sa = a.out, sb = b.out;
        for (std::string* s : {&sa, &sb})
            for (const std::string& f : {p("c.h5"), p("d.h5"), oc, od})
                for (std::size_t at; (at = s->find(f)) != std::string::npos;) s->replace(at, f.size(), "FILE");
        EXPECT_EQ(sa, sb) << commands[i];
    }
    // The outputs of commands that write clips hold ordinary rotations, never the stream.
    const Archive out(p("oc0.h5"));
    for (const std::string& c : out.clips()) {
        EXPECT_FALSE(out.info(c).compressed);
        EXPECT_FALSE(out.has_dataset(c, "compressed"));
    }
    ASSERT_EQ(qlift("export " + p("c.h5") + " " + p("bvh_c")).status, 0);
    ASSERT_EQ(qlift("export " + p("d.h5") + " " + p("bvh_d")).status, 0);
    for (const char* clip : {"louise.bvh", "cmu_131_03.bvh"})
        EXPECT_EQ(testing::slurp(path("bvh_c") / clip), testing::slurp(path("bvh_d") / clip)) << clip;
    // reconstruct: a compressed clip has no wavelet group.
    const CliResult r = qlift("reconstruct " + p("c.h5") + " " + p("r.h5"));
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.err.find("no wavelet group"), std::string::npos) << r.err;
}

TEST_F(CompressCli, DecompressInBlocksGivesTheSameArchive) {
    make_archives();
    for (const char* n : {"100", "1", "1101"}) {  // blocks shorter than a clip; of one frame; the cmu clip less one
        const std::string out = p((std::string("b") + n + ".h5").c_str());
        const CliResult r = qlift("decompress " + p("c.h5") + " " + out + " --block-frames " + n);
        ASSERT_EQ(r.status, 0) << r.err;
        EXPECT_EQ(testing::archive_difference(out, p("d.h5")), "") << n;
    }
}

TEST_F(CompressCli, Float64ClipsDecodeAsFloat64) {
    make_archives("double");
    const Archive c(p("c.h5")), d(p("d.h5"));
    for (const std::string& clip : c.clips()) {
        EXPECT_EQ(c.info(clip).precision, Precision::f64);
        EXPECT_EQ(d.info(clip).precision, Precision::f64);
        EXPECT_EQ(c.rotations<double>(clip).data, d.rotations<double>(clip).data);
    }
}

TEST_F(CompressCli, InfoShowsTheStream) {
    make_archives();
    const CliResult c = qlift("info " + p("c.h5"));
    ASSERT_EQ(c.status, 0) << c.err;
    EXPECT_NE(c.out.find("compressed: "), std::string::npos) << c.out;
    EXPECT_NE(c.out.find("shell bound 0.01 cm at 3 cm; unit 1 cm; decodes to float32"), std::string::npos) << c.out;
    const Archive a(p("c.h5"));
    EXPECT_NE(c.out.find(std::to_string(a.info("louise").stored_bytes) + " bytes"), std::string::npos) << c.out;
    const CliResult m = qlift("info " + p("m.h5"));
    EXPECT_EQ(m.out.find("compressed"), std::string::npos) << m.out;  // an ordinary archive's table as it was
}

TEST_F(CompressCli, BadOptionsAreUsageErrors) {
    ASSERT_EQ(qlift("import " + data_dir + "/louise.bvh " + p("m.h5")).status, 0);
    for (const std::string bad : {"--precision 0", "--precision -1", "--precision nan", "--precision inf",
                                   "--precision x", "--precision 0.1 --unit furlong", "--precision 0.1 --unit 0",
                                   "--precision 0.1 --shell 0", "--precision 0.1 --max-angle 0", ""}) {
        const CliResult r = qlift("compress " + p("m.h5") + " " + p("c.h5") + " " + bad);
        EXPECT_EQ(r.status, 64) << bad << ": " << r.err;
        EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << bad << ": " << r.err;
        EXPECT_FALSE(fs::exists(path("c.h5")));
    }
    for (const std::string unit : {"cm", "mm", "m", "in", "5.644"}) {
        const CliResult r = qlift("compress " + p("m.h5") + " " + p("c.h5") + " --force --precision 0.1 --unit " + unit);
        EXPECT_EQ(r.status, 0) << unit << ": " << r.err;
    }
    EXPECT_EQ(Archive(p("c.h5")).info("louise").bound.unit_cm, 5.644);
}

TEST_F(CompressCli, DataErrorsNameTheClip) {
    {
        ArchiveOutput out(path("bare.h5"));
        std::vector<double> q(20 * 3 * 4, 0.0);
        for (std::size_t i = 0; i < q.size(); i += 4) q[i] = 1;
        out.add_clip<double>("bare", QuatView<const double>::contiguous(q.data(), 20, 3), 30.0, Precision::f32);
        out.commit();
    }
    const CliResult r = qlift("compress " + p("bare.h5") + " " + p("c.h5") + " --precision 0.1");
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.err.find("clip 'bare'"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("--max-angle"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(path("c.h5")));
    EXPECT_EQ(qlift("compress " + p("bare.h5") + " " + p("c.h5") + " --precision 0.1 --max-angle 0.1").status, 0);
    // Zero-length bones: the codec's refusal, prefixed with the file and clip.
    {
        ArchiveOutput out(path("flat.h5"));
        std::vector<double> q(20 * 3 * 4, 0.0);
        for (std::size_t i = 0; i < q.size(); i += 4) q[i] = 1;
        out.add_clip<double>("flat", QuatView<const double>::contiguous(q.data(), 20, 3), 30.0, Precision::f32, {},
                             {-1, 0, 1});
        out.commit();
    }
    {
        using io::h5::Handle;
        Handle f(H5Fopen(p("flat.h5").c_str(), H5F_ACC_RDWR, H5P_DEFAULT));
        const hsize_t dims[2] = {3, 3};
        Handle space(H5Screate_simple(2, dims, nullptr));
        Handle ds(H5Dcreate2(f.get(), "/clips/flat/offsets", H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
        const double zero[9] = {};
        ASSERT_GE(H5Dwrite(ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, zero), 0);
    }
    const CliResult flat = qlift("compress " + p("flat.h5") + " " + p("f.h5") + " --precision 0.1");
    EXPECT_EQ(flat.status, 1) << flat.err;
    EXPECT_NE(flat.err.find("flat.h5: clip 'flat': "), std::string::npos) << flat.err;
    EXPECT_NE(flat.err.find("zero length"), std::string::npos) << flat.err;
    const CliResult again = qlift("compress " + p("c.h5") + " " + p("cc.h5") + " --precision 0.1 --max-angle 0.1");
    EXPECT_EQ(again.status, 1);
    EXPECT_NE(again.err.find("clip 'bare': compressed already"), std::string::npos) << again.err;
}

TEST_F(CompressCli, CorruptStreamIsOneLineExitOne) {
    make_archives();
    {
        using io::h5::Handle;
        Handle f(H5Fopen(p("c.h5").c_str(), H5F_ACC_RDWR, H5P_DEFAULT));
        Handle ds(H5Dopen2(f.get(), "/clips/louise/compressed", H5P_DEFAULT));
        Handle space(H5Dget_space(ds.get()));
        hsize_t n = 0;
        H5Sget_simple_extent_dims(space.get(), &n, nullptr);
        std::vector<unsigned char> b(n);
        H5Dread(ds.get(), H5T_NATIVE_UCHAR, H5S_ALL, H5S_ALL, H5P_DEFAULT, b.data());
        for (std::size_t i = n / 2; i < n / 2 + 16; ++i) b[i] ^= 0x5A;
        H5Dwrite(ds.get(), H5T_NATIVE_UCHAR, H5S_ALL, H5S_ALL, H5P_DEFAULT, b.data());
    }
    int i = 0;
    for (const std::string cmd : {"denoise", "decompress", "export", "features --clip louise", "resample --rate 30",
                                   "decompose --levels 3", "denoise --block-frames 300"}) {
        const std::string verb = cmd.substr(0, cmd.find(' '));
        const std::string out = p(("out" + std::to_string(i++) + (verb == "features" ? ".csv" : "")).c_str());
        const CliResult r = qlift(verb + " " + p("c.h5") + " " + out + (cmd.size() > verb.size() ? cmd.substr(verb.size()) : ""));
        EXPECT_EQ(r.status, 1) << cmd << ": " << r.err;
        // The error is the last line of stderr (progress lines come before it), and one line.
        const std::size_t at = r.err.rfind("qlift: error: ");
        ASSERT_NE(at, std::string::npos) << cmd << ": " << r.err;
        const std::string line = r.err.substr(at);
        EXPECT_NE(line.find("clip 'louise', dataset 'compressed'"), std::string::npos) << cmd << ": " << line;
        EXPECT_EQ(line.find('\n'), line.size() - 1) << cmd << ": " << line;
        EXPECT_FALSE(fs::exists(out)) << cmd;
    }
    EXPECT_EQ(qlift("denoise " + p("c.h5") + " " + p("ok.h5") + " --clip cmu_131_03").status, 0);
}

}  // namespace
}  // namespace qlift
