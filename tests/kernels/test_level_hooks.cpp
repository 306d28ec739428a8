// The multi-level drivers' hooks (kernels/views.hpp, LevelHooks) on every architecture this CPU
// runs: a driver that is fed its rows as it first reads them computes bit for bit what it computes
// on a filled buffer (rows not fed yet hold NaN, so an early read shows); the details hook sees
// every detail once, final and before the inverse reads it (changing details in the hook equals
// changing them all between forward and inverse); the rows reported done are final; and the
// round trip's one wavefront equals forward, the change, inverse.

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "base/levels.hpp"
#include "engine/transform/planes.hpp"
#include "engine/transform/transform.hpp"
#include "kernels/dispatch.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace qlift {
namespace {

using kernels::Direction;

template <class T>
bool same_bits(const QuatPlanes<T>& a, const QuatPlanes<T>& b) {
    if (a.frames() != b.frames() || a.stride() != b.stride()) return false;
    for (std::size_t p = 0; p < 4; ++p)
        if (std::memcmp(a.plane(p), b.plane(p), a.frames() * a.stride() * sizeof(T)) != 0) return false;
    return true;
}

using testing::view_of;

template <class T>
void copy_rows(const QuatPlanes<T>& from, QuatPlanes<T>& to, std::size_t r0, std::size_t r1) {
    for (std::size_t p = 0; p < 4; ++p)
        std::memcpy(to.plane(p) + r0 * to.stride(), from.plane(p) + r0 * from.stride(), (r1 - r0) * to.stride() * sizeof(T));
}

// The change the details hook makes: every third detail of a level set to the identity, the
// others turned a little (a change an inverse step would show if it read the detail before).
template <class T>
void change_detail(QuatPlanes<T>& q, int level, std::size_t i) {
    const std::size_t r = (2 * i + 1) << (level - 1);
    for (std::size_t l = 0; l < q.lanes(); ++l) {
        const Quat<double> d = testing::at(q, r, l);
        testing::put(q, r, l, i % 3 == 0 ? Quat<double>{1, 0, 0, 0} : normalize(d * Quat<double>{1, 0.01, 0, 0}));
    }
}

template <class T>
struct Recorder {
    const QuatPlanes<T>* source = nullptr;  // fed rows come from here
    QuatPlanes<T>* target = nullptr;        // the driver's buffer
    QuatPlanes<T>* captured = nullptr;      // done rows copied here when reported
    std::size_t fed = 0, done = 0;
    std::vector<std::vector<int>> seen;  // per level, how often each detail was hooked
    bool order_ok = true;

    static void feed(void* c, std::size_t r0, std::size_t r1) noexcept {
        auto& s = *static_cast<Recorder*>(c);
        s.order_ok = s.order_ok && r0 == s.fed && r1 > r0 && r1 <= s.target->frames();
        if (s.source) copy_rows(*s.source, *s.target, r0, r1);
        s.fed = r1;
    }
    static void details(void* c, int level, std::size_t d0, std::size_t d1) noexcept {
        auto& s = *static_cast<Recorder*>(c);
        auto& count = s.seen[std::size_t(level - 1)];
        s.order_ok = s.order_ok && d0 < d1 && d1 <= count.size();
        for (std::size_t i = d0; i < d1 && i < count.size(); ++i) {
            ++count[i];
            change_detail(*s.target, level, i);
        }
    }
    static void finished(void* c, std::size_t r0, std::size_t r1) noexcept {
        auto& s = *static_cast<Recorder*>(c);
        s.order_ok = s.order_ok && r0 == s.done && r1 > r0 && r1 <= s.target->frames();
        if (s.captured) copy_rows(*s.target, *s.captured, r0, r1);
        s.done = r1;
    }
    kernels::LevelHooks hooks(bool with_details) {
        return {this, &feed, with_details ? &details : nullptr, &finished};
    }
    bool every_detail_once() const {
        for (const auto& level : seen)
            for (int c : level)
                if (c != 1) return false;
        return true;
    }
};

template <class T>
QuatPlanes<T> poisoned(std::size_t frames, std::size_t lanes) {
    QuatPlanes<T> q(frames, lanes);
    for (std::size_t p = 0; p < 4; ++p)
        std::fill(q.plane(p), q.plane(p) + frames * q.stride(), std::numeric_limits<T>::quiet_NaN());
    return q;
}

template <class T>
class LevelHooks : public ::testing::Test {};
using Precisions = ::testing::Types<float, double>;
TYPED_TEST_SUITE(LevelHooks, Precisions);

TYPED_TEST(LevelHooks, FedDetailedAndDoneRowsGiveTheBitsOfThePlainDrivers) {
    using T = TypeParam;
    for (Arch arch : all_archs) {
        if (!arch_supported(arch)) continue;
        const kernels::ArchKernels<T> k = kernels::kernels_for<T>(arch);
        for (std::size_t frames : {2, 3, 5, 17, 64, 100, 257, 1000})
            for (Scheme scheme : {Scheme::haar, Scheme::linear})
                for (int levels : {1, 2, max_levels(frames)})
                    for (std::size_t window : {1, 7, 256}) {
                        if (levels > max_levels(frames)) continue;
                        const std::string where = std::string(arch_name(arch)) + " " + std::string(scheme_name(scheme)) + " " +
                                                  std::to_string(frames) + " frames, L " + std::to_string(levels) +
                                                  ", window " + std::to_string(window);
                        const std::size_t lanes = lane_pad<T>;
                        const QuatPlanes<T> input = testing::random_walk_planes<T>(frames, lanes, unsigned(frames * 31 + levels));
                        auto plain = [&](QuatPlanes<T>& q, Direction d) {
                            auto v = view_of(q);
                            k.levels(d, v, scheme, levels, 0, q.stride(), window, nullptr);
                        };
                        auto fresh_recorder = [&] {
                            Recorder<T> r;
                            for (int j = 1; j <= levels; ++j) r.seen.emplace_back(detail_length(frames, j), 0);
                            return r;
                        };
                        // The plain reference: forward; every detail changed; inverse.
                        QuatPlanes<T> coefficients = input.clone();
                        plain(coefficients, Direction::forward);
                        QuatPlanes<T> changed = coefficients.clone();
                        for (int j = 1; j <= levels; ++j)
                            for (std::size_t i = 0; i < detail_length(frames, j); ++i) change_detail(changed, j, i);
                        QuatPlanes<T> restored = changed.clone();
                        plain(restored, Direction::inverse);

                        {  // forward, fed
                            QuatPlanes<T> q = poisoned<T>(frames, lanes);
                            Recorder<T> r = fresh_recorder();
                            r.source = &input, r.target = &q;
                            const kernels::LevelHooks h = r.hooks(false);
                            k.levels(Direction::forward, view_of(q), scheme, levels, 0, q.stride(), window, &h);
                            EXPECT_TRUE(r.order_ok && r.fed == frames) << where << ": forward's feed";
                            EXPECT_TRUE(same_bits(q, coefficients)) << where << ": forward fed";
                        }
                        {  // forward with the details hook: the changed coefficients
                            QuatPlanes<T> q = input.clone();
                            Recorder<T> r = fresh_recorder();
                            r.target = &q;
                            const kernels::LevelHooks h = r.hooks(true);
                            k.levels(Direction::forward, view_of(q), scheme, levels, 0, q.stride(), window, &h);
                            EXPECT_TRUE(r.order_ok && r.every_detail_once()) << where << ": forward's details";
                            EXPECT_TRUE(same_bits(q, changed)) << where << ": forward, details changed";
                        }
                        {  // inverse, fed, details changed as read, done rows captured
                            QuatPlanes<T> q = poisoned<T>(frames, lanes), captured = poisoned<T>(frames, lanes);
                            Recorder<T> r = fresh_recorder();
                            r.source = &coefficients, r.target = &q, r.captured = &captured;
                            const kernels::LevelHooks h = r.hooks(true);
                            k.levels(Direction::inverse, view_of(q), scheme, levels, 0, q.stride(), window, &h);
                            EXPECT_TRUE(r.order_ok && r.fed == frames && r.done == frames && r.every_detail_once())
                                << where << ": inverse's hooks";
                            EXPECT_TRUE(same_bits(q, restored)) << where << ": inverse";
                            EXPECT_TRUE(same_bits(captured, restored)) << where << ": inverse's done rows";
                        }
                        {  // the round trip: fed, changed, captured
                            QuatPlanes<T> q = poisoned<T>(frames, lanes), captured = poisoned<T>(frames, lanes);
                            Recorder<T> r = fresh_recorder();
                            r.source = &input, r.target = &q, r.captured = &captured;
                            const kernels::LevelHooks h = r.hooks(true);
                            k.levels(Direction::round_trip, view_of(q), scheme, levels, 0, q.stride(), window, &h);
                            EXPECT_TRUE(r.order_ok && r.fed == frames && r.done == frames && r.every_detail_once())
                                << where << ": round trip's hooks";
                            EXPECT_TRUE(same_bits(q, restored)) << where << ": round trip";
                            EXPECT_TRUE(same_bits(captured, restored)) << where << ": round trip's done rows";
                        }
                    }
    }
}

}  // namespace
}  // namespace qlift
