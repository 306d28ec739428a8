// A threshold denoise in frame blocks (engine/denoise/denoise.hpp, ThresholdStream; the archive job's
// --block-frames) is bitwise the one-piece threshold_denoise(): for each rule, float and double,
// blocks that are and are not multiples of 2^levels, the first and last block included, and
// through transform_archive with block_frames.

#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "engine/denoise/denoise.hpp"
#include "engine/jobs/archive_transform.hpp"
#include "engine/transform/transform.hpp"
#include "io/archive.hpp"
#include "tests/fixtures/quat_testing.hpp"
#include "tests/fixtures/temp_dir.hpp"

namespace qlift {
namespace {

constexpr double deg = 3.14159265358979323846 / 180;
using testing::rows_of;

template <class T>
void expect_blocks_bitwise(std::size_t frames, std::size_t lanes, int levels, const ThresholdOptions& o,
                           std::size_t block_frames, const std::string& what, Scheme scheme = Scheme::linear) {
    const QuatPlanes<T> in = testing::noisy_motion<T>(frames, lanes, 7 + frames, 0.3);
    QuatPlanes<T> whole = in.clone();
    threshold_denoise(whole, scheme, levels, o, Exec{std::nullopt, 1});
    ThresholdStream<T> stream(frames, lanes, scheme, levels, o, Exec{std::nullopt, 2});
    const std::vector<FrameBlock> blocks = stream.blocks(block_frames);
    ASSERT_GE(blocks.size(), 3u) << what;
    // Passes 1 and 2 in reverse order of blocks: any order gives the same statistics.
    for (auto b = blocks.rbegin(); b != blocks.rend(); ++b) stream.add_noise(rows_of(in, b->begin, b->end), *b);
    stream.finish_noise();
    for (auto b = blocks.rbegin(); b != blocks.rend(); ++b) stream.add_details(rows_of(in, b->begin, b->end), *b);
    stream.finish_details();
    std::size_t differ = 0;
    for (const FrameBlock& b : blocks) {
        const QuatPlanes<T> out = stream.denoise(rows_of(in, b.begin, b.end), b);
        ASSERT_EQ(out.frames(), b.last - b.first);
        for (std::size_t f = b.first; f < b.last; ++f)
            for (std::size_t p = 0; p < 4; ++p)
                differ += std::memcmp(out.plane(p) + (f - b.first) * out.stride(), whole.plane(p) + f * whole.stride(),
                                      lanes * sizeof(T)) != 0;
    }
    EXPECT_EQ(differ, 0u) << what << ": rows that differ from one piece";
    // And the result denoises: not the input.
    EXPECT_GT(testing::rotation_distance(testing::at(whole, frames / 2, 0), testing::at(in, frames / 2, 0)), 0) << what;
}

template <class T>
void each_rule(std::size_t frames, std::size_t block_frames) {
    for (ThresholdRule rule : {ThresholdRule::sure, ThresholdRule::bayes, ThresholdRule::universal, ThresholdRule::fixed}) {
        ThresholdOptions o = default_threshold_options();
        o.rule = rule;
        o.tau = rule == ThresholdRule::fixed ? 1.5 * deg : 0;
        o.mode = rule == ThresholdRule::universal ? ThresholdMode::hard : ThresholdMode::soft;
        expect_blocks_bitwise<T>(frames, 37, 4, o, block_frames,
                                 std::string(threshold_rule_name(rule)) + ", blocks of " + std::to_string(block_frames));
    }
}

TEST(DenoiseBlocks, BitwiseAsOnePieceFloat) {
    each_rule<float>(1000, 100);  // blocks of 112 frames (rounded to 2^4), the last one longer
    each_rule<float>(700, 64);
}

TEST(DenoiseBlocks, BitwiseAsOnePieceDouble) {
    each_rule<double>(1000, 150);
    each_rule<double>(500, 48);
}

TEST(DenoiseBlocks, DefaultWithFourShiftsAndMoreLanesThanABlock) {
    ThresholdOptions o = default_threshold_options();
    o.shifts = 4;
    expect_blocks_bitwise<float>(900, 70, 5, o, 200, "default, 4 shifts, 70 lanes");
}

TEST(DenoiseBlocks, HaarBlocksAreBitwiseToo) {
    ThresholdOptions o = default_threshold_options();
    o.shifts = 3;
    expect_blocks_bitwise<float>(800, 20, 4, o, 90, "haar, 3 shifts", Scheme::haar);
    expect_blocks_bitwise<double>(800, 20, 3, o, 50, "haar, 3 shifts, double", Scheme::haar);
}

TEST(DenoiseBlocks, ArchiveJobWithBlockFramesIsBitwiseOnePiece) {
    testing::TempDir dir{"denoise-blocks"};
    const std::size_t frames = 1300, joints = 5;
    const QuatPlanes<double> q = testing::noisy_motion<double>(frames, joints, 3, 0.3);
    io::QuatArray<double> a{frames, joints, std::vector<double>(frames * joints * 4)};
    q.to_interleaved(a.data.data());
    const auto in = dir.path() / "in.h5";
    {
        io::ArchiveWriter w(in, false);
        w.create_clip("long", 120);
        w.write_rotations("long", a, io::Precision::f64);
        w.commit();
    }
    auto run = [&](std::size_t block_frames, const std::string& name) {
        jobs::TransformRequest r;
        r.op = jobs::Operation::denoise;
        r.in = in;
        r.out = dir.path() / name;
        r.scheme = default_denoise_scheme();
        r.thresholds = default_threshold_options();
        r.block_frames = block_frames;
        r.exec.threads = 2;
        const jobs::TransformResult result = jobs::transform_archive(r);
        EXPECT_GT(result.noise, 0.5 * deg);
        EXPECT_LT(result.noise, 1.5 * deg);
        return io::ArchiveReader(r.out).rotations<double>("long").data;
    };
    const std::vector<double> whole = run(0, "whole.h5");
    for (std::size_t bf : {std::size_t(100), std::size_t(333)}) {
        std::string name = std::to_string(bf);
        name += "-frame-blocks.h5";
        EXPECT_EQ(run(bf, name), whole) << bf;
    }
    // One piece through the job is the engine's threshold_denoise.
    QuatPlanes<double> e = q.clone();
    threshold_denoise(e, default_denoise_scheme(), default_denoise_levels(frames), default_threshold_options());
    std::vector<double> engine(whole.size());
    e.to_interleaved(engine.data());
    EXPECT_EQ(whole, engine);
}

}  // namespace
}  // namespace qlift
