#pragma once
// Multi-level quaternion lifting (paper, section V) over QuatPlanes, in place.
//
// After forward(q, scheme, L) the rows of q hold the decomposition in the interleaved
// in-place layout of the lifting scheme: detail_j (j = 1 is the finest) in the rows of
// detail_band(frames, j), the coarse signal in coarse_band(frames, L). inverse() undoes it.
//
// How a transform splits its work (the names every engine folder uses):
//   lane block   consecutive lanes, a multiple of lane_pad<T> wide (so the last may reach into the
//                padding lanes), transformed through every level by one driver call
//                (kernels/levels.hpp, LaneBlock); HookBlock is what its hooks see of it.
//   frame piece  a run of a lane block's frames transformed as a task of its own when there are
//                fewer lane blocks than threads (Haar: independent 2^levels groups; linear:
//                engine/transform/frame_pieces.hpp).
//   frame block  a long signal's part transformed alone over a window with context, for the
//                archive jobs' memory (engine/transform/frame_blocks.hpp, FrameBlock).
//   task         an index of parallel_tasks() (engine/parallel/tasks.hpp): a lane block, a frame
//                piece or a group of them.

#include <cstddef>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "base/levels.hpp"
#include "engine/parallel/exec.hpp"
#include "engine/transform/coarse_gain.hpp"
#include "engine/transform/planes.hpp"
#include "base/errors.hpp"
#include "base/scheme.hpp"
#include "kernels/dispatch.hpp"  // Direction, LevelHooks

namespace qlift {

/// Bad arguments to a transform (too many levels, K > levels, an architecture the CPU lacks):
/// what() says what was asked and what is allowed. An InputError (base/errors.hpp).
class TransformError : public InputError {
public:
    using InputError::InputError;
};

/// Runs f inside the process's oneTBB arena of `threads` threads (threads >= 2), the one the
/// transforms use (made on first use and kept).
void run_in_arena(int threads, const std::function<void()>& f);

/// Throws TransformError unless 1 <= levels <= max_levels(frames).
void check_levels(std::size_t frames, int levels);

/// Rows first, first + step, ... (count of them) of the in-place layout.
struct Band {
    std::size_t first, step, count;
};
/// detail_level: floor(n_(level-1) / 2) rows.
Band detail_band(std::size_t frames, int level) noexcept;
/// The coarse signal after `levels` levels: n_levels rows.
Band coarse_band(std::size_t frames, int levels) noexcept;

/// Contract: unit quaternions. The schemes are exact inverses only on the unit sphere (the
/// Haar midpoint bisects e and o only when |e| = |o|): renormalize() data that is unit
/// merely within a tolerance first.
template <class T>
void forward(QuatPlanes<T>& q, Scheme scheme, int levels, const Exec& exec = {});
template <class T>
void inverse(QuatPlanes<T>& q, Scheme scheme, int levels, const Exec& exec = {});

/// What each lane block's hooks get as their ctx from transform_blocks(): a `const HookBlock*`.
struct HookBlock {
    void* ctx;                 ///< transform_blocks()'s per_block.ctx
    std::size_t lane0;         ///< the lane block's first lane
    std::size_t width;         ///< its lanes from lane0, padding lanes included (the last block's may reach into them)
    std::size_t frame0;        ///< the hooks' rows r are the planes' rows frame0 + r (a multiple of 2^levels)
};
/// forward(), inverse() or both as one wavefront (kernels/levels.hpp), with per_block's hooks
/// (kernels/views.hpp) run for each block of lanes (or of lanes and frames) the transform splits
/// q into, by the thread transforming it; each hook's ctx is a `const HookBlock*` naming the block.
/// The same splits as forward() and inverse(): hooks that feed the rows those would find give
/// bitwise their result.
template <class T>
void transform_blocks(QuatPlanes<T>& q, kernels::Direction d, Scheme scheme, int levels,
                      const kernels::LevelHooks& per_block, const Exec& exec = {});
/// The same over planes in any layout (v.stride elements between a plane's rows, each row 64-byte
/// aligned; `width` lanes, padding lanes included, a multiple of lane_pad<T>), as ONE lane block
/// on the calling thread.
template <class T>
void transform_blocks(const kernels::PlanesView<T>& v, std::size_t width, kernels::Direction d, Scheme scheme, int levels,
                      const kernels::LevelHooks& per_block, const Exec& exec = {});

/// transform_blocks() of the inverse, out of place (kernels/levels.hpp, inverse_levels with a
/// source): the coefficients are read from `source` (q's frames, at least q's lanes, rows 64-byte
/// aligned; never written) and the result is built in q, whose rows need hold nothing before (the
/// done hook sees rows written in full). Bitwise transform_blocks() of the inverse on q holding a
/// copy of `source`. The feed hook is called as there; the details hook must not change anything.
template <class T>
void inverse_blocks_from(const kernels::PlanesView<const T>& source, QuatPlanes<T>& q, Scheme scheme, int levels,
                         const kernels::LevelHooks& per_block, const Exec& exec = {});
/// The same over planes in any layout, as transform_blocks() over a view does it.
template <class T>
void inverse_blocks_from(const kernels::PlanesView<const T>& source, const kernels::PlanesView<T>& v, std::size_t width,
                         Scheme scheme, int levels, const kernels::LevelHooks& per_block, const Exec& exec = {});

/// transform_blocks() of the forward from an interleaved input (kernels/levels.hpp, forward_levels
/// with an input): level 1 reads `input` (q's frames, lanes from input.joints on the identity) in
/// its row kernels, and q's rows need hold nothing before. Bitwise transform_blocks() of the
/// forward on q holding the input, unless some input quaternion fails the 16 eps unit look (NaN
/// too): then the off_unit hook is called (per block, at its end) and q holds no result. The feed
/// hook is called as there (its rows may be ignored).
template <class T>
void forward_blocks_from(const kernels::InterleavedView<T>& input, QuatPlanes<T>& q, Scheme scheme, int levels,
                         const kernels::LevelHooks& per_block, const Exec& exec = {});

/// Scales every quaternion to unit norm, leaving those already unit to rounding (| |q|^2 - 1 |
/// <= 64 epsilon) bit for bit: so it is a no-op on a valid decomposition, whose details carry the
/// linear scheme's recorded choices in their lowest bits (kernels/rows.hpp). Contract: no
/// quaternion is zero.
template <class T>
void renormalize(QuatPlanes<T>& q) noexcept;
/// renormalize() of rows [first, last) only (for callers that split the rows among threads).
template <class T>
void renormalize_rows(QuatPlanes<T>& q, std::size_t first, std::size_t last) noexcept;
/// The same for n quaternions given as four arrays (part of a row, say).
template <class T>
void renormalize_span(T* w, T* x, T* y, T* z, std::size_t n) noexcept;

/// Sets every quaternion of detail_1 ... detail_zero (the finest `zero` levels) to the
/// identity. Contract: q holds a decomposition with >= zero levels.
template <class T>
void reset_details(QuatPlanes<T>& q, int zero);

/// Denoising by the paper's section VI: decompose to `levels`, reset the finest `zero`
/// levels' details to the identity, reconstruct. zero = 0 returns the input.
template <class T>
void denoise(QuatPlanes<T>& q, Scheme scheme, int levels, int zero, const Exec& exec = {});

/// Multi-resolution editing's gains (docs/method.md "Editing"): row j - 1 of plane 0 holds level
/// j's gain per lane, >= 0 and finite (QuatPlanes(levels, lanes) starts every gain, padding lanes
/// included, at 1: the identity gain). The other planes are unused.
template <class T>
using LevelGains = QuatPlanes<T>;

/// Scales the rotation angle of every detail of levels 1 .. gains.frames() (at most q's levels) of
/// q's in-place layout by its lane's gain of that level (base/quat.hpp, scale_angle), by exec's
/// architecture and threads (bitwise the same for any thread count; a level whose gains are all 1
/// is not visited). Returns the details clamped at 180 degrees: of level j's details those with
/// band index in [(*counted)[j - 1].first, (*counted)[j - 1].second) when `counted` is given,
/// else all. Contract: q holds a decomposition with >= gains.frames() levels, gains.stride() ==
/// q.stride().
template <class T>
std::size_t scale_details(QuatPlanes<T>& q, const LevelGains<T>& gains, const Exec& exec = {},
                          const std::vector<std::pair<std::size_t, std::size_t>>* counted = nullptr);

/// The checks of an edit's gains (base/errors.hpp's OptionError for Option::gains, `where` naming
/// the file and clip or empty): every gain finite and >= 0 ("gains level 2 = -1 must be a finite
/// number >= 0"), and, with levels > 0, no gain beyond the levels ("gains level 5 must be between 1
/// and levels 4"). Every front end's check is this one.
void check_gains(const std::vector<double>& gains, int levels, const std::string& where = {});
/// The check of an edit's coarse gain: finite and >= 0 (OptionError for Option::coarse_gain,
/// "coarse_gain -1 must be a finite number >= 0"). Every front end's check is this one.
void check_coarse_gain(double gain);

/// Editing: decompose to `levels`, scale_details, reconstruct, as one wavefront (the gains in the
/// details hook: bitwise the three steps, any thread count). Returns the details clamped, of the
/// band indices in `counted` when given (as scale_details). With `coarse` (some gain not 1) the
/// coarse samples are scaled too (engine/transform/coarse_gain.hpp, scale_coarse) between the
/// forward and the inverse, run as the three steps, and its clamps of the coarse band indices in
/// `coarse_counted` (all when null) are added. Throws TransformError for bad levels or more gain
/// levels than levels.
template <class T>
std::size_t edit(QuatPlanes<T>& q, Scheme scheme, int levels, const LevelGains<T>& gains, const Exec& exec = {},
                 const std::vector<std::pair<std::size_t, std::size_t>>* counted = nullptr,
                 const CoarseGains* coarse = nullptr, const std::pair<std::size_t, std::size_t>* coarse_counted = nullptr);

}  // namespace qlift
