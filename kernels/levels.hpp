#pragma once
// Multi-level lifting, in place, over a block of lanes; one body for every element type V
// (see rows.hpp). Level j (1 = finest) works on the rows k * 2^(j-1), k < n_(j-1), of the
// previous level's coarse signal: evens (k = 2i) become coarse, odds (k = 2i+1) details.
//
// Boundary rules (whole-sample symmetric extension, linear scheme): a missing e_(i+1) is e_i,
// a missing d_(-1) is d_0, and with odd length the last even's missing d_i is d_(i-1).
// Haar with odd length: the last even passes to the coarse signal unchanged.

#include <cstddef>

#include "engine/scheme.hpp"
#include "kernels/rows.hpp"

namespace qlift::kernels {

/// The four planes of a QuatPlanes, as raw pointers.
template <class T>
struct PlanesView {
    T* plane[4];
    std::size_t stride;  ///< elements between consecutive rows
    std::size_t frames;

    Row<T> row(std::size_t r, std::size_t lane0) const noexcept {
        const std::size_t o = r * stride + lane0;
        return {plane[0] + o, plane[1] + o, plane[2] + o, plane[3] + o};
    }
};

namespace detail {

// One level on the n rows first-row-index k * step. Rows of lanes [lane0, lane0 + lanes).
template <class V, class T>
void forward_level(const PlanesView<T>& s, Scheme scheme, std::size_t n, std::size_t step,
                   std::size_t lane0, std::size_t lanes) noexcept {
    const std::size_t n_even = (n + 1) / 2, n_odd = n / 2;
    auto even = [&](std::size_t i) { return s.row(2 * i * step, lane0); };
    auto odd = [&](std::size_t i) { return s.row((2 * i + 1) * step, lane0); };
    if (scheme == Scheme::haar) {
        for (std::size_t i = 0; i < n_odd; ++i) haar_forward_row<V>(even(i), odd(i), lanes);
        return;
    }
    for (std::size_t i = 0; i < n_odd; ++i)
        linear_predict_row<V, T>(even(i), even(i + 1 < n_even ? i + 1 : i), odd(i), lanes);
    for (std::size_t i = 0; i < n_even; ++i)
        linear_update_row<V, T>(odd(i > 0 ? i - 1 : 0), odd(i < n_odd ? i : i - 1), even(i), lanes);
}

template <class V, class T>
void inverse_level(const PlanesView<T>& s, Scheme scheme, std::size_t n, std::size_t step,
                   std::size_t lane0, std::size_t lanes) noexcept {
    const std::size_t n_even = (n + 1) / 2, n_odd = n / 2;
    auto even = [&](std::size_t i) { return s.row(2 * i * step, lane0); };
    auto odd = [&](std::size_t i) { return s.row((2 * i + 1) * step, lane0); };
    if (scheme == Scheme::haar) {
        for (std::size_t i = 0; i < n_odd; ++i) haar_inverse_row<V>(even(i), odd(i), lanes);
        return;
    }
    for (std::size_t i = 0; i < n_even; ++i)
        linear_undo_update_row<V, T>(odd(i > 0 ? i - 1 : 0), odd(i < n_odd ? i : i - 1), even(i), lanes);
    for (std::size_t i = 0; i < n_odd; ++i)
        linear_undo_predict_row<V, T>(even(i), even(i + 1 < n_even ? i + 1 : i), odd(i), lanes);
}

}  // namespace detail

/// Contract: 1 <= levels <= max_levels(s.frames); lane0 and lanes multiples of lanes_per<V>.
template <class V, class T>
void forward_levels(const PlanesView<T>& s, Scheme scheme, int levels, std::size_t lane0,
                    std::size_t lanes) noexcept {
    std::size_t n = s.frames, step = 1;
    for (int j = 1; j <= levels; ++j, n = (n + 1) / 2, step *= 2)
        detail::forward_level<V>(s, scheme, n, step, lane0, lanes);
}

/// The exact inverse of forward_levels with the same arguments.
template <class V, class T>
void inverse_levels(const PlanesView<T>& s, Scheme scheme, int levels, std::size_t lane0,
                    std::size_t lanes) noexcept {
    for (int j = levels; j >= 1; --j) {
        std::size_t n = s.frames;  // n_(j-1): the length level j reads
        for (int k = 1; k < j; ++k) n = (n + 1) / 2;
        detail::inverse_level<V>(s, scheme, n, std::size_t(1) << (j - 1), lane0, lanes);
    }
}

}  // namespace qlift::kernels
