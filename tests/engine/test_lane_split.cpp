// The transforms split the lanes into blocks (as wide as whole rows, at least one per thread,
// engine/transform/transform.cpp) and Haar's frames into pieces; lanes are independent, so whatever the
// split, every lane must come out bit for bit as when it is transformed alone (a one-lane
// signal: a single block, one vector, no split at all). Checked on the scalar reference and the
// best architecture this CPU runs (the splits are the same for all), for shapes that give several
// blocks on one thread (more than 4 KiB of a plane's row), blocks of the narrowest width on two
// and three threads and uneven last blocks, and Haar's frame pieces (tall, thin signals).

#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "engine/transform/planes.hpp"
#include "engine/transform/transform.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace qlift {
namespace {

// Smooth random walks with a jump every few lanes and a 180° turn every 11th frame of some lanes
// (the linear scheme's recorded choices), unit in T.
template <class T>
QuatPlanes<T> signal(std::size_t frames, std::size_t lanes, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> step(0, 0.05);
    QuatPlanes<T> p(frames, lanes);
    for (std::size_t l = 0; l < lanes; ++l) {
        Quat<double> q = testing::random_rotation<double>(rng);
        for (std::size_t f = 0; f < frames; ++f) {
            if (l % 5 == 0 && f % 97 == 0) q = testing::random_rotation<double>(rng);
            else q = normalize(q * Quat<double>{1, step(rng), step(rng), step(rng)});
            Quat<double> v = q;
            if (l % 3 == 1 && f % 11 == 0) v = q * Quat<double>{0, 0, 0, 1};  // a half turn away
            const std::size_t i = f * p.stride() + l;
            p.plane(0)[i] = T(v.w), p.plane(1)[i] = T(v.x), p.plane(2)[i] = T(v.y), p.plane(3)[i] = T(v.z);
        }
    }
    renormalize(p);
    return p;
}

template <class T>
QuatPlanes<T> lane_of(const QuatPlanes<T>& q, std::size_t lane) {
    QuatPlanes<T> one(q.frames(), 1);
    for (std::size_t f = 0; f < q.frames(); ++f)
        for (std::size_t p = 0; p < 4; ++p) one.plane(p)[f * one.stride()] = q.plane(p)[f * q.stride() + lane];
    return one;
}

// The lanes of `whole` that differ bit for bit from `alone` (transformed one by one).
template <class T>
std::string differing_lanes(const QuatPlanes<T>& whole, const std::vector<QuatPlanes<T>>& alone) {
    std::string bad;
    for (std::size_t l = 0; l < whole.lanes(); ++l)
        for (std::size_t f = 0; f < whole.frames(); ++f) {
            bool same = true;
            for (std::size_t p = 0; p < 4; ++p)
                same &= std::memcmp(&whole.plane(p)[f * whole.stride() + l], &alone[l].plane(p)[f * alone[l].stride()],
                                    sizeof(T)) == 0;
            if (!same) {
                bad += " lane " + std::to_string(l) + " frame " + std::to_string(f);
                if (bad.size() > 200) return bad + " ...";
                break;
            }
        }
    return bad;
}

template <class T>
class LaneSplit : public ::testing::Test {};
using Precisions = ::testing::Types<float, double>;
TYPED_TEST_SUITE(LaneSplit, Precisions);

TYPED_TEST(LaneSplit, EveryLaneComesOutAsWhenTransformedAlone) {
    using T = TypeParam;
    struct Shape {
        std::size_t lanes, frames;
    };
    // 1100 lanes: 2 (float) or 3 (double) blocks on one thread, uneven; 128 lanes: the narrowest
    // blocks on two and three threads (double: an uneven last one); 64 and 40 lanes: Haar's
    // frame pieces (and for double 64, two narrowest blocks).
    const Shape shapes[] = {{1100, 40}, {128, 300}, {64, 600}, {40, 530}};
    for (const Shape& s : shapes) {
        const QuatPlanes<T> input = signal<T>(s.frames, s.lanes, s.lanes * 31 + s.frames);
        const int levels = std::min(6, max_levels(s.frames));
        for (Arch arch : {Arch::scalar, best_arch()}) {
            for (Scheme scheme : {Scheme::haar, Scheme::linear}) {
                std::vector<QuatPlanes<T>> fwd, back;
                for (std::size_t l = 0; l < s.lanes; ++l) {
                    QuatPlanes<T> one = lane_of(input, l);
                    forward(one, scheme, levels, Exec{arch, 1});
                    fwd.push_back(one.clone());
                    inverse(one, scheme, levels, Exec{arch, 1});
                    back.push_back(std::move(one));
                }
                for (int threads : {1, 2, 3}) {
                    const std::string what = std::to_string(s.lanes) + " x " + std::to_string(s.frames) + ", " +
                                             std::string(arch_name(arch)) + ", " + std::string(scheme_name(scheme)) +
                                             ", " + std::to_string(threads) + " threads:";
                    QuatPlanes<T> q = input.clone();
                    forward(q, scheme, levels, Exec{arch, threads});
                    EXPECT_EQ(differing_lanes(q, fwd), "") << what << " forward";
                    inverse(q, scheme, levels, Exec{arch, threads});
                    EXPECT_EQ(differing_lanes(q, back), "") << what << " inverse";
                }
            }
        }
    }
}

}  // namespace
}  // namespace qlift
