// The jobs layer (engine/jobs/) without the CLI: an archive transform is one call, its result is
// the engine's transform of each whole clip, and its progress arrives through the callback, in
// order, block by block for a long clip.

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <hdf5.h>

#include "engine/transform/frame_blocks.hpp"
#include "engine/jobs/archive_transform.hpp"
#include "engine/jobs/common.hpp"
#include "engine/transform/planes.hpp"
#include "engine/transform/transform.hpp"
#include "io/archive.hpp"
#include "tests/fixtures/temp_dir.hpp"

namespace qlift {
namespace {

// A smooth unit-quaternion signal per joint: rotation by a wandering angle about a fixed axis.
io::QuatArray<double> motion(std::size_t frames, std::size_t joints) {
    io::QuatArray<double> a{frames, joints, std::vector<double>(frames * joints * 4)};
    for (std::size_t f = 0; f < frames; ++f)
        for (std::size_t j = 0; j < joints; ++j) {
            const double half = 0.4 * std::sin(0.03 * double(f) + double(j)) + 0.01 * std::sin(1.7 * double(f * (j + 1)));
            const double ax[3] = {1 / std::sqrt(3.0), -1 / std::sqrt(3.0), 1 / std::sqrt(3.0)};
            double* q = &a.data[4 * (f * joints + j)];
            q[0] = std::cos(half);
            for (int k = 0; k < 3; ++k) q[k + 1] = std::sin(half) * ax[(k + j) % 3] * (k == 1 && j % 2 ? -1 : 1);
        }
    return a;
}

std::vector<double> denoised_whole(const io::QuatArray<double>& a, Scheme scheme, int levels, int zero) {
    QuatPlanes<double> q = QuatPlanes<double>::from_interleaved(a.data.data(), a.frames, a.joints);
    renormalize(q);
    denoise(q, scheme, levels, zero);
    std::vector<double> out(a.data.size());
    q.to_interleaved(out.data());
    return out;
}

struct Recorder : jobs::TransformProgress {
    std::vector<std::string> calls;
    void started(std::size_t clips) override { calls.push_back("started " + std::to_string(clips)); }
    void blocks_started(const std::string& clip, std::size_t blocks) override {
        calls.push_back("blocks " + clip + " " + std::to_string(blocks));
    }
    void block_done(const std::string& clip, const FrameBlock& b) override {
        calls.push_back("block " + clip + " " + std::to_string(b.first) + "-" + std::to_string(b.last));
    }
    void blocks_finished(const std::string& clip) override { calls.push_back("blocks done " + clip); }
    void clip_done(const jobs::ClipResult& r) override {
        calls.push_back("clip " + r.clip + " " + std::to_string(r.frames) + "x" + std::to_string(r.joints));
    }
};

class Jobs : public ::testing::Test {
protected:
    testing::TempDir dir{"jobs"};
    io::QuatArray<double> walk = motion(300, 3), run = motion(90, 2);

    std::filesystem::path archive() {
        const auto p = dir.path() / "in.h5";
        io::ArchiveWriter w(p, false);
        w.create_clip("walk", 100);
        w.write_rotations("walk", walk, io::Precision::f64);
        w.create_clip("run", 100);
        w.write_rotations("run", run, io::Precision::f64);
        w.commit();
        return p;
    }
    jobs::TransformRequest request(jobs::Operation op, const std::string& out, Scheme scheme, int levels) {
        jobs::TransformRequest r;
        r.op = op;
        r.in = archive();
        r.out = dir.path() / out;
        r.scheme = scheme;
        r.levels = levels;
        return r;
    }
};

TEST_F(Jobs, DenoiseOfAnArchiveIsOneCallReportingItsBlocks) {
    jobs::TransformRequest r = request(jobs::Operation::denoise, "out.h5", Scheme::linear, 3);
    r.zero = 1;
    r.block_frames = 100;  // walk: blocks of 104 frames (a multiple of 2^3), the last one longer
    r.exec.threads = 2;
    Recorder progress;
    const jobs::TransformResult result = jobs::transform_archive(r, &progress);
    EXPECT_EQ(result.clips, 2u);
    EXPECT_GT(result.change.max, 0);
    // Clips in the archive's order (sorted), walk's blocks reported in order.
    EXPECT_EQ(progress.calls, (std::vector<std::string>{"started 2", "clip run 90x2", "blocks walk 2", "block walk 0-104",
                                                        "block walk 104-300", "blocks done walk", "clip walk 300x3"}));
    const io::ArchiveReader out(r.out);
    EXPECT_EQ(out.rotations<double>("walk").data, denoised_whole(walk, Scheme::linear, 3, 1));
    EXPECT_EQ(out.rotations<double>("run").data, denoised_whole(run, Scheme::linear, 3, 1));
}

TEST_F(Jobs, DecomposeThenReconstructGivesTheClipBack) {
    jobs::TransformRequest r = request(jobs::Operation::decompose, "w.h5", Scheme::haar, 4);
    r.clips = {"walk"};
    EXPECT_EQ(jobs::transform_archive(r).clips, 1u);
    const io::ArchiveReader w(r.out);
    EXPECT_EQ(w.clips(), std::vector<std::string>{"walk"});
    EXPECT_EQ(w.info("walk").wavelet->levels, 4);
    r.op = jobs::Operation::reconstruct;
    r.in = r.out;
    r.out = dir.path() / "back.h5";
    r.levels = 0;  // taken from the archive
    EXPECT_EQ(jobs::transform_archive(r).clips, 1u);
    const auto back = io::ArchiveReader(r.out).rotations<double>("walk");
    ASSERT_EQ(back.data.size(), walk.data.size());
    for (std::size_t i = 0; i < back.data.size(); ++i) ASSERT_NEAR(back.data[i], walk.data[i], 1e-12) << i;
}

// TransformRequest::storage only switches how values move (io/rotation_io.hpp): with the raw
// reads or writes off (chunks or HDF5 instead), in blocks or whole, into unfiltered or deflated
// outputs, every value is what the engine gives and what the default paths store.
TEST_F(Jobs, StorageSwitchesChangeNoValue) {
    walk = motion(3000, 31);  // large enough that later blocks' windows start in later chunks
    const std::vector<double> walk_denoised = denoised_whole(walk, Scheme::linear, 3, 1),
                              run_denoised = denoised_whole(run, Scheme::linear, 3, 1);
    std::optional<io::WaveletArrays<double>> first_wavelet;
    std::optional<std::vector<double>> first_back;
    const jobs::TransformRequest base = request(jobs::Operation::denoise, "n.h5", Scheme::linear, 3);
    ASSERT_GT(io::ArchiveReader(base.in).rotations_layout("walk").chunk_rows, 0u);
    ASSERT_LT(io::ArchiveReader(base.in).rotations_layout("walk").chunk_rows, 1000u);
    int n = 0;
    for (const std::optional<io::Compression> c : {std::optional<io::Compression>(), std::optional(io::Compression{1})})
        for (const std::size_t block_frames : {std::size_t(0), std::size_t(500)})
            for (const bool raw_reads : {true, false})
                for (const bool raw_writes : {true, false}) {
                    SCOPED_TRACE(std::string(c ? "deflate" : "as stored") + ", block frames " + std::to_string(block_frames) +
                                 (raw_reads ? ", raw reads" : "") + (raw_writes ? ", raw writes" : ""));
                    const std::string tag = std::to_string(n++);
                    jobs::TransformRequest r = base;
                    r.out = dir.path() / ("n" + tag + ".h5");
                    r.zero = 1;
                    r.compression = c;
                    r.block_frames = block_frames;
                    r.storage = io::StorageOptions{raw_reads, raw_writes};
                    r.exec.threads = 2;
                    jobs::transform_archive(r);
                    {
                        const io::ArchiveReader out(r.out);
                        EXPECT_EQ(out.rotations<double>("walk").data, walk_denoised);
                        EXPECT_EQ(out.rotations<double>("run").data, run_denoised);
                    }
                    r.op = jobs::Operation::decompose;
                    r.out = dir.path() / ("w" + tag + ".h5");
                    jobs::transform_archive(r);
                    {
                        const io::ArchiveReader w(r.out);
                        EXPECT_EQ(w.rotations<double>("walk").data, walk.data);  // the rotations stay
                        const io::WaveletArrays<double> got = w.wavelet<double>("walk");
                        if (!first_wavelet) first_wavelet = got;
                        EXPECT_EQ(got.coarse.data, first_wavelet->coarse.data);
                        ASSERT_EQ(got.details.size(), 3u);
                        for (std::size_t j = 0; j < 3; ++j) EXPECT_EQ(got.details[j].data, first_wavelet->details[j].data);
                    }
                    r.op = jobs::Operation::reconstruct;
                    r.in = r.out;
                    r.out = dir.path() / ("b" + tag + ".h5");
                    jobs::transform_archive(r);
                    const std::vector<double> back = io::ArchiveReader(r.out).rotations<double>("walk").data;
                    if (!first_back) first_back = back;
                    EXPECT_EQ(back, *first_back);
                    ASSERT_EQ(back.size(), walk.data.size());
                    for (std::size_t i = 0; i < back.size(); ++i) ASSERT_NEAR(back[i], walk.data[i], 1e-12) << i;
                }
}

TEST_F(Jobs, ARepeatedOrUnknownClipIsRefusedBeforeAnyOutput) {
    jobs::TransformRequest r = request(jobs::Operation::denoise, "out.h5", Scheme::linear, 2);
    r.zero = 1;
    for (const auto& [clips, message] : std::vector<std::pair<std::vector<std::string>, std::string>>{
             {{"walk", "run", "walk"}, "clip 'walk' is selected twice"}, {{"jump"}, "no clip 'jump' (clips: run, walk)"}}) {
        r.clips = clips;
        try {
            jobs::transform_archive(r);
            ADD_FAILURE() << message;
        } catch (const FileError& e) {
            EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
        }
        EXPECT_FALSE(std::filesystem::exists(r.out));
    }
}

}  // namespace
// A valid archive whose rotations are resizable with a chunk longer than the clip (as h5py's
// maxshape=(None, j, 4), chunks=(128, j, 4) stores 90 frames): the new rotations get a chunk as
// long as the clip, and the jobs give the values of the contiguous input.
TEST_F(Jobs, AChunkLongerThanTheClipIsAccepted) {
    const auto in = archive();
    {
        const hid_t f = H5Fopen(in.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
        ASSERT_GE(f, 0);
        ASSERT_GE(H5Ldelete(f, "clips/run/rotations", H5P_DEFAULT), 0);
        const hsize_t dims[3] = {90, 2, 4}, maxdims[3] = {H5S_UNLIMITED, 2, 4}, chunk[3] = {128, 2, 4};
        const hid_t space = H5Screate_simple(3, dims, maxdims);
        const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
        H5Pset_chunk(dcpl, 3, chunk);
        const hid_t ds = H5Dcreate2(f, "clips/run/rotations", H5T_IEEE_F64LE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
        ASSERT_GE(ds, 0);
        ASSERT_GE(H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, run.data.data()), 0);
        H5Dclose(ds), H5Pclose(dcpl), H5Sclose(space), H5Fclose(f);
    }
    for (const std::size_t block : {std::size_t(0), std::size_t(16)}) {
        jobs::TransformRequest r;
        r.op = jobs::Operation::denoise;
        r.in = in;
        r.out = dir.path() / ("long_chunk_" + std::to_string(block) + ".h5");
        r.scheme = Scheme::linear;
        r.levels = 3;
        r.zero = 1;
        r.block_frames = block;
        jobs::transform_archive(r);
        EXPECT_EQ(io::ArchiveReader(r.out).rotations<double>("run").data, denoised_whole(run, Scheme::linear, 3, 1)) << block;
    }
}

// The free-space refusal's sizes: a unit for every magnitude, never cut (a 32-byte buffer used to
// cut "1000000000000000000000.00 GB").
TEST(JobsText, SizeTextHasAUnitForEveryMagnitude) {
    using qlift::jobs::size_text;
    EXPECT_EQ(size_text(0), "0 B");
    EXPECT_EQ(size_text(512), "512 B");
    EXPECT_EQ(size_text(1500), "1.5 kB");
    EXPECT_EQ(size_text(2.5e9), "2.5 GB");
    EXPECT_EQ(size_text(999.4e6), "999 MB");
    EXPECT_EQ(size_text(999.6e6), "1 GB");
    EXPECT_EQ(size_text(7.25e18), "7.25 EB");
    EXPECT_EQ(size_text(2e24), "2.00e+06 EB");
    EXPECT_EQ(size_text(1e300), "1.00e+282 EB");
}

}  // namespace qlift
