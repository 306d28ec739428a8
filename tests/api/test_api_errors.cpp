// The error model of the public API (base/errors.hpp), job by job: a bad argument is an
// InputError (an OptionError naming the option where one is at fault), a file that is missing,
// malformed or exists a FileError (OutputExists for an existing output). Each case is classified
// by the most specific type it is caught as, so a bad option reported as a FileError, or an
// OptionError naming the wrong option, fails.

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "engine/api/qlift.hpp"
#include "tests/fixtures/arch_names.hpp"
#include "tests/fixtures/temp_dir.hpp"

namespace qlift {
namespace {

namespace fs = std::filesystem;
const fs::path data_dir = QLIFT_TEST_DATA_DIR;

// "OptionError <option>", "OutputExists", "InputError", "FileError", "OutOfMemory", "other: ..."
// or "nothing thrown".
std::string kind_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const OptionError& e) {
        return std::string("OptionError ") + option_name(e.option);
    } catch (const OutputExists&) {
        return "OutputExists";
    } catch (const InputError&) {
        return "InputError";
    } catch (const FileError&) {
        return "FileError";
    } catch (const OutOfMemory&) {
        return "OutOfMemory";
    } catch (const std::exception& e) {
        return std::string("other: ") + e.what();
    }
    return "nothing thrown";
}

class ApiErrors : public ::testing::Test {
protected:
    void SetUp() override {
        ImportJob j;
        j.inputs = {data_dir / "cmu_131_03.bvh"};
        j.out = archive;
        import_bvh(j);
    }
    testing::TempDir dir{"api-errors"};
    const fs::path archive = dir / "m.h5";
    const fs::path missing = dir / "missing.h5";
    const fs::path out = dir / "out.h5";
};

// reconstruct() of a view whose frames claim far more than its bands hold: the shapes are
// refused (InputError) before the result of that size is allocated (no OutOfMemory).
TEST(ReconstructShapes, CheckedBeforeTheResultIsAllocated) {
    std::vector<double> q(64 * 3 * 4, 0.0);
    for (std::size_t i = 0; i < q.size(); i += 4) q[i] = 1;
    DecomposeOptions o;
    o.scheme = Scheme::haar, o.levels = 2;
    const Decomposition<double> d = decompose(QuatView<const double>::contiguous(q.data(), 64, 3), o);
    DecompositionView<double> v = view(d);
    EXPECT_EQ(kind_of([&] { (void)reconstruct(v); }), "nothing thrown");
    for (const std::size_t frames : {std::size_t(1) << 30, std::size_t(1) << 62}) {
        v.frames = frames;  // [2^30, 3, 4] doubles: 96 GiB
        EXPECT_EQ(kind_of([&] { (void)reconstruct(v); }), "InputError") << frames;
        EXPECT_EQ(kind_of([&] { check_decomposition(v); }), "InputError") << frames;
    }
}

TEST_F(ApiErrors, RunArchiveJob) {
    ArchiveJob j;
    j.in = archive;
    j.out = out;
    j.op = ArchiveOperation::decompose;
    j.options.levels = 99;  // more than the clip allows: the argument's fault, not the file's
    EXPECT_EQ(kind_of([&] { run_archive_job(j); }), "InputError");
    j.op = ArchiveOperation::denoise;
    j.options.levels = 3;
    j.options.method = DenoiseMethod::threshold;
    j.options.shifts = 9;  // > 2^3
    EXPECT_EQ(kind_of([&] { run_archive_job(j); }), "OptionError shifts");
    j.options.method = DenoiseMethod::zero;
    j.options.levels = 2;
    j.options.zero = 3;
    EXPECT_EQ(kind_of([&] { run_archive_job(j); }), "OptionError zero");
    j.options.method = DenoiseMethod::threshold;
    j.options.rule = ThresholdRule::fixed;
    j.options.shifts = 1;
    j.options.tau = -1;
    EXPECT_EQ(kind_of([&] { run_archive_job(j); }), "OptionError tau");
    j = ArchiveJob{};
    j.in = missing;
    j.out = out;
    EXPECT_EQ(kind_of([&] { run_archive_job(j); }), "FileError");
    j.in = archive;
    j.out = archive;  // exists
    EXPECT_EQ(kind_of([&] { run_archive_job(j); }), "OutputExists");
    j.out = out;
    j.clips = {"nope"};
    EXPECT_EQ(kind_of([&] { run_archive_job(j); }), "FileError");
    EXPECT_FALSE(fs::exists(out));
}

TEST_F(ApiErrors, ImportBvh) {
    ImportJob j;
    j.inputs = {dir / "none.bvh"};
    j.out = out;
    EXPECT_EQ(kind_of([&] { import_bvh(j); }), "FileError");
    j.inputs = {data_dir / "cmu_131_03.bvh"};
    j.out = archive;
    EXPECT_EQ(kind_of([&] { import_bvh(j); }), "OutputExists");
    // strict and a file too large: a FileError whose line names both options as the remedy.
    j.out = out;
    j.strict = true;
    j.max_bvh_bytes = 1000;
    try {
        import_bvh(j);
        ADD_FAILURE() << "a too large file was imported";
    } catch (const FileError& e) {
        const auto* hint = dynamic_cast<const OptionHint*>(&e);
        ASSERT_NE(hint, nullptr) << e.what();
        const std::string line = hint->line.phrased([](Option o) { return std::string("<") + option_name(o) + ">"; });
        EXPECT_NE(line.find("(<max_bvh_bytes> raises the limit) (<strict>: nothing imported)"), std::string::npos) << line;
        EXPECT_EQ(hint->line.api(), e.what());
    }
    EXPECT_FALSE(fs::exists(out));
}

TEST_F(ApiErrors, ExportBvh) {
    ExportJob j;
    j.in = missing;
    j.out_dir = dir / "bvh";
    EXPECT_EQ(kind_of([&] { export_bvh(j); }), "FileError");
    j.in = archive;
    j.clips = {"nope"};
    EXPECT_EQ(kind_of([&] { export_bvh(j); }), "FileError");
    j.clips = {};
    export_bvh(j);
    EXPECT_EQ(kind_of([&] { export_bvh(j); }), "OutputExists");  // bvh/cmu_131_03.bvh exists
}

TEST_F(ApiErrors, ResampleArchive) {
    ResampleJob j;
    j.in = archive;
    j.out = out;
    j.rate = 0;
    EXPECT_EQ(kind_of([&] { resample_archive(j); }), "OptionError rate");
    j.rate = 30;
    j.in = missing;
    EXPECT_EQ(kind_of([&] { resample_archive(j); }), "FileError");
    j.in = archive;
    j.out = archive;
    EXPECT_EQ(kind_of([&] { resample_archive(j); }), "OutputExists");
}

TEST_F(ApiErrors, FeaturesArchive) {
    FeaturesJob j;
    j.in = archive;
    j.out = dir / "f.csv";
    j.options.levels = 17;
    EXPECT_EQ(kind_of([&] { features_archive(j); }), "OptionError levels");
    j.options.levels = 3;
    j.options.window = -1;
    EXPECT_EQ(kind_of([&] { features_archive(j); }), "OptionError window");
    j.options.window = 0;
    j.options.rate = 0;
    EXPECT_EQ(kind_of([&] { features_archive(j); }), "OptionError rate");
    j.options.rate = 30;
    j.in = missing;
    EXPECT_EQ(kind_of([&] { features_archive(j); }), "FileError");
    j.in = archive;
    j.out = archive;
    EXPECT_EQ(kind_of([&] { features_archive(j); }), "OutputExists");
}

// The array API: the same classes.
TEST(ApiArrayErrors, DenoiseDecomposeReconstructResampleFeatures) {
    std::vector<double> unit(64 * 2 * 4, 0.0);
    for (std::size_t i = 0; i < unit.size(); i += 4) unit[i] = 1;
    const auto q = QuatView<const double>::contiguous(unit.data(), 64, 2);
    DenoiseOptions t;
    t.method = DenoiseMethod::threshold;
    t.levels = 3;
    t.shifts = 9;
    EXPECT_EQ(kind_of([&] { denoise(q, t); }), "OptionError shifts");
    t.shifts = 1;
    t.rule = ThresholdRule::fixed;
    t.tau = -1;
    EXPECT_EQ(kind_of([&] { denoise(q, t); }), "OptionError tau");
    DenoiseOptions z;
    z.method = DenoiseMethod::zero;
    z.levels = 2;
    z.zero = 3;
    EXPECT_EQ(kind_of([&] { denoise(q, z); }), "OptionError zero");
    DecomposeOptions many;
    many.levels = 99;
    EXPECT_EQ(kind_of([&] { decompose(q, many); }), "InputError");
    DecomposeOptions two;
    two.levels = 2;
    std::vector<double> off = unit;
    off[4 * 5] = 2;  // norm 2 at frame 2, joint 1
    const auto bad = QuatView<const double>::contiguous(off.data(), 64, 2);
    try {
        decompose(bad, two);
        ADD_FAILURE() << "a quaternion of norm 2 was accepted";
    } catch (const InputError& e) {
        const auto* hint = dynamic_cast<const OptionHint*>(&e);
        ASSERT_NE(hint, nullptr) << e.what();
        EXPECT_NE(hint->line.phrased([](Option o) { return std::string("<") + option_name(o) + ">"; })
                      .find("; <renormalize> accepts it)"),
                  std::string::npos);
    }
    Decomposition<double> d = decompose(q, two);
    d.details.pop_back();
    EXPECT_EQ(kind_of([&] { reconstruct(d); }), "InputError");
    EXPECT_EQ(kind_of([&] { resample(q, 30.0, 0.0); }), "InputError");
    FeaturesOptions f;
    f.frame = JointFrame::local;
    f.levels = 17;
    EXPECT_EQ(kind_of([&] { features(q, 30.0, {}, {}, f); }), "OptionError levels");
    f.levels = 3;
    f.rate = -1;
    EXPECT_EQ(kind_of([&] { features(q, 30.0, {}, {}, f); }), "OptionError rate");
}

}  // namespace
}  // namespace qlift

namespace qlift {
namespace {

// DenoiseOptions::validate(): the checks every front end runs before a clip is known.
TEST(DenoiseOptionsValidate, NamesTheOptionAtFault) {
    const auto kind = [](const DenoiseOptions& o) { return kind_of([&] { o.validate(); }); };
    DenoiseOptions o;
    EXPECT_EQ(kind(o), "nothing thrown");  // the defaults: automatic
    o.levels = -1;
    EXPECT_EQ(kind(o), "OptionError levels");
    o.levels = 65;
    EXPECT_EQ(kind(o), "OptionError levels");
    o.levels = 0;
    o.method = DenoiseMethod::zero;
    EXPECT_EQ(kind(o), "InputError");  // levels required with method zero
    o.levels = 3;
    EXPECT_EQ(kind(o), "nothing thrown");
    o.zero = 4;  // more levels zeroed than given
    EXPECT_EQ(kind(o), "OptionError zero");
    o.zero = 3;
    EXPECT_EQ(kind(o), "nothing thrown");
    o.method = DenoiseMethod::threshold;
    o.shifts = 9;  // more shifts than the given levels allow (2^3)
    EXPECT_EQ(kind(o), "OptionError shifts");
    o.levels = 0;  // the levels a clip gets decide, once it is known
    EXPECT_EQ(kind(o), "nothing thrown");
    o.levels = 3;
    o.shifts = 8;
    o.rule = ThresholdRule::fixed;
    for (double tau : {-1.0, std::nan(""), HUGE_VAL}) {
        o.tau = tau;
        EXPECT_EQ(kind(o), "OptionError tau") << tau;
    }
    o.tau = 0;
    EXPECT_EQ(kind(o), "nothing thrown");
    o.method = DenoiseMethod::automatic;  // its mode, rule, tau and shifts are not used: not checked
    o.tau = -1;
    EXPECT_EQ(kind(o), "nothing thrown");
}

}  // namespace
}  // namespace qlift

namespace qlift {
namespace {

// resolve_arch(): the one resolution and message of an architecture's name, which the CLI's
// --arch, Python's arch= and $QLIFT_ARCH (arch_from_environment) share.
TEST(ResolveArch, OneMessageForEveryFrontEnd) {
    EXPECT_EQ(resolve_arch(""), std::nullopt);
    EXPECT_EQ(resolve_arch("scalar"), Arch::scalar);
    const auto cli = [](Option o) { return o == Option::arch ? std::string("--arch") : std::string("?"); };
    try {
        resolve_arch("sve");
        ADD_FAILURE() << "sve resolved";
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()), std::string("unknown arch 'sve' (expected ") + testing::arch_choices_text + ")");
        const auto* hint = dynamic_cast<const OptionHint*>(&e);
        ASSERT_NE(hint, nullptr);
        EXPECT_EQ(hint->line.phrased(cli), std::string("unknown --arch 'sve' (expected ") + testing::arch_choices_text + ")");
    }
    for (Arch a : all_archs) {
        if (arch_supported(a)) {
            EXPECT_EQ(resolve_arch(arch_name(a)), a);
            continue;
        }
        try {
            resolve_arch(arch_name(a));
            ADD_FAILURE() << arch_name(a) << " resolved on a CPU without it";
        } catch (const InputError& e) {
            EXPECT_EQ(std::string(e.what()), "arch " + std::string(arch_name(a)) + ": this CPU does not support it (best: " +
                                                 std::string(arch_name(best_arch())) + ")");
        }
    }
    ::setenv("QLIFT_ARCH", "sve", 1);
    try {
        arch_from_environment();
        ADD_FAILURE() << "QLIFT_ARCH=sve resolved";
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()), std::string("QLIFT_ARCH=sve: unknown arch 'sve' (expected ") +
                                             testing::arch_choices_text + ")");
    }
    ::setenv("QLIFT_ARCH", "scalar", 1);
    EXPECT_EQ(arch_from_environment(), Arch::scalar);
    ::unsetenv("QLIFT_ARCH");
    EXPECT_EQ(arch_from_environment(), std::nullopt);
}

}  // namespace
}  // namespace qlift
