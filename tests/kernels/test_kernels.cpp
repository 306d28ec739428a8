// The dispatched SIMD kernels against the scalar reference, on every architecture this CPU
// runs (others are skipped, and say so), on random and adversarial rows; and the drivers'
// determinism: any thread count and any wavefront window give bitwise the same result.

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "engine/transform/frame_pieces.hpp"
#include "engine/transform/planes.hpp"
#include "engine/transform/transform.hpp"
#include "kernels/dispatch.hpp"
#include "kernels/levels.hpp"
#include "tests/fixtures/arch_names.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace qlift {
namespace {

using kernels::RowOp;

constexpr RowOp all_ops[] = {RowOp::midpoint,     RowOp::product,        RowOp::conj_product,
                             RowOp::haar_forward, RowOp::haar_inverse,   RowOp::linear_predict,
                             RowOp::linear_undo_predict, RowOp::linear_update, RowOp::linear_undo_update};

// Rows of quaternions: random, identical in a and b, antipodal, near-identical, near the
// identity, and off unit norm within the archive tolerance.
template <class T>
struct Rows {
    QuatPlanes<T> q;  // rows 0, 1, 2 are a, b, c
    explicit Rows(std::size_t lanes, std::uint64_t seed) : q(3, lanes) {
        std::mt19937_64 rng(seed);
        for (std::size_t l = 0; l < q.stride(); ++l) {
            Quat<double> a = testing::random_rotation<double>(rng), b = testing::random_rotation<double>(rng),
                         c = testing::random_rotation<double>(rng);
            switch (l % 6) {
            case 1: b = a; break;
            case 2: b = a * -1.0; break;
            case 3: b = a * testing::axis_angle<double>(1, 2, 3, 1e-6); break;
            case 4: a = testing::axis_angle<double>(0, 0, 1, 1e-7), b = testing::axis_angle<double>(1, 0, 0, -1e-7); break;
            case 5: a = a * (1 + 1e-3), b = b * (1 - 1e-3), c = c * (1 + 5e-4); break;
            }
            set(0, l, a), set(1, l, b), set(2, l, c);
        }
    }
    void set(std::size_t r, std::size_t l, const Quat<double>& v) {
        const std::size_t i = r * q.stride() + l;
        q.plane(0)[i] = T(v.w), q.plane(1)[i] = T(v.x), q.plane(2)[i] = T(v.y), q.plane(3)[i] = T(v.z);
    }
    kernels::Row<T> row(std::size_t r, std::size_t lane0) {
        const std::size_t i = r * q.stride() + lane0;
        return {q.plane(0) + i, q.plane(1) + i, q.plane(2) + i, q.plane(3) + i};
    }
};

template <class T>
double max_abs_difference(const QuatPlanes<T>& a, const QuatPlanes<T>& b) {
    double worst = 0;
    for (std::size_t p = 0; p < 4; ++p)
        for (std::size_t i = 0; i < a.frames() * a.stride(); ++i)
            worst = std::max(worst, std::abs(double(a.plane(p)[i]) - double(b.plane(p)[i])));
    return worst;
}

template <class T>
bool bitwise_equal(const QuatPlanes<T>& a, const QuatPlanes<T>& b) {
    for (std::size_t p = 0; p < 4; ++p)
        if (std::memcmp(a.plane(p), b.plane(p), a.frames() * a.stride() * sizeof(T)) != 0) return false;
    return true;
}

std::string name(Arch a) { return std::string(arch_name(a)); }

template <class T>
class Kernels : public ::testing::Test {};
using Precisions = ::testing::Types<float, double>;
TYPED_TEST_SUITE(Kernels, Precisions);

// FMA contraction (AVX2, AVX-512) rounds a*b+c once instead of twice: a few ulp per step.
template <class T>
constexpr double row_tolerance = 8 * std::numeric_limits<T>::epsilon();

TYPED_TEST(Kernels, EveryRowOpMatchesTheScalarReference) {
    using T = TypeParam;
    const auto reference = kernels::kernels_for<T>(Arch::scalar);
    int archs_run = 0;
    for (Arch arch : simd_archs) {
        if (!arch_supported(arch)) continue;
        ++archs_run;
        const auto k = kernels::kernels_for<T>(arch);
        const std::size_t v = k.lanes_per_vector, pad = lane_pad<T>;
        // Counts around the vector width, at lane offsets that are multiples of the row padding.
        for (std::size_t count : {v, 2 * v, 3 * v, 7 * v, 8 * v + 2 * v})
            for (std::size_t lane0 : {std::size_t(0), pad, 3 * pad})
                for (RowOp op : all_ops) {
                    Rows<T> mine(lane0 + count + pad, 7 + count), ref(lane0 + count + pad, 7 + count);
                    k.row(op, mine.row(0, lane0), mine.row(1, lane0), mine.row(2, lane0), count);
                    reference.row(op, ref.row(0, lane0), ref.row(1, lane0), ref.row(2, lane0), count);
                    EXPECT_LE(max_abs_difference(mine.q, ref.q), row_tolerance<T>)
                        << name(arch) << " op " << int(op) << " count " << count << " lane0 " << lane0;
                    for (std::size_t p = 0; p < 4; ++p)
                        for (std::size_t i = 0; i < 3 * mine.q.stride(); ++i) ASSERT_TRUE(std::isfinite(mine.q.plane(p)[i]));
                }
    }
    if (archs_run == 0) GTEST_SKIP() << "this CPU runs none of SSE4.2, AVX2, AVX-512";
}

TYPED_TEST(Kernels, KernelsTouchOnlyTheirLanes) {
    using T = TypeParam;
    for (Arch arch : all_archs) {
        if (!arch_supported(arch)) continue;
        const auto k = kernels::kernels_for<T>(arch);
        const std::size_t pad = lane_pad<T>;
        for (RowOp op : all_ops) {
            Rows<T> r(4 * pad, 3);
            const QuatPlanes<T> before = r.q.clone();
            k.row(op, r.row(0, pad), r.row(1, pad), r.row(2, pad), pad);
            for (std::size_t p = 0; p < 4; ++p)
                for (std::size_t row = 0; row < 3; ++row)
                    for (std::size_t l = 0; l < r.q.stride(); ++l) {
                        if (l >= pad && l < 2 * pad) continue;
                        const std::size_t i = row * r.q.stride() + l;
                        ASSERT_EQ(r.q.plane(p)[i], before.plane(p)[i]) << name(arch) << " op " << int(op) << " lane " << l;
                    }
        }
    }
}

// Random walks (real motion is smooth), with every seventh lane white noise.
template <class T>
QuatPlanes<T> random_signal(std::size_t frames, std::size_t lanes, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> step(0, 0.05);
    std::vector<T> v(frames * lanes * 4);
    for (std::size_t l = 0; l < lanes; ++l) {
        Quat<double> q = testing::random_rotation<double>(rng);
        for (std::size_t f = 0; f < frames; ++f) {
            if (l % 7 == 0) q = testing::random_rotation<double>(rng);
            else q = normalize(q * Quat<double>{1, step(rng), step(rng), step(rng)});
            T* d = &v[(f * lanes + l) * 4];
            d[0] = T(q.w), d[1] = T(q.x), d[2] = T(q.y), d[3] = T(q.z);
        }
    }
    QuatPlanes<T> p = QuatPlanes<T>::from_interleaved(v.data(), frames, lanes);
    renormalize(p);  // unit in T, as the engine's contract asks
    return p;
}

TYPED_TEST(Kernels, WholeTransformsOnEveryArchitectureStayNearTheScalarReference) {
    using T = TypeParam;
    for (Scheme scheme : {Scheme::haar, Scheme::linear})
        for (std::size_t frames : {2, 5, 1001}) {
            const int levels = std::min(6, max_levels(frames));
            const QuatPlanes<T> input = random_signal<T>(frames, 37, frames);
            QuatPlanes<T> ref = input.clone();
            forward(ref, scheme, levels, Exec{Arch::scalar, 1});
            for (Arch arch : simd_archs) {
                if (!arch_supported(arch)) continue;
                QuatPlanes<T> q = input.clone();
                forward(q, scheme, levels, Exec{arch, 1});
                // Each level compounds the previous one's rounding differences.
                EXPECT_LE(max_abs_difference(q, ref), row_tolerance<T> * 4 * levels)
                    << name(arch) << " " << scheme_name(scheme) << " " << frames;
                inverse(q, scheme, levels, Exec{arch, 1});
                EXPECT_LE(max_abs_difference(q, input), sizeof(T) == 4 ? 2e-5 : 1e-12) << name(arch);
            }
        }
}

TYPED_TEST(Kernels, ResultsAreBitwiseIdenticalForAnyThreadCount) {
    using T = TypeParam;
    const QuatPlanes<T> input = random_signal<T>(777, 300, 1);
    for (Scheme scheme : {Scheme::haar, Scheme::linear}) {
        QuatPlanes<T> one = input.clone();
        forward(one, scheme, 6, Exec{std::nullopt, 1});
        for (int threads : {2, 3, 8, 0}) {
            QuatPlanes<T> many = input.clone();
            forward(many, scheme, 6, Exec{std::nullopt, threads});
            EXPECT_TRUE(bitwise_equal(one, many)) << threads << " threads, " << scheme_name(scheme);
            inverse(many, scheme, 6, Exec{std::nullopt, threads});
            QuatPlanes<T> back = one.clone();
            inverse(back, scheme, 6, Exec{std::nullopt, 1});
            EXPECT_TRUE(bitwise_equal(back, many)) << threads << " threads, inverse";
        }
    }
}

// Tall, thin signals (no more lane blocks than threads): Haar splits the frames across threads in
// pieces of whole 2^levels blocks (engine/transform/transform.cpp), every lane block in the same pieces;
// every length, period and count of pieces gives the bits of one thread, the last piece's odd
// rest included. 4096 / sizeof(T) + 1 lanes are two lane blocks.
TYPED_TEST(Kernels, HaarFramePiecesGiveTheBitsOfOneThread) {
    using T = TypeParam;
    const std::size_t two_blocks = 4096 / sizeof(T) + 1;
    for (std::size_t lanes : {std::size_t(1), std::size_t(lane_pad<T>), std::size_t(3 * lane_pad<T> + 1), two_blocks})
        for (std::size_t frames : {std::size_t(512), std::size_t(4096 + 13), std::size_t(64 * 37 + 63)})
            for (int levels : {1, 3, 6}) {
                if (lanes == two_blocks && (frames == 4096 + 13 || levels == 1)) continue;  // kept short
                const QuatPlanes<T> input = random_signal<T>(frames, lanes, frames + lanes + std::size_t(levels));
                QuatPlanes<T> one = input.clone();
                forward(one, Scheme::haar, levels, Exec{std::nullopt, 1});
                for (int threads : {2, 3, 8}) {
                    QuatPlanes<T> many = input.clone();
                    forward(many, Scheme::haar, levels, Exec{std::nullopt, threads});
                    EXPECT_TRUE(bitwise_equal(one, many)) << lanes << " x " << frames << ", L " << levels << ", " << threads;
                    inverse(many, Scheme::haar, levels, Exec{std::nullopt, threads});
                    QuatPlanes<T> back = one.clone();
                    inverse(back, Scheme::haar, levels, Exec{std::nullopt, 1});
                    EXPECT_TRUE(bitwise_equal(back, many)) << lanes << " x " << frames << ", L " << levels << ", " << threads
                                                           << " threads, inverse";
                }
            }
}

// The linear scheme on tall, thin signals splits the frames too, in pieces whose rows near an
// inner end are recomputed from a zone around it (engine/transform/frame_pieces.hpp): every length, level
// count and piece count gives the bits of one thread, white-noise lanes included (every seventh).
TYPED_TEST(Kernels, LinearFramePiecesGiveTheBitsOfOneThread) {
    using T = TypeParam;
    // 9 pads + 5 lanes (one length and level count, to keep the test fast): on two and three
    // threads the zones split into lane blocks of their own.
    const std::size_t wide = 9 * lane_pad<T> + 5;
    for (std::size_t lanes : {std::size_t(1), std::size_t(3 * lane_pad<T> + 1), wide})
        for (std::size_t frames : {std::size_t(64 * 73 + 63), std::size_t(4096 + 13)})
            for (int levels : {1, 3, 6}) {
                if (lanes == wide && (frames != 4096 + 13 || levels != 6)) continue;
                ASSERT_GE(linear_frame_pieces(frames, levels, 2), 2u) << "the case must split";
                const QuatPlanes<T> input = random_signal<T>(frames, lanes, frames + lanes + std::size_t(levels));
                QuatPlanes<T> one = input.clone();
                forward(one, Scheme::linear, levels, Exec{std::nullopt, 1});
                QuatPlanes<T> back = one.clone();
                inverse(back, Scheme::linear, levels, Exec{std::nullopt, 1});
                for (int threads : {2, 3, 8}) {
                    QuatPlanes<T> many = input.clone();
                    forward(many, Scheme::linear, levels, Exec{std::nullopt, threads});
                    EXPECT_TRUE(bitwise_equal(one, many)) << lanes << " x " << frames << ", L " << levels << ", " << threads;
                    many = one.clone();
                    inverse(many, Scheme::linear, levels, Exec{std::nullopt, threads});
                    EXPECT_TRUE(bitwise_equal(back, many)) << lanes << " x " << frames << ", L " << levels << ", " << threads
                                                           << " threads, inverse";
                }
            }
}

// Both zone orders (engine/transform/frame_pieces.hpp) called directly: the zones in the pieces' tasks
// (where a task may find its neighbour's half not saved yet, and the zone is left to after the
// pieces) and all zones after the pieces give the bits of one thread, forward and inverse, for two
// to four pieces on one to four threads.
TYPED_TEST(Kernels, LinearFramePiecesEitherZoneOrderGivesTheBitsOfOneThread) {
    using T = TypeParam;
    const std::size_t lanes = 2 * lane_pad<T> + 3, frames = 4 * 16 * 32 + 77;
    const int levels = 3;
    ASSERT_GE(linear_frame_pieces(frames, levels, 4), 4u);
    const QuatPlanes<T> input = random_signal<T>(frames, lanes, 5);
    QuatPlanes<T> one = input.clone();
    forward(one, Scheme::linear, levels, Exec{std::nullopt, 1});
    QuatPlanes<T> back = one.clone();
    inverse(back, Scheme::linear, levels, Exec{std::nullopt, 1});
    const kernels::ArchKernels<T> k = kernels::kernels_for<T>(default_arch());
    const std::size_t stride = one.stride();
    for (ZoneOrder order : {ZoneOrder::in_tasks, ZoneOrder::after})
        for (std::size_t pieces : {std::size_t(2), std::size_t(3), std::size_t(4)})
            for (int threads : {1, 2, 4}) {  // one thread: the tasks in turn, every zone left to after them
                const std::string what = std::string(order == ZoneOrder::in_tasks ? "in tasks" : "after") + ", " +
                                         std::to_string(pieces) + " pieces, " + std::to_string(threads) + " threads";
                QuatPlanes<T> many = input.clone();
                kernels::PlanesView<T> v{{many.plane(0), many.plane(1), many.plane(2), many.plane(3)}, stride, frames};
                run_linear_frame_pieces(k, v, kernels::Direction::forward, levels, pieces, threads, stride, 32,
                                        lane_pad<T>, 16, order);
                EXPECT_TRUE(bitwise_equal(one, many)) << what;
                many = one.clone();
                v = {{many.plane(0), many.plane(1), many.plane(2), many.plane(3)}, stride, frames};
                run_linear_frame_pieces(k, v, kernels::Direction::inverse, levels, pieces, threads, stride, 32,
                                        lane_pad<T>, 16, order);
                EXPECT_TRUE(bitwise_equal(back, many)) << what << ", inverse";
            }
}

// level(row, len, step) for levels 1..levels (inverse: levels..1), row(r) the planes' row r and
// len the level's input length.
template <class T, class F>
void level_by_level(QuatPlanes<T>& q, int levels, bool inverse, F&& level) {
    auto row = [&](std::size_t r) {
        const std::size_t o = r * q.stride();
        return kernels::Row<T>{q.plane(0) + o, q.plane(1) + o, q.plane(2) + o, q.plane(3) + o};
    };
    for (int n = 0; n < levels; ++n) {
        const int j = inverse ? levels - n : n + 1;
        level(row, level_length(q.frames(), j - 1), std::size_t(1) << (j - 1));
    }
}

// The linear scheme level by level from the dispatched row kernels, in the paper's order (all
// predicts, then all updates; the inverse in reverse): the multi-level drivers, whose wavefront
// interleaves the steps of all levels (kernels/levels.hpp), must give these bits on every
// architecture, recorded choices included.
template <class T>
void linear_by_rows(const kernels::ArchKernels<T>& k, QuatPlanes<T>& q, int levels, bool inverse) {
    level_by_level(q, levels, inverse, [&](auto row, std::size_t len, std::size_t step) {
        const std::size_t n_even = (len + 1) / 2, n_odd = len / 2;
        auto e = [&](std::size_t i) { return row(2 * i * step); };
        auto d = [&](std::size_t i) { return row((2 * i + 1) * step); };
        auto predicts = [&](RowOp op) {
            for (std::size_t i = 0; i < n_odd; ++i) k.row(op, e(i), e(i + 1 < n_even ? i + 1 : i), d(i), q.stride());
        };
        auto updates = [&](RowOp op) {
            for (std::size_t i = 0; i < n_even; ++i) k.row(op, d(i > 0 ? i - 1 : 0), d(i < n_odd ? i : i - 1), e(i), q.stride());
        };
        if (!inverse) predicts(RowOp::linear_predict), updates(RowOp::linear_update);
        else updates(RowOp::linear_undo_update), predicts(RowOp::linear_undo_predict);
    });
}

TYPED_TEST(Kernels, LinearDriversGiveTheBitsOfTheRowKernels) {
    using T = TypeParam;
    for (Arch arch : all_archs) {
        if (!arch_supported(arch)) continue;
        const auto k = kernels::kernels_for<T>(arch);
        for (std::size_t frames : {2, 3, 4, 7, 64, 333, 1001}) {
            const int levels = std::min(6, max_levels(frames));
            QuatPlanes<T> input = random_signal<T>(frames, 2 * lane_pad<T> + 3, frames);
            // Lane 1: identity evens, odds alternating identity and a turn by just over 180°: the
            // finest updates' two details are nearly orthogonal (g = -1e-6), so each records its
            // choice (a set bit).
            for (std::size_t f = 0; f < frames; ++f) {
                const bool turned = f % 4 == 3;
                input.plane(0)[f * input.stride() + 1] = turned ? T(-1e-6) : T(1);
                input.plane(1)[f * input.stride() + 1] = turned ? T(1) : T(0);
                input.plane(2)[f * input.stride() + 1] = input.plane(3)[f * input.stride() + 1] = T(0);
            }
            // Lane 2: evens alternating identity and a turn by just over 180°: the finest predicts'
            // two evens are nearly orthogonal (g = -1e-10, inside the band of float and of
            // double), so each records its choice (a set bit) in its detail's w; the odds alternate
            // two rotations, so that some details' w have the bit clear before it is recorded.
            for (std::size_t f = 0; f < frames; ++f) {
                const bool turned = f % 4 == 2, other = f % 4 == 3;
                input.plane(0)[f * input.stride() + 2] = turned ? T(-1e-10) : other ? T(0.8) : T(1);
                input.plane(2)[f * input.stride() + 2] = turned ? T(1) : T(0);
                input.plane(3)[f * input.stride() + 2] = other ? T(0.6) : T(0);
                input.plane(1)[f * input.stride() + 2] = T(0);
            }
            QuatPlanes<T> rows = input.clone(), fused = input.clone();
            linear_by_rows(k, rows, levels, false);
            forward(fused, Scheme::linear, levels, Exec{arch, 1});
            EXPECT_TRUE(bitwise_equal(rows, fused)) << name(arch) << " frames " << frames;
            linear_by_rows(k, rows, levels, true);
            inverse(fused, Scheme::linear, levels, Exec{arch, 1});
            EXPECT_TRUE(bitwise_equal(rows, fused)) << name(arch) << " frames " << frames << " inverse";
            // The round-trip driver (forward and inverse in one wavefront, windows of 1 to 16 rows).
            for (std::size_t window : {1, 5, 16}) {
                QuatPlanes<T> trip = input.clone();
                const kernels::PlanesView<T> v{{trip.plane(0), trip.plane(1), trip.plane(2), trip.plane(3)},
                                               trip.stride(), trip.frames()};
                k.levels(kernels::Direction::round_trip, v, Scheme::linear, levels, 0, trip.stride(), window, nullptr);
                EXPECT_TRUE(bitwise_equal(rows, trip)) << name(arch) << " frames " << frames << " round trip, window "
                                                       << window;
            }
        }
    }
}

// Haar level by level from the dispatched pair kernels (every pair of a level, then the next
// level): the drivers, which run two levels at once over four rows where they can
// (kernels/levels.hpp, haar_forward_rows4), must give these bits on every architecture, with
// odd lengths and odd level counts (a level left alone, tails of single pairs), forward and
// inverse, also through the round-trip driver.
template <class T>
void haar_by_rows(const kernels::ArchKernels<T>& k, QuatPlanes<T>& q, int levels, bool inverse) {
    level_by_level(q, levels, inverse, [&](auto row, std::size_t len, std::size_t step) {
        for (std::size_t i = 0; i < len / 2; ++i)
            k.row(inverse ? RowOp::haar_inverse : RowOp::haar_forward, row(2 * i * step), row((2 * i + 1) * step),
                  row(0), q.stride());
    });
}

TYPED_TEST(Kernels, HaarDriversGiveTheBitsOfThePairKernels) {
    using T = TypeParam;
    for (Arch arch : all_archs) {
        if (!arch_supported(arch)) continue;
        const auto k = kernels::kernels_for<T>(arch);
        for (std::size_t frames : {2, 3, 4, 5, 6, 7, 8, 11, 64, 67, 333}) {
            for (int levels = 1; levels <= std::min(6, max_levels(frames)); ++levels) {
                const QuatPlanes<T> input = random_signal<T>(frames, lane_pad<T> + 3, frames + 17 * levels);
                QuatPlanes<T> rows = input.clone(), driven = input.clone();
                haar_by_rows(k, rows, levels, false);
                forward(driven, Scheme::haar, levels, Exec{arch, 1});
                EXPECT_TRUE(bitwise_equal(rows, driven)) << name(arch) << " frames " << frames << " L " << levels;
                haar_by_rows(k, rows, levels, true);
                inverse(driven, Scheme::haar, levels, Exec{arch, 1});
                EXPECT_TRUE(bitwise_equal(rows, driven)) << name(arch) << " frames " << frames << " L " << levels << " inverse";
                // The round-trip driver (forward and inverse in one wavefront, windows of 1 to 16 rows).
                for (std::size_t window : {1, 5, 16}) {
                    QuatPlanes<T> trip = input.clone();
                    const kernels::PlanesView<T> v{{trip.plane(0), trip.plane(1), trip.plane(2), trip.plane(3)},
                                                   trip.stride(), trip.frames()};
                    k.levels(kernels::Direction::round_trip, v, Scheme::haar, levels, 0, trip.stride(), window, nullptr);
                    EXPECT_TRUE(bitwise_equal(rows, trip)) << name(arch) << " frames " << frames << " L " << levels
                                                           << " round trip, window " << window;
                }
            }
        }
    }
}

TYPED_TEST(Kernels, AnyWavefrontWindowComputesTheSameBits) {
    using T = TypeParam;
    for (std::size_t frames : {2, 3, 10, 129, 1000}) {
        const QuatPlanes<T> input = random_signal<T>(frames, lane_pad<T>, frames + 5);
        const int levels = max_levels(frames);
        for (Scheme scheme : {Scheme::haar, Scheme::linear}) {
            auto run = [&](std::size_t window, bool back) {
                QuatPlanes<T> q = input.clone();
                const kernels::PlanesView<T> v{{q.plane(0), q.plane(1), q.plane(2), q.plane(3)}, q.stride(), q.frames()};
                kernels::forward_levels<T>(v, scheme, levels, 0, q.stride(), window);
                if (back) kernels::inverse_levels<T>(v, scheme, levels, 0, q.stride(), window);
                return q;
            };
            const std::size_t whole = std::size_t(1) << 40;  // one step: the level-by-level order
            for (bool back : {false, true}) {
                const QuatPlanes<T> expected = run(whole, back);
                for (std::size_t window : {1, 2, 3, 5, 16, 256})
                    EXPECT_TRUE(bitwise_equal(run(window, back), expected))
                        << scheme_name(scheme) << " frames " << frames << " window " << window << (back ? " inverse" : "");
            }
        }
    }
}

// A build has its CPU family's architectures only (CMakeLists.txt): the others are neither
// named, nor parsed, nor supported, and a transform asked for one refuses.
TEST(Dispatch, NamesAndOverride) {
    EXPECT_EQ(parse_arch("scalar"), Arch::scalar);
#if defined(QLIFT_ARCHS_X86)
    const std::vector<Arch> built = {Arch::scalar, Arch::sse4_2, Arch::avx2, Arch::avx512};
    EXPECT_EQ(parse_arch("avx2"), Arch::avx2);
    EXPECT_EQ(parse_arch("sse4.2"), Arch::sse4_2);
    EXPECT_FALSE(parse_arch("neon"));
#elif defined(QLIFT_ARCHS_NEON)
    const std::vector<Arch> built = {Arch::scalar, Arch::neon64};
    EXPECT_EQ(parse_arch("neon"), Arch::neon64);
    EXPECT_TRUE(arch_supported(Arch::neon64));  // every aarch64 CPU
    EXPECT_EQ(best_arch(), Arch::neon64);
    EXPECT_FALSE(parse_arch("avx2"));
#else
    const std::vector<Arch> built = {Arch::scalar};
    EXPECT_FALSE(parse_arch("avx2"));
    EXPECT_FALSE(parse_arch("neon"));
    EXPECT_EQ(best_arch(), Arch::scalar);
#endif
    EXPECT_EQ(std::vector<Arch>(std::begin(all_archs), std::end(all_archs)), built);
    EXPECT_EQ(arch_choices(), testing::arch_choices_text);
    EXPECT_TRUE(arch_supported(Arch::scalar));
    EXPECT_TRUE(arch_supported(best_arch()));
    QuatPlanes<float> q(8, 1);
    for (Arch a : {Arch::sse4_2, Arch::avx2, Arch::avx512, Arch::neon64}) {
        const bool in_build = std::find(built.begin(), built.end(), a) != built.end();
        if (!in_build) {
            EXPECT_FALSE(arch_supported(a)) << arch_name(a);
        }
        if (!arch_supported(a)) {
            EXPECT_THROW(forward(q, Scheme::haar, 1, Exec{a, 1}), TransformError);
        }
    }
}

}  // namespace
}  // namespace qlift
