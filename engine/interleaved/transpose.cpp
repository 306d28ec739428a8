#include "engine/interleaved/transpose.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>

#include "engine/transform/transform.hpp"
#include "engine/interleaved/rows.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

namespace qlift {
// Serial in ThreadSanitizer builds, whose oneTBB is uninstrumented (engine/parallel/thread_order.hpp):
// the copies are plain loops that need no parallel check.
void parallel_rows(std::size_t rows, std::size_t row_bytes, const Exec& exec,
                   const std::function<void(std::size_t, std::size_t)>& body) {
    const std::size_t grain = std::max<std::size_t>(1, (std::size_t(1) << 18) / std::max<std::size_t>(row_bytes, 1));
#if defined(__SANITIZE_THREAD__)
    const bool serial = true;
#else
    const bool serial = exec.threads == 1 || rows <= grain;
#endif
    if (serial) {
        body(std::size_t(0), rows);
        return;
    }
    auto run = [&] {
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, rows, grain),
                          [&](const tbb::blocked_range<std::size_t>& r) { body(r.begin(), r.end()); });
    };
    if (exec.threads <= 0) run();
    else run_in_arena(exec.threads, run);
}

namespace {

template <class F>
void for_rows(std::size_t rows, std::size_t row_bytes, const Exec& exec, const F& body) {
    parallel_rows(rows, row_bytes, exec, std::function<void(std::size_t, std::size_t)>(std::cref(body)));
}

// Rows first, first + step, ... of the planes <-> rows k of a view.
template <class T>
void gather(const QuatPlanes<T>& p, Band b, QuatView<T> out, const Exec& exec) {
    const rows::Interleave<T> ik = rows::interleave_for<T>(exec);
    for_rows(b.count, p.lanes() * 4 * sizeof(T), exec, [&](std::size_t k0, std::size_t k1) {
        for (std::size_t k = k0; k < k1; ++k) rows::store(ik, p.row(b.first + k * b.step), out, k, 0, p.lanes());
    });
}

template <class T>
void scatter(QuatPlanes<T>& p, Band b, QuatView<const T> v, const Exec& exec, bool unit = false) {
    const rows::Interleave<T> ik = rows::interleave_for<T>(exec);
    for_rows(b.count, p.lanes() * 4 * sizeof(T), exec, [&](std::size_t k0, std::size_t k1) {
        for (std::size_t k = k0; k < k1; ++k) rows::load(ik, v, k, p.row(b.first + k * b.step), 0, p.lanes());
        // Whole-signal rows (b.step = 1) renormalized while they are in cache.
        if (unit) renormalize_rows(p, b.first + k0, b.first + k1);
    });
}

}  // namespace

template <class T>
QuatPlanes<T> unit_planes_of(QuatView<const T> q, const Exec& exec) {
    QuatPlanes<T> p(q.frames, q.joints, rows_unset);  // every row is written below
    scatter(p, Band{0, 1, q.frames}, q, exec, true);
    return p;
}

template <class T>
QuatPlanes<T> unit_planes_checked(QuatView<const T> q, const Exec& exec, std::size_t& first_doubtful) {
    QuatPlanes<T> p(q.frames, q.joints, rows_unset);  // every row is written below
    std::atomic<std::size_t> first{q.frames};
    const rows::Interleave<T> ik = rows::interleave_for<T>(exec);
    for_rows(q.frames, p.lanes() * 4 * sizeof(T), exec, [&](std::size_t f0, std::size_t f1) {
        std::size_t doubt = q.frames;
        for (std::size_t f = f0; f < f1; ++f)
            if ((rows::load_unit(ik, q, f, p.row(f), 0, q.joints) & rows::doubtful) && doubt == q.frames) doubt = f;
        for (std::size_t seen = first.load(); doubt < seen && !first.compare_exchange_weak(seen, doubt);) {
        }
    });
    first_doubtful = first.load();
    return p;
}

template <class T>
QuatPlanes<T> unit_copy(const QuatPlanes<T>& p, const Exec& exec) {
    QuatPlanes<T> c(p.frames(), p.lanes(), rows_unset);
    const std::size_t stride = p.stride();
    const rows::Interleave<T> ik = rows::interleave_for<T>(exec);
    for_rows(p.frames(), stride * 4 * sizeof(T), exec, [&](std::size_t r0, std::size_t r1) {
        for (std::size_t k = 0; k < 4; ++k)
            std::memcpy(c.plane(k) + r0 * stride, p.plane(k) + r0 * stride, (r1 - r0) * stride * sizeof(T));
        for (std::size_t r = r0; r < r1; ++r) {
            const kernels::Row<T> row = c.row(r);
            rows::renormalize_flagged(rows::norm_flags(ik, kernels::Row<const T>(row), 0, stride), row, 0, stride);
        }
    });
    return c;
}

template <class T>
void renormalize_parallel(QuatPlanes<T>& p, const Exec& exec) {
    for_rows(p.frames(), p.stride() * 4 * sizeof(T), exec,
             [&](std::size_t r0, std::size_t r1) { renormalize_rows(p, r0, r1); });
}

template <class T>
void write_planes(const QuatPlanes<T>& p, QuatView<T> out, const Exec& exec) {
    gather(p, Band{0, 1, p.frames()}, out, exec);
}

template <class T>
QuatArray<T> band_of(const QuatPlanes<T>& p, Band b, const Exec& exec) {
    QuatArray<T> a{b.count, p.lanes(), std::vector<T>(b.count * p.lanes() * 4)};
    gather(p, b, a.view(), exec);
    return a;
}

template <class T>
void gather_band(const QuatPlanes<T>& p, Band b, QuatView<T> out, const Exec& exec) {
    gather(p, b, out, exec);
}

template <class T>
void scatter_band(QuatPlanes<T>& p, Band b, QuatView<const T> v, const Exec& exec) {
    scatter(p, b, v, exec);
}

#define QLIFT_INSTANTIATE(T)                                                          \
    template QuatPlanes<T> unit_planes_of<T>(QuatView<const T>, const Exec&);         \
    template QuatPlanes<T> unit_planes_checked<T>(QuatView<const T>, const Exec&, std::size_t&); \
    template QuatPlanes<T> unit_copy<T>(const QuatPlanes<T>&, const Exec&);           \
    template void renormalize_parallel<T>(QuatPlanes<T>&, const Exec&);               \
    template void write_planes<T>(const QuatPlanes<T>&, QuatView<T>, const Exec&);    \
    template QuatArray<T> band_of<T>(const QuatPlanes<T>&, Band, const Exec&);        \
    template void scatter_band<T>(QuatPlanes<T>&, Band, QuatView<const T>, const Exec&); \
    template void gather_band<T>(const QuatPlanes<T>&, Band, QuatView<T>, const Exec&);
QLIFT_INSTANTIATE(float)
QLIFT_INSTANTIATE(double)
#undef QLIFT_INSTANTIATE

}  // namespace qlift
