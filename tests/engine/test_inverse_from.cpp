// The out-of-place inverse (kernels/levels.hpp, inverse_levels with a source; engine/transform/transform.hpp,
// inverse_blocks_from): the coefficients read from a read-only source, the result built in planes
// of another stride that hold NaN before, bit for bit the in-place inverse of a copy of the source.
// Every architecture the CPU has, Haar and linear, float and double, every level count, odd, even
// and short lengths (2^L - 1, 2^L, 2^L + 1 frames), windows of 1 and 256 rows, a lane block
// inside wider planes, 1 and 2 threads (lane blocks, and Haar's frame pieces); the done hook sees
// only rows written in full; the source is left as it was. And the reconstructs that run it
// optimistically (engine/interleaved/fused.hpp): coefficients off unit norm beyond the 16 eps look,
// NaN and zero give the copying way's bits (unit_copy, inverse, write_planes: the pass-by-pass
// functions), and so do NaN padding lanes; and the kernels' look flags exactly what the copy's
// look flags.

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "base/levels.hpp"
#include "engine/transform/planes.hpp"
#include "engine/api/qlift.hpp"  // allocate_array_memory
#include "engine/transform/transform.hpp"
#include "engine/interleaved/transpose.hpp"
#include "engine/interleaved/fused.hpp"
#include "kernels/interleave.hpp"  // UnitLook
#include "kernels/dispatch.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace qlift {
namespace {

using kernels::Direction;
using testing::fill_nan;
using testing::same_rows;
using testing::view_of;

template <class T>
kernels::PlanesView<const T> source_of(const QuatPlanes<T>& q) {
    return {{q.plane(0), q.plane(1), q.plane(2), q.plane(3)}, q.stride(), q.frames()};
}

// Rows [r0, r1), lanes [l0, l1) of q all NaN (never written).
template <class T>
bool untouched(const QuatPlanes<T>& q, std::size_t r0, std::size_t r1, std::size_t l0, std::size_t l1) {
    for (std::size_t r = r0; r < r1; ++r)
        for (std::size_t p = 0; p < 4; ++p)
            for (std::size_t l = l0; l < l1; ++l)
                if (!std::isnan(q.plane(p)[r * q.stride() + l])) return false;
    return true;
}

// The done hook's check: each range consecutive from 0, and its rows already the expected ones.
template <class T>
struct DoneCheck {
    const QuatPlanes<T>* got;
    const QuatPlanes<T>* want;
    std::size_t l0, l1;
    std::size_t next = 0;
    bool ok = true;
    static void done(void* ctx, std::size_t r0, std::size_t r1) noexcept {
        DoneCheck& d = *static_cast<DoneCheck*>(ctx);
        d.ok = d.ok && r0 == d.next && r1 > r0 && same_rows(*d.got, *d.want, r0, r1, d.l0, d.l1);
        d.next = r1;
    }
};

template <class T>
class InverseFrom : public ::testing::Test {};
using Precisions = ::testing::Types<float, double>;
TYPED_TEST_SUITE(InverseFrom, Precisions);

TYPED_TEST(InverseFrom, DriversGiveTheBitsOfTheInPlaceInverseOfACopy) {
    using T = TypeParam;
    const std::size_t pad = lane_pad<T>;
    testing::for_each_driver_case([&](Arch arch, std::size_t frames, Scheme scheme, int levels, std::size_t window) {
        const kernels::ArchKernels<T> k = kernels::kernels_for<T>(arch);
        // Coefficients of three vectors' lanes (a forward's: real recorded choices); the
        // block is the middle one, the result planes wider than the source.
        QuatPlanes<T> c = testing::random_walk_planes<T>(frames, 3 * pad, unsigned(frames * 131 + levels));
        k.levels(Direction::forward, view_of(c), scheme, levels, 0, c.stride(), 256, nullptr);
        const QuatPlanes<T> kept = c.clone();
        QuatPlanes<T> want = c.clone();
        k.levels(Direction::inverse, view_of(want), scheme, levels, pad, pad, window, nullptr);
        QuatPlanes<T> got(frames, 5 * pad);
        fill_nan(got);
        DoneCheck<T> check{&got, &want, pad, 2 * pad};
        kernels::LevelHooks h;
        h.ctx = &check, h.done = &DoneCheck<T>::done;
        k.inverse_from(source_of(c), view_of(got), scheme, levels, pad, pad, window, &h);
        EXPECT_TRUE(check.ok);
        EXPECT_EQ(check.next, frames);
        EXPECT_TRUE(same_rows(got, want, 0, frames, pad, 2 * pad));
        EXPECT_TRUE(untouched(got, 0, frames, 0, pad));
        EXPECT_TRUE(untouched(got, 0, frames, 2 * pad, got.stride()));
        EXPECT_TRUE(same_rows(c, kept, 0, frames, 0, c.stride()));
        // Without hooks, over all lanes.
        QuatPlanes<T> all = c.clone(), out(frames, 3 * pad);
        k.levels(Direction::inverse, view_of(all), scheme, levels, 0, all.stride(), window, nullptr);
        fill_nan(out);
        k.inverse_from(source_of(c), view_of(out), scheme, levels, 0, out.stride(), window, nullptr);
        EXPECT_TRUE(same_rows(out, all, 0, frames, 0, out.stride()));
        // And the inverse it undoes: back to the signal up to rounding (a check that the
        // reference above is an inverse at all).
        if (window == 256 && levels == max_levels(frames)) {
            const QuatPlanes<T> signal = testing::random_walk_planes<T>(frames, 3 * pad, unsigned(frames * 131 + levels));
            double worst = 0;
            for (std::size_t f = 0; f < frames; ++f)
                for (std::size_t l = 0; l < 3 * pad; ++l)
                    worst = std::max(worst, testing::rotation_distance(testing::at(out, f, l), testing::at(signal, f, l)));
            EXPECT_LT(worst, sizeof(T) == 4 ? 1e-3 : 1e-9);
        }
    });
}

// The look the out-of-place inverse takes in its row kernels: the off_unit hook is called exactly
// when UnitLook (the copy's look, kernels/interleave.hpp) flags some quaternion of the source,
// for one quaternion scaled across the 16 eps threshold in a coarse row, a detail row and the row
// that Haar passes through (33 frames, 5 levels: n_4 = 3), and for NaN.
TYPED_TEST(InverseFrom, TheKernelsLookFlagsWhatTheCopysLookFlags) {
    using T = TypeParam;
    constexpr T eps = std::numeric_limits<T>::epsilon();
    const std::size_t pad = lane_pad<T>, frames = 33;
    const int levels = 5;
    for (Arch arch : all_archs) {
        if (!arch_supported(arch)) continue;
        const kernels::ArchKernels<T> k = kernels::kernels_for<T>(arch);
        for (Scheme scheme : {Scheme::haar, Scheme::linear}) {
            QuatPlanes<T> c = testing::random_walk_planes<T>(frames, 2 * pad, 5);
            k.levels(Direction::forward, view_of(c), scheme, levels, 0, c.stride(), 256, nullptr);
            kernels::UnitLook<T> before{T(1)};
            for (std::size_t r = 0; r < frames; ++r)
                for (std::size_t l = 0; l < c.stride(); ++l)
                    before(c.plane(0)[r * c.stride() + l], c.plane(1)[r * c.stride() + l], c.plane(2)[r * c.stride() + l],
                           c.plane(3)[r * c.stride() + l]);
            ASSERT_EQ(before.flags() & 1, 0u);  // a forward's coefficients pass the look
            struct Seen {
                bool off = false;
                static void hook(void* ctx) noexcept { static_cast<Seen*>(ctx)->off = true; }
            };
            std::size_t flagged = 0, passed = 0;
            for (std::size_t row : {std::size_t(0), std::size_t(8), std::size_t(7), std::size_t(32)})
                for (int step = 0; step <= 48; ++step) {
                    SCOPED_TRACE(std::string(arch_name(arch)) + " " + std::string(scheme_name(scheme)) + " row " +
                                 std::to_string(row) + " step " + std::to_string(step));
                    QuatPlanes<T> e = c.clone();
                    const std::size_t at = row * e.stride() + pad + 3;
                    const T s = step == 48 ? std::numeric_limits<T>::quiet_NaN() : T(1) + T(step) * eps / 4;
                    for (std::size_t p = 0; p < 4; ++p) e.plane(p)[at] *= s;
                    kernels::UnitLook<T> look{T(1)};
                    look(e.plane(0)[at], e.plane(1)[at], e.plane(2)[at], e.plane(3)[at]);
                    const bool want = look.flags() & 1;
                    (want ? flagged : passed) += 1;
                    Seen seen;
                    kernels::LevelHooks h;
                    h.ctx = &seen, h.off_unit = &Seen::hook;
                    QuatPlanes<T> out(frames, 2 * pad);
                    k.inverse_from(source_of(e), view_of(out), scheme, levels, 0, out.stride(), 7, &h);
                    EXPECT_EQ(seen.off, want);
                }
            EXPECT_GT(flagged, 20u);  // both sides of the threshold were tried
            EXPECT_GT(passed, 20u);
        }
    }
}

// The engine's splits: lane blocks on two threads (wide float rows), and a thin Haar signal whose
// frames are split into pieces (the source offset with them).
TYPED_TEST(InverseFrom, EngineBlocksOnOneAndTwoThreadsGiveTheBitsOfTheInPlaceInverse) {
    using T = TypeParam;
    struct Case {
        std::size_t frames, lanes;
        int levels;
    };
    for (const Case& cs : {Case{70, 1100, 4}, Case{1024, 16, 5}, Case{1031, 16, 3}, Case{129, 40, 7}})
        for (Scheme scheme : {Scheme::haar, Scheme::linear})
            for (int threads : {1, 2}) {
                SCOPED_TRACE(std::to_string(cs.frames) + "x" + std::to_string(cs.lanes) + " " +
                             std::string(scheme_name(scheme)) + ", threads " + std::to_string(threads));
                const Exec e{std::nullopt, threads};
                QuatPlanes<T> c = testing::random_walk_planes<T>(cs.frames, cs.lanes, unsigned(cs.frames + cs.lanes));
                forward(c, scheme, cs.levels, e);
                QuatPlanes<T> want = c.clone();
                inverse(want, scheme, cs.levels, e);
                QuatPlanes<T> got(cs.frames, cs.lanes, rows_unset);
                fill_nan(got);
                inverse_blocks_from(source_of(c), got, scheme, cs.levels, kernels::LevelHooks{}, e);
                EXPECT_TRUE(same_rows(got, want, 0, cs.frames, 0, got.stride()));
            }
}

// The reconstructs: optimistic where every coefficient passes the look, else the copying way;
// either way the bits of unit_copy + inverse + write_planes.
TYPED_TEST(InverseFrom, ReconstructsGiveTheCopyingWaysBitsForAnyCoefficients) {
    using T = TypeParam;
    constexpr T eps = std::numeric_limits<T>::epsilon();
    const T nan = std::numeric_limits<T>::quiet_NaN();
    enum class Edit { none, within_look, beyond_look, far, nan, zero, padding_nan };
    struct Case {
        std::size_t frames, joints;
        int levels;
    };
    for (const Case& cs : {Case{77, 19, 4}, Case{65, 16, 6}, Case{40, 300, 3}, Case{33, 1, 5}})
        for (Scheme scheme : {Scheme::haar, Scheme::linear})
            for (Edit edit : {Edit::none, Edit::within_look, Edit::beyond_look, Edit::far, Edit::nan, Edit::zero,
                              Edit::padding_nan})
                for (int threads : {1, 2}) {
                    SCOPED_TRACE(std::to_string(cs.frames) + "x" + std::to_string(cs.joints) + " " +
                                 std::string(scheme_name(scheme)) + ", edit " + std::to_string(int(edit)) + ", threads " +
                                 std::to_string(threads));
                    const Exec e{std::nullopt, threads};
                    QuatPlanes<T> c = testing::random_walk_planes<T>(cs.frames, cs.joints, unsigned(cs.frames * 7 + cs.joints));
                    forward(c, scheme, cs.levels, e);
                    // An edit in the last row (the last look) and one in a detail row in the middle.
                    const std::size_t r = cs.frames - 1, m = (cs.frames / 2) | 1, j = cs.joints - 1;
                    for (std::size_t row : {r, m}) {
                        T* w = c.plane(0) + row * c.stride();
                        const auto scale = [&](T s) {
                            for (std::size_t p = 0; p < 4; ++p) c.plane(p)[row * c.stride() + j] *= s;
                        };
                        switch (edit) {
                            case Edit::none: break;
                            case Edit::within_look: scale(1 + 2 * eps); break;   // |q|^2 off by ~4 eps: not flagged
                            case Edit::beyond_look: scale(1 + 12 * eps); break;  // ~24 eps: flagged, left as it is
                            case Edit::far: scale(T(1.01)); break;               // renormalized
                            case Edit::nan: w[j] = nan; break;
                            case Edit::zero:
                                for (std::size_t p = 0; p < 4; ++p) c.plane(p)[row * c.stride() + j] = 0;
                                break;
                            case Edit::padding_nan:
                                if (c.stride() > cs.joints) w[cs.joints] = nan;
                                break;
                        }
                    }
                    const std::size_t n = cs.frames * cs.joints * 4;
                    // The reference: the pass-by-pass functions.
                    std::vector<T> want(n);
                    {
                        QuatPlanes<T> p = unit_copy(c, e);
                        inverse(p, scheme, cs.levels, e);
                        write_planes(p, QuatView<T>::contiguous(want.data(), cs.frames, cs.joints), e);
                    }
                    auto same = [&](const T* got) { return std::memcmp(got, want.data(), n * sizeof(T)) == 0; };
                    std::vector<T> out(n, T(7));
                    inverse_of_planes(c, scheme, cs.levels, QuatView<T>::contiguous(out.data(), cs.frames, cs.joints), e);
                    EXPECT_TRUE(same(out.data()));
                    if (threads == 1) {
                        const std::size_t room = result_buffer_elements<T>(cs.frames, cs.joints);
                        const std::unique_ptr<T, void (*)(void*)> buffer(
                            static_cast<T*>(allocate_array_memory(room * sizeof(T))), &free_array_memory);
                        std::fill(buffer.get(), buffer.get() + room, nan);
                        inverse_of_planes_in_buffer(c, scheme, cs.levels, buffer.get(), e);
                        EXPECT_TRUE(same(buffer.get()));
                    }
                }
}

}  // namespace
}  // namespace qlift
