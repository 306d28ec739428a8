// Tests of what the reader accepts in a wavelet group (io/archive.hpp, io/archive_schema.hpp):
// every attribute checked against the others and against the datasets before any arithmetic,
// and coefficients that are unit quaternions. The archives are built here with the HDF5 C API;
// band lengths come from the closed form n_j = ceil(frames / 2^j), detail_j = n_(j-1) - n_j, and
// the most levels from 2^(L-1) < frames <= 2^L, not from base/levels.hpp.

#include "tests/fixtures/raw_hdf5.hpp"
#include "tests/fixtures/temp_dir.hpp"
#include "io/archive.hpp"
#include "io/hdf5_handle.hpp"

#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace fs = std::filesystem;
using namespace qlift::io;
using qlift::io::h5::Handle;

namespace {

struct TempDir : qlift::testing::TempDir {
    TempDir() : qlift::testing::TempDir("archive-wavelet") {}
};

/// Runs fn, expects an ArchiveError; returns its message (one line).
std::string error_of(const std::function<void()>& fn) {
    try {
        fn();
    } catch (const ArchiveError& e) {
        const std::string msg = e.what();
        EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
        return msg;
    } catch (const std::exception& e) {
        ADD_FAILURE() << "expected ArchiveError, got another exception: " << e.what();
        return {};
    }
    ADD_FAILURE() << "expected ArchiveError, nothing was thrown";
    return {};
}

// ---- hand-built archives -----------------------------------------------------------------

/// n_j = ceil(frames / 2^j) (j < 64).
std::size_t coarse_len(std::size_t frames, int j) {
    if (j >= 63) return frames > 0 ? 1 : 0;
    const std::size_t p = std::size_t{1} << j;
    return frames / p + (frames % p != 0 ? 1 : 0);
}

using qlift::testing::write_num_attr;
using qlift::testing::write_string_attr;
void attr_i32(hid_t g, const char* n, std::int32_t v) { write_num_attr(g, n, H5T_STD_I32LE, H5T_NATIVE_INT32, v); }
void attr_i64(hid_t g, const char* n, std::int64_t v) { write_num_attr(g, n, H5T_STD_I64LE, H5T_NATIVE_INT64, v); }
void attr_u64(hid_t g, const char* n, std::uint64_t v) { write_num_attr(g, n, H5T_STD_U64LE, H5T_NATIVE_UINT64, v); }
void attr_f64(hid_t g, const char* n, double v) { write_num_attr(g, n, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, v); }

/// [rows, joints, 4] float32 identity quaternions, with `edit` applied to the values.
void quat_dataset(hid_t loc, const char* name, std::size_t rows, std::size_t joints, hid_t ftype = H5T_IEEE_F32LE,
                  const std::function<void(std::vector<double>&)>& edit = {}) {
    const hsize_t dims[3] = {rows, joints, 4};
    std::vector<double> v(rows * joints * 4, 0.0);
    for (std::size_t i = 0; i < rows * joints; ++i) v[i * 4] = 1.0;
    if (edit) edit(v);
    Handle s(H5Screate_simple(3, dims, nullptr));
    Handle d(H5Dcreate2(loc, name, ftype, s.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    ASSERT_TRUE(d.valid());
    if (!v.empty()) {
        ASSERT_GE(H5Dwrite(d.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0);
    }
}

struct Clip {
    std::size_t frames = 1102;
    std::size_t joints = 2;
    int dataset_levels = 3;  ///< detail_1 .. detail_<dataset_levels> and coarse are made for this
    /// Writes the wavelet group's attributes (default: haar, levels = dataset_levels, frames).
    std::function<void(hid_t wavelet_group)> attrs = {};
    /// Edits the group after its datasets are made (replace one, ...).
    std::function<void(hid_t wavelet_group)> edit = {};
    /// Edits the values of one part (0 = coarse) before it is written.
    int edit_part = -1;
    std::function<void(std::vector<double>&)> edit_values = {};
};

/// /clips/c with frame_rate, identity rotations [frames, joints, 4] float32 and a wavelet group.
void make_archive(const fs::path& p, const Clip& c) {
    Handle f(H5Fcreate(p.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
    ASSERT_TRUE(f.valid());
    write_string_attr(f.get(), "format", "qlift");
    attr_i32(f.get(), "format_version", 1);
    Handle clips(H5Gcreate2(f.get(), "clips", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    Handle g(H5Gcreate2(clips.get(), "c", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    attr_f64(g.get(), "frame_rate", 120.0);
    quat_dataset(g.get(), "rotations", c.frames, c.joints);
    Handle w(H5Gcreate2(g.get(), "wavelet", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    if (c.attrs) {
        c.attrs(w.get());
    } else {
        write_string_attr(w.get(), "scheme", "haar");
        attr_i32(w.get(), "levels", c.dataset_levels);
        attr_i64(w.get(), "frames", static_cast<std::int64_t>(c.frames));
    }
    for (int j = 1; j <= c.dataset_levels; ++j) {
        const std::string name = "detail_" + std::to_string(j);
        quat_dataset(w.get(), name.c_str(), coarse_len(c.frames, j - 1) - coarse_len(c.frames, j), c.joints,
                     H5T_IEEE_F32LE, c.edit_part == j ? c.edit_values : nullptr);
    }
    quat_dataset(w.get(), "coarse", coarse_len(c.frames, c.dataset_levels), c.joints, H5T_IEEE_F32LE,
                 c.edit_part == 0 ? c.edit_values : nullptr);
    if (c.edit) c.edit(w.get());
}

/// Attributes scheme / levels / frames written by the given writers.
std::function<void(hid_t)> attrs(std::function<void(hid_t)> scheme, std::function<void(hid_t)> levels,
                                 std::function<void(hid_t)> frames) {
    return [=](hid_t g) {
        if (scheme) scheme(g);
        if (levels) levels(g);
        if (frames) frames(g);
    };
}
auto scheme_is(std::string s) { return [=](hid_t g) { write_string_attr(g, "scheme", s); }; }
auto levels_i32(std::int32_t v) { return [=](hid_t g) { attr_i32(g, "levels", v); }; }
auto levels_i64(std::int64_t v) { return [=](hid_t g) { attr_i64(g, "levels", v); }; }
auto frames_i64(std::int64_t v) { return [=](hid_t g) { attr_i64(g, "frames", v); }; }

/// The reader's three ways in to a wavelet group refuse with the same one line.
void expect_refused(const fs::path& p, const std::string& line) {
    ArchiveReader r(p);
    EXPECT_EQ(error_of([&] { (void)r.info("c"); }), line);
    EXPECT_EQ(error_of([&] { (void)r.wavelet<float>("c"); }), line);
    EXPECT_EQ(error_of([&] { (void)r.wavelet<double>("c"); }), line);
    EXPECT_EQ(error_of([&] { (void)r.wavelet_rows<float>("c", 0, 0, 1); }), line);
    EXPECT_NO_THROW((void)r.rotations<float>("c"));  // the rotations themselves are fine
}

// ---- attributes --------------------------------------------------------------------------

TEST(ArchiveWaveletAttributes, ValidGroupIsAccepted) {
    TempDir dir;
    const fs::path p = dir / "ok.h5";
    make_archive(p, Clip{});
    ArchiveReader r(p);
    const ClipInfo info = r.info("c");
    ASSERT_TRUE(info.wavelet.has_value());
    EXPECT_EQ(info.wavelet->levels, 3);
    EXPECT_EQ(info.wavelet->frames, 1102u);
    const auto w = r.wavelet<float>("c");
    ASSERT_EQ(w.details.size(), 3u);
    EXPECT_EQ(w.details[0].frames, 551u);
    EXPECT_EQ(w.details[2].frames, 138u);
    EXPECT_EQ(w.coarse.frames, 138u);

    // The most levels 1102 frames allow: 2^10 < 1102 <= 2^11.
    const fs::path most = dir / "most.h5";
    make_archive(most, Clip{.dataset_levels = 11});
    EXPECT_EQ(ArchiveReader(most).info("c").wavelet->levels, 11);
    EXPECT_EQ(ArchiveReader(most).wavelet<float>("c").coarse.frames, 1u);
}

TEST(ArchiveWaveletAttributes, LevelsOutOfRangeNamedWithTheRange) {
    TempDir dir;
    struct Case {
        std::function<void(hid_t)> levels;
        int dataset_levels;
        std::string found;
    };
    const std::int32_t i32max = std::numeric_limits<std::int32_t>::max();
    const std::vector<Case> cases = {
        {levels_i32(0), 3, "0"},
        {levels_i32(-1), 3, "-1"},
        {levels_i32(12), 12, "12"},  // one more than 1102 frames allow, with every dataset there
        {levels_i32(64), 64, "64"},  // a shift by 64 if it got through
        {levels_i32(1000), 11, "1000"},
        {levels_i32(i32max), 11, std::to_string(i32max)},
        {levels_i64(std::int64_t{1} << 32), 11, "4294967296"},
        {levels_i64(std::numeric_limits<std::int64_t>::max()), 11, "9223372036854775807"},
        {levels_i64(std::numeric_limits<std::int64_t>::min()), 11, "-9223372036854775808"},
        {[](hid_t g) { attr_u64(g, "levels", std::numeric_limits<std::uint64_t>::max()); }, 11, "18446744073709551615"},
    };
    int i = 0;
    for (const Case& c : cases) {
        SCOPED_TRACE("levels " + c.found);
        const fs::path p = dir.path() / std::string("l").append(std::to_string(i++)).append(".h5");
        make_archive(p, Clip{.dataset_levels = c.dataset_levels,
                             .attrs = attrs(scheme_is("haar"), c.levels, frames_i64(1102))});
        expect_refused(p, p.string() + ": clip 'c', wavelet group: attribute 'levels' is " + c.found +
                              "; expected 1 to 11 for 1102 frames");
    }
}

TEST(ArchiveWaveletAttributes, SchemeFramesAndTypes) {
    TempDir dir;
    struct Case {
        Clip clip;
        std::string what;  ///< after "<file>: clip 'c', wavelet group: "
    };
    const std::string rest_haar = "haar";
    const std::vector<Case> cases = {
        {Clip{.attrs = attrs(scheme_is("cubic"), levels_i32(3), frames_i64(1102))},
         "attribute 'scheme' is 'cubic'; expected 'haar' or 'linear'"},
        {Clip{.attrs = attrs(scheme_is("Haar"), levels_i32(3), frames_i64(1102))},
         "attribute 'scheme' is 'Haar'; expected 'haar' or 'linear'"},
        {Clip{.attrs = attrs(scheme_is(""), levels_i32(3), frames_i64(1102))},
         "attribute 'scheme' is ''; expected 'haar' or 'linear'"},
        {Clip{.attrs = attrs([](hid_t g) { attr_i32(g, "scheme", 1); }, levels_i32(3), frames_i64(1102))},
         "attribute 'scheme': expected a string, found int32"},
        {Clip{.attrs = attrs(scheme_is("linear"), [](hid_t g) { attr_f64(g, "levels", 3.0); }, frames_i64(1102))},
         "attribute 'levels': expected an integer, found float64"},
        {Clip{.attrs = attrs(scheme_is("linear"), [](hid_t g) { write_string_attr(g, "levels", "3"); }, frames_i64(1102))},
         "attribute 'levels': expected an integer, found variable-length string"},
        {Clip{.attrs = attrs(scheme_is("linear"), levels_i32(3), [](hid_t g) { attr_f64(g, "frames", 1102.0); })},
         "attribute 'frames': expected an integer, found float64"},
        {Clip{.attrs = attrs(scheme_is("linear"), levels_i32(3), nullptr)},
         "attribute 'frames' missing (expected an integer)"},
        {Clip{.attrs = attrs(scheme_is("haar"), levels_i32(3), frames_i64(1101))},
         "attribute 'frames' is 1101; expected 1102 (the frames of rotations)"},
        {Clip{.attrs = attrs(scheme_is("haar"), levels_i32(3), frames_i64(0))},
         "attribute 'frames' is 0; expected 1102 (the frames of rotations)"},
        {Clip{.attrs = attrs(scheme_is("haar"), levels_i32(3), frames_i64(-5))},
         "attribute 'frames' is -5; expected 1102 (the frames of rotations)"},
        {Clip{.attrs = attrs(scheme_is("haar"), levels_i32(3), frames_i64(std::numeric_limits<std::int64_t>::max()))},
         "attribute 'frames' is 9223372036854775807; expected 1102 (the frames of rotations)"},
        {Clip{.attrs = attrs(scheme_is("haar"), levels_i32(3),
                             [](hid_t g) { attr_u64(g, "frames", (std::uint64_t{1} << 63) + 1102); })},
         "attribute 'frames' is 9223372036854776910; expected 1102 (the frames of rotations)"},
        {Clip{.frames = 1, .dataset_levels = 1, .attrs = attrs(scheme_is("haar"), levels_i32(1), frames_i64(1))},
         "attribute 'frames' is 1; the clip has 1 frame, too few for a decomposition (at least 2)"},
    };
    int i = 0;
    for (const Case& c : cases) {
        SCOPED_TRACE(c.what);
        const fs::path p = dir.path() / std::string("s").append(std::to_string(i++)).append(".h5");
        make_archive(p, c.clip);
        expect_refused(p, p.string() + ": clip 'c', wavelet group: " + c.what);
    }
}

TEST(ArchiveWaveletAttributes, DatasetsAgreeWithTheAttributes) {
    TempDir dir;
    struct Case {
        std::function<void(hid_t)> edit;
        std::string what;  ///< after "<file>: clip 'c', "
    };
    auto replace = [](const char* name, std::size_t rows, std::size_t joints, hid_t type = H5T_IEEE_F32LE) {
        return [=](hid_t g) {
            ASSERT_GE(H5Ldelete(g, name, H5P_DEFAULT), 0);
            quat_dataset(g, name, rows, joints, type);
        };
    };
    const std::vector<Case> cases = {
        {replace("detail_3", 139, 2), "dataset 'wavelet/detail_3': expected 138 rows (floor(276 / 2) for level 3 of 1102 "
                                      "frames), found shape [139, 2, 4]"},
        {replace("detail_1", 550, 2), "dataset 'wavelet/detail_1': expected 551 rows (floor(1102 / 2) for level 1 of "
                                      "1102 frames), found shape [550, 2, 4]"},
        {replace("coarse", 137, 2), "dataset 'wavelet/coarse': expected 138 rows (the length after 3 levels of 1102 "
                                    "frames), found shape [137, 2, 4]"},
        {replace("detail_2", 276, 3), "dataset 'wavelet/detail_2': expected 2 joints (as rotations), found shape "
                                      "[276, 3, 4]"},
        {replace("coarse", 138, 2, H5T_IEEE_F64LE), "dataset 'wavelet/coarse': expected float32 (the precision of "
                                                    "rotations), found float64"},
        {[](hid_t g) { ASSERT_GE(H5Ldelete(g, "detail_2", H5P_DEFAULT), 0); }, "dataset 'wavelet/detail_2': missing"},
    };
    int i = 0;
    for (const Case& c : cases) {
        SCOPED_TRACE(c.what);
        const fs::path p = dir.path() / std::string("d").append(std::to_string(i++)).append(".h5");
        make_archive(p, Clip{.edit = c.edit});
        expect_refused(p, p.string() + ": clip 'c', " + c.what);
    }
}

// The CLI reaches the transform only through the reader: a hostile levels is refused there,
// with status 1 and one line, before any shift by it.
TEST(ArchiveWaveletAttributes, ReconstructRefusesHostileLevels) {
    TempDir dir;
    const fs::path in = dir / "in.h5", out = dir / "out.h5";
    make_archive(in, Clip{.frames = 2, .joints = 1, .dataset_levels = 64,
                          .attrs = attrs(scheme_is("haar"), levels_i32(64), frames_i64(2))});
    const std::string cmd = std::string(QLIFT_CLI_PATH) + " reconstruct " + in.string() + " " + out.string() + " 2>&1";
    FILE* pipe = ::popen(cmd.c_str(), "r");
    ASSERT_NE(pipe, nullptr);
    std::string text;
    char buf[4096];
    for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, pipe)) > 0;) text.append(buf, n);
    const int status = ::pclose(pipe);
    ASSERT_TRUE(WIFEXITED(status)) << text;
    EXPECT_EQ(WEXITSTATUS(status), 1) << text;
    EXPECT_EQ(text, "qlift: error: " + in.string() +
                        ": clip 'c', wavelet group: attribute 'levels' is 64; expected 1 to 1 for 2 frames\n");
    EXPECT_FALSE(fs::exists(out));
}

// ---- coefficient values ------------------------------------------------------------------

/// Sets quaternion (row, joint) of a part with `joints` joints to (w, x, y, z).
std::function<void(std::vector<double>&)> set_quat(std::size_t row, std::size_t joint, std::size_t joints,
                                                   std::vector<double> q) {
    return [=](std::vector<double>& v) {
        for (std::size_t c = 0; c < 4; ++c) v[(row * joints + joint) * 4 + c] = q[c];
    };
}

/// Runs `args` through the built qlift; returns (exit status, stderr, and stdout if asked).
std::pair<int, std::string> run_cli(const std::string& args, bool with_stdout = false) {
    const std::string cmd = std::string(QLIFT_CLI_PATH) + " " + args + (with_stdout ? " 2>&1" : " 2>&1 >/dev/null");
    FILE* pipe = ::popen(cmd.c_str(), "r");
    if (pipe == nullptr) return {-1, "popen failed"};
    std::string text;
    char buf[4096];
    for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, pipe)) > 0;) text.append(buf, n);
    const int status = ::pclose(pipe);
    return {WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status), text};
}

TEST(ArchiveWaveletCoefficients, ZeroQuaternionRefusedWithDatasetRowAndJoint) {
    TempDir dir;
    const fs::path p = dir / "zero.h5";
    make_archive(p, Clip{.edit_part = 2, .edit_values = set_quat(5, 1, 2, {0, 0, 0, 0})});
    ArchiveReader r(p);
    EXPECT_NO_THROW((void)r.info("c"));  // metadata and shapes are fine
    const std::string line =
        p.string() + ": clip 'c', dataset 'wavelet/detail_2': quaternion at row 5, joint 1 has norm 0 (expected 1 within 0.001)";
    EXPECT_EQ(error_of([&] { (void)r.wavelet<float>("c"); }), line);
    EXPECT_EQ(error_of([&] { (void)r.wavelet<double>("c"); }), line);
    // The block path: rows are named as in the dataset, and only the rows read are checked.
    EXPECT_EQ(error_of([&] { (void)r.wavelet_rows<float>("c", 2, 0, 275); }), line);
    EXPECT_EQ(error_of([&] { (void)r.wavelet_rows<double>("c", 2, 3, 10); }), line);
    EXPECT_NO_THROW((void)r.wavelet_rows<float>("c", 2, 6, 100));
    EXPECT_NO_THROW((void)r.wavelet_rows<float>("c", 1, 0, 551));
    // A zero has no direction: refused even when off-unit coefficients are accepted.
    std::size_t off = 0;
    const std::string small = p.string() + ": clip 'c', dataset 'wavelet/detail_2': quaternion at row 5, joint 1 has "
                                           "norm 0 (too small to renormalize)";
    EXPECT_EQ(error_of([&] { (void)r.wavelet<float>("c", &off); }), small);
    EXPECT_EQ(error_of([&] { (void)r.wavelet_rows<float>("c", 2, 0, 10, &off); }), small);
}

TEST(ArchiveWaveletCoefficients, OffUnitRefusedOrCountedNonFiniteRefused) {
    TempDir dir;
    const fs::path p = dir / "off.h5";
    // 1.25 = |(0.75, 1, 0, 0)|: off unit, finite, with a direction.
    make_archive(p, Clip{.edit_part = 0, .edit_values = set_quat(137, 0, 2, {0.75, 1, 0, 0})});
    ArchiveReader r(p);
    EXPECT_EQ(error_of([&] { (void)r.wavelet<float>("c"); }),
              p.string() + ": clip 'c', dataset 'wavelet/coarse': quaternion at row 137, joint 0 has norm 1.25 "
                           "(expected 1 within 0.001; reconstruct renormalize accepts it)");
    EXPECT_EQ(error_of([&] { (void)r.wavelet_rows<double>("c", 0, 130, 8); }),
              p.string() + ": clip 'c', dataset 'wavelet/coarse': quaternion at row 137, joint 0 has norm 1.25 "
                           "(expected 1 within 0.001; reconstruct renormalize accepts it)");
    std::size_t off = 0;
    const auto w = r.wavelet<double>("c", &off);
    EXPECT_EQ(off, 1u);
    EXPECT_EQ(w.coarse.data[137 * 2 * 4 + 0], 0.75);  // as stored: the caller renormalizes
    EXPECT_EQ(w.coarse.data[137 * 2 * 4 + 1], 1.0);
    off = 0;
    (void)r.wavelet_rows<float>("c", 0, 100, 38, &off);
    EXPECT_EQ(off, 1u);
    off = 0;
    (void)r.wavelet_rows<float>("c", 0, 0, 137, &off);  // row 137 not among them
    EXPECT_EQ(off, 0u);

    const fs::path nan = dir / "nan.h5";
    make_archive(nan, Clip{.edit_part = 1, .edit_values = set_quat(9, 1, 2, {1, std::nan(""), 0, 0})});
    ArchiveReader rn(nan);
    const std::string line = nan.string() + ": clip 'c', dataset 'wavelet/detail_1': non-finite value at row 9, joint 1 (x = nan)";
    EXPECT_EQ(error_of([&] { (void)rn.wavelet<float>("c", &off); }), line);
    EXPECT_EQ(error_of([&] { (void)rn.wavelet_rows<double>("c", 1, 0, 20); }), line);
}

TEST(ArchiveWaveletCoefficients, ReconstructRefusesAZeroDetailAndWritesNothing) {
    TempDir dir;
    const fs::path in = dir / "in.h5", out = dir / "out.h5";
    make_archive(in, Clip{.edit_part = 3, .edit_values = set_quat(100, 0, 2, {0, 0, 0, 0})});
    for (const char* extra : {"", " --block-frames 256"}) {
        SCOPED_TRACE(extra);
        const auto [status, text] = run_cli("reconstruct " + in.string() + " " + out.string() + extra);
        EXPECT_EQ(status, 1) << text;
        // Progress lines ("[1/4] c: frames 0 to 256", block path) aside, one error line.
        std::vector<std::string> errors;
        for (std::size_t at = 0, end; at < text.size(); at = end + 1) {
            end = text.find('\n', at);
            if (end == std::string::npos) end = text.size();
            if (text.compare(at, 7, "qlift: ") == 0) errors.push_back(text.substr(at, end - at));
        }
        EXPECT_EQ(errors, std::vector<std::string>{"qlift: error: " + in.string() +
                                                   ": clip 'c', dataset 'wavelet/detail_3': quaternion at row 100, "
                                                   "joint 0 has norm 0 (expected 1 within 0.001)"})
            << text;
        EXPECT_FALSE(fs::exists(out));
        EXPECT_EQ(qlift::testing::entries(dir.path()), std::vector<std::string>{"in.h5"});
    }
}

TEST(ArchiveWaveletCoefficients, ReconstructRenormalizeAcceptsOffUnitAndCountsEachOnce) {
    TempDir dir;
    const fs::path in = dir / "in.h5", out = dir / "out.h5";
    // 1.25 = |(0.75, 1, 0, 0)| at coarse row 32 (frame 256) of a linear group: in the windows
    // (block and context) of the blocks on both sides of frame 256, for blocks of 256 or 64 frames.
    make_archive(in, Clip{.attrs = attrs(scheme_is("linear"), levels_i32(3), frames_i64(1102)), .edit_part = 0,
                          .edit_values = set_quat(32, 0, 2, {0.75, 1, 0, 0})});
    const auto [refused, why] = run_cli("reconstruct " + in.string() + " " + out.string());
    EXPECT_EQ(refused, 1);
    EXPECT_NE(why.find("has norm 1.25 (expected 1 within 0.001; reconstruct --renormalize accepts it)"), std::string::npos)
        << why;
    EXPECT_FALSE(fs::exists(out));
    for (const char* extra : {"", " --block-frames 256", " --block-frames 64"}) {
        SCOPED_TRACE(extra);
        const auto [status, text] =
            run_cli("reconstruct " + in.string() + " " + out.string() + " --force --renormalize" + extra, true);
        EXPECT_EQ(status, 0) << text;
        EXPECT_NE(text.find("reconstructed 1 clip; 1 off-unit coefficients renormalized into"), std::string::npos) << text;
        const auto q = ArchiveReader(out).rotations<double>("c");
        for (std::size_t i = 0; i < q.data.size(); i += 4) {
            const double n = std::sqrt(q.data[i] * q.data[i] + q.data[i + 1] * q.data[i + 1] +
                                       q.data[i + 2] * q.data[i + 2] + q.data[i + 3] * q.data[i + 3]);
            ASSERT_NEAR(n, 1.0, 1e-6) << "quaternion " << i / 4;
        }
    }
}

}  // namespace
