// The public C++ API (engine/api/qlift.hpp) over strided views: round trips, agreement with the CLI's
// output, the Haar level against its closed form, strides, every error path, no signal handler
// installed by the library, BVH and archive reading and writing.

#include <signal.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "base/quat.hpp"
#include "engine/api/qlift.hpp"
#include "tests/fixtures/quat_testing.hpp"
#include "tests/fixtures/temp_dir.hpp"

namespace qlift {
namespace {

// The paper's method with its options (DenoiseOptions' default method is automatic).
DenoiseOptions zero_options(Scheme scheme, int levels, int zero, bool renormalize, Exec exec) {
    DenoiseOptions o;
    o.scheme = scheme, o.levels = levels, o.method = DenoiseMethod::zero, o.zero = zero, o.renormalize = renormalize;
    o.exec = exec;
    return o;
}

using testing::random_rotation;
using testing::rotation_distance;

const std::string data_dir = QLIFT_TEST_DATA_DIR;

template <class T>
QuatArray<T> random_signal(std::size_t frames, std::size_t joints, unsigned seed, double step = 0.2) {
    // A smooth-ish random walk per joint: each frame turns by up to `step` radians.
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1);
    QuatArray<T> a{frames, joints, std::vector<T>(frames * joints * 4)};
    for (std::size_t j = 0; j < joints; ++j) {
        Quat<double> q = random_rotation<double>(rng);
        for (std::size_t f = 0; f < frames; ++f) {
            q = normalize(q * testing::axis_angle<double>(u(rng), u(rng), u(rng) + 0.01, step * u(rng)));
            T* p = &a.data[(f * joints + j) * 4];
            p[0] = T(q.w), p[1] = T(q.x), p[2] = T(q.y), p[3] = T(q.z);
        }
    }
    return a;
}

template <class T>
Quat<double> at(QuatView<const T> v, std::size_t f, std::size_t j) {
    return {double(v(f, j, 0)), double(v(f, j, 1)), double(v(f, j, 2)), double(v(f, j, 3))};
}

template <class T>
double max_distance(QuatView<const T> a, QuatView<const T> b) {
    double worst = 0;
    for (std::size_t f = 0; f < a.frames; ++f)
        for (std::size_t j = 0; j < a.joints; ++j) worst = std::max(worst, rotation_distance(at(a, f, j), at(b, f, j)));
    return worst;
}

using testing::bitwise_equal;  // tests/fixtures/quat_testing.hpp

template <class F>
std::string error_of(F f) {
    try {
        f();
    } catch (const InputError& e) {
        return std::string("InputError: ") + e.what();
    } catch (const FileError& e) {
        return std::string("FileError: ") + e.what();
    }
    return "no error";
}

template <class T>
class ApiRoundTrip : public ::testing::Test {};
using Precisions = ::testing::Types<float, double>;
TYPED_TEST_SUITE(ApiRoundTrip, Precisions);

// decompose then reconstruct gives the signal back to rounding, for both schemes, odd lengths
// and every level count the length allows.
TYPED_TEST(ApiRoundTrip, ReconstructsTheSignal) {
    using T = TypeParam;
    const double tol = std::is_same_v<T, float> ? 2e-5 : 1e-12;
    for (std::size_t frames : {2u, 3u, 37u, 130u}) {
        const QuatArray<T> q = random_signal<T>(frames, 5, unsigned(frames));
        for (Scheme s : {Scheme::haar, Scheme::linear})
            for (int levels = 1; levels <= max_levels(frames); ++levels) {
                const Decomposition<T> d = decompose(q.view(), {s, levels, false, {}});
                ASSERT_EQ(d.details.size(), std::size_t(levels));
                EXPECT_EQ(d.coarse.frames, level_length(frames, levels));
                for (int j = 1; j <= levels; ++j) EXPECT_EQ(d.details[j - 1].frames, detail_length(frames, j));
                const QuatArray<T> back = reconstruct(d);
                EXPECT_LE(max_distance<T>(back.view(), q.view()), tol)
                    << scheme_name(s) << ", " << levels << " levels of " << frames << " frames";
            }
    }
}

// Haar, one level, against the paper's formulas evaluated here: the coarse sample is the geodesic
// midpoint of each (even, odd) pair, and detail * coarse is the odd sample.
TYPED_TEST(ApiRoundTrip, HaarLevelOneIsTheMidpointAndTheQuotient) {
    using T = TypeParam;
    const double tol = std::is_same_v<T, float> ? 3e-6 : 1e-14;
    const QuatArray<T> q = random_signal<T>(40, 3, 7, 1.0);
    const Decomposition<T> d = decompose(q.view(), {Scheme::haar, 1, false, {}});
    for (std::size_t i = 0; i < 20; ++i)
        for (std::size_t j = 0; j < 3; ++j) {
            const Quat<double> e = at(q.view(), 2 * i, j), o = at(q.view(), 2 * i + 1, j);
            const Quat<double> c = at(d.coarse.view(), i, j), det = at(d.details[0].view(), i, j);
            EXPECT_NEAR(rotation_distance(c, e), rotation_distance(e, o) / 2, tol);
            EXPECT_NEAR(rotation_distance(c, o), rotation_distance(e, o) / 2, tol);
            EXPECT_LE(rotation_distance(det * c, o), tol);
        }
}

// Any strides give what the contiguous array gives, bit for bit: a [joints, frames, 4] buffer
// seen transposed (Fortran-like), and every other frame of a longer signal.
TYPED_TEST(ApiRoundTrip, StridedViewsGiveTheContiguousResult) {
    using T = TypeParam;
    const std::size_t frames = 50, joints = 4;
    const QuatArray<T> q = random_signal<T>(frames, joints, 3);
    std::vector<T> fortran(frames * joints * 4), stepped(2 * frames * joints * 4, T(7));
    for (std::size_t f = 0; f < frames; ++f)
        for (std::size_t j = 0; j < joints; ++j)
            for (std::size_t c = 0; c < 4; ++c) {
                fortran[(c * joints + j) * frames + f] = q.data[(f * joints + j) * 4 + c];  // column-major
                stepped[((2 * f) * joints + j) * 4 + c] = q.data[(f * joints + j) * 4 + c];
            }
    const QuatView<const T> fv{fortran.data(), frames, joints, 1, std::ptrdiff_t(frames), std::ptrdiff_t(frames * joints)};
    const QuatView<const T> sv{stepped.data(), frames, joints, std::ptrdiff_t(2 * joints * 4), 4, 1};
    const DenoiseOptions o = zero_options(Scheme::linear, 3, 2, false, {});
    const QuatArray<T> want = denoise(q.view(), o);
    EXPECT_TRUE(bitwise_equal<T>(denoise(fv, o).view(), want.view()));
    EXPECT_TRUE(bitwise_equal<T>(denoise(sv, o).view(), want.view()));
    const Decomposition<T> d = decompose(q.view(), {Scheme::linear, 3, false, {}});
    const Decomposition<T> df = decompose(fv, {Scheme::linear, 3, false, {}});
    for (int j = 0; j < 3; ++j) EXPECT_TRUE(bitwise_equal<T>(df.details[j].view(), d.details[j].view()));
    // Into a strided output, and in place.
    std::vector<T> out(frames * joints * 4);
    const QuatView<T> ov{out.data(), frames, joints, 1, std::ptrdiff_t(frames), std::ptrdiff_t(frames * joints)};
    reconstruct(view(d), ov);
    EXPECT_TRUE(bitwise_equal<T>(ov, reconstruct(d).view()));
    QuatArray<T> inplace = q;
    denoise<T>(inplace.view(), inplace.view(), o);
    EXPECT_TRUE(bitwise_equal<T>(inplace.view(), want.view()));
}

// Results do not depend on the thread count (bitwise).
TYPED_TEST(ApiRoundTrip, ThreadCountDoesNotChangeResults) {
    using T = TypeParam;
    const QuatArray<T> q = random_signal<T>(300, 70, 11);
    DenoiseOptions one = zero_options(Scheme::linear, 4, 2, false, Exec{std::nullopt, 1}), all = one;
    all.exec.threads = 0;
    EXPECT_TRUE(bitwise_equal<T>(denoise(q.view(), one).view(), denoise(q.view(), all).view()));
}

// ---- errors -------------------------------------------------------------------------------

TEST(ApiErrors, EveryContractIsCheckedWithTheCliPhrasing) {
    QuatArray<double> q = random_signal<double>(10, 2, 1);
    EXPECT_EQ(error_of([&] { decompose(q.view(), {Scheme::haar, 5, false, {}}); }),
              "InputError: cannot decompose 10 frames into 5 levels: allowed 1 to 4 (each level needs at least 2 samples)");
    EXPECT_EQ(error_of([&] { decompose(q.view(), {Scheme::haar, 0, false, {}}); }),
              "InputError: cannot decompose 10 frames into 0 levels: allowed 1 to 4 (each level needs at least 2 samples)");
    EXPECT_EQ(error_of([&] { denoise(q.view(), zero_options(Scheme::haar, 2, 3, false, {})); }),
              "InputError: zero 3 must be between 0 and levels 2");
    EXPECT_EQ(error_of([&] { decompose(QuatView<const double>::contiguous(q.data.data(), 0, 2)); }),
              "InputError: the rotations array has shape [0, 2, 4]; expected at least one frame and one joint");
    QuatArray<double> bad = q;
    bad.data[(3 * 2 + 1) * 4 + 0] *= 1.25;  // frame 3, joint 1: w scaled
    const double n = std::sqrt(1 + bad.data[(3 * 2 + 1) * 4] * bad.data[(3 * 2 + 1) * 4] -
                               q.data[(3 * 2 + 1) * 4] * q.data[(3 * 2 + 1) * 4]);
    ASSERT_GT(std::abs(n - 1), 1e-3);
    const std::string msg = error_of([&] { decompose(bad.view()); });
    EXPECT_EQ(msg.rfind("InputError: quaternion at frame 3, joint 1 has norm ", 0), 0u) << msg;
    EXPECT_NE(msg.find("(expected 1 within 0.001; renormalize accepts it)"), std::string::npos) << msg;
    // With renormalize it is accepted, and the result is the renormalized input's.
    QuatArray<double> fixed = bad;
    const Quat<double> u = normalize(Quat<double>{fixed.data[28], fixed.data[29], fixed.data[30], fixed.data[31]});
    fixed.data[28] = u.w, fixed.data[29] = u.x, fixed.data[30] = u.y, fixed.data[31] = u.z;
    EXPECT_LE(max_distance<double>(denoise(bad.view(), zero_options(Scheme::linear, 2, 1, true, {})).view(),
                                   denoise(fixed.view(), zero_options(Scheme::linear, 2, 1, false, {})).view()),
              1e-15);
    bad.data[5] = std::nan("");
    EXPECT_EQ(error_of([&] { decompose(bad.view()); }), "InputError: non-finite value at frame 0, joint 1 (x = nan)");
    std::fill(bad.data.begin() + 8, bad.data.begin() + 12, 0.0);
    EXPECT_EQ(error_of([&] { decompose(bad.view(), {Scheme::linear, 2, true, {}}); }),
              "InputError: non-finite value at frame 0, joint 1 (x = nan)");
    bad.data[5] = 0;
    EXPECT_EQ(error_of([&] { decompose(bad.view(), {Scheme::linear, 2, true, {}}); }),
              "InputError: quaternion at frame 1, joint 0 has norm 0 (too small to renormalize)");
    EXPECT_EQ(error_of([&] { decompose(q.view(), {Scheme::linear, 2, false, {Arch(99), 1}}); }).rfind("InputError: architecture ", 0), 0u);
}

TEST(ApiErrors, ReconstructChecksEveryBand) {
    const QuatArray<double> q = random_signal<double>(11, 2, 2);
    const Decomposition<double> d = decompose(q.view(), {Scheme::linear, 2, false, {}});
    DecompositionView<double> v = view(d);
    v.details.pop_back();
    EXPECT_EQ(error_of([&] { reconstruct(v); }),
              "InputError: the decomposition has 1 detail arrays; expected 2 (one per level, finest first)");
    v = view(d);
    std::swap(v.details[0], v.details[1]);
    EXPECT_EQ(error_of([&] { reconstruct(v); }),
              "InputError: detail_1 has shape [3, 2, 4]; expected [5, 2, 4] for linear, 2 levels of 11 frames");
    v = view(d);
    v.coarse.joints = 1;
    EXPECT_EQ(error_of([&] { reconstruct(v); }),
              "InputError: coarse has shape [3, 1, 4]; expected [3, 2, 4] for linear, 2 levels of 11 frames");
    v = view(d);
    v.levels = 5;
    EXPECT_EQ(error_of([&] { reconstruct(v); }),
              "InputError: cannot decompose 11 frames into 5 levels: allowed 1 to 4 (each level needs at least 2 samples)");
    Decomposition<double> e = d;
    e.details[1].data[4] = 2;  // row 0, joint 1: w = 2
    const std::string msg = error_of([&] { reconstruct(e); });
    EXPECT_EQ(msg.rfind("InputError: detail_2: quaternion at frame 0, joint 1 has norm ", 0), 0u) << msg;
    EXPECT_NO_THROW(reconstruct(e, {true, {}}));
    std::vector<double> small(4 * 2 * 10);
    EXPECT_EQ(error_of([&] { reconstruct(view(d), QuatView<double>::contiguous(small.data(), 10, 2)); }),
              "InputError: the output has shape [10, 2, 4]; expected [11, 2, 4]");
}

// ---- agreement with the CLI ---------------------------------------------------------------

int run_cli(const std::string& args) {
    const int rc = std::system((std::string(QLIFT_CLI_PATH) + " " + args + " >/dev/null 2>&1").c_str());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

// The API gives bitwise what `qlift denoise` and `qlift decompose` write, on a bundled clip in
// float and double (the CLI and the API take the same architecture: $QLIFT_ARCH or the best).
TEST(ApiVsCli, DenoiseAndDecomposeAreBitwiseTheCommands) {
    testing::TempDir dir("api-cli");
    const std::string in = (dir / "in.h5").string();
    for (const char* precision : {"float", "double"}) {
        SCOPED_TRACE(precision);
        ASSERT_EQ(run_cli("import " + data_dir + "/cmu_131_03.bvh " + in + " --force --precision " + precision), 0);
        ASSERT_EQ(run_cli("denoise " + in + " " + (dir / "den.h5").string() + " --force --scheme linear --levels 4 --zero 2"), 0);
        ASSERT_EQ(run_cli("decompose " + in + " " + (dir / "dec.h5").string() + " --force --scheme haar --levels 3"), 0);
        const Archive a(in), den(dir / "den.h5"), dec(dir / "dec.h5");
        ASSERT_EQ(a.clips(), std::vector<std::string>{"cmu_131_03"});
        const Exec exec{arch_from_environment(), 0};
        auto check = [&]<class T>() {
            const QuatArray<T> q = a.rotations<T>("cmu_131_03");
            const QuatArray<T> mine = denoise(q.view(), zero_options(Scheme::linear, 4, 2, false, exec));
            EXPECT_TRUE(bitwise_equal<T>(mine.view(), den.rotations<T>("cmu_131_03").view()));
            const Decomposition<T> d = decompose(q.view(), {Scheme::haar, 3, false, exec});
            const Decomposition<T> stored = dec.decomposition<T>("cmu_131_03");
            EXPECT_EQ(stored.scheme, Scheme::haar);
            EXPECT_EQ(stored.frames, q.frames);
            EXPECT_TRUE(bitwise_equal<T>(d.coarse.view(), stored.coarse.view()));
            for (int j = 0; j < 3; ++j) EXPECT_TRUE(bitwise_equal<T>(d.details[j].view(), stored.details[j].view()));
        };
        if (std::string(precision) == "float") check.template operator()<float>();
        else check.template operator()<double>();
        // The archive job gives the command's bytes of rotations too.
        ArchiveJob job;
        job.in = in;
        job.out = dir / "job.h5";
        job.overwrite = true;
        job.options.exec = exec;
        job.options.method = DenoiseMethod::zero;
        job.options.levels = 4;
        job.options.zero = 2;
        const ArchiveJobResult r = run_archive_job(job);
        EXPECT_EQ(r.clips, 1u);
        EXPECT_GT(r.max_change, 0);
        EXPECT_TRUE(bitwise_equal<double>(Archive(job.out).rotations<double>("cmu_131_03").view(),
                                          den.rotations<double>("cmu_131_03").view()));
    }
}

// The threshold methods: the automatic default (`qlift denoise IN OUT`, no option) and a chosen
// threshold are bitwise the command's output, in float and double; the report's noise is the
// figure the archive job (and so the command's summary) gives.
std::string cli_error(const std::string& args, const std::string& err_file, int status = 1) {
    const int rc = std::system((std::string(QLIFT_CLI_PATH) + " " + args + " >/dev/null 2>" + err_file).c_str());
    EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == status) << args;
    std::string line;
    if (FILE* f = std::fopen(err_file.c_str(), "r")) {
        char buf[1024];
        if (std::fgets(buf, sizeof buf, f)) line = buf;
        std::fclose(f);
    }
    if (!line.empty() && line.back() == '\n') line.pop_back();
    return line;
}

TEST(ApiVsCli, ThresholdDenoisingIsBitwiseTheCommand) {
    testing::TempDir dir("api-cli-thr");
    const std::string in = (dir / "in.h5").string(), aut = (dir / "auto.h5").string(), thr = (dir / "thr.h5").string();
    const Exec exec{arch_from_environment(), 0};
    for (const char* precision : {"float", "double"}) {
        SCOPED_TRACE(precision);
        ASSERT_EQ(run_cli("import " + data_dir + "/cmu_131_03.bvh " + in + " --force --precision " + precision), 0);
        ASSERT_EQ(run_cli("denoise " + in + " " + aut + " --force"), 0);
        ASSERT_EQ(run_cli("denoise " + in + " " + thr + " --force --threshold hard --rule bayes --shifts 2 --levels 3 --scheme haar"), 0);
        const Archive a(in), da(aut), dt(thr);
        auto check = [&]<class T>() {
            const QuatArray<T> q = a.rotations<T>("cmu_131_03");
            DenoiseOptions o;  // the defaults: automatic
            o.exec = exec;
            DenoiseReport rep;
            const QuatArray<T> mine = denoise(q.view(), o, &rep);
            EXPECT_TRUE(bitwise_equal<T>(mine.view(), da.rotations<T>("cmu_131_03").view()));
            EXPECT_EQ(rep.levels, 5);  // min(5, max_levels(1102))
            EXPECT_EQ(rep.noise.size(), q.joints);
            double mean = 0;
            for (double s : rep.noise) {
                EXPECT_GE(s, 0);  // a still joint has none
                mean += s;
            }
            EXPECT_GT(mean, 0);
            EXPECT_NEAR(rep.mean_noise, mean / double(q.joints), 1e-15);
            // The archive job's defaults are the command's too, with the same noise figure.
            ArchiveJob job;
            job.in = in;
            job.out = dir / "job.h5";
            job.overwrite = true;
            job.options.exec = exec;
            const ArchiveJobResult r = run_archive_job(job);
            EXPECT_EQ(r.noise, rep.mean_noise);
            EXPECT_TRUE(bitwise_equal<T>(Archive(job.out).rotations<T>("cmu_131_03").view(), mine.view()));
            DenoiseOptions t;
            t.method = DenoiseMethod::threshold, t.scheme = Scheme::haar, t.levels = 3;
            t.mode = ThresholdMode::hard, t.rule = ThresholdRule::bayes, t.shifts = 2, t.exec = exec;
            EXPECT_TRUE(bitwise_equal<T>(denoise(q.view(), t).view(), dt.rotations<T>("cmu_131_03").view()));
            // A fixed tau: radians in the API, degrees on the command line; and with compression.
            ASSERT_EQ(run_cli("denoise " + in + " " + thr + " --force --threshold soft --tau 2 --compression deflate"), 0);
            t.mode = ThresholdMode::soft, t.rule = ThresholdRule::fixed, t.tau = 2 * 3.14159265358979323846 / 180;
            t.scheme = Scheme::linear, t.levels = 0, t.shifts = automatic_shifts;  // the command's default
            EXPECT_TRUE(bitwise_equal<T>(denoise(q.view(), t).view(), Archive(thr).rotations<T>("cmu_131_03").view()));
            job.options.method = DenoiseMethod::threshold, job.options.mode = t.mode, job.options.rule = t.rule, job.options.tau = t.tau;
            job.compression = Compression::deflate(1);
            run_archive_job(job);
            EXPECT_TRUE(bitwise_equal<T>(Archive(job.out).rotations<T>("cmu_131_03").view(),
                                         Archive(thr).rotations<T>("cmu_131_03").view()));
        };
        if (std::string(precision) == "float") check.template operator()<float>();
        else check.template operator()<double>();
    }
    // Error paths in the CLI's words (the API's without the option dashes).
    const QuatArray<double> q = Archive(in).rotations<double>("cmu_131_03");
    DenoiseOptions t;
    t.method = DenoiseMethod::threshold, t.levels = 3, t.shifts = 9;
    const std::string api = error_of([&] { denoise(q.view(), t); });
    EXPECT_EQ(api, "InputError: shifts 9 must be between 1 and 2^levels = 8");
    const std::string cli = cli_error("denoise " + in + " " + thr + " --force --levels 3 --shifts 9", (dir / "err").string(),
                                      64);  // with --levels given: a usage error
    EXPECT_NE(cli.find("--" + api.substr(std::string("InputError: ").size())), std::string::npos) << cli;
    t.shifts = 0;
    EXPECT_EQ(error_of([&] { denoise(q.view(), t); }), "InputError: shifts 0 must be between 1 and 2^levels = 8");
    t.shifts = 1, t.rule = ThresholdRule::fixed, t.tau = -1;
    EXPECT_EQ(error_of([&] { denoise(q.view(), t); }), "InputError: tau -1 is not a threshold (expected radians >= 0)");
    DenoiseOptions z;
    z.method = DenoiseMethod::zero;
    EXPECT_EQ(error_of([&] { denoise(q.view(), z); }), "InputError: levels is required with method zero");
    z.levels = 12;
    EXPECT_EQ(error_of([&] { denoise(q.view(), z); }),
              "InputError: cannot decompose 1102 frames into 12 levels: allowed 1 to 11 (each level needs at least 2 samples)");
}

// resample gives `qlift resample`'s rotations bitwise on a bundled clip; features has the
// command's columns and windows (its values are compared with the command's table bitwise in
// tests/python, which reads the HDF5 table with h5py).
TEST(ApiVsCli, ResampleIsBitwiseTheCommandAndFeaturesHaveItsColumns) {
    testing::TempDir dir("api-cli-res");
    const std::string in = (dir / "in.h5").string(), out = (dir / "r.h5").string();
    ASSERT_EQ(run_cli("import " + data_dir + "/cmu_131_03.bvh " + in + " --force --precision float"), 0);
    ASSERT_EQ(run_cli("resample " + in + " " + out + " --force --rate 50 --method bezier"), 0);
    const Archive a(in);
    const QuatArray<float> q = a.rotations<float>("cmu_131_03");
    const double rate = a.info("cmu_131_03").frame_rate;
    const Exec exec{arch_from_environment(), 0};
    const QuatArray<float> mine = resample(q.view(), rate, 50.0, Interp::bezier, exec);
    EXPECT_EQ(mine.frames, std::size_t(std::floor((q.frames - 1) * 50.0 / rate)) + 1);
    EXPECT_TRUE(bitwise_equal<float>(mine.view(), Archive(out).rotations<float>("cmu_131_03").view()));
    EXPECT_TRUE(bitwise_equal<float>(resample(q.view(), rate, rate).view(), q.view()));  // same rate: the input
    EXPECT_EQ(error_of([&] { resample(q.view(), rate, 0.0); }).rfind("InputError: ", 0), 0u);

    const std::vector<std::string> names = a.strings("cmu_131_03", "joint_names");
    std::vector<int> parents;
    for (double p : a.dataset("cmu_131_03", "parents")) parents.push_back(int(p));
    FeaturesOptions o;
    o.frame = JointFrame::local, o.all_statistics = true, o.window = 2, o.hop = 1;
    const FeatureTable t = features(q.view(), rate, names, parents, o);
    // Every statistic of every joint: 3 levels x 4 detail statistics + 10 coarse ones.
    EXPECT_EQ(t.columns.size(), names.size() * (3 * 4 + 10));
    EXPECT_EQ(t.columns[0], names[0] + "/1/log_energy");
    EXPECT_EQ(t.values.size(), t.rows * t.columns.size());
    // 1102 frames at 120 Hz = 9.18 s: windows of 2 s every 1 s start at 0 .. 7 s.
    EXPECT_EQ(t.rows, 8u);
    EXPECT_EQ(t.start_frame[1], 120);
    EXPECT_EQ(error_of([&] { features(q.view(), rate, names, {}); }).rfind("InputError: parents missing", 0), 0u);
}

// The kept blocks are bounded in bytes, not only in number: freeing more than the limit keeps
// at most kept_memory_limit, preferring the larger blocks; a block past the limit is never kept.
TEST(ApiMemory, KeptBlocksAreCappedInBytes) {
    release_cached_memory();
    constexpr std::size_t mib = std::size_t(1) << 20;
    const std::size_t default_limit = set_cached_memory_limit(256 * mib);  // the figures below are for 256 MiB
    EXPECT_EQ(default_limit, kept_memory_limit);
    std::vector<void*> blocks;
    for (std::size_t size : {100 * mib, 100 * mib, 60 * mib, 40 * mib, 20 * mib, 20 * mib, 20 * mib})
        blocks.push_back(allocate_array_memory(size));  // untouched: no page is faulted in
    for (void* p : blocks) free_array_memory(p);
    EXPECT_LE(cached_memory(), 256 * mib);
    EXPECT_GE(cached_memory(), 240 * mib);  // 100 + 100 + 40 (the 60 MiB one would pass the limit), give or take headers
    void* huge = allocate_array_memory(256 * mib + mib);
    const std::size_t before = cached_memory();
    free_array_memory(huge);
    EXPECT_EQ(cached_memory(), before);
    // A reused block is accounted at its true size when it comes back.
    void* again = allocate_array_memory(90 * mib);  // takes one of the 100 MiB blocks
    EXPECT_LT(cached_memory(), before);
    free_array_memory(again);
    EXPECT_EQ(cached_memory(), before);
    // A lower limit releases the smallest blocks beyond it; a higher one keeps more.
    EXPECT_EQ(set_cached_memory_limit(210 * mib), 256 * mib);
    EXPECT_LE(cached_memory(), 210 * mib);
    EXPECT_GE(cached_memory(), 200 * mib);  // the two 100 MiB blocks
    EXPECT_EQ(set_cached_memory_limit(kept_memory_limit), 210 * mib);
    const std::size_t kept = cached_memory();
    EXPECT_EQ(release_cached_memory(), kept);
    EXPECT_EQ(cached_memory(), 0u);
}

// ---- files and side effects ----------------------------------------------------------------

TEST(ApiFiles, BvhArchiveWriteAndReadBack) {
    const BvhClip c = read_bvh(data_dir + "/cmu_131_03.bvh");
    EXPECT_GT(c.frames, 100u);
    EXPECT_EQ(c.rotations.size(), c.frames * c.joints * 4);
    EXPECT_EQ(c.translations.size(), c.frames * c.joints * 3);
    EXPECT_EQ(c.joint_names.size(), c.joints);
    EXPECT_EQ(c.parents[0], -1);
    EXPECT_EQ(c.channels[0].size(), 6u);
    EXPECT_NEAR(c.frame_rate, 120, 1e-3);  // Frame Time: 0.008333
    testing::TempDir dir("api-files");
    {
        ArchiveOutput out(dir / "a.h5");
        const auto v = QuatView<const double>::contiguous(c.rotations.data(), c.frames, c.joints);
        out.add_clip<double>("walk", v, c.frame_rate, Precision::f64, c.joint_names, c.parents);
        out.add_decomposition<double>("walk", view(decompose(v, {Scheme::haar, 2, false, {}})), Precision::f64);
        out.commit();
    }
    const Archive a(dir / "a.h5");
    const ClipInfo i = a.info("walk");
    EXPECT_EQ(i.frames, c.frames);
    EXPECT_TRUE(i.has_decomposition);
    EXPECT_EQ(i.scheme, Scheme::haar);
    EXPECT_EQ(i.levels, 2);
    EXPECT_EQ(a.strings("walk", "joint_names"), c.joint_names);
    EXPECT_EQ(a.rotations<double>("walk").data, c.rotations);
    EXPECT_EQ(error_of([&] { ArchiveOutput again(dir / "a.h5"); }),
              "FileError: " + (dir / "a.h5").string() + ": exists");  // OutputExists: the front ends add how to replace it
    EXPECT_EQ(error_of([&] { Archive missing(dir / "missing.h5"); }).rfind("FileError: " + (dir / "missing.h5").string(), 0), 0u);
    EXPECT_EQ(error_of([&] { read_bvh(dir / "missing.bvh"); }).rfind("FileError: " + (dir / "missing.bvh").string(), 0), 0u);
}

// The library installs no signal handler: inside Python, SIGINT must stay KeyboardInterrupt.
// Writing an archive and a failed write leave SIGINT, SIGTERM and SIGHUP as they were.
TEST(ApiFiles, WritingInstallsNoSignalHandler) {
    testing::TempDir dir("api-signals");
    auto handlers = [] {
        std::vector<void (*)(int)> h;
        for (int sig : {SIGINT, SIGTERM, SIGHUP, SIGXFSZ}) {
            struct sigaction old {};
            ::sigaction(sig, nullptr, &old);
            h.push_back(old.sa_handler);
        }
        return h;
    };
    const auto before = handlers();
    {
        ArchiveOutput out(dir / "a.h5");
        const QuatArray<float> q = random_signal<float>(4, 1, 1);
        out.add_clip<float>("c", q.view(), 30, Precision::f32);
        EXPECT_EQ(handlers(), before);
        out.commit();
    }
    { ArchiveOutput abandoned(dir / "b.h5"); }
    EXPECT_EQ(handlers(), before);
}

// ---- interpolation -------------------------------------------------------------------------

TEST(ApiInterpolation, ArraysFollowTheClosedForms) {
    std::mt19937_64 rng(5);
    const std::size_t n = 64;
    std::vector<double> a(4 * n), b(4 * n), t(n), out(4 * n), s0(4 * n), s1(4 * n);
    std::uniform_real_distribution<double> u(0, 1);
    for (std::size_t i = 0; i < n; ++i) {
        const Quat<double> qa = random_rotation<double>(rng), qb = random_rotation<double>(rng);
        a[4 * i] = qa.w, a[4 * i + 1] = qa.x, a[4 * i + 2] = qa.y, a[4 * i + 3] = qa.z;
        b[4 * i] = qb.w, b[4 * i + 1] = qb.x, b[4 * i + 2] = qb.y, b[4 * i + 3] = qb.z;
        t[i] = u(rng);
    }
    auto q = [](const std::vector<double>& v, std::size_t i) { return Quat<double>{v[4 * i], v[4 * i + 1], v[4 * i + 2], v[4 * i + 3]}; };
    slerp(n, a.data(), b.data(), t.data(), out.data());
    for (std::size_t i = 0; i < n; ++i) {  // on the arc: t of the way from a, 1 - t from b
        const double whole = rotation_distance(q(a, i), q(b, i));
        EXPECT_NEAR(rotation_distance(q(a, i), q(out, i)), t[i] * whole, 1e-12);
        EXPECT_NEAR(rotation_distance(q(out, i), q(b, i)), (1 - t[i]) * whole, 1e-12);
    }
    // squad and bezier with every control point equal to the ends reduce to slerp.
    std::vector<double> sq(4 * n), bz(4 * n);
    squad(n, a.data(), b.data(), a.data(), b.data(), t.data(), sq.data());
    for (std::size_t i = 0; i < n; ++i) EXPECT_LE(rotation_distance(q(sq, i), q(out, i)), 1e-12);  // slerp(x, x, k) = x
    std::vector<double> zeros(n, 0.0), ones(n, 1.0);
    bezier(n, a.data(), b.data(), a.data(), b.data(), zeros.data(), bz.data());
    for (std::size_t i = 0; i < n; ++i) EXPECT_LE(rotation_distance(q(bz, i), q(a, i)), 1e-12);
    bezier(n, a.data(), b.data(), a.data(), b.data(), ones.data(), bz.data());
    for (std::size_t i = 0; i < n; ++i) EXPECT_LE(rotation_distance(q(bz, i), q(b, i)), 1e-12);
    squad_controls(n, a.data(), s0.data());
    EXPECT_EQ(q(s0, 0).w, q(a, 0).w);
}

}  // namespace
}  // namespace qlift
