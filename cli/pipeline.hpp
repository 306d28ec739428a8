#pragma once
// The bridge between archive arrays (interleaved, io/) and the engine's planes: one clip's
// decomposition, reconstruction and denoising, in the clip's own precision.

#include <algorithm>
#include <cstddef>

#include "engine/exec.hpp"
#include "engine/scheme.hpp"
#include "io/archive.hpp"

namespace qlift::cli {

template <class T>
io::WaveletArrays<T> decompose_clip(const io::QuatArray<T>& rotations, Scheme scheme, int levels, const Exec& exec);
/// Contract: w.meta.scheme is a valid scheme name and the shapes are consistent (ArchiveReader
/// checks both).
template <class T>
io::QuatArray<T> reconstruct_clip(const io::WaveletArrays<T>& w, const Exec& exec);
template <class T>
io::QuatArray<T> denoise_clip(const io::QuatArray<T>& rotations, Scheme scheme, int levels, int zero, const Exec& exec);

/// Rows [first, first + count) of a. Contract: first + count <= a.frames.
template <class T>
io::QuatArray<T> row_slice(const io::QuatArray<T>& a, std::size_t first, std::size_t count) {
    const std::size_t row = a.joints * 4;
    io::QuatArray<T> out{count, a.joints, std::vector<T>(count * row)};
    std::copy_n(a.data.begin() + std::ptrdiff_t(first * row), count * row, out.data.begin());
    return out;
}

/// Rotation angle between corresponding quaternions of a and b (same shape), in radians.
struct Change {
    double mean = 0, max = 0;
};
template <class T>
Change rotation_change(const io::QuatArray<T>& a, const io::QuatArray<T>& b);

}  // namespace qlift::cli
