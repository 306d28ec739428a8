#pragma once
// The bridge between archive arrays (interleaved, io/) and the engine's planes: one clip's
// decomposition, reconstruction and denoising, in the clip's own precision.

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

/// Rotation angle between corresponding quaternions of a and b (same shape), in radians.
struct Change {
    double mean = 0, max = 0;
};
template <class T>
Change rotation_change(const io::QuatArray<T>& a, const io::QuatArray<T>& b);

}  // namespace qlift::cli
