// The threshold denoiser runs its passes through the level drivers' hooks (engine/denoise/stream.cpp:
// rows filled as first read, details thresholded once final, each frame's rotation mean once its
// rows are final). This holds it, bit for bit, to the plain order written here from the public
// kernels: for each shift s, a window of S_s (the input without its first s - pad frames, away from
// the ends, so no extension is involved) copied whole, transformed forward, every detail
// thresholded, transformed back; then the shifts' rows of each frame sign-aligned to the input,
// summed in shift order and normalized (engine/denoise/denoise.hpp, steps 2 and 5). The window starts on a
// multiple of 2^levels and reaches block_context() + 2^levels beyond the frames compared, which makes
// its coefficients those of the whole S_s (engine/transform/frame_blocks.hpp; tests/engine/test_frame_blocks.cpp). Every
// architecture, both schemes, hard and soft, 1 to 5 shifts (5: two groups of the drivers' shifts),
// two lane blocks. And the ends' extra shifts (ThresholdOptions::end_shifts) leave every frame
// beyond their ramp bit for bit as it was.

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <span>
#include <vector>
#include <string>

#include <gtest/gtest.h>

#include "engine/transform/frame_blocks.hpp"
#include "engine/denoise/denoise.hpp"
#include "engine/denoise/noise.hpp"
#include "engine/transform/transform.hpp"
#include "kernels/dispatch.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace qlift {
namespace {

constexpr double deg = 3.14159265358979323846 / 180;

template <class T>
kernels::Row<T> row(QuatPlanes<T>& q, std::size_t r) {
    const std::size_t i = r * q.stride();
    return {q.plane(0) + i, q.plane(1) + i, q.plane(2) + i, q.plane(3) + i};
}

// Frames [lo, hi) by the plain order (fixed threshold tau: no rule, no end guard), into out rows
// [0, hi - lo).
template <class T>
QuatPlanes<T> plain_reference(const QuatPlanes<T>& in, Scheme scheme, int levels, ThresholdMode mode, double tau,
                              std::size_t shifts, Arch arch, std::size_t lo, std::size_t hi) {
    const kernels::ArchKernels<T> k = kernels::kernels_for<T>(arch);
    const std::size_t n = in.frames(), period = std::size_t(1) << levels;
    const std::size_t pad = std::min(n - 1, 2 * period), reach = block_context(scheme, levels) + period;
    const std::size_t lanes = in.stride();
    // The threshold kernel's cos(tau/2), sin(tau/2) per lane (64-byte aligned: a QuatPlanes row).
    QuatPlanes<T> halves(1, in.lanes());
    T* c = halves.plane(0);
    T* s = halves.plane(1);
    std::fill(c, c + lanes, T(std::cos(tau / 2)));
    std::fill(s, s + lanes, T(std::sin(tau / 2)));
    std::vector<QuatPlanes<T>> rec;
    std::vector<std::size_t> first;  // per shift: the S_s row of window row 0
    for (std::size_t sh = 0; sh < shifts; ++sh) {
        // S_s row r is input frame r + s - pad; frame f is row pad - s + f.
        const std::size_t B = (pad - sh + lo - reach) / period * period;
        const std::size_t E = std::min((pad - sh + hi + reach + period - 1) / period * period, pad - sh + n);
        EXPECT_GE(B + sh, pad);  // the window holds input frames only
        QuatPlanes<T> w(E - B, in.lanes());
        for (std::size_t r = 0; r < E - B; ++r)
            for (std::size_t p = 0; p < 4; ++p)
                std::memcpy(w.plane(p) + r * w.stride(), in.plane(p) + (B + r + sh - pad) * in.stride(), lanes * sizeof(T));
        const kernels::PlanesView<T> v{{w.plane(0), w.plane(1), w.plane(2), w.plane(3)}, w.stride(), E - B};
        k.levels(kernels::Direction::forward, v, scheme, levels, 0, lanes, 256, nullptr);
        for (int j = 1; j <= levels; ++j) {
            const Band b = detail_band(E - B, j);
            for (std::size_t i = 0; i < b.count; ++i)
                k.threshold(mode == ThresholdMode::hard ? kernels::ThresholdKind::hard : kernels::ThresholdKind::soft,
                            row(w, b.first + i * b.step), c, s, lanes);
        }
        k.levels(kernels::Direction::inverse, v, scheme, levels, 0, lanes, 256, nullptr);
        rec.push_back(std::move(w));
        first.push_back(B);
    }
    QuatPlanes<T> out(hi - lo, in.lanes());
    auto& ref = const_cast<QuatPlanes<T>&>(in);
    for (std::size_t f = lo; f < hi; ++f) {
        for (std::size_t sh = 0; sh < shifts; ++sh) {
            const kernels::Row<T> x = row(rec[sh], pad - sh + f - first[sh]);
            if (shifts == 1) {
                for (std::size_t p = 0; p < 4; ++p)
                    std::memcpy(out.plane(p) + (f - lo) * out.stride(), rec[sh].plane(p) + (pad + f - first[sh]) * lanes,
                                lanes * sizeof(T));
            } else {
                k.mean_add(row(ref, f), x, row(out, f - lo), sh == 0, lanes);
            }
        }
        if (shifts > 1) k.normalize(row(out, f - lo), lanes);
    }
    return out;
}

template <class T>
void fused_is_the_plain_order() {
    const std::size_t frames = 400, lanes = 2 * 4 * lane_pad<T> - 5;  // two lane blocks, the second partial
    const QuatPlanes<T> in = testing::noisy_motion<T>(frames, lanes, 11, 0);
    for (Arch arch : all_archs) {
        if (!arch_supported(arch)) continue;
        for (Scheme scheme : {Scheme::haar, Scheme::linear})
            for (ThresholdMode mode : {ThresholdMode::soft, ThresholdMode::hard})
                for (std::size_t shifts : {1, 2, 3, 5}) {
                    const int levels = 4;
                    const std::size_t period = std::size_t(1) << levels;
                    const std::size_t margin = 2 * period + block_context(scheme, levels) + 2 * period + shifts;
                    const std::size_t lo = margin, hi = frames - margin;
                    ThresholdOptions o;
                    o.mode = mode, o.rule = ThresholdRule::fixed, o.tau = 1.5 * deg, o.shifts = int(shifts);
                    QuatPlanes<T> q = in.clone();
                    threshold_denoise(q, scheme, levels, o, Exec{arch, 1});
                    const QuatPlanes<T> want = plain_reference(in, scheme, levels, mode, o.tau, shifts, arch, lo, hi);
                    const std::string what = std::string(arch_name(arch)) + " " + std::string(scheme_name(scheme)) + " " +
                                             std::string(threshold_mode_name(mode)) + ", " + std::to_string(shifts) + " shifts";
                    std::size_t differ = 0;
                    for (std::size_t f = lo; f < hi; ++f)
                        for (std::size_t p = 0; p < 4; ++p)
                            differ += std::memcmp(q.plane(p) + f * q.stride(), want.plane(p) + (f - lo) * want.stride(),
                                                  lanes * sizeof(T)) != 0;
                    EXPECT_EQ(differ, 0u) << what;
                }
    }
}

TEST(DenoiseFused, BitwiseThePlainOrderFloat) { fused_is_the_plain_order<float>(); }
TEST(DenoiseFused, BitwiseThePlainOrderDouble) { fused_is_the_plain_order<double>(); }

// The ends' extra shifts change only the first and last 2^(levels+1) frames (their ramp), and move
// the end frames.
TEST(DenoiseFused, EndShiftsChangeOnlyTheirRamp) {
    const std::size_t frames = 500, lanes = 70;
    const int levels = 4;
    const std::size_t ramp = std::size_t(2) << levels;
    const QuatPlanes<float> in = testing::noisy_motion<float>(frames, lanes, 5, 0);
    for (ThresholdRule rule : {ThresholdRule::sure, ThresholdRule::bayes}) {
        ThresholdOptions o;
        o.rule = rule, o.shifts = 2;
        QuatPlanes<float> plain = in.clone(), ends = in.clone();
        threshold_denoise(plain, Scheme::linear, levels, o, Exec{std::nullopt, 1});
        o.end_shifts = 4;
        threshold_denoise(ends, Scheme::linear, levels, o, Exec{std::nullopt, 1});
        std::size_t inner_differ = 0, end_differ = 0;
        for (std::size_t f = 0; f < frames; ++f)
            for (std::size_t p = 0; p < 4; ++p) {
                const bool d = std::memcmp(plain.plane(p) + f * plain.stride(), ends.plane(p) + f * ends.stride(),
                                           lanes * sizeof(float)) != 0;
                if (f >= ramp && f < frames - ramp) inner_differ += d;
                if (f == 0 || f == frames - 1) end_differ += d;
            }
        EXPECT_EQ(inner_differ, 0u) << threshold_rule_name(rule);
        EXPECT_GT(end_differ, 0u) << threshold_rule_name(rule);
    }
}

// In place (one piece) and out of place (frame blocks, the output apart from the input) agree bit
// for bit with the ends' shifts, for 1 to 5 shifts: the ramps' kept sums and the rotation mean read
// the input before the output overwrites it.
TEST(DenoiseFused, EndShiftsInPlaceAreTheBlocksResult) {
    const std::size_t frames = 300, lanes = 70;
    const int levels = 4;
    QuatPlanes<float> in = testing::noisy_motion<float>(frames, lanes, 9, 0);
    std::mt19937_64 rng(4);  // signs at random (q and -q are one rotation): the mean aligns to the input's
    for (std::size_t f = 0; f < frames; ++f)
        for (std::size_t l = 0; l < lanes; ++l)
            if (rng() % 2) testing::put(in, f, l, Quat<double>{0, 0, 0, 0} - testing::at(in, f, l));
    for (int shifts : {1, 2, 3, 5})
        for (std::size_t block_frames : {40, 1000}) {
            ThresholdOptions o;
            o.rule = ThresholdRule::sure, o.shifts = shifts, o.end_shifts = 4;
            QuatPlanes<float> whole = in.clone();
            threshold_denoise(whole, Scheme::linear, levels, o, Exec{std::nullopt, 1});
            ThresholdStream<float> stream(frames, lanes, Scheme::linear, levels, o, Exec{std::nullopt, 1});
            const std::vector<FrameBlock> blocks = stream.blocks(block_frames);
            auto window = [&](const FrameBlock& b) {
                QuatPlanes<float> w(b.end - b.begin, lanes);
                for (std::size_t p = 0; p < 4; ++p)
                    std::memcpy(w.plane(p), in.plane(p) + b.begin * in.stride(), (b.end - b.begin) * in.stride() * sizeof(float));
                return w;
            };
            for (const FrameBlock& b : blocks) stream.add_noise(window(b), b);
            stream.finish_noise();
            for (const FrameBlock& b : blocks) stream.add_details(window(b), b);
            stream.finish_details();
            std::size_t differ = 0;
            for (const FrameBlock& b : blocks) {
                const QuatPlanes<float> out = stream.denoise(window(b), b);
                for (std::size_t f = b.first; f < b.last; ++f)
                    for (std::size_t p = 0; p < 4; ++p)
                        differ += std::memcmp(out.plane(p) + (f - b.first) * out.stride(), whole.plane(p) + f * whole.stride(),
                                              lanes * sizeof(float)) != 0;
            }
            EXPECT_EQ(differ, 0u) << shifts << " shifts, blocks of " << block_frames;
        }
}

// The noise estimate from float angles (a radix selection) is bitwise the sorted one's
// (nth_element over doubles), odd and even counts, ties and zeros included.
TEST(DenoiseFused, NoiseFromFloatAnglesIsTheSortedEstimate) {
    std::mt19937_64 rng(3);
    std::gamma_distribution<double> chi2(1.5, 2.0);
    for (std::size_t n : {1, 2, 3, 4, 7, 100, 2047, 2048}) {
        for (int kind = 0; kind < 3; ++kind) {
            std::vector<float> a(n);
            for (float& v : a) {
                v = float(std::sqrt(chi2(rng)) * 0.01);
                if (kind == 1) v = std::round(v * 300) / 300;  // many ties
                if (kind == 2 && rng() % 3 == 0) v = 0;        // zeros
            }
            for (Scheme scheme : {Scheme::haar, Scheme::linear}) {
                std::vector<double> d(a.begin(), a.end());
                const double want = noise_from_finest(scheme, std::span<double>(d));
                const double got = noise_from_finest(scheme, std::span<const float>(a));
                EXPECT_EQ(std::memcmp(&want, &got, sizeof want), 0) << n << " angles, kind " << kind << ": " << want << " vs " << got;
            }
        }
    }
    EXPECT_EQ(noise_from_finest(Scheme::linear, std::span<const float>()), 0.0);
}

}  // namespace
}  // namespace qlift
