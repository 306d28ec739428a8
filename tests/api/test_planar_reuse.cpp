// decompose_planar_into (engine/api/qlift.hpp): a decomposition's planes reused for the next signal
// of the same shape. Reference: decompose_planar() of the same signal, band for band bit for bit,
// and reconstruct_in_buffer() of both; the memory is the same block only when nothing else holds
// it; a failed call leaves the target empty.

#include <cstring>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "engine/api/qlift.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace qlift {
namespace {

template <class T>
bool same_band(const QuatView<const T>& a, const QuatView<const T>& b) {
    if (a.frames != b.frames || a.joints != b.joints) return false;
    for (std::size_t f = 0; f < a.frames; ++f)
        for (std::size_t j = 0; j < a.joints; ++j)
            for (std::size_t c = 0; c < 4; ++c)
                if (std::memcmp(&a(f, j, c), &b(f, j, c), sizeof(T)) != 0) return false;
    return true;
}

template <class T>
bool same_decomposition(const PlanarDecomposition<T>& a, const PlanarDecomposition<T>& b) {
    const DecompositionView<T> x = a.view(), y = b.view();
    if (a.scheme != b.scheme || a.levels != b.levels || a.frames != b.frames || a.joints != b.joints ||
        x.details.size() != y.details.size())
        return false;
    if (!same_band<T>(x.coarse, y.coarse)) return false;
    for (std::size_t j = 0; j < x.details.size(); ++j)
        if (!same_band<T>(x.details[j], y.details[j])) return false;
    return true;
}

template <class T>
std::vector<T> round_trip(const PlanarDecomposition<T>& d) {
    const std::size_t n = std::max(d.frames * d.joints * 4, result_buffer_elements<T>(d.frames, d.joints));
    const std::unique_ptr<T, void (*)(void*)> buffer(static_cast<T*>(allocate_array_memory(n * sizeof(T))),
                                                     &free_array_memory);
    reconstruct_in_buffer(d, buffer.get(), ReconstructOptions{false, Exec{std::nullopt, 1}});
    return std::vector<T>(buffer.get(), buffer.get() + d.frames * d.joints * 4);
}

template <class T>
class PlanarReuse : public ::testing::Test {};
using Types = ::testing::Types<float, double>;
TYPED_TEST_SUITE(PlanarReuse, Types);

TYPED_TEST(PlanarReuse, IntoIsBitwiseANewDecompositionAndReusesTheMemory) {
    using T = TypeParam;
    constexpr std::size_t frames = 150, joints = 21;
    for (Scheme scheme : {Scheme::haar, Scheme::linear})
        for (int threads : {1, 2}) {
            const DecomposeOptions o{scheme, 4, false, Exec{std::nullopt, threads}};
            const std::vector<T> a = testing::random_walk_array<T>(frames, joints, 1), b = testing::random_walk_array<T>(frames, joints, 2);
            const auto va = QuatView<const T>::contiguous(a.data(), frames, joints);
            const auto vb = QuatView<const T>::contiguous(b.data(), frames, joints);
            PlanarDecomposition<T> d = decompose_planar(va, o);
            const void* memory = d.memory().get();
            decompose_planar_into(vb, o, d);
            EXPECT_EQ(d.memory().get(), memory);  // the same planes, overwritten
            const PlanarDecomposition<T> want = decompose_planar(vb, o);
            EXPECT_TRUE(same_decomposition(d, want));
            EXPECT_EQ(round_trip(d), round_trip(want));
            // Edited through span(), then reused: a fresh, unedited decomposition again.
            d.span();
            ASSERT_TRUE(d.edited());
            decompose_planar_into(va, o, d);
            EXPECT_FALSE(d.edited());
            EXPECT_EQ(d.memory().get(), memory);
            EXPECT_TRUE(same_decomposition(d, decompose_planar(va, o)));
        }
}

TYPED_TEST(PlanarReuse, SharedOrOtherShapedPlanesAreNotReused) {
    using T = TypeParam;
    const DecomposeOptions o{Scheme::linear, 3, false, Exec{std::nullopt, 1}};
    const std::vector<T> a = testing::random_walk_array<T>(64, 5, 3), b = testing::random_walk_array<T>(64, 5, 4),
                         c = testing::random_walk_array<T>(40, 5, 5);
    const auto va = QuatView<const T>::contiguous(a.data(), 64, 5);
    PlanarDecomposition<T> d = decompose_planar(va, o);
    const PlanarDecomposition<T> copy = d;  // holds the planes too: they keep a's coefficients
    decompose_planar_into(QuatView<const T>::contiguous(b.data(), 64, 5), o, d);
    EXPECT_NE(d.memory().get(), copy.memory().get());
    EXPECT_TRUE(same_decomposition(copy, decompose_planar(va, o)));
    EXPECT_TRUE(same_decomposition(d, decompose_planar(QuatView<const T>::contiguous(b.data(), 64, 5), o)));
    const void* before = d.memory().get();
    const auto vc = QuatView<const T>::contiguous(c.data(), 40, 5);
    decompose_planar_into(vc, o, d);  // another shape: new planes
    EXPECT_NE(d.memory().get(), before);
    EXPECT_EQ(d.frames, 40u);
    EXPECT_TRUE(same_decomposition(d, decompose_planar(vc, o)));
}

TYPED_TEST(PlanarReuse, AFailedCallLeavesTheTargetEmpty) {
    using T = TypeParam;
    const DecomposeOptions o{Scheme::linear, 3, false, Exec{std::nullopt, 1}};
    std::vector<T> a = testing::random_walk_array<T>(64, 5, 6);
    PlanarDecomposition<T> d = decompose_planar(QuatView<const T>::contiguous(a.data(), 64, 5), o);
    a[4 * 7 + 1] *= T(3);  // frame 1, joint 2: far off unit
    EXPECT_THROW(decompose_planar_into(QuatView<const T>::contiguous(a.data(), 64, 5), o, d), InputError);
    EXPECT_FALSE(d.memory());
    const std::vector<T> b = testing::random_walk_array<T>(64, 5, 7);
    const auto vb = QuatView<const T>::contiguous(b.data(), 64, 5);
    d = decompose_planar(vb, o);
    EXPECT_THROW(decompose_planar_into(vb, DecomposeOptions{Scheme::linear, 9, false, Exec{std::nullopt, 1}}, d),
                 InputError);  // 64 frames allow 6 levels
    EXPECT_FALSE(d.memory());
}

}  // namespace
}  // namespace qlift
