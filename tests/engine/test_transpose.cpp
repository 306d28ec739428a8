// Every transpose between interleaved [frames, joints, 4] and planes (engine/interleaved/transpose.hpp,
// QuatPlanes::from_interleaved / gather_rows / scatter_rows), all through kernels/interleave.hpp's
// rows, against direct indexing: element (f, j, c) of the view is plane c's row f, lane j; padding
// lanes the identity. On every architecture this CPU runs, for an interleaved view and for one with
// strided joints and components (the per-quaternion path), with joints that fill no vector evenly.

#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "engine/interleaved/transpose.hpp"
#include "engine/parallel/exec.hpp"
#include "engine/transform/planes.hpp"

namespace qlift {
namespace {

// frames x joints unit quaternions, then a view of them: interleaved, or strided (joints 6 apart,
// components reversed with stride -1 from the last).
template <class T>
struct Data {
    std::vector<T> store;
    QuatView<T> view;
};
template <class T>
Data<T> data(std::size_t frames, std::size_t joints, bool strided, unsigned seed) {
    Data<T> d;
    std::mt19937 rng(seed);
    std::normal_distribution<double> g;
    const std::size_t js = strided ? 6 : 4;
    d.store.assign(frames * joints * js + 8, T(-7));
    if (strided) d.view = {d.store.data() + 3, frames, joints, std::ptrdiff_t(joints * js), std::ptrdiff_t(js), -1};
    else d.view = QuatView<T>::contiguous(d.store.data(), frames, joints);
    for (std::size_t f = 0; f < frames; ++f)
        for (std::size_t j = 0; j < joints; ++j) {
            double q[4], n = 0;
            for (double& c : q) c = g(rng), n += c * c;
            for (int c = 0; c < 4; ++c) d.view(f, j, std::size_t(c)) = T(q[c] / std::sqrt(n));
        }
    return d;
}

template <class T>
void expect_planes_hold(const QuatPlanes<T>& p, QuatView<const T> v, std::size_t row0, std::size_t step,
                        const char* what) {
    for (std::size_t k = 0; k < v.frames; ++k)
        for (std::size_t l = 0; l < p.stride(); ++l)
            for (std::size_t c = 0; c < 4; ++c) {
                const T want = l < v.joints ? v(k, l, c) : T(c == 0 ? 1 : 0);
                ASSERT_EQ(p.plane(c)[(row0 + k * step) * p.stride() + l], want) << what << " frame " << k << " lane " << l;
            }
}

template <class T>
void every_transpose() {
    for (bool strided : {false, true})
        for (std::size_t joints : {std::size_t(1), std::size_t(7), std::size_t(37)}) {
            const std::size_t frames = 9;
            const Data<T> in = data<T>(frames, joints, strided, unsigned(joints));
            const QuatView<const T> v = in.view;
            for (Arch arch : all_archs) {
                if (!arch_supported(arch)) continue;
                SCOPED_TRACE(std::string(arch_name(arch)) + (strided ? " strided" : " interleaved") + " joints " +
                             std::to_string(joints));
                const Exec exec{arch, 1};
                // unit_planes_of: the values are unit to rounding, so it copies them as they are.
                const QuatPlanes<T> p = unit_planes_of(v, exec);
                expect_planes_hold(p, v, 0, 1, "unit_planes_of");
                std::size_t doubtful = 0;
                expect_planes_hold(unit_planes_checked(v, exec, doubtful), v, 0, 1, "unit_planes_checked");
                EXPECT_EQ(doubtful, frames);
                // Planes -> view: write_planes, and a band (rows 1, 3, 5, 7) both ways.
                Data<T> out = data<T>(frames, joints, strided, 99);
                write_planes(p, out.view, exec);
                for (std::size_t f = 0; f < frames; ++f)
                    for (std::size_t j = 0; j < joints; ++j)
                        for (std::size_t c = 0; c < 4; ++c) ASSERT_EQ(out.view(f, j, c), v(f, j, c)) << "write_planes";
                const Band band{1, 2, 4};
                const QuatArray<T> a = band_of(p, band, exec);
                for (std::size_t k = 0; k < band.count; ++k)
                    for (std::size_t j = 0; j < joints; ++j)
                        for (std::size_t c = 0; c < 4; ++c)
                            ASSERT_EQ(a.data[(k * joints + j) * 4 + c], v(1 + 2 * k, j, c)) << "band_of";
                QuatPlanes<T> q(frames, joints);
                scatter_band(q, band, a.view(), exec);
                expect_planes_hold(q, a.view(), band.first, band.step, "scatter_band");
            }
            if (strided) continue;
            // QuatPlanes' own (default architecture), contiguous only.
            const QuatPlanes<T> p = QuatPlanes<T>::from_interleaved(v.data, frames, joints);
            expect_planes_hold(p, v, 0, 1, "from_interleaved");
            std::vector<T> back(frames * joints * 4);
            p.to_interleaved(back.data());
            for (std::size_t i = 0; i < back.size(); ++i) ASSERT_EQ(back[i], v.data[i]) << "to_interleaved " << i;
            QuatPlanes<T> q(frames, joints);
            q.scatter_rows(2, 3, 3, v.data);
            expect_planes_hold(q, QuatView<const T>{v.data, 3, joints, v.frame_stride, 4, 1}, 2, 3, "scatter_rows");
            std::vector<T> rows(3 * joints * 4);
            q.gather_rows(2, 3, 3, rows.data());
            for (std::size_t i = 0; i < rows.size(); ++i) ASSERT_EQ(rows[i], v.data[i]) << "gather_rows " << i;
        }
}

TEST(Transpose, FloatEveryWayAgainstDirectIndexing) { every_transpose<float>(); }
TEST(Transpose, DoubleEveryWayAgainstDirectIndexing) { every_transpose<double>(); }

}  // namespace
}  // namespace qlift
