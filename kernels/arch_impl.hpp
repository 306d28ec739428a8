#pragma once
// The body every architecture's translation unit instantiates (kernels/arch_<name>.cpp), each
// compiled with its own flags only. The one-definition trap: a non-template inline function
// emitted by two such files is a single weak symbol after linking, possibly the AVX-512 copy,
// which then crashes a CPU without AVX-512. So everything reachable from here is templated
// on the vector type V (the batch carries the architecture) or always inlined, and scalar
// code lives in the baseline file arch_scalar.cpp.

#include "kernels/angles.hpp"
#include "kernels/dispatch.hpp"
#include "kernels/fast_math.hpp"
#include "kernels/levels.hpp"
#include "kernels/resample_rows.hpp"
#include "kernels/rows.hpp"
#include "kernels/threshold.hpp"

namespace qlift::kernels {

template <class V, class T>
void run_levels(Direction d, const PlanesView<T>& s, Scheme scheme, int levels, std::size_t lane0, std::size_t width,
                std::size_t window, const LevelHooks* hooks) noexcept {
    switch (d) {
    case Direction::forward: forward_levels<V>(s, scheme, levels, lane0, width, window, hooks); break;
    case Direction::inverse: inverse_levels<V>(s, scheme, levels, lane0, width, window, hooks); break;
    case Direction::round_trip: round_trip_levels<V>(s, scheme, levels, lane0, width, window, hooks); break;
    }
}

template <class V, class T>
void run_inverse_from(const PlanesView<const T>& source, const PlanesView<T>& s, Scheme scheme, int levels,
                      std::size_t lane0, std::size_t width, std::size_t window, const LevelHooks* hooks) noexcept {
    inverse_levels<V>(s, scheme, levels, lane0, width, window, hooks, &source);
}

template <class V, class T>
void run_forward_from(const InterleavedView<T>& input, const PlanesView<T>& s, Scheme scheme, int levels,
                      std::size_t lane0, std::size_t width, std::size_t window, const LevelHooks* hooks) noexcept {
    forward_levels<V>(s, scheme, levels, lane0, width, window, hooks, &input);
}

template <class V, class T>
void run_row(RowOp op, Row<T> a, Row<T> b, Row<T> c, std::size_t n) noexcept {
    switch (op) {
    case RowOp::midpoint: midpoint_row<V, T>(a, b, c, n); break;
    case RowOp::product: product_row<V, T>(a, b, c, n); break;
    case RowOp::conj_product: conj_product_row<V, T>(a, b, c, n); break;
    case RowOp::haar_forward: haar_forward_row<V>(a, b, n); break;
    case RowOp::haar_inverse: haar_inverse_row<V>(a, b, n); break;
    case RowOp::linear_predict: linear_predict_row<V, T>(a, b, c, n); break;
    case RowOp::linear_undo_predict: linear_undo_predict_row<V, T>(a, b, c, n); break;
    case RowOp::linear_update: linear_update_row<V, T>(a, b, c, n); break;
    case RowOp::linear_undo_update: linear_undo_update_row<V, T>(a, b, c, n); break;
    }
}

template <class V, class T>
ArchKernels<T> make_kernels() noexcept {
    return {&run_levels<V, T>, &run_row<V, T>, lanes_per<V>, &control_row<V, T>, &interpolate_row<V, T>,
            &threshold_row<V, T>, &gain_row<V, T>, &mean_add_row<V, T>, &normalize_row<V, T>,
            &detail_angles_row<typename vec_of<V, float>::type>,
            &rotation_change_row<typename vec_of<V, double>::type, T>, &run_inverse_from<V, T>, &run_forward_from<V, T>};
}

}  // namespace qlift::kernels

/// In kernels/arch_<name>.cpp: the entry points of architecture A for float and double.
#define QLIFT_ARCH_KERNELS(A, fn)                                                                      \
    namespace qlift::kernels {                                                                         \
    template <class T>                                                                                 \
    ArchKernels<T> fn() noexcept {                                                                     \
        return make_kernels<xsimd::batch<T, A>, T>();                                                  \
    }                                                                                                  \
    template ArchKernels<float> fn<float>() noexcept;                                                  \
    template ArchKernels<double> fn<double>() noexcept;                                                \
    }
