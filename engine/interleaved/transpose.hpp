#pragma once
// Between strided views of interleaved quaternions (base/arrays.hpp) and the engine's planes
// (engine/transform/planes.hpp), in parallel over frames, for the public API (engine/api/qlift.hpp)
// and the archive jobs (engine/jobs/block_transforms.cpp). Each row goes through
// engine/interleaved/rows.hpp, so through the kernels' rows (kernels/interleave.hpp), the one
// transpose, on exec's architecture.

#include <functional>

#include "base/unit_norm.hpp"
#include "engine/parallel/exec.hpp"
#include "engine/transform/planes.hpp"
#include "engine/transform/transform.hpp"
#include "base/arrays.hpp"

namespace qlift {

/// Runs body(r0, r1) over consecutive row ranges covering [0, rows), in parallel on
/// exec.threads threads (0: all; serial for 1, for few rows, and in ThreadSanitizer builds).
void parallel_rows(std::size_t rows, std::size_t row_bytes, const Exec& exec,
                   const std::function<void(std::size_t, std::size_t)>& body);

/// The planes of q (a copy: the SoA transpose), renormalized (engine/transform/transform.hpp) row by row
/// as they are written.
template <class T>
QuatPlanes<T> unit_planes_of(QuatView<const T> q, const Exec& exec);
/// unit_planes_of(q) in the same single pass as a first look at the norms: returns the planes
/// and the first frame holding a quaternion whose squared norm is off 1 by more than
/// planes_check_slack, or not finite (q.frames if none; the frames before it pass any unit
/// check). Rows are renormalized only where a quaternion is off by more than 16 eps (those
/// within 64 eps renormalize_rows() leaves as they are): bitwise unit_planes_of(q).
template <class T>
QuatPlanes<T> unit_planes_checked(QuatView<const T> q, const Exec& exec, std::size_t& first_doubtful);
/// The slack on |q|^2 - 1 (base/unit_norm.hpp's tolerance): a squared norm within it is a norm
/// within unit_tolerance of 1 (|n^2 - 1| <= tol implies |n - 1| <= tol), so it passes any unit check.
inline constexpr double planes_check_slack = unit_tolerance;
/// A copy of p, renormalized as renormalize_parallel() does (rows passing the 16 eps look are
/// copied only), in parallel: bitwise p.clone() then renormalize_parallel().
template <class T>
QuatPlanes<T> unit_copy(const QuatPlanes<T>& p, const Exec& exec);
/// renormalize(p), in parallel.
template <class T>
void renormalize_parallel(QuatPlanes<T>& p, const Exec& exec);
/// Every row of p into out (same frames and lanes).
template <class T>
void write_planes(const QuatPlanes<T>& p, QuatView<T> out, const Exec& exec);
/// The rows of a band as an array.
template <class T>
QuatArray<T> band_of(const QuatPlanes<T>& p, Band b, const Exec& exec);
/// The rows of a band into out (b.count rows, p.lanes() joints).
template <class T>
void gather_band(const QuatPlanes<T>& p, Band b, QuatView<T> out, const Exec& exec);
/// The rows of a band from v (b.count rows, p.lanes() joints).
template <class T>
void scatter_band(QuatPlanes<T>& p, Band b, QuatView<const T> v, const Exec& exec);

}  // namespace qlift
