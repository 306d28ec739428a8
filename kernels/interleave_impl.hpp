#pragma once
// The body of kernels/interleave.hpp's rows, instantiated by kernels/interleave_<arch>.cpp, each
// compiled with its architecture's flags and -ffp-contract=off. The one-definition trap
// (kernels/arch_impl.hpp): everything here is templated on the architecture A, so that no two
// files emit the same symbol (tests/kernels/odr_check.sh checks these objects too). Plain loops, which
// GCC vectorizes for the file's instruction set (the deinterleave into permutes).

#include <cstddef>

#include "kernels/interleave.hpp"

namespace qlift::kernels::interleave {

// The loops take their pointers as __restrict parameters: GCC vectorizes the eight-stream copy
// only so (restrict locals left it scalar).
template <Arch A, class T>
unsigned load_lanes(const T* __restrict s, T* __restrict w, T* __restrict x, T* __restrict y, T* __restrict z,
                    std::size_t n, T slack) noexcept {
    UnitLook<T> look{slack};
    for (std::size_t l = 0; l < n; ++l) {
        const T a = s[4 * l], b = s[4 * l + 1], c = s[4 * l + 2], d = s[4 * l + 3];
        w[l] = a, x[l] = b, y[l] = c, z[l] = d;
        look(a, b, c, d);
    }
    return look.flags();
}

template <Arch A, class T>
void store_lanes(const T* __restrict w, const T* __restrict x, const T* __restrict y, const T* __restrict z,
                 T* __restrict d, std::size_t n) noexcept {
    for (std::size_t l = 0; l < n; ++l) d[4 * l] = w[l], d[4 * l + 1] = x[l], d[4 * l + 2] = y[l], d[4 * l + 3] = z[l];
}

template <Arch A, class T>
unsigned copy_lanes(const T* __restrict sw, const T* __restrict sx, const T* __restrict sy, const T* __restrict sz,
                    T* __restrict w, T* __restrict x, T* __restrict y, T* __restrict z, std::size_t n, T slack) noexcept {
    UnitLook<T> look{slack};
    for (std::size_t l = 0; l < n; ++l) {
        const T a = sw[l], b = sx[l], c = sy[l], d = sz[l];
        w[l] = a, x[l] = b, y[l] = c, z[l] = d;
        look(a, b, c, d);
    }
    return look.flags();
}

template <Arch A, class T>
unsigned flags_lanes(const T* __restrict w, const T* __restrict x, const T* __restrict y, const T* __restrict z,
                     std::size_t n, T slack) noexcept {
    UnitLook<T> look{slack};
    for (std::size_t l = 0; l < n; ++l) look(w[l], x[l], y[l], z[l]);
    return look.flags();
}

template <Arch A, class T>
unsigned load(const T* s, Row<T> r, std::size_t n, T slack) noexcept {
    return load_lanes<A, T>(s, r.w, r.x, r.y, r.z, n, slack);
}
template <Arch A, class T>
void store(Row<const T> r, T* d, std::size_t n) noexcept {
    store_lanes<A, T>(r.w, r.x, r.y, r.z, d, n);
}
template <Arch A, class T>
unsigned copy(Row<const T> s, Row<T> r, std::size_t n, T slack) noexcept {
    return copy_lanes<A, T>(s.w, s.x, s.y, s.z, r.w, r.x, r.y, r.z, n, slack);
}
template <Arch A, class T>
unsigned flags(Row<const T> s, std::size_t n, T slack) noexcept {
    return flags_lanes<A, T>(s.w, s.x, s.y, s.z, n, slack);
}

template <Arch A, class T>
InterleaveKernels<T> make() noexcept {
    return {&load<A, T>, &store<A, T>, &copy<A, T>, &flags<A, T>};
}

}  // namespace qlift::kernels::interleave

/// In kernels/interleave_<name>.cpp: architecture A's rows for float and double as fn<T>().
#define QLIFT_INTERLEAVE_KERNELS(A, fn)                                         \
    namespace qlift::kernels {                                                  \
    template <class T>                                                          \
    InterleaveKernels<T> fn() noexcept {                                        \
        return interleave::make<A, T>();                                        \
    }                                                                           \
    template InterleaveKernels<float> fn<float>() noexcept;                     \
    template InterleaveKernels<double> fn<double>() noexcept;                   \
    }
