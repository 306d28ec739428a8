// The planar round trip (engine/api/qlift.hpp PlanarDecomposition, engine/interleaved/transpose.hpp
// unit_planes_checked / unit_copy): bitwise the array path it replaces in the Python module
// (unit check, unit_planes_of, forward, gather; scatter, renormalize, inverse, write) for every
// architecture the CPU has, thread counts, strides, off-unit rows on both sides of the fused
// look's thresholds, and the errors of the exact check.

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "base/quat.hpp"
#include "engine/api/qlift.hpp"
#include "engine/transform/transform.hpp"
#include "engine/interleaved/transpose.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace qlift {
namespace {

// Scales quaternion (f, j) so that |q|^2 - 1 is about `dev`.
template <class T>
void off_unit(std::vector<T>& a, std::size_t joints, std::size_t f, std::size_t j, double dev) {
    T* p = &a[(f * joints + j) * 4];
    for (int k = 0; k < 4; ++k) p[k] = T(double(p[k]) * std::sqrt(1 + dev));
}

template <class T>
bool same_bits(const QuatPlanes<T>& a, const QuatPlanes<T>& b) {
    if (a.frames() != b.frames() || a.lanes() != b.lanes()) return false;
    for (std::size_t p = 0; p < 4; ++p)
        if (std::memcmp(a.plane(p), b.plane(p), a.frames() * a.stride() * sizeof(T)) != 0) return false;
    return true;
}

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

template <class T>
class Planar : public ::testing::Test {};
using Types = ::testing::Types<float, double>;
TYPED_TEST_SUITE(Planar, Types);

// unit_planes_checked == unit_planes_of bit for bit, and its first doubtful frame is exact
// enough: rows off by less than 16 eps, between 16 and 64 eps (renormalize_rows leaves them),
// beyond 64 eps (renormalized), and a frame beyond the check's slack.
TYPED_TEST(Planar, FusedTransposeIsUnitPlanesOf) {
    using T = TypeParam;
    const double eps = std::numeric_limits<T>::epsilon();
    const std::size_t frames = 2000, joints = 21;  // past parallel_rows' grain: 2 threads split the rows
    for (int threads : {1, 2}) {
        std::vector<T> a = testing::random_walk_array<T>(frames, joints, 3);
        off_unit(a, joints, 2, 5, 8 * eps);
        off_unit(a, joints, 4, 20, 40 * eps);
        off_unit(a, joints, 9, 0, 200 * eps);
        off_unit(a, joints, 11, 7, 1e-4);
        const auto v = QuatView<const T>::contiguous(a.data(), frames, joints);
        const Exec e{std::nullopt, threads};
        std::size_t first = 0;
        const QuatPlanes<T> p = unit_planes_checked(v, e, first);
        EXPECT_TRUE(same_bits(p, unit_planes_of(v, e))) << threads << " threads";
        EXPECT_EQ(first, frames);  // nothing past the slack
        off_unit(a, joints, 1800, 3, 0.01);
        off_unit(a, joints, 1250, 4, 0.01);
        unit_planes_checked(v, e, first);
        EXPECT_EQ(first, 1250u);
        a[(1900 * joints + 2) * 4 + 1] = std::numeric_limits<T>::quiet_NaN();
        unit_planes_checked(v, e, first);
        EXPECT_EQ(first, 1250u);
        a[(1 * joints + 2) * 4 + 1] = std::numeric_limits<T>::quiet_NaN();
        unit_planes_checked(v, e, first);
        EXPECT_EQ(first, 1u);
    }
    // Any strides: a view with a step over frames and joints in reverse.
    std::vector<T> a = testing::random_walk_array<T>(2 * frames, joints, 4);
    const QuatView<const T> v{a.data() + (joints - 1) * 4, frames, joints, std::ptrdiff_t(2 * joints * 4), -4, 1};
    std::size_t first = 0;
    EXPECT_TRUE(same_bits(unit_planes_checked(v, Exec{}, first), unit_planes_of(v, Exec{})));
}

TYPED_TEST(Planar, UnitCopyIsCloneThenRenormalize) {
    using T = TypeParam;
    const double eps = std::numeric_limits<T>::epsilon();
    const std::size_t frames = 3000, joints = 9;
    std::vector<T> a = testing::random_walk_array<T>(frames, joints, 5);
    QuatPlanes<T> p = QuatPlanes<T>::from_interleaved(a.data(), frames, joints);
    const auto scale = [&](std::size_t f, std::size_t j, double dev) {
        for (std::size_t k = 0; k < 4; ++k) p.plane(k)[f * p.stride() + j] *= T(std::sqrt(1 + dev));
    };
    scale(3, 1, 8 * eps), scale(7, 8, 40 * eps), scale(12, 0, 300 * eps), scale(2900, 4, 0.1);
    QuatPlanes<T> want = p.clone();
    renormalize_parallel(want, Exec{});
    for (int threads : {1, 2}) EXPECT_TRUE(same_bits(unit_copy(p, Exec{std::nullopt, threads}), want));
}

// decompose_planar + reconstruct(planar) == decompose + reconstruct of the array path, bit for
// bit, on every architecture, and the views hold decompose()'s bands.
TYPED_TEST(Planar, RoundTripIsTheArrayPath) {
    using T = TypeParam;
    for (Arch arch : testing::supported_archs())
        for (Scheme scheme : {Scheme::haar, Scheme::linear})
            for (int threads : {1, 2}) {
                const std::size_t frames = 77, joints = 19;
                const int levels = 4;
                const std::vector<T> a = testing::random_walk_array<T>(frames, joints, 6);
                const auto v = QuatView<const T>::contiguous(a.data(), frames, joints);
                const DecomposeOptions o{scheme, levels, false, Exec{arch, threads}};
                const Decomposition<T> want = decompose(v, o);
                PlanarDecomposition<T> p = decompose_planar(v, o);
                const DecompositionView<T> pv = p.view();
                ASSERT_EQ(pv.details.size(), std::size_t(levels));
                const auto same_band = [](const QuatArray<T>& x, QuatView<const T> y) {
                    if (x.frames != y.frames || x.joints != y.joints) return false;
                    for (std::size_t f = 0; f < x.frames; ++f)
                        for (std::size_t j = 0; j < x.joints; ++j)
                            for (std::size_t c = 0; c < 4; ++c)
                                if (std::memcmp(&x.view()(f, j, c), &y(f, j, c), sizeof(T)) != 0) return false;
                    return true;
                };
                const std::string what = std::string(arch_name(arch)) + " " + std::string(scheme_name(scheme)) + " " +
                                         std::to_string(threads) + " threads";
                EXPECT_TRUE(same_band(want.coarse, pv.coarse)) << what;
                for (int j = 0; j < levels; ++j) EXPECT_TRUE(same_band(want.details[j], pv.details[j])) << what;
                EXPECT_FALSE(p.edited());
                const ReconstructOptions r{false, Exec{arch, threads}};
                const QuatArray<T> back = reconstruct(want, r);
                std::vector<T> got(a.size());
                reconstruct(p, QuatView<T>::contiguous(got.data(), frames, joints), r);
                EXPECT_TRUE(same_bits(got, back.data)) << what;
            }
}

// Coefficients written through span() are checked and renormalized (in a copy) by reconstruct.
TYPED_TEST(Planar, EditedCoefficientsAreChecked) {
    using T = TypeParam;
    const std::size_t frames = 40, joints = 3;
    const std::vector<T> a = testing::random_walk_array<T>(frames, joints, 7);
    const auto v = QuatView<const T>::contiguous(a.data(), frames, joints);
    PlanarDecomposition<T> p = decompose_planar(v, {Scheme::linear, 3, false, {}});
    const PlanarDecomposition<T> copy = p;
    DecompositionSpan<T> s = p.span();
    EXPECT_TRUE(copy.edited());  // copies share the memory and the flag
    std::vector<T> out(a.size());
    const auto ov = QuatView<T>::contiguous(out.data(), frames, joints);
    s.details[0](2, 1, 0) = T(2);  // |q| > 1
    try {
        reconstruct(p, ov);
        ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()).rfind("detail_1: quaternion at frame 2, joint 1 has norm", 0), 0u) << e.what();
    }
    reconstruct(p, ov, {true, {}});  // renormalize accepts it; the planes keep the written value
    EXPECT_EQ(p.view().details[0](2, 1, 0), T(2));
    // Zeroing the finest details through the views is denoise's method zero.
    const T identity[4] = {1, 0, 0, 0};
    PlanarDecomposition<T> z = decompose_planar(v, {Scheme::linear, 3, false, {}});
    DecompositionSpan<T> zs = z.span();
    for (std::size_t f = 0; f < zs.details[0].frames; ++f)
        for (std::size_t j = 0; j < joints; ++j)
            for (std::size_t c = 0; c < 4; ++c) zs.details[0](f, j, c) = identity[c];
    reconstruct(z, ov);
    DenoiseOptions d;
    d.levels = 3, d.method = DenoiseMethod::zero, d.zero = 1;
    EXPECT_TRUE(same_bits(out, denoise(v, d).data));
}

TYPED_TEST(Planar, ErrorsAreDecomposes) {
    using T = TypeParam;
    const std::size_t frames = 16, joints = 2;
    std::vector<T> a = testing::random_walk_array<T>(frames, joints, 8);
    const auto v = QuatView<const T>::contiguous(a.data(), frames, joints);
    const auto message = [](auto&& f) -> std::string {
        try {
            f();
        } catch (const InputError& e) {
            return e.what();
        }
        return "no error";
    };
    const auto both = [&](const DecomposeOptions& o) {
        const std::string want = message([&] { decompose(v, o); });
        EXPECT_NE(want, "no error");
        EXPECT_EQ(message([&] { decompose_planar(v, o); }), want);
    };
    both({Scheme::linear, 5, false, {}});  // too many levels
    a[(9 * joints + 1) * 4] = T(1.5);
    both({Scheme::linear, 2, false, {}});  // not unit
    a[(9 * joints + 1) * 4] = std::numeric_limits<T>::infinity();
    both({Scheme::haar, 2, false, {}});  // not finite
    EXPECT_EQ(message([&] { decompose_planar(QuatView<const T>::contiguous(a.data(), 0, joints)); }),
              message([&] { decompose(QuatView<const T>::contiguous(a.data(), 0, joints)); }));
    PlanarDecomposition<T> p = decompose_planar(QuatView<const T>::contiguous(a.data(), 8, joints), {Scheme::haar, 2, false, {}});
    std::vector<T> out(7 * joints * 4);
    EXPECT_EQ(message([&] { reconstruct(p, QuatView<T>::contiguous(out.data(), 7, joints)); }),
              "the output has shape [7, 2, 4]; expected [8, 2, 4]");
}

}  // namespace
}  // namespace qlift
