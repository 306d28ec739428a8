// The forward from an interleaved input (kernels/levels.hpp, forward_levels with an input;
// engine/transform/transform.hpp, forward_blocks_from): level 1's row kernels read the input, deinterleaved
// in registers (kernels/deinterleave.hpp), into planes that hold NaN before; bit for bit the
// in-place forward of planes holding the input (padding lanes the identity). Every architecture
// the CPU has, Haar and linear, float and double, every level count, short, odd and even lengths
// (2, 3, 2^L - 1, 2^L, 2^L + 1, ...), joints 1..33 (partial last vectors: the padding lanes), a
// frame stride wider than the joints, several lane blocks, windows of 1 and 256 rows, 1 and 2
// threads (lane blocks; Haar's frame pieces). And the look the kernels take: the off_unit hook
// is called exactly when UnitLook (the feed's look) flags some input quaternion. And the decompose
// that runs it optimistically (engine/interleaved/fused.hpp, forward_of_view): for inputs off unit
// within and beyond the look, far off, NaN, zero, in the last joint (next to the padding) and in
// the middle, its planes, bands and first doubtful row are the feeding way's bits.

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "base/levels.hpp"
#include "engine/transform/planes.hpp"
#include "engine/transform/transform.hpp"
#include "engine/interleaved/transpose.hpp"
#include "engine/interleaved/fused.hpp"
#include "kernels/dispatch.hpp"
#include "kernels/interleave.hpp"  // UnitLook
#include "tests/fixtures/quat_testing.hpp"

namespace qlift {
namespace {

using kernels::Direction;
using testing::fill_nan;
using testing::same_rows;
using testing::view_of;

// An interleaved input of the planes' lanes [0, lanes()), each frame `extra` elements wider than
// its joints (a strided view; the gap NaN).
template <class T>
std::vector<T> interleaved(const QuatPlanes<T>& p, std::size_t extra) {
    const std::size_t stride = 4 * p.lanes() + extra;
    std::vector<T> v(p.frames() * stride, std::numeric_limits<T>::quiet_NaN());
    for (std::size_t f = 0; f < p.frames(); ++f)
        for (std::size_t l = 0; l < p.lanes(); ++l)
            for (std::size_t c = 0; c < 4; ++c) v[f * stride + 4 * l + c] = p.plane(c)[f * p.stride() + l];
    return v;
}

struct Seen {
    bool off = false;
    static void hook(void* ctx) noexcept { static_cast<Seen*>(ctx)->off = true; }
};

template <class T>
class ForwardFrom : public ::testing::Test {};
using Precisions = ::testing::Types<float, double>;
TYPED_TEST_SUITE(ForwardFrom, Precisions);

TYPED_TEST(ForwardFrom, DriversGiveTheBitsOfTheInPlaceForwardOfTheInput) {
    using T = TypeParam;
    const std::size_t pad = lane_pad<T>;
    testing::for_each_driver_case([&](Arch arch, std::size_t frames, Scheme scheme, int levels, std::size_t window) {
        const kernels::ArchKernels<T> k = kernels::kernels_for<T>(arch);
        // Joints: every count 1..33 on a few shapes, a few elsewhere (kept fast).
        const bool all_joints = window == 256 && (frames == 17 || frames == 64) && levels <= 2;
        for (std::size_t joints = 1; joints <= 33; ++joints) {
            if (!all_joints && joints != 1 && joints != 3 && joints != pad - 1 && joints != 2 * pad + 1)
                continue;
            SCOPED_TRACE(std::to_string(joints) + " joints");
            QuatPlanes<T> want = testing::random_walk_planes<T>(frames, joints, unsigned(frames * 131 + joints));
            const std::size_t extra = joints % 2 == 0 ? 0 : 8;
            const std::vector<T> in = interleaved(want, extra);
            const kernels::InterleavedView<T> input{in.data(), std::ptrdiff_t(4 * joints + extra), joints};
            k.levels(Direction::forward, view_of(want), scheme, levels, 0, want.stride(), window, nullptr);
            // One block of all lanes, then one block per vector row of 64 bytes.
            QuatPlanes<T> got(frames, joints);
            fill_nan(got);
            Seen seen;
            kernels::LevelHooks h;
            h.ctx = &seen, h.off_unit = &Seen::hook;
            k.forward_from(input, view_of(got), scheme, levels, 0, got.stride(), window, &h);
            EXPECT_FALSE(seen.off);
            EXPECT_TRUE(same_rows(got, want, 0, got.frames(), 0, got.stride()));
            fill_nan(got);
            for (std::size_t l0 = 0; l0 < got.stride(); l0 += pad)
                k.forward_from(input, view_of(got), scheme, levels, l0, pad, window, nullptr);
            EXPECT_TRUE(same_rows(got, want, 0, got.frames(), 0, got.stride()));
        }
    });
}

// The look the kernels take: the off_unit hook is called exactly when UnitLook flags some input
// quaternion, for one quaternion scaled across the 16 eps threshold in rows 0, 1 (the first
// even and odd), a middle one and the last (33 frames: Haar's pass-through even at level 1),
// in the last joint (beside the padding lanes), and for NaN.
TYPED_TEST(ForwardFrom, TheKernelsLookFlagsWhatTheFeedsLookFlags) {
    using T = TypeParam;
    constexpr T eps = std::numeric_limits<T>::epsilon();
    const std::size_t frames = 33, joints = 19;
    for (Arch arch : all_archs) {
        if (!arch_supported(arch)) continue;
        const kernels::ArchKernels<T> k = kernels::kernels_for<T>(arch);
        for (Scheme scheme : {Scheme::haar, Scheme::linear})
            for (int levels : {1, 5}) {
                const QuatPlanes<T> signal = testing::random_walk_planes<T>(frames, joints, 5);
                std::size_t flagged = 0, passed = 0;
                for (std::size_t row : {std::size_t(0), std::size_t(1), std::size_t(8), std::size_t(32)})
                    for (int step = 0; step <= 48; ++step) {
                        SCOPED_TRACE(std::string(arch_name(arch)) + " " + std::string(scheme_name(scheme)) + " L " +
                                     std::to_string(levels) + " row " + std::to_string(row) + " step " + std::to_string(step));
                        std::vector<T> in = interleaved(signal, 0);
                        T* q = &in[(row * joints + joints - 1) * 4];
                        const T s = step == 48 ? std::numeric_limits<T>::quiet_NaN() : T(1) + T(step) * eps / 4;
                        for (std::size_t c = 0; c < 4; ++c) q[c] *= s;
                        kernels::UnitLook<T> look{T(1)};
                        look(q[0], q[1], q[2], q[3]);
                        const bool want = look.flags() & 1;
                        (want ? flagged : passed) += 1;
                        Seen seen;
                        kernels::LevelHooks h;
                        h.ctx = &seen, h.off_unit = &Seen::hook;
                        QuatPlanes<T> out(frames, joints);
                        const kernels::InterleavedView<T> input{in.data(), std::ptrdiff_t(4 * joints), joints};
                        k.forward_from(input, view_of(out), scheme, levels, 0, out.stride(), 7, &h);
                        EXPECT_EQ(seen.off, want);
                    }
                EXPECT_GT(flagged, 20u);  // both sides of the threshold were tried
                EXPECT_GT(passed, 20u);
            }
    }
}

// The decompose: direct where every input quaternion passes the look, else the feeding way;
// either way the feeding way's planes, bands and first doubtful row (InputWay::feed),
// and, for a unit input, the bits of the pass-by-pass functions (unit_planes_checked, forward).
TYPED_TEST(ForwardFrom, DecomposeGivesTheFeedingWaysBitsForAnyInput) {
    using T = TypeParam;
    constexpr T eps = std::numeric_limits<T>::epsilon();
    const T nan = std::numeric_limits<T>::quiet_NaN();
    enum class Edit { none, within_look, beyond_look, far, nan, zero };
    struct Case {
        std::size_t frames, joints;
        int levels;
        std::size_t extra;  // the frame stride's elements beyond 4 joints
    };
    for (const Case& cs : {Case{70, 1100, 4, 0}, Case{1024, 16, 5, 0}, Case{1031, 17, 3, 12}, Case{129, 40, 7, 4},
                           Case{33, 1, 5, 0}, Case{2, 3, 1, 0}, Case{3, 5, 1, 4}})
        for (Scheme scheme : {Scheme::haar, Scheme::linear})
            for (Edit edit : {Edit::none, Edit::within_look, Edit::beyond_look, Edit::far, Edit::nan, Edit::zero})
                for (int threads : {1, 2}) {
                    // Kept fast (the sanitizers' -O0 run): the large shapes with one edit, on one thread.
                    if (cs.frames * cs.joints > 20000 && edit != Edit::none && (edit != Edit::far || threads == 2)) continue;
                    SCOPED_TRACE(std::to_string(cs.frames) + "x" + std::to_string(cs.joints) + " " +
                                 std::string(scheme_name(scheme)) + ", edit " + std::to_string(int(edit)) + ", threads " +
                                 std::to_string(threads));
                    const Exec e{std::nullopt, threads};
                    const QuatPlanes<T> signal = testing::random_walk_planes<T>(cs.frames, cs.joints, unsigned(cs.frames * 7 + cs.joints));
                    std::vector<T> in = interleaved(signal, cs.extra);
                    const std::ptrdiff_t fs = std::ptrdiff_t(4 * cs.joints + cs.extra);
                    // An edit in the last joint of the last row and of a middle row.
                    for (std::size_t row : {cs.frames - 1, cs.frames / 2}) {
                        T* q = &in[std::size_t(fs) * row + 4 * (cs.joints - 1)];
                        const auto scale = [&](T s) {
                            for (std::size_t c = 0; c < 4; ++c) q[c] *= s;
                        };
                        switch (edit) {
                            case Edit::none: break;
                            case Edit::within_look: scale(1 + 2 * eps); break;   // |q|^2 off by ~4 eps: not flagged
                            case Edit::beyond_look: scale(1 + 12 * eps); break;  // ~24 eps: renormalized, not doubtful
                            case Edit::far: scale(T(1.01)); break;               // renormalized and doubtful
                            case Edit::nan: q[0] = nan; break;
                            case Edit::zero: std::fill(q, q + 4, T(0)); break;
                        }
                    }
                    const QuatView<const T> v{in.data(), cs.frames, cs.joints, fs, 4, 1};
                    // The bands as a caller gets them (every band's rows).
                    struct Bands {
                        std::vector<std::vector<T>> data;
                        DecompositionSpan<T> span;
                    };
                    const auto bands = [&] {
                        Bands b;
                        for (int j = 0; j <= cs.levels; ++j) {
                            const std::size_t rows = j == 0 ? level_length(cs.frames, cs.levels) : detail_length(cs.frames, j);
                            b.data.emplace_back(rows * cs.joints * 4, T(7));
                        }
                        for (int j = 0; j <= cs.levels; ++j) {
                            const std::size_t rows = b.data[std::size_t(j)].size() / (4 * cs.joints);
                            const QuatView<T> bv = QuatView<T>::contiguous(b.data[std::size_t(j)].data(), rows, cs.joints);
                            if (j == 0) b.span.coarse = bv;
                            else b.span.details.push_back(bv);
                        }
                        return b;
                    };
                    Bands want_bands = bands(), got_bands = bands();
                    std::size_t want_first = 0, got_first = 1;
                    const QuatPlanes<T> want =
                        forward_of_view(v, scheme, cs.levels, e, want_first, &want_bands.span, InputWay::feed);
                    const QuatPlanes<T> got = forward_of_view(v, scheme, cs.levels, e, got_first, &got_bands.span);
                    EXPECT_TRUE(same_rows(got, want, 0, got.frames(), 0, got.stride()));
                    EXPECT_EQ(got_first, want_first);
                    for (int j = 0; j <= cs.levels; ++j)
                        EXPECT_EQ(std::memcmp(got_bands.data[std::size_t(j)].data(), want_bands.data[std::size_t(j)].data(),
                                              want_bands.data[std::size_t(j)].size() * sizeof(T)),
                                  0)
                            << "band " << j;
                    // Into reused planes (the rows hold an earlier result: NaN here).
                    QuatPlanes<T> reused(cs.frames, cs.joints);
                    fill_nan(reused);
                    std::size_t reused_first = 1;
                    forward_of_view(v, scheme, cs.levels, e, reused_first, reused);
                    EXPECT_TRUE(same_rows(reused, want, 0, reused.frames(), 0, reused.stride()));
                    EXPECT_EQ(reused_first, want_first);
                    if (edit == Edit::none) {  // the pass-by-pass functions
                        EXPECT_EQ(got_first, cs.frames);
                        std::size_t first = 0;
                        QuatPlanes<T> ref = unit_planes_checked(v, e, first);
                        forward(ref, scheme, cs.levels, e);
                        EXPECT_TRUE(same_rows(got, ref, 0, got.frames(), 0, got.stride()));
                    }
                }
}

}  // namespace
}  // namespace qlift
