#include "engine/view_planes.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>

#include "engine/transform.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

namespace qlift {
// Serial in ThreadSanitizer builds, whose oneTBB is uninstrumented (engine/thread_order.hpp):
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
    const std::size_t lanes = p.lanes(), stride = p.stride();
    for_rows(b.count, lanes * 4 * sizeof(T), exec, [&](std::size_t k0, std::size_t k1) {
        for (std::size_t k = k0; k < k1; ++k) {
            const std::size_t r = b.first + k * b.step;
            const T* w = p.plane(0) + r * stride;
            const T* x = p.plane(1) + r * stride;
            const T* y = p.plane(2) + r * stride;
            const T* z = p.plane(3) + r * stride;
            if (out.component_stride == 1 && out.joint_stride == 4) {
                T* d = &out(k, 0, 0);
                for (std::size_t l = 0; l < lanes; ++l) {
                    d[4 * l] = w[l], d[4 * l + 1] = x[l], d[4 * l + 2] = y[l], d[4 * l + 3] = z[l];
                }
            } else {
                for (std::size_t l = 0; l < lanes; ++l) {
                    out(k, l, 0) = w[l], out(k, l, 1) = x[l], out(k, l, 2) = y[l], out(k, l, 3) = z[l];
                }
            }
        }
    });
}

template <class T>
void scatter(QuatPlanes<T>& p, Band b, QuatView<const T> v, const Exec& exec, bool unit = false) {
    const std::size_t lanes = p.lanes(), stride = p.stride();
    for_rows(b.count, lanes * 4 * sizeof(T), exec, [&](std::size_t k0, std::size_t k1) {
        for (std::size_t k = k0; k < k1; ++k) {
            const std::size_t r = b.first + k * b.step;
            T* w = p.plane(0) + r * stride;
            T* x = p.plane(1) + r * stride;
            T* y = p.plane(2) + r * stride;
            T* z = p.plane(3) + r * stride;
            if (v.component_stride == 1 && v.joint_stride == 4) {
                const T* s = &v(k, 0, 0);
                for (std::size_t l = 0; l < lanes; ++l) {
                    w[l] = s[4 * l], x[l] = s[4 * l + 1], y[l] = s[4 * l + 2], z[l] = s[4 * l + 3];
                }
            } else {
                for (std::size_t l = 0; l < lanes; ++l) {
                    w[l] = v(k, l, 0), x[l] = v(k, l, 1), y[l] = v(k, l, 2), z[l] = v(k, l, 3);
                }
            }
        }
        // Whole-signal rows (b.step = 1) renormalized while they are in cache.
        if (unit) renormalize_rows(p, b.first + k0, b.first + k1);
    });
}

// Bit 0: some quaternion of a row (w, x, y, z: n lanes) is off unit norm by more than 16 eps
// (or NaN), bit 1: by more than planes_check_slack. The sum in T, as renormalize_rows() takes it
// (a few eps from its own, whatever the rounding).
template <class T>
unsigned norm_flags(const T* __restrict w, const T* __restrict x, const T* __restrict y, const T* __restrict z,
                    std::size_t n) noexcept {
    const T renorm = 16 * std::numeric_limits<T>::epsilon(), check = T(planes_check_slack);
    unsigned far = 0, very = 0;
    for (std::size_t l = 0; l < n; ++l) {
        const T dev = std::abs(w[l] * w[l] + x[l] * x[l] + y[l] * y[l] + z[l] * z[l] - T(1));
        far |= !(dev <= renorm);
        very |= !(dev <= check);
    }
    return far | (very << 1);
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
    const std::size_t lanes = p.lanes(), stride = p.stride();
    const bool interleaved = q.component_stride == 1 && q.joint_stride == 4;
    for_rows(q.frames, lanes * 4 * sizeof(T), exec, [&](std::size_t f0, std::size_t f1) {
        std::size_t doubt = q.frames;
        for (std::size_t f = f0; f < f1; ++f) {
            T* __restrict w = p.plane(0) + f * stride;
            T* __restrict x = p.plane(1) + f * stride;
            T* __restrict y = p.plane(2) + f * stride;
            T* __restrict z = p.plane(3) + f * stride;
            unsigned flags;
            if (interleaved) {  // one loop: the row is read once
                const T* __restrict s = &q(f, 0, 0);
                const T renorm = 16 * std::numeric_limits<T>::epsilon(), check = T(planes_check_slack);
                unsigned far = 0, very = 0;
                for (std::size_t l = 0; l < lanes; ++l) {
                    const T a = s[4 * l], b = s[4 * l + 1], c = s[4 * l + 2], d = s[4 * l + 3];
                    w[l] = a, x[l] = b, y[l] = c, z[l] = d;
                    const T dev = std::abs(a * a + b * b + c * c + d * d - T(1));
                    far |= !(dev <= renorm);
                    very |= !(dev <= check);
                }
                flags = far | (very << 1);
            } else {
                for (std::size_t l = 0; l < lanes; ++l) w[l] = q(f, l, 0), x[l] = q(f, l, 1), y[l] = q(f, l, 2), z[l] = q(f, l, 3);
                flags = norm_flags(w, x, y, z, lanes);
            }
            if (flags & 1u) renormalize_rows(p, f, f + 1);
            if ((flags & 2u) && doubt == q.frames) doubt = f;
        }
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
    for_rows(p.frames(), stride * 4 * sizeof(T), exec, [&](std::size_t r0, std::size_t r1) {
        for (std::size_t k = 0; k < 4; ++k)
            std::memcpy(c.plane(k) + r0 * stride, p.plane(k) + r0 * stride, (r1 - r0) * stride * sizeof(T));
        for (std::size_t r = r0; r < r1; ++r) {
            const std::size_t o = r * stride;
            if (norm_flags(c.plane(0) + o, c.plane(1) + o, c.plane(2) + o, c.plane(3) + o, stride) & 1u)
                renormalize_rows(c, r, r + 1);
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
