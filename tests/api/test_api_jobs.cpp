// The archive jobs of the public API (engine/api/jobs.hpp): import, denoise, resample, features
// and export of an archive give what the per-array API computes on the same rotations; the
// observer sees every clip, block and skipped file; a CancelFlag stops a job with nothing left;
// an existing output is an OutputExists.

#include <map>
#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "engine/api/qlift.hpp"
#include "tests/fixtures/quat_testing.hpp"
#include "tests/fixtures/temp_dir.hpp"

namespace qlift {
namespace {

namespace fs = std::filesystem;
using testing::rotation_distance;

const fs::path data_dir = QLIFT_TEST_DATA_DIR;

using testing::bitwise_equal;  // tests/fixtures/quat_testing.hpp

// Everything the observer is told, in order.
struct Recorder : JobObserver {
    std::vector<std::string> events;
    std::vector<JobClip> clips;
    std::size_t started_with = 0;
    void started(std::size_t n) override {
        started_with = n;
        events.push_back("started " + std::to_string(n));
    }
    void blocks_started(const std::string& c, std::size_t n) override {
        events.push_back("blocks " + c + " " + std::to_string(n));
    }
    void block_done(const std::string& c, std::size_t first, std::size_t last) override {
        events.push_back("block " + c + " " + std::to_string(first) + " " + std::to_string(last));
    }
    void blocks_finished(const std::string& c) override { events.push_back("blocks done " + c); }
    void clip_done(const JobClip& c) override {
        clips.push_back(c);
        events.push_back("clip " + c.clip + (c.skipped ? " skipped" : ""));
    }
    void skipped(const fs::path& file, const std::string& message) override {
        events.push_back("skip " + file.filename().string() + ": " + message);
    }
};

// Files left in a folder (temporaries included).
std::size_t files_in(const fs::path& dir) {
    std::size_t n = 0;
    for (const auto& e : fs::recursive_directory_iterator(dir)) n += e.is_regular_file();
    return n;
}

// Two bundled BVH files imported in double: the archive holds read_bvh's rotations exactly.
TEST(ApiJobs, ImportStoresWhatReadBvhReads) {
    testing::TempDir dir("api-jobs");
    fs::create_directories(dir / "in");
    fs::copy_file(data_dir / "cmu_131_03.bvh", dir / "in" / "a.bvh");
    fs::copy_file(data_dir / "louise.bvh", dir / "in" / "b.bvh");
    ImportJob job;
    job.inputs = {dir / "in"};
    job.out = dir / "m.h5";
    job.precision = Precision::f64;
    Recorder rec;
    const ImportResult r = import_bvh(job, {.observer = &rec});
    EXPECT_EQ(r.clips, 2u);
    EXPECT_EQ(r.skipped, 0u);
    const BvhClip a = read_bvh(data_dir / "cmu_131_03.bvh"), b = read_bvh(data_dir / "louise.bvh");
    EXPECT_EQ(r.frames, a.frames + b.frames);
    EXPECT_EQ(r.max_joints, std::max(a.joints, b.joints));
    ASSERT_EQ(rec.started_with, 2u);
    ASSERT_EQ(rec.clips.size(), 2u);
    EXPECT_EQ(rec.clips[0].clip, "a");
    EXPECT_EQ(rec.clips[0].frames, a.frames);
    EXPECT_EQ(rec.clips[0].joints, a.joints);
    EXPECT_DOUBLE_EQ(rec.clips[0].frame_rate, a.frame_rate);
    EXPECT_EQ(rec.clips[1].clip, "b");
    const Archive out(job.out);
    ASSERT_EQ(out.clips(), (std::vector<std::string>{"a", "b"}));
    const QuatArray<double> stored = out.rotations<double>("a");
    EXPECT_TRUE(bitwise_equal<double>(stored.view(), QuatView<const double>::contiguous(a.rotations.data(), a.frames, a.joints)));
    EXPECT_EQ(out.strings("a", "joint_names"), a.joint_names);
}

// Whatever the precision and storage, every clip's rotations are read_bvh's (rounded to nearest
// in float32) and its translations read_bvh's, bit for bit: the import encodes the chunks on
// its own threads, and HDF5's filters must read back what the parser read.
TEST(ApiJobs, ImportStoresReadBvhValuesInEveryPrecisionAndStorage) {
    testing::TempDir dir("api-jobs");
    fs::create_directories(dir / "in");
    fs::copy_file(data_dir / "cmu_131_03.bvh", dir / "in" / "a.bvh");
    fs::copy_file(data_dir / "louise.bvh", dir / "in" / "b.bvh");
    const BvhClip parsed[2] = {read_bvh(data_dir / "cmu_131_03.bvh"), read_bvh(data_dir / "louise.bvh")};
    for (const Precision precision : {Precision::f32, Precision::f64})
        for (const char* compression : {"none", "deflate:2"}) {
            ImportJob job;
            job.inputs = {dir / "in"};
            job.out = dir / (std::string(compression == std::string("none") ? "n" : "d") +
                             (precision == Precision::f32 ? "32" : "64") + ".h5");
            job.precision = precision;
            job.compression = *Compression::parse(compression);
            import_bvh(job);
            const Archive out(job.out);
            for (int i = 0; i < 2; ++i) {
                const std::string clip = i == 0 ? "a" : "b";
                SCOPED_TRACE(clip + " " + compression + (precision == Precision::f32 ? " f32" : " f64"));
                const BvhClip& c = parsed[i];
                std::vector<std::size_t> shape;
                const std::vector<double> rotations = out.dataset(clip, "rotations", &shape);
                EXPECT_EQ(shape, (std::vector<std::size_t>{c.frames, c.joints, 4}));
                ASSERT_EQ(rotations.size(), c.rotations.size());
                std::size_t differ = 0;
                for (std::size_t k = 0; k < rotations.size(); ++k) {
                    const double want = precision == Precision::f32 ? double(float(c.rotations[k])) : c.rotations[k];
                    differ += std::bit_cast<std::uint64_t>(rotations[k]) != std::bit_cast<std::uint64_t>(want);
                }
                EXPECT_EQ(differ, 0u);
                const std::vector<double> translations = out.dataset(clip, "translations", &shape);
                EXPECT_EQ(shape, (std::vector<std::size_t>{c.frames, c.joints, 3}));
                EXPECT_EQ(translations, c.translations);
            }
        }
}

// A bad file in a folder is reported and skipped; strict refuses the whole import; an existing
// output is refused as OutputExists.
TEST(ApiJobs, ImportSkipsBadFilesAndWordsErrorsForItsCaller) {
    testing::TempDir dir("api-jobs");
    fs::create_directories(dir / "in");
    fs::copy_file(data_dir / "cmu_131_03.bvh", dir / "in" / "good.bvh");
    std::ofstream(dir / "in" / "bad.bvh") << "HIERARCHY\nROOT Hips\n{\n";
    ImportJob job;
    job.inputs = {dir / "in"};
    job.out = dir / "m.h5";
    Recorder rec;
    const ImportResult r = import_bvh(job, {.observer = &rec});
    EXPECT_EQ(r.clips, 1u);
    EXPECT_EQ(r.skipped, 1u);
    bool reported = false;
    for (const auto& e : rec.events)  // "skip bad.bvh: <path>/bad.bvh:<line>: ..."
        reported |= e.rfind("skip bad.bvh: ", 0) == 0 && e.find("bad.bvh", 14) != std::string::npos;
    EXPECT_TRUE(reported) << "no skip event naming bad.bvh";
    ASSERT_EQ(rec.clips.size(), 2u);
    EXPECT_TRUE(rec.clips[0].skipped);  // "bad" sorts first
    EXPECT_FALSE(rec.clips[1].skipped);

    job.out = dir / "strict.h5";
    job.strict = true;
    try {
        import_bvh(job);
        ADD_FAILURE() << "strict import of a bad file succeeded";
    } catch (const FileError& e) {
        EXPECT_NE(std::string(e.what()).find("(strict: nothing imported)"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(job.out));

    job.strict = false;
    job.out = dir / "m.h5";  // exists
    try {
        import_bvh(job);
        ADD_FAILURE() << "an existing output was replaced without overwrite";
    } catch (const OutputExists& e) {  // structured: each front end says how to replace it
        EXPECT_EQ(std::string(e.what()), job.out.string() + ": exists");
        EXPECT_EQ(e.path, job.out);
        EXPECT_TRUE(e.replaceable);
    }
}

// The archive jobs compute what the per-array API computes on the stored rotations: denoise
// (automatic, and zero in frame blocks), resample and features, bitwise.
TEST(ApiJobs, DenoiseResampleFeaturesAreThePerArrayResults) {
    testing::TempDir dir("api-jobs");
    ImportJob imp;
    imp.inputs = {data_dir / "cmu_131_03.bvh"};
    imp.out = dir / "m.h5";
    import_bvh(imp);
    const Archive in(imp.out);
    const QuatArray<float> q = in.rotations<float>("cmu_131_03");
    const double rate = in.info("cmu_131_03").frame_rate;
    std::vector<int> parents;
    for (double p : in.dataset("cmu_131_03", "parents")) parents.push_back(int(p));
    const std::vector<std::string> names = in.strings("cmu_131_03", "joint_names");

    ArchiveJob job;
    job.in = imp.out;
    job.out = dir / "auto.h5";
    Recorder rec;
    const ArchiveJobResult r = run_archive_job(job, {.observer = &rec});
    DenoiseReport report;
    const QuatArray<float> mine = denoise(q.view(), {}, &report);
    EXPECT_TRUE(bitwise_equal<float>(Archive(job.out).rotations<float>("cmu_131_03").view(), mine.view()));
    EXPECT_DOUBLE_EQ(r.noise, report.mean_noise);
    ASSERT_EQ(rec.clips.size(), 1u);
    EXPECT_EQ(rec.clips[0].frames, q.frames);
    EXPECT_EQ(rec.clips[0].levels, report.levels);
    EXPECT_GT(rec.clips[0].max_change, 0);

    // The paper's method in blocks of 300 frames: the blocks cover the clip in order.
    job.out = dir / "zero.h5";
    job.options.method = DenoiseMethod::zero;
    job.options.levels = 3;
    job.options.zero = 1;
    job.block_frames = 300;
    Recorder blocks;
    run_archive_job(job, {.observer = &blocks});
    DenoiseOptions zero_options;
    zero_options.levels = 3, zero_options.method = DenoiseMethod::zero, zero_options.zero = 1;
    const QuatArray<float> zeroed = denoise(q.view(), zero_options);
    EXPECT_TRUE(bitwise_equal<float>(Archive(job.out).rotations<float>("cmu_131_03").view(), zeroed.view()));
    std::size_t next = 0, nblocks = 0;
    for (const auto& e : blocks.events)
        if (e.rfind("block cmu_131_03 ", 0) == 0) {
            std::size_t first = 0, last = 0;
            ASSERT_EQ(std::sscanf(e.c_str(), "block cmu_131_03 %zu %zu", &first, &last), 2);
            EXPECT_EQ(first, next);
            EXPECT_GT(last, first);
            next = last;
            ++nblocks;
        }
    EXPECT_EQ(next, q.frames);
    EXPECT_GE(nblocks, 3u);

    ResampleJob rs;
    rs.in = imp.out;
    rs.out = dir / "r.h5";
    rs.rate = 30;
    Recorder rrec;
    const ResampleJobResult rr = resample_archive(rs, {.observer = &rrec});
    EXPECT_EQ(rr.clips, 1u);
    const QuatArray<float> resampled = resample(q.view(), rate, 30.0);
    EXPECT_TRUE(bitwise_equal<float>(Archive(rs.out).rotations<float>("cmu_131_03").view(), resampled.view()));
    ASSERT_EQ(rrec.clips.size(), 1u);
    EXPECT_EQ(rrec.clips[0].frames_out, resampled.frames);

    FeaturesJob fj;
    fj.in = imp.out;
    fj.out = dir / "f.h5";
    const FeaturesJobResult fr = features_archive(fj);
    const FeatureTable t = features(q.view(), rate, names, parents);
    EXPECT_EQ(fr.rows, t.rows);
    EXPECT_EQ(fr.columns, t.columns.size());
}

// A cancel request before the start or during the job: Cancelled, and nothing in the folder
// but the input.
TEST(ApiJobs, CancelLeavesNothing) {
    testing::TempDir dir("api-jobs"), src("api-jobs-src");
    fs::copy_file(data_dir / "cmu_131_03.bvh", src / "a.bvh");  // two small clips
    fs::copy_file(data_dir / "cmu_131_03.bvh", src / "b.bvh");
    ImportJob imp;
    imp.inputs = {src / "a.bvh", src / "b.bvh"};
    imp.out = dir / "m.h5";
    import_bvh(imp);
    ASSERT_EQ(files_in(dir.path()), 1u);

    CancelFlag cancel;
    cancel.request();
    ArchiveJob job;
    job.in = imp.out;
    job.out = dir / "out.h5";
    job.options.method = DenoiseMethod::zero;
    job.options.levels = 3;
    EXPECT_THROW(run_archive_job(job, {.cancel = &cancel}), Cancelled);
    EXPECT_EQ(files_in(dir.path()), 1u);

    // Raised from the observer after the first clip (as a signal handler would, between clips).
    struct CancelAfterOne : JobObserver {
        CancelFlag* flag;
        std::size_t done = 0;
        void clip_done(const JobClip&) override {
            ++done;
            flag->request();
        }
    } observer;
    observer.flag = &cancel;
    cancel.reset();
    EXPECT_THROW(run_archive_job(job, {.observer = &observer, .cancel = &cancel}), Cancelled);
    EXPECT_EQ(observer.done, 1u);
    EXPECT_EQ(files_in(dir.path()), 1u);

    cancel.reset();
    observer.done = 0;
    imp.out = dir / "again.h5";
    EXPECT_THROW(import_bvh(imp, {.observer = &observer, .cancel = &cancel}), Cancelled);
    EXPECT_EQ(files_in(dir.path()), 1u);

    cancel.reset();
    ResampleJob rs;
    rs.in = job.in;
    rs.out = dir / "r.h5";
    rs.rate = 30;
    EXPECT_THROW(resample_archive(rs, {.observer = &observer, .cancel = &cancel}), Cancelled);
    EXPECT_EQ(files_in(dir.path()), 1u);

    cancel.reset();
    FeaturesJob fj;
    fj.in = job.in;
    fj.out = dir / "f.csv";
    EXPECT_THROW(features_archive(fj, {.observer = &observer, .cancel = &cancel}), Cancelled);
    EXPECT_EQ(files_in(dir.path()), 1u);

    cancel.reset();
    ExportJob exp;
    exp.in = job.in;
    exp.out_dir = dir / "bvh";
    EXPECT_THROW(export_bvh(exp, {.observer = &observer, .cancel = &cancel}), Cancelled);
    EXPECT_FALSE(fs::exists(exp.out_dir));
    EXPECT_EQ(files_in(dir.path()), 1u);

    cancel.reset();
    CompressJob cj;
    cj.in = job.in;
    cj.out = dir / "c.h5";
    EXPECT_THROW(compress_archive(cj, {.observer = &observer, .cancel = &cancel}), Cancelled);
    EXPECT_EQ(files_in(dir.path()), 1u);

    // decompress, of an archive compressed uncancelled (made in the source folder).
    cj.out = src / "c.h5";
    EXPECT_EQ(compress_archive(cj).clips, 2u);
    cancel.reset();
    DecompressJob dj;
    dj.in = cj.out;
    dj.out = dir / "d.h5";
    EXPECT_THROW(decompress_archive(dj, {.observer = &observer, .cancel = &cancel}), Cancelled);
    EXPECT_EQ(files_in(dir.path()), 1u);
}

// compress and decompress report each clip to the observer with what the command prints.
TEST(ApiJobs, CompressReportsEveryClip) {
    testing::TempDir dir("api-jobs-compress");
    ImportJob imp;
    imp.inputs = {data_dir / "louise.bvh", data_dir / "cmu_131_03.bvh"};
    imp.out = dir / "m.h5";
    import_bvh(imp);
    struct Seen : JobObserver {
        std::vector<JobClip> clips;
        std::size_t clip_count = 0;
        void started(std::size_t n) override { clip_count = n; }
        void clip_done(const JobClip& c) override { clips.push_back(c); }
    } seen;
    CompressJob cj;
    cj.in = imp.out;
    cj.out = dir / "c.h5";
    cj.bound.precision_cm = 0.1;
    const CompressJobResult r = compress_archive(cj, {.observer = &seen});
    ASSERT_EQ(seen.clips.size(), 2u);
    EXPECT_EQ(seen.clip_count, 2u);
    std::size_t stored = 0, frames = 0;
    const Archive c(cj.out);
    for (const JobClip& j : seen.clips) {
        EXPECT_EQ(j.stored_bytes, c.info(j.clip).stored_bytes) << j.clip;
        EXPECT_GT(j.input_bytes, j.stored_bytes) << j.clip;
        EXPECT_LE(j.max_error_cm, 0.1) << j.clip;
        EXPECT_GT(j.max_error_cm, 0) << j.clip;
        stored += j.stored_bytes, frames += j.frames;
    }
    EXPECT_EQ(r.stored_bytes, stored);
    EXPECT_EQ(r.frames, frames);
    EXPECT_EQ(r.float32_bytes, (2998u * 18u + 1102u * 31u) * 28u);
    EXPECT_EQ(c.info("louise").bound.precision_cm, 0.1);
    EXPECT_TRUE(c.info("louise").compressed);
    seen.clips.clear();
    DecompressJob dj;
    dj.in = cj.out;
    dj.out = dir / "d.h5";
    const DecompressJobResult d = decompress_archive(dj, {.observer = &seen});
    EXPECT_EQ(d.clips, 2u);
    EXPECT_EQ(d.decoded, 2u);
    ASSERT_EQ(seen.clips.size(), 2u);
    EXPECT_TRUE(seen.clips[0].decoded);
}

// Export writes BVH files that read back as the archive's rotations (to the text's precision).
TEST(ApiJobs, ExportReadsBackAsTheArchive) {
    testing::TempDir dir("api-jobs");
    ImportJob imp;
    imp.inputs = {data_dir / "cmu_131_03.bvh"};
    imp.out = dir / "m.h5";
    imp.precision = Precision::f64;
    import_bvh(imp);
    ExportJob exp;
    exp.in = imp.out;
    exp.out_dir = dir / "bvh";
    Recorder rec;
    EXPECT_EQ(export_bvh(exp, {.observer = &rec}).clips, 1u);
    ASSERT_EQ(rec.clips.size(), 1u);
    EXPECT_EQ(rec.clips[0].file, exp.out_dir / "cmu_131_03.bvh");
    const BvhClip back = read_bvh(exp.out_dir / "cmu_131_03.bvh");
    const BvhClip orig = read_bvh(data_dir / "cmu_131_03.bvh");
    ASSERT_EQ(back.rotations.size(), orig.rotations.size());
    double worst = 0;
    for (std::size_t i = 0; i < orig.rotations.size(); i += 4) {
        const Quat<double> a{orig.rotations[i], orig.rotations[i + 1], orig.rotations[i + 2], orig.rotations[i + 3]};
        const Quat<double> b{back.rotations[i], back.rotations[i + 1], back.rotations[i + 2], back.rotations[i + 3]};
        worst = std::max(worst, rotation_distance(a, b));
    }
    EXPECT_LT(worst, 1e-4);  // BVH text keeps about 6 significant digits of degrees
}

// Stage times are an option of the call, not a process-wide switch: the library reads no
// QLIFT_PROFILE and prints nothing; asked, it reports every stage the job ran.
TEST(ApiJobs, StageTimesOnlyWhenAskedAndNeverPrinted) {
    testing::TempDir dir("api-jobs");
    ImportJob imp;
    imp.inputs = {data_dir / "cmu_131_03.bvh", data_dir / "louise.bvh"};
    imp.out = dir / "m.h5";
    import_bvh(imp);
    ::setenv("QLIFT_PROFILE", "1", 1);
    ArchiveJob job;
    job.in = imp.out;
    job.out = dir / "plain.h5";
    ::testing::internal::CaptureStderr();
    run_archive_job(job);
    EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
    std::vector<StageTime> stages{{"stale", 1, 1}};
    job.out = dir / "timed.h5";
    ::testing::internal::CaptureStderr();
    run_archive_job(job, {.stage_times = &stages});
    EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
    ::unsetenv("QLIFT_PROFILE");
    std::map<std::string, std::size_t> calls;
    for (const StageTime& s : stages) {
        calls[s.stage] = s.calls;
        EXPECT_GE(s.seconds, 0) << s.stage;
    }
    EXPECT_EQ(calls.count("stale"), 0u);
    EXPECT_EQ(calls["transform"], 2u);  // one per clip, each one block
    EXPECT_EQ(calls["commit"], 1u);
    EXPECT_EQ(calls["write_values"], 2u);
}

TEST(ApiJobs, SelectClipsNamesWhatIsWrong) {
    testing::TempDir dir("api-jobs");
    ImportJob imp;
    imp.inputs = {data_dir / "cmu_131_03.bvh"};
    imp.out = dir / "m.h5";
    import_bvh(imp);
    const Archive a(imp.out);
    EXPECT_EQ(select_clips(a, {}), std::vector<std::string>{"cmu_131_03"});
    try {
        select_clips(a, {"walk"});
        ADD_FAILURE() << "an unknown clip was selected";
    } catch (const FileError& e) {
        EXPECT_EQ(std::string(e.what()), imp.out.string() + ": no clip 'walk' (clips: cmu_131_03)");
    }
    EXPECT_EQ(Compression::parse("deflate:9"), Compression::deflate(9));
    EXPECT_FALSE(Compression::parse("deflate:10"));
}

}  // namespace
}  // namespace qlift
