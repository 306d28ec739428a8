// Frame blocks (engine/transform/frame_blocks.hpp): transforming a long signal block by block, each over its
// window, must give bitwise what transforming it whole gives, for denoising, the forward
// transform (coefficients) and the inverse. The least context that is exact is measured here
// and held below block_context(); with too little context the results differ, so the
// comparison can fail.

#include <cstdio>
#include <cstring>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "engine/transform/frame_blocks.hpp"
#include "engine/transform/planes.hpp"
#include "engine/transform/transform.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace qlift {
namespace {

constexpr std::size_t kJoints = 5;  // not a multiple of any vector width: padded lanes too

template <class T>
std::vector<T> white_noise(std::size_t frames, unsigned seed) {
    std::mt19937_64 rng(seed);
    std::vector<T> v(frames * kJoints * 4);
    for (std::size_t i = 0; i < frames * kJoints; ++i) {
        const Quat<T> q = testing::random_rotation<T>(rng);
        v[4 * i] = q.w, v[4 * i + 1] = q.x, v[4 * i + 2] = q.y, v[4 * i + 3] = q.z;
    }
    return v;
}

// Rows [first, first + count) of an interleaved [rows, kJoints, 4] array.
template <class T>
const T* rows_of(const std::vector<T>& a, std::size_t first) {
    return a.data() + first * kJoints * 4;
}

template <class T>
std::vector<T> interleaved(const QuatPlanes<T>& q, Band b) {
    std::vector<T> out(b.count * kJoints * 4);
    q.gather_rows(b.first, b.step, b.count, out.data());
    return out;
}

// The whole signal's forward transform, as bands: [0] coarse, [j] detail_j.
template <class T>
std::vector<std::vector<T>> bands_of(const QuatPlanes<T>& q, std::size_t frames, int levels) {
    std::vector<std::vector<T>> b{interleaved(q, coarse_band(frames, levels))};
    for (int j = 1; j <= levels; ++j) b.push_back(interleaved(q, detail_band(frames, j)));
    return b;
}

bool same_bytes(const void* a, const void* b, std::size_t n) { return std::memcmp(a, b, n) == 0; }

struct Case {
    Scheme scheme;
    int levels;
    std::size_t frames, block_frames;
};

// Denoise, forward and inverse block by block under `plan`; true if all three are bitwise
// the whole signal's.
template <class T>
bool blocks_are_exact(const Case& c, const std::vector<FrameBlock>& plan, int zero) {
    const std::size_t n = c.frames, row = kJoints * 4;
    const std::vector<T> input = white_noise<T>(n, unsigned(n * 31 + std::size_t(c.levels)));
    const Exec exec{Arch::scalar, 1};

    QuatPlanes<T> whole = QuatPlanes<T>::from_interleaved(input.data(), n, kJoints);
    QuatPlanes<T> denoised = whole.clone();
    denoise(denoised, c.scheme, c.levels, zero, exec);
    const std::vector<T> want_denoised = interleaved(denoised, Band{0, 1, n});
    forward(whole, c.scheme, c.levels, exec);
    const std::vector<std::vector<T>> want_bands = bands_of(whole, n, c.levels);
    QuatPlanes<T> restored = whole.clone();
    inverse(restored, c.scheme, c.levels, exec);
    const std::vector<T> want_restored = interleaved(restored, Band{0, 1, n});

    bool exact = true;
    std::size_t covered = 0;
    for (const FrameBlock& b : plan) {
        EXPECT_EQ(b.first, covered);
        covered = b.last;
        const std::size_t m = b.end - b.begin;
        // Denoise.
        QuatPlanes<T> w = QuatPlanes<T>::from_interleaved(rows_of(input, b.begin), m, kJoints);
        QuatPlanes<T> wf = w.clone();
        denoise(w, c.scheme, c.levels, zero, exec);
        const std::vector<T> got = interleaved(w, Band{b.first - b.begin, 1, b.last - b.first});
        exact &= same_bytes(got.data(), rows_of(want_denoised, b.first), got.size() * sizeof(T));
        // Forward: the block's share of every band.
        forward(wf, c.scheme, c.levels, exec);
        const std::vector<std::vector<T>> bands = bands_of(wf, m, c.levels);
        for (int j = 0; j <= c.levels; ++j) {
            const BandSlice s = j == 0 ? block_coarse_rows(b, n, c.levels) : block_detail_rows(b, n, j);
            exact &= same_bytes(rows_of(bands[std::size_t(j)], s.local), rows_of(want_bands[std::size_t(j)], s.first),
                                s.count * row * sizeof(T));
        }
        // Inverse from the window's slices of the whole signal's bands.
        QuatPlanes<T> wi(m, kJoints);
        for (int j = 0; j <= c.levels; ++j) {
            const BandSlice s = j == 0 ? window_coarse_rows(b, n, c.levels) : window_detail_rows(b, n, j);
            const Band local = j == 0 ? coarse_band(m, c.levels) : detail_band(m, j);
            EXPECT_EQ(s.count, local.count);
            EXPECT_LE(s.first + s.count, want_bands[std::size_t(j)].size() / row);
            wi.scatter_rows(local.first, local.step, local.count, rows_of(want_bands[std::size_t(j)], s.first));
        }
        inverse(wi, c.scheme, c.levels, exec);
        const std::vector<T> back = interleaved(wi, Band{b.first - b.begin, 1, b.last - b.first});
        exact &= same_bytes(back.data(), rows_of(want_restored, b.first), back.size() * sizeof(T));
    }
    EXPECT_EQ(covered, n);
    return exact;
}

TEST(FrameBlocks, PlanCoversTheSignalWithAlignedWindows) {
    for (Scheme scheme : {Scheme::haar, Scheme::linear})
        for (int levels = 1; levels <= 6; ++levels)
            for (std::size_t frames : {64u, 100u, 1000u, 1001u, 4099u})
                for (std::size_t block : {1u, 50u, 128u, 333u, 5000u})
                    for (std::size_t align : {1u, 48u}) {
                        if (max_levels(frames) < levels) {
                            continue;
                        }
                        const std::size_t group = std::size_t(1) << levels, ctx = block_context(scheme, levels);
                        const auto plan = frame_blocks(frames, scheme, levels, block, align);
                        ASSERT_FALSE(plan.empty());
                        std::size_t at = 0;
                        for (const FrameBlock& b : plan) {
                            SCOPED_TRACE(std::to_string(frames) + " frames, block " + std::to_string(block));
                            EXPECT_EQ(b.first, at);
                            EXPECT_LT(b.first, b.last);
                            EXPECT_EQ(b.begin % group, 0u);
                            EXPECT_EQ(b.first % group, 0u);
                            EXPECT_EQ(b.first % align, 0u);
                            EXPECT_TRUE(b.last == frames || b.last % align == 0);
                            EXPECT_TRUE(b.end == frames || b.end % group == 0);
                            EXPECT_EQ(b.begin, b.first > ctx ? b.first - ctx : 0);
                            EXPECT_EQ(b.end, std::min(frames, b.last + ctx));
                            EXPECT_GE(max_levels(b.end - b.begin), levels);
                            at = b.last;
                        }
                        EXPECT_EQ(at, frames);
                        if (block >= frames) {
                            EXPECT_EQ(plan.size(), 1u);
                        }
                    }
}

class FrameBlocksExact : public ::testing::TestWithParam<Scheme> {};

TEST_P(FrameBlocksExact, BlockByBlockIsBitwiseTheWholeSignal) {
    const Scheme scheme = GetParam();
    for (int levels : {1, 2, 3, 4, 6})
        for (std::size_t frames : {257u, 1000u, 1001u, 1537u})
            for (std::size_t block : {1u, 100u, 256u, 300u}) {
                    const Case c{scheme, levels, frames, block};
                    const auto plan = frame_blocks(frames, scheme, levels, block, block == 300 ? 48 : 1);
                    SCOPED_TRACE(std::string(scheme_name(scheme)) + ", " + std::to_string(levels) + " levels, " +
                                 std::to_string(frames) + " frames, block " + std::to_string(block) + ": " +
                                 std::to_string(plan.size()) + " blocks");
                    EXPECT_TRUE(blocks_are_exact<double>(c, plan, levels));
                    EXPECT_TRUE(blocks_are_exact<double>(c, plan, levels > 1 ? 1 : 0));
                    if (levels == 4) {
                        EXPECT_TRUE(blocks_are_exact<float>(c, plan, 2));
                    }
                }
}

INSTANTIATE_TEST_SUITE_P(Schemes, FrameBlocksExact, ::testing::Values(Scheme::haar, Scheme::linear),
                         [](const auto& i) { return std::string(scheme_name(i.param)); });

// The least context (in steps of 2^levels) for which the linear scheme's blocks are exact on
// white noise: more than none, and no more than block_context() gives.
TEST(FrameBlocks, LinearNeedsContextAndBlockContextSuffices) {
    for (int levels = 1; levels <= 6; ++levels) {
        const std::size_t group = std::size_t(1) << levels;
        std::size_t least = 0;
        for (std::size_t ctx = 0; ctx <= 4 * block_context(Scheme::linear, levels); ctx += group) {
            bool exact = true;
            for (std::size_t frames : {1000u, 1001u})
                for (std::size_t block : {group, 4 * group})
                    exact &= blocks_are_exact<double>({Scheme::linear, levels, frames, block},
                                                      frame_blocks_with_context(frames, levels, block, 1, ctx), levels);
            if (exact) {
                least = ctx;
                break;
            }
        }
        std::printf("linear, %d levels: least exact context %zu frames, block_context %zu\n", levels, least,
                    block_context(Scheme::linear, levels));
        EXPECT_GT(least, 0u) << levels << " levels";
        EXPECT_LE(least, block_context(Scheme::linear, levels)) << levels << " levels";
    }
}

}  // namespace
}  // namespace qlift
