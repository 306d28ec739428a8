#pragma once
// The public API's transforms between strided views of interleaved quaternions and the engine's
// planes, with the transposes fused into the transforms' wavefront (kernels/views.hpp,
// LevelHooks; engine/transform/transform.hpp, transform_blocks): each lane block's rows are transposed in
// as the driver first reads them and out as they become final, while they are in cache, instead
// of whole passes over the memory before and after. Each function is bitwise the unfused sequence
// it names (engine/interleaved/transpose.hpp, engine/transform/transform.hpp).
//
// The unit check: the input is transposed and renormalized as unit_planes_checked() does it, and
// `first_doubtful` says the same; since the transform has already run by then, a caller that
// throws on a bad quaternion (engine/api) leaves its outputs' contents unspecified.

#include <cstddef>
#include <vector>

#include "base/arrays.hpp"
#include "engine/parallel/exec.hpp"
#include "engine/transform/planes.hpp"
#include "engine/transform/transform.hpp"

namespace qlift {

/// unit_planes_checked(q, exec, first_doubtful) then forward(scheme, levels): the decomposition
/// in the in-place layout. With `bands`, also gather_band() of every band into *bands (the
/// details as they become final, the coarse band after the transform). `way`: whether an
/// interleaved input is first read directly by level 1's row kernels (the default) or always fed
/// into the planes first; both give the same bits (a choice for tests and benchmarks).
enum class InputWay { direct_first, feed };
template <class T>
QuatPlanes<T> forward_of_view(QuatView<const T> q, Scheme scheme, int levels, const Exec& exec, std::size_t& first_doubtful,
                              const DecompositionSpan<T>* bands = nullptr, InputWay way = InputWay::direct_first);
/// The same into planes p of q's shape (p.frames() == q.frames, p.lanes() == q.joints), every
/// row of which it writes (e.g. the planes of an earlier decomposition, reused).
template <class T>
void forward_of_view(QuatView<const T> q, Scheme scheme, int levels, const Exec& exec, std::size_t& first_doubtful,
                     QuatPlanes<T>& p, const DecompositionSpan<T>* bands = nullptr, InputWay way = InputWay::direct_first);

/// unit_copy(c) then inverse(scheme, levels) then write_planes(out): c is left as it is.
template <class T>
void inverse_of_planes(const QuatPlanes<T>& c, Scheme scheme, int levels, QuatView<T> out, const Exec& exec);

/// The planes of d's bands (scatter_band() of each, then renormalize_parallel()), inverse(), then
/// write_planes(out). first_doubtful[0] (coarse) and [j] (detail_j): the first row of the band
/// holding a quaternion off unit norm by more than planes_check_slack or not finite, or the band's
/// rows (the rows before it pass any unit check). `out` must not overlap d's arrays.
template <class T>
void inverse_of_bands(const DecompositionView<T>& d, QuatView<T> out, const Exec& exec,
                      std::vector<std::size_t>& first_doubtful);

/// The paper's denoising as one wavefront (kernels::Direction::round_trip): unit_planes_checked(q),
/// forward, reset_details(zero), inverse, write_planes(out). `out` may be q itself (the same view)
/// but must not overlap it otherwise.
template <class T>
void zero_denoise_of_view(QuatView<const T> q, QuatView<T> out, Scheme scheme, int levels, int zero, const Exec& exec,
                          std::size_t& first_doubtful);

/// The elements of a result buffer for the *_in_buffer functions: [frames, joints, 4] and the
/// engine's planes of it (each frame's four rows side by side, the lanes padded), which the
/// transform then uses in place of planes of its own: a third less memory traffic.
template <class T>
std::size_t result_buffer_elements(std::size_t frames, std::size_t joints) noexcept;
/// inverse_of_planes(c, ..., out) with out = the C-contiguous [frames, joints, 4] at the start of
/// `buffer` (result_buffer_elements(), 64-byte aligned): bitwise the same. One block of all lanes,
/// on the calling thread.
template <class T>
void inverse_of_planes_in_buffer(const QuatPlanes<T>& c, Scheme scheme, int levels, T* buffer, const Exec& exec);
/// zero_denoise_of_view(q, out, ...) the same way; q must not overlap the buffer.
template <class T>
void zero_denoise_in_buffer(QuatView<const T> q, T* buffer, Scheme scheme, int levels, int zero, const Exec& exec,
                            std::size_t& first_doubtful);

/// Whether two views' memory ranges overlap.
template <class T>
bool views_overlap(QuatView<const T> a, QuatView<const T> b) noexcept;

}  // namespace qlift
