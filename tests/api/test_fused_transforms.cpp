// The transforms with their transposes fused into the wavefront (engine/interleaved/fused.hpp),
// bit for bit against the unfused sequences they replace, built here from the pass-by-pass
// functions (engine/interleaved/transpose.hpp, engine/transform/transform.hpp): unit_planes_checked + forward +
// gather_band; unit_copy or scatter_band + renormalize_parallel, inverse, write_planes; and the
// zeroing denoise. Every architecture the CPU has, both schemes, float and double, 1 and 2
// threads (2 threads split the lanes into blocks; a thin Haar signal splits the frames too),
// strided views (Fortran order, a step over frames, joints reversed, one joint), rows off unit
// norm on both sides of the renormalization's and the check's thresholds, and the first
// doubtful rows of every band.

#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "base/quat.hpp"
#include "engine/api/qlift.hpp"  // allocate_array_memory
#include "engine/transform/transform.hpp"
#include "engine/interleaved/transpose.hpp"
#include "engine/interleaved/fused.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace qlift {
namespace {

// Quaternion (f, j) of a view scaled so that |q|^2 - 1 is about dev.
template <class T>
void scale(QuatView<T> v, std::size_t f, std::size_t j, double dev) {
    for (std::size_t k = 0; k < 4; ++k) v(f, j, k) = T(double(v(f, j, k)) * std::sqrt(1 + dev));
}

// The same signal as `c` (C-contiguous) in another layout, in `store`.
enum class Layout { contiguous, fortran, every_other_frame, joints_reversed };
template <class T>
QuatView<T> laid_out(const std::vector<T>& c, std::size_t frames, std::size_t joints, Layout l, std::vector<T>& store) {
    QuatView<T> v;
    const auto J = std::ptrdiff_t(joints), F = std::ptrdiff_t(frames);
    switch (l) {
        case Layout::contiguous: store = c; v = QuatView<T>::contiguous(store.data(), frames, joints); break;
        case Layout::fortran:  // numpy's asfortranarray of [frames, joints, 4]
            store.assign(c.size(), T(0));
            v = {store.data(), frames, joints, 1, F, F * J};
            break;
        case Layout::every_other_frame:
            store.assign(2 * c.size(), T(0));
            v = {store.data(), frames, joints, 8 * J, 4, 1};
            break;
        case Layout::joints_reversed:
            store.assign(c.size(), T(0));
            v = {store.data() + (joints - 1) * 4, frames, joints, 4 * J, -4, 1};
            break;
    }
    const auto src = QuatView<const T>::contiguous(c.data(), frames, joints);
    for (std::size_t f = 0; f < frames; ++f)
        for (std::size_t j = 0; j < joints; ++j)
            for (std::size_t k = 0; k < 4; ++k) v(f, j, k) = src(f, j, k);
    return v;
}

template <class T>
bool same_bits(const QuatPlanes<T>& a, const QuatPlanes<T>& b) {
    if (a.frames() != b.frames() || a.lanes() != b.lanes()) return false;
    for (std::size_t f = 0; f < a.frames(); ++f)
        for (std::size_t p = 0; p < 4; ++p)
            if (std::memcmp(a.plane(p) + f * a.stride(), b.plane(p) + f * b.stride(), a.lanes() * sizeof(T)) != 0) return false;
    return true;
}
template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

// Owned band arrays of a decomposition's shape, as a span and as a view.
template <class T>
struct Bands {
    std::vector<std::vector<T>> data;  // coarse, detail_1, ...
    DecompositionSpan<T> span;
    DecompositionView<T> view;
    Bands(Scheme s, int levels, std::size_t frames, std::size_t joints) : view{s, levels, frames, joints, {}, {}} {
        for (int j = 0; j <= levels; ++j) {
            const std::size_t rows = j == 0 ? level_length(frames, levels) : detail_length(frames, j);
            data.emplace_back(rows * joints * 4, std::numeric_limits<T>::quiet_NaN());
            const auto v = QuatView<T>::contiguous(data.back().data(), rows, joints);
            if (j == 0) span.coarse = v, view.coarse = v;
            else span.details.push_back(v), view.details.push_back(v);
        }
    }
};

template <class T>
class ViewTransforms : public ::testing::Test {};
using Types = ::testing::Types<float, double>;
TYPED_TEST_SUITE(ViewTransforms, Types);

struct Case {
    std::size_t frames, joints;
    int levels;
};
// Odd and even lengths, a lone joint, lanes past one vector, and a wide signal that two threads
// split into lane blocks; 3 joints x 700 frames with Haar on 2 threads is split into frame pieces.
const Case kCases[] = {{77, 19, 4}, {64, 1, 6}, {700, 3, 5}, {150, 70, 3}};

TYPED_TEST(ViewTransforms, ForwardOfViewIsUnitPlanesThenForward) {
    using T = TypeParam;
    const double eps = std::numeric_limits<T>::epsilon();
    for (const Case& c : kCases)
        for (Arch arch : testing::supported_archs())
            for (Scheme scheme : {Scheme::haar, Scheme::linear})
                for (int threads : {1, 2})
                    for (Layout layout : {Layout::contiguous, Layout::fortran, Layout::every_other_frame, Layout::joints_reversed}) {
                        if (layout != Layout::contiguous && arch != testing::supported_archs().back()) continue;
                        SCOPED_TRACE(std::to_string(c.frames) + "x" + std::to_string(c.joints) + " " +
                                     std::string(scheme_name(scheme)) + " " + std::string(arch_name(arch)) + " threads " +
                                     std::to_string(threads) + " layout " + std::to_string(int(layout)));
                        const std::vector<T> sig = testing::random_walk_array<T>(c.frames, c.joints, unsigned(c.frames + c.joints));
                        std::vector<T> store;
                        QuatView<T> v = laid_out(sig, c.frames, c.joints, layout, store);
                        scale(v, 1, c.joints - 1, 8 * eps);    // left alone
                        scale(v, 3, 0, 300 * eps);             // renormalized, passes the look
                        scale(v, c.frames - 2, c.joints / 2, 0.01);  // doubtful
                        const Exec e{arch, threads};
                        std::size_t want_first = 0, first = 0;
                        QuatPlanes<T> want = unit_planes_checked(QuatView<const T>(v), e, want_first);
                        forward(want, scheme, c.levels, e);
                        EXPECT_TRUE(same_bits(forward_of_view(QuatView<const T>(v), scheme, c.levels, e, first), want));
                        EXPECT_EQ(first, want_first);
                        EXPECT_EQ(first, c.frames - 2);
                        // With bands: each band as gather_band() gives it.
                        Bands<T> bands(scheme, c.levels, c.frames, c.joints);
                        EXPECT_TRUE(same_bits(forward_of_view(QuatView<const T>(v), scheme, c.levels, e, first, &bands.span), want));
                        Bands<T> gathered(scheme, c.levels, c.frames, c.joints);
                        gather_band(want, coarse_band(c.frames, c.levels), gathered.span.coarse, e);
                        for (int j = 1; j <= c.levels; ++j)
                            gather_band(want, detail_band(c.frames, j), gathered.span.details[std::size_t(j - 1)], e);
                        for (int j = 0; j <= c.levels; ++j)
                            EXPECT_TRUE(same_bits(bands.data[std::size_t(j)], gathered.data[std::size_t(j)])) << "band " << j;
                    }
}

TYPED_TEST(ViewTransforms, InversesAreTheCopyOrScatterThenInverseThenWrite) {
    using T = TypeParam;
    const double eps = std::numeric_limits<T>::epsilon();
    for (const Case& c : kCases)
        for (Arch arch : testing::supported_archs())
            for (Scheme scheme : {Scheme::haar, Scheme::linear})
                for (int threads : {1, 2})
                    for (Layout layout : {Layout::contiguous, Layout::fortran, Layout::joints_reversed}) {
                        if (layout != Layout::contiguous && arch != testing::supported_archs().back()) continue;
                        SCOPED_TRACE(std::to_string(c.frames) + "x" + std::to_string(c.joints) + " " +
                                     std::string(scheme_name(scheme)) + " " + std::string(arch_name(arch)) + " threads " +
                                     std::to_string(threads) + " layout " + std::to_string(int(layout)));
                        const Exec e{arch, threads};
                        const std::vector<T> sig = testing::random_walk_array<T>(c.frames, c.joints, unsigned(3 * c.frames + c.joints));
                        std::size_t first = 0;
                        QuatPlanes<T> coef = unit_planes_checked(QuatView<const T>::contiguous(sig.data(), c.frames, c.joints), e, first);
                        forward(coef, scheme, c.levels, e);
                        // Coefficients off unit norm: the copy renormalizes them.
                        const auto nudge = [&](std::size_t r, std::size_t l, double dev) {
                            for (std::size_t k = 0; k < 4; ++k) coef.plane(k)[r * coef.stride() + l] *= T(std::sqrt(1 + dev));
                        };
                        nudge(1, 0, 300 * eps), nudge(c.frames - 1, c.joints - 1, 40 * eps), nudge(0, c.joints / 2, 1e-4);
                        const QuatPlanes<T> before = coef.clone();

                        QuatPlanes<T> p = unit_copy(coef, e);
                        inverse(p, scheme, c.levels, e);
                        std::vector<T> want_store, got_store;
                        const std::vector<T> zeros(sig.size(), T(0));
                        QuatView<T> want_out = laid_out(zeros, c.frames, c.joints, layout, want_store);
                        write_planes(p, want_out, e);
                        QuatView<T> out = laid_out(zeros, c.frames, c.joints, layout, got_store);
                        inverse_of_planes(coef, scheme, c.levels, out, e);
                        EXPECT_TRUE(same_bits(got_store, want_store));
                        EXPECT_TRUE(same_bits(coef, before));  // the coefficients are left as they were

                        // From band arrays (a doubtful coefficient in the coarse band and in detail_2).
                        Bands<T> bands(scheme, c.levels, c.frames, c.joints);
                        gather_band(coef, coarse_band(c.frames, c.levels), bands.span.coarse, e);
                        for (int j = 1; j <= c.levels; ++j)
                            gather_band(coef, detail_band(c.frames, j), bands.span.details[std::size_t(j - 1)], e);
                        scale(bands.span.coarse, bands.span.coarse.frames - 1, 0, 0.01);
                        scale(bands.span.details[1], 0, c.joints - 1, 0.01);
                        scale(bands.span.details[0], 2, 0, 300 * eps);
                        QuatPlanes<T> q(c.frames, c.joints);
                        scatter_band(q, coarse_band(c.frames, c.levels), bands.view.coarse, e);
                        for (int j = 1; j <= c.levels; ++j)
                            scatter_band(q, detail_band(c.frames, j), bands.view.details[std::size_t(j - 1)], e);
                        renormalize_parallel(q, e);
                        inverse(q, scheme, c.levels, e);
                        write_planes(q, want_out, e);
                        std::vector<std::size_t> doubt;
                        inverse_of_bands(bands.view, out, e, doubt);
                        EXPECT_TRUE(same_bits(got_store, want_store));
                        ASSERT_EQ(doubt.size(), std::size_t(c.levels) + 1);
                        EXPECT_EQ(doubt[0], bands.span.coarse.frames - 1);
                        EXPECT_EQ(doubt[1], bands.span.details[0].frames);  // 300 eps passes the look
                        EXPECT_EQ(doubt[2], 0u);
                        for (int j = 3; j <= c.levels; ++j) EXPECT_EQ(doubt[std::size_t(j)], bands.span.details[std::size_t(j - 1)].frames);
                    }
}

TYPED_TEST(ViewTransforms, ZeroDenoiseIsOneWavefrontOfTheThreePasses) {
    using T = TypeParam;
    for (const Case& c : kCases)
        for (Arch arch : testing::supported_archs())
            for (Scheme scheme : {Scheme::haar, Scheme::linear})
                for (int threads : {1, 2})
                    for (int zero : {1, c.levels}) {
                        SCOPED_TRACE(std::to_string(c.frames) + "x" + std::to_string(c.joints) + " " +
                                     std::string(scheme_name(scheme)) + " " + std::string(arch_name(arch)) + " threads " +
                                     std::to_string(threads) + " zero " + std::to_string(zero));
                        const Exec e{arch, threads};
                        std::vector<T> sig = testing::random_walk_array<T>(c.frames, c.joints, unsigned(5 * c.frames + c.joints));
                        const auto in = QuatView<T>::contiguous(sig.data(), c.frames, c.joints);
                        scale(in, 2, 0, 0.02);  // renormalized, and doubtful
                        std::size_t want_first = 0, first = 0;
                        QuatPlanes<T> p = unit_planes_checked(QuatView<const T>(in), e, want_first);
                        denoise(p, scheme, c.levels, zero, e);
                        std::vector<T> want(sig.size()), got(sig.size(), T(0));
                        write_planes(p, QuatView<T>::contiguous(want.data(), c.frames, c.joints), e);
                        zero_denoise_of_view(QuatView<const T>(in), QuatView<T>::contiguous(got.data(), c.frames, c.joints), scheme,
                                             c.levels, zero, e, first);
                        EXPECT_TRUE(same_bits(got, want));
                        EXPECT_EQ(first, want_first);
                        EXPECT_EQ(first, 2u);
                        // Into the input itself.
                        zero_denoise_of_view(QuatView<const T>(in), in, scheme, c.levels, zero, e, first);
                        EXPECT_TRUE(same_bits(sig, want));
                    }
}

// The transforms whose planes live in the result's own buffer: bitwise the transforms into a
// separate output, for joints that fill whole vectors or not, and signals wider than one block.
TYPED_TEST(ViewTransforms, PlanesInTheResultBufferGiveTheSameResult) {
    using T = TypeParam;
    const Case cases[] = {{77, 19, 4}, {64, 16, 6}, {40, 1100, 3}, {33, 1, 5}};
    for (const Case& c : cases)
        for (Arch arch : testing::supported_archs())
            for (Scheme scheme : {Scheme::haar, Scheme::linear}) {
                if (c.joints > 100 && arch != testing::supported_archs().back()) continue;
                SCOPED_TRACE(std::to_string(c.frames) + "x" + std::to_string(c.joints) + " " +
                             std::string(scheme_name(scheme)) + " " + std::string(arch_name(arch)));
                const Exec e{arch, 1};
                std::vector<T> sig = testing::random_walk_array<T>(c.frames, c.joints, unsigned(7 * c.frames + c.joints));
                const auto in = QuatView<T>::contiguous(sig.data(), c.frames, c.joints);
                scale(in, 1, 0, 0.02);
                const std::size_t n = c.frames * c.joints * 4, room = result_buffer_elements<T>(c.frames, c.joints);
                ASSERT_GE(room, n);
                std::size_t first = 0, want_first = 0;
                QuatPlanes<T> coef = forward_of_view(QuatView<const T>(in), scheme, c.levels, e, first);
                coef.plane(1)[3 * coef.stride()] *= T(1 + 1e-4);  // renormalized by the copy
                std::vector<T> want(n);
                // The buffer 64-byte aligned, as the planes' rows must be; NaN where nothing is written.
                const std::unique_ptr<T, void (*)(void*)> buffer(static_cast<T*>(allocate_array_memory(room * sizeof(T))),
                                                                 &free_array_memory);
                const auto got = [&] { return std::vector<T>(buffer.get(), buffer.get() + n); };
                std::fill(buffer.get(), buffer.get() + room, std::numeric_limits<T>::quiet_NaN());
                inverse_of_planes(coef, scheme, c.levels, QuatView<T>::contiguous(want.data(), c.frames, c.joints), e);
                inverse_of_planes_in_buffer(coef, scheme, c.levels, buffer.get(), e);
                EXPECT_TRUE(same_bits(got(), want));
                for (int zero : {1, c.levels}) {
                    zero_denoise_of_view(QuatView<const T>(in), QuatView<T>::contiguous(want.data(), c.frames, c.joints), scheme,
                                         c.levels, zero, e, want_first);
                    std::fill(buffer.get(), buffer.get() + room, std::numeric_limits<T>::quiet_NaN());
                    zero_denoise_in_buffer(QuatView<const T>(in), buffer.get(), scheme, c.levels, zero, e, first);
                    EXPECT_TRUE(same_bits(got(), want)) << "zero " << zero;
                    EXPECT_EQ(first, want_first);
                    EXPECT_EQ(first, 1u);
                }
            }
}

TEST(ViewTransforms, OverlapOfViews) {
    std::vector<float> a(400);
    const auto v = QuatView<const float>::contiguous(a.data(), 10, 10);
    EXPECT_TRUE(views_overlap(v, v));
    EXPECT_TRUE(views_overlap(v, QuatView<const float>::contiguous(a.data() + 396, 1, 1)));
    EXPECT_FALSE(views_overlap(QuatView<const float>::contiguous(a.data(), 5, 10), QuatView<const float>::contiguous(a.data() + 200, 5, 10)));
    // Joints reversed: from its last joint's first element back to the first joint.
    const QuatView<const float> r{a.data() + 36, 1, 10, 40, -4, 1};
    EXPECT_TRUE(views_overlap(r, QuatView<const float>::contiguous(a.data(), 1, 1)));
    EXPECT_FALSE(views_overlap(r, QuatView<const float>::contiguous(a.data() + 40, 1, 1)));
    EXPECT_FALSE(views_overlap(v, QuatView<const float>{}));
}

}  // namespace
}  // namespace qlift
