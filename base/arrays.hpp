#pragma once
// The array types every layer passes quaternion signals in (part of the public API,
// engine/api/qlift.hpp): a strided view of interleaved [frames, joints, 4] quaternions (w, x, y, z),
// an owned contiguous array, and a decomposition as a value. Standard library only.

#include <cstddef>
#include <vector>

#include "base/levels.hpp"
#include "base/scheme.hpp"

namespace qlift {

/// A view of interleaved quaternions [frames, joints, 4] (w, x, y, z), element (f, j, c) at
/// data[f * frame_stride + j * joint_stride + c * component_stride]. Strides are in ELEMENTS of
/// T (not bytes), of any sign; T is float or double, const for a read-only view.
template <class T>
struct QuatView {
    T* data = nullptr;
    std::size_t frames = 0, joints = 0;
    std::ptrdiff_t frame_stride = 0, joint_stride = 4, component_stride = 1;

    /// A C-contiguous [frames, joints, 4] block at data.
    static constexpr QuatView contiguous(T* data, std::size_t frames, std::size_t joints) noexcept {
        return {data, frames, joints, std::ptrdiff_t(joints * 4), 4, 1};
    }
    T& operator()(std::size_t f, std::size_t j, std::size_t c) const noexcept {
        return data[std::ptrdiff_t(f) * frame_stride + std::ptrdiff_t(j) * joint_stride + std::ptrdiff_t(c) * component_stride];
    }
    bool is_contiguous() const noexcept {
        return component_stride == 1 && joint_stride == 4 && (frames <= 1 || frame_stride == std::ptrdiff_t(joints * 4));
    }
    operator QuatView<const T>() const noexcept { return {data, frames, joints, frame_stride, joint_stride, component_stride}; }
};

/// Owned interleaved quaternions [frames, joints, 4] (w, x, y, z), C-contiguous.
template <class T>
struct QuatArray {
    std::size_t frames = 0;
    std::size_t joints = 0;
    std::vector<T> data;  ///< frames * joints * 4

    QuatView<T> view() noexcept { return QuatView<T>::contiguous(data.data(), frames, joints); }
    QuatView<const T> view() const noexcept { return QuatView<const T>::contiguous(data.data(), frames, joints); }
};

/// A multi-level decomposition (paper, section V) of a signal of `frames` frames: the coarse
/// signal after `levels` levels, [level_length(frames, levels), joints, 4], and the details of
/// each level, finest first: details[j - 1] is detail_j, [detail_length(frames, j), joints, 4]
/// (base/levels.hpp). Every coefficient is a unit quaternion.
template <class T>
struct Decomposition {
    Scheme scheme = Scheme::linear;
    int levels = 0;
    std::size_t frames = 0, joints = 0;
    QuatArray<T> coarse;
    std::vector<QuatArray<T>> details;  ///< details[0] is detail_1, the finest
};

/// The same over views (coefficients held elsewhere, e.g. numpy arrays).
template <class T>
struct DecompositionView {
    Scheme scheme = Scheme::linear;
    int levels = 0;
    std::size_t frames = 0, joints = 0;
    QuatView<const T> coarse;
    std::vector<QuatView<const T>> details;  ///< details[0] is detail_1, the finest
};

/// Where decompose() may write a decomposition's bands (shapes as in Decomposition).
template <class T>
struct DecompositionSpan {
    QuatView<T> coarse;
    std::vector<QuatView<T>> details;  ///< details[0] is detail_1, the finest
};

template <class T>
DecompositionView<T> view(const Decomposition<T>& d) {
    DecompositionView<T> v{d.scheme, d.levels, d.frames, d.joints, d.coarse.view(), {}};
    v.details.reserve(d.details.size());
    for (const auto& a : d.details) v.details.push_back(a.view());
    return v;
}

}  // namespace qlift
