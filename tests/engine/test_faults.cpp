// Capture faults before the threshold denoiser (engine/denoise/faults.hpp): spikes of 20 and 45
// degrees and runs of 3 to 10 held or identity frames on smooth motion with noise are found at
// their frames and repaired close to the clean motion (the reference: the clean signal, built here);
// the same motion without faults has none; detect changes nothing; the stream in blocks, any thread
// count and every architecture find the same faults, and the denoised result is bitwise the
// one-piece result (blocks, threads) or close to the scalar reference (architectures).

#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "engine/denoise/denoise.hpp"
#include "engine/denoise/faults.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace qlift {
namespace {

using testing::at;
using testing::axis_angle;
using testing::put;
using testing::rows_of;
using testing::rotation_distance;

constexpr double deg = 3.14159265358979323846 / 180;

// Smooth motion (each lane its own axis, speed and swing) and the same with noise of sigma per axis.
struct Signal {
    QuatPlanes<double> clean, noisy;
};

Signal smooth_motion(std::size_t frames, std::size_t lanes, double sigma, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0.0, sigma);
    Signal s{QuatPlanes<double>(frames, lanes), QuatPlanes<double>(frames, lanes)};
    for (std::size_t l = 0; l < lanes; ++l) {
        const Quat<double> base = testing::random_rotation<double>(rng);
        const double speed = 0.01 + 0.01 * double(l % 5), swing = 0.3 + 0.2 * double(l % 3);
        for (std::size_t f = 0; f < frames; ++f) {
            // Lanes 2 mod 4 (where held runs go) also turn steadily, 1.7 deg per frame: a held run is a
            // fault only where the joint moves.
            const double drift = l % 4 == 2 ? 0.03 * double(f) : 0.0;
            const Quat<double> c =
                base * axis_angle<double>(1, double(l % 3), 0.5, swing * std::sin(speed * double(f)) + drift);
            put(s.clean, f, l, c);
            const double nx = g(rng), ny = g(rng), nz = g(rng), t = std::sqrt(nx * nx + ny * ny + nz * nz);
            put(s.noisy, f, l, t > 0 ? c * axis_angle<double>(nx, ny, nz, t) : c);
        }
    }
    return s;
}

struct Planted {
    std::size_t lane, first, last;
};

// Spikes (turned by `angle` about a fixed axis), held runs (the frame before repeated) and
// identity runs, at frames well inside the clip and apart.
std::vector<Planted> plant(QuatPlanes<double>& q, double angle) {
    std::vector<Planted> p;
    const std::size_t lanes = q.lanes();
    for (std::size_t l = 0; l < lanes; ++l) {
        const std::size_t f = 60 + 37 * l;
        switch (l % 4) {
        case 0: put(q, f, l, at(q, f, l) * axis_angle<double>(0.3, 1, -0.2, angle)); p.push_back({l, f, f}); break;
        case 1: put(q, f, l, at(q, f, l) * axis_angle<double>(-1, 0.1, 0.4, angle)); p.push_back({l, f, f}); break;
        case 2: {
            const std::size_t m = 3 + l % 8;
            for (std::size_t k = 0; k < m; ++k) put(q, f + k, l, at(q, f - 1, l));
            p.push_back({l, f, f + m - 1});
            break;
        }
        default: {
            const std::size_t m = 3 + (l * 3) % 8;
            for (std::size_t k = 0; k < m; ++k) put(q, f + k, l, Quat<double>{1, 0, 0, 0});
            p.push_back({l, f, f + m - 1});
        }
        }
    }
    return p;
}

TEST(Faults, PlantedFaultsAreFoundAndRepairedNearTheCleanMotion) {
    for (double angle : {20 * deg, 45 * deg}) {
        SCOPED_TRACE("spikes of " + std::to_string(angle / deg) + " deg");
        const double sigma = 0.5 * deg;
        Signal s = smooth_motion(800, 12, sigma, 11);
        const std::vector<Planted> planted = plant(s.noisy, angle);
        const std::vector<double> noise(12, sigma);
        QuatPlanes<double> q = s.noisy.clone();
        std::vector<FaultRepair> found;
        find_faults(q, 0, 800, noise, true, 0, 800, &found);
        for (const Planted& p : planted) {
            bool covered = false;  // a fault found that holds every planted frame (and at most 2 more each side)
            for (const FaultRepair& f : found)
                covered |= f.joint == p.lane && f.first <= p.first && f.last >= p.last && p.first - f.first <= 2 &&
                           f.last - p.last <= 2;
            EXPECT_TRUE(covered) << "lane " << p.lane << " frames " << p.first << ".." << p.last;
            // Repaired: within a few noise deviations of the clean motion (the fault was 20+ degrees,
            // or a run's motion).
            for (std::size_t k = p.first; k <= p.last; ++k)
                EXPECT_LT(rotation_distance(at(q, k, p.lane), at(s.clean, k, p.lane)), 6 * sigma)
                    << "lane " << p.lane << " frame " << k;
        }
        EXPECT_LE(found.size(), planted.size()) << "faults found beyond the planted ones";
    }
}

// Spikes that crowd (a second one 1 or 3 frames from the first: each is among the other's anchors,
// and within the peak's 4 frames) and spikes 4 to 7 frames from the clip's edges (fewer than 4
// frames on one side to anchor them) are found and repaired too. (Two spikes 2 apart can put the
// peak of the statistic between them, on a good frame, and are then left: docs/method.md.)
TEST(Faults, CrowdedSpikesAndSpikesNearTheEdgesAreRepaired) {
    const double sigma = 0.5 * deg;
    const std::size_t frames = 600, lanes = 12;
    Signal s = smooth_motion(frames, lanes, sigma, 17);
    std::vector<std::size_t> spiked_lane, spiked_frame;
    const auto spike = [&](std::size_t l, std::size_t f, double ax) {
        put(s.noisy, f, l, at(s.noisy, f, l) * axis_angle<double>(ax, 1, -0.3, 45 * deg));
        spiked_lane.push_back(l), spiked_frame.push_back(f);
    };
    for (std::size_t l = 0; l < lanes; ++l) {
        const std::size_t gap = l % 2 ? 3 : 1, f = 100 + 31 * l;
        spike(l, f, 0.4);
        spike(l, f + gap, -1.0);  // another direction: two spikes, not one excursion over 2 frames
        spike(l, 4 + l % 4, 0.2);
        spike(l, frames - 5 - l % 4, -0.6);
    }
    QuatPlanes<double> q = s.noisy.clone();
    std::vector<FaultRepair> found;
    find_faults(q, 0, frames, std::vector<double>(lanes, sigma), true, 0, frames, &found);
    for (std::size_t k = 0; k < spiked_lane.size(); ++k)
        EXPECT_LT(rotation_distance(at(q, spiked_frame[k], spiked_lane[k]), at(s.clean, spiked_frame[k], spiked_lane[k])),
                  6 * sigma)
            << "lane " << spiked_lane[k] << " frame " << spiked_frame[k];
    EXPECT_LE(found.size(), spiked_lane.size()) << "faults found beyond the planted ones";
}

// A joint that turns out over 2 frames about one axis and snaps back (a toe's push-off in a run at
// 30 Hz: 16 and 33 degrees, then back) is motion, not a fault with its neighbour dropped as an
// anchor.
TEST(Faults, AJointTurningOutOverTwoFramesAndBackIsMotion) {
    const double sigma = 0.5 * deg;
    const std::size_t frames = 400, lanes = 8;
    Signal s = smooth_motion(frames, lanes, sigma, 23);
    for (std::size_t l = 0; l < lanes; ++l)
        for (std::size_t f = 60 + 7 * l; f + 40 < frames; f += 90) {
            const double bump[2] = {16, 33};
            for (std::size_t k = 0; k < 2; ++k)
                put(s.noisy, f + k, l, at(s.noisy, f + k, l) * axis_angle<double>(0.2, 1, 0.1, bump[k] * deg));
        }
    QuatPlanes<double> q = s.noisy.clone();
    std::vector<FaultRepair> found;
    find_faults(q, 0, frames, std::vector<double>(lanes, sigma), true, 0, frames, &found);
    EXPECT_TRUE(found.empty()) << found.size() << " faults, the first at lane " << (found.empty() ? 0 : found[0].joint)
                               << " frames " << (found.empty() ? 0 : found[0].first) << ".." << (found.empty() ? 0 : found[0].last);
}

TEST(Faults, NoneOnTheSameMotionWithoutFaults) {
    for (double sigma : {0.0, 0.1 * deg, 0.5 * deg, 2 * deg}) {
        SCOPED_TRACE("noise " + std::to_string(sigma / deg) + " deg");
        Signal s = smooth_motion(3000, 16, sigma, 5);
        QuatPlanes<double> q = s.noisy.clone();
        std::vector<FaultRepair> found;
        find_faults(q, 0, 3000, std::vector<double>(16, sigma), true, 0, 3000, &found);
        EXPECT_TRUE(found.empty()) << found.size() << " faults, the first at lane " << (found.empty() ? 0 : found[0].joint)
                                   << " frame " << (found.empty() ? 0 : found[0].first);
        for (std::size_t p = 0; p < 4; ++p)
            EXPECT_EQ(std::memcmp(q.plane(p), s.noisy.plane(p), q.frames() * q.stride() * sizeof(double)), 0);
    }
}

// The fault options' denoise in one piece: what the rest is held to.
template <class T>
QuatPlanes<T> faulty_signal(std::size_t frames, std::size_t lanes, std::size_t period = 150) {
    Signal s = smooth_motion(frames, lanes, 0.5 * deg, 3);
    // Faults every `period` frames, at another offset in each lane.
    for (std::size_t l = 0; l < lanes; ++l)
        for (std::size_t f = 40 + 13 * l; f + 20 < frames; f += period) {
            if (f % 3 == 0) put(s.noisy, f, l, at(s.noisy, f, l) * axis_angle<double>(1, 1, 0, 30 * deg));
            else
                for (std::size_t k = 0; k < 5; ++k) put(s.noisy, f + k, l, at(s.noisy, f - 1, l));
        }
    QuatPlanes<T> q(frames, lanes);
    for (std::size_t f = 0; f < frames; ++f)
        for (std::size_t l = 0; l < lanes; ++l) put(q, f, l, at(s.noisy, f, l));
    return q;
}

bool same_faults(const std::vector<FaultRepair>& a, const std::vector<FaultRepair>& b) {
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i)
        if (a[i].joint != b[i].joint || a[i].first != b[i].first || a[i].last != b[i].last || a[i].angle != b[i].angle)
            return false;
    return true;
}

template <class T>
void expect_blocks_bitwise(std::size_t block_frames, int levels = 5, Scheme scheme = Scheme::linear) {
    const std::size_t frames = 1500, lanes = 9;
    ThresholdOptions o = default_threshold_options();
    o.faults = FaultMode::repair;
    // Faults every 29 frames, and spikes just inside every block but the first: their decisions and
    // repairs read frames well before the block.
    QuatPlanes<T> in = faulty_signal<T>(frames, lanes, 29);
    {
        const ThresholdStream<T> plan(frames, lanes, scheme, levels, o);
        std::size_t i = 0;
        for (const FrameBlock& b : plan.blocks(block_frames))
            if (b.first > 0)
                for (std::size_t d = 1; d <= 3; ++d, ++i) {
                    put(in, b.first + d, i % lanes, at(in, b.first + d, i % lanes) * axis_angle<double>(0, 1, 1, 25 * deg));
                    // And a crowded pair, whose second spike is found only as a dropped anchor.
                    const std::size_t f = b.first + 4 * d + 6, l = (i + 4) % lanes;
                    put(in, f, l, at(in, f, l) * axis_angle<double>(1, 0, 1, 40 * deg));
                    put(in, f + 3, l, at(in, f + 3, l) * axis_angle<double>(-1, 1, 0, 40 * deg));
                }
    }
    QuatPlanes<T> whole = in.clone();
    const ThresholdReport r = threshold_denoise(whole, scheme, levels, o, Exec{std::nullopt, 1});
    ASSERT_GT(r.faults.size(), 10u);
    ThresholdStream<T> stream(frames, lanes, scheme, levels, o, Exec{std::nullopt, 2});
    const std::vector<FrameBlock> blocks = stream.blocks(block_frames);
    ASSERT_GE(blocks.size(), 3u);
    for (const FrameBlock& b : blocks) stream.add_noise(rows_of(in, b.begin, b.end), b);
    stream.finish_noise();
    for (const FrameBlock& b : blocks) stream.add_details(rows_of(in, b.begin, b.end), b);
    stream.finish_details();
    std::size_t differ = 0;
    std::vector<FaultRepair> found;
    for (const FrameBlock& b : blocks) {
        const QuatPlanes<T> w = rows_of(in, b.begin, b.end);
        for (const FaultRepair& f : stream.faults(w, b)) found.push_back(f);
        const QuatPlanes<T> out = stream.denoise(w, b);
        for (std::size_t f = b.first; f < b.last; ++f)
            for (std::size_t p = 0; p < 4; ++p)
                differ += std::memcmp(out.plane(p) + (f - b.first) * out.stride(), whole.plane(p) + f * whole.stride(),
                                      lanes * sizeof(T)) != 0;
    }
    EXPECT_EQ(differ, 0u) << "rows that differ from one piece";
    std::sort(found.begin(), found.end(), [](const FaultRepair& a, const FaultRepair& b) {
        return a.joint != b.joint ? a.joint < b.joint : a.first < b.first;
    });
    EXPECT_TRUE(same_faults(found, r.faults)) << found.size() << " faults in blocks, " << r.faults.size() << " in one piece";
}

TEST(Faults, BlocksAreBitwiseOnePiece) {
    expect_blocks_bitwise<float>(256);
    expect_blocks_bitwise<double>(256);
    expect_blocks_bitwise<float>(300);
    // Few levels: the thresholds' own context is short (Haar's: 2^(levels+1) frames), the faults'
    // margin is what reaches far enough.
    expect_blocks_bitwise<float>(256, 2);
    expect_blocks_bitwise<float>(256, 2, Scheme::haar);
    expect_blocks_bitwise<double>(200, 1, Scheme::haar);
}

TEST(Faults, DetectChangesNothingAndReportsWhatRepairRepairs) {
    const QuatPlanes<float> in = faulty_signal<float>(1200, 7);
    ThresholdOptions o = default_threshold_options();
    QuatPlanes<float> off = in.clone(), detect = in.clone(), repair = in.clone();
    threshold_denoise(off, Scheme::linear, 5, o, Exec{});
    o.faults = FaultMode::detect;
    const ThresholdReport d = threshold_denoise(detect, Scheme::linear, 5, o, Exec{});
    o.faults = FaultMode::repair;
    const ThresholdReport r = threshold_denoise(repair, Scheme::linear, 5, o, Exec{});
    for (std::size_t p = 0; p < 4; ++p)
        EXPECT_EQ(std::memcmp(off.plane(p), detect.plane(p), off.frames() * off.stride() * sizeof(float)), 0);
    EXPECT_TRUE(same_faults(d.faults, r.faults));
    EXPECT_FALSE(r.faults.empty());
    std::size_t changed = 0;
    for (std::size_t f = 0; f < in.frames(); ++f)
        for (std::size_t l = 0; l < in.lanes(); ++l) changed += rotation_distance(at(off, f, l), at(repair, f, l)) > 1 * deg;
    EXPECT_GT(changed, 0u);
}

TEST(Faults, SameForAnyThreadCountAndCloseAcrossArchitectures) {
    const QuatPlanes<float> in = faulty_signal<float>(900, 70);  // 70 lanes: two lane blocks, one partial
    ThresholdOptions o = default_threshold_options();
    o.faults = FaultMode::repair;
    QuatPlanes<float> one = in.clone();
    const ThresholdReport ref = threshold_denoise(one, Scheme::linear, 5, o, Exec{Arch::scalar, 1});
    for (Arch arch : all_archs) {
        if (!arch_supported(arch)) continue;
        SCOPED_TRACE(arch_name(arch));
        QuatPlanes<float> a = in.clone(), b = in.clone();
        const ThresholdReport ra = threshold_denoise(a, Scheme::linear, 5, o, Exec{arch, 1});
        const ThresholdReport rb = threshold_denoise(b, Scheme::linear, 5, o, Exec{arch, 3});
        for (std::size_t p = 0; p < 4; ++p)
            EXPECT_EQ(std::memcmp(a.plane(p), b.plane(p), a.frames() * a.stride() * sizeof(float)), 0);
        EXPECT_TRUE(same_faults(ra.faults, rb.faults));
        // The faults are found in double from the input and the noise estimate (the same on every
        // architecture to rounding); the thresholds' rounding as in tests/engine/test_denoise.cpp.
        EXPECT_TRUE(same_faults(ra.faults, ref.faults));
        double s = 0;
        for (std::size_t f = 0; f < a.frames(); ++f)
            for (std::size_t l = 0; l < a.lanes(); ++l) s += rotation_distance(at(a, f, l), at(one, f, l));
        EXPECT_LT(s / double(a.frames() * a.lanes()), 2e-4);
    }
}

}  // namespace
}  // namespace qlift
