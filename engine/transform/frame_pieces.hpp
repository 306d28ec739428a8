#pragma once
// The linear scheme's frames split across threads, for signals with fewer lane blocks than
// threads (tall, thin shapes such as 64 x 131072, or 1,000 x 8,192 on two cores), bitwise the
// transform of the whole signal.
//
// A coefficient of the linear scheme depends on the samples less than C = 2^(levels+1) frames
// away (half of block_context(), engine/transform/frame_blocks.hpp, which proves the reach and doubles it), so a
// piece of the frames transformed as a signal of its own is exact except within C of an end it
// does not share with the signal. In place:
//   1. every piece [b_p, b_p+1) (b_p multiples of 2^levels) is transformed alone, in parallel;
//      before it writes, it saves its rows within 2C of each inner end to that boundary's zone
//      (a small buffer of 4C rows: [b - 2C, b + 2C) around boundary b, each half saved by the
//      piece holding it);
//   2. every zone is transformed alone and its middle rows [b - C, b + C), exact in the zone,
//      replace the pieces' rows near b, the only ones step 1 got wrong: each half once its piece
//      is transformed. By default (ZoneOrder::in_tasks, whole-row pieces) the piece below a
//      boundary transforms its zone right after itself, if the piece above has saved its half by
//      then (no task waits for another), and is 4C frames shorter for it; what no task could do
//      runs after them, in parallel (zones split into lane blocks), as every zone does with
//      ZoneOrder::after. On two threads the zone then costs no step of its own (as a step after
//      the pieces it is a sizeable share of each direction's time on short signals).
// The same row kernels on the same samples in every exact row: the bits of one transform, for
// the forward and the inverse alike. The cost: 4C rows of extra work per inner boundary.

#include <cstddef>

#include "base/scheme.hpp"
#include "kernels/dispatch.hpp"

namespace qlift {

/// How many frame pieces run() splits a linear transform of `frames` frames into on `threads`
/// threads when the lanes give fewer blocks than threads (1: no split). N / pieces >= 16C: the
/// pieces (at least 16C - 4C frames with the zones in the tasks) hold their boundary zones' halves,
/// and the zones' extra rows stay within a quarter of the signal's.
std::size_t linear_frame_pieces(std::size_t frames, int levels, int threads) noexcept;

/// Where the zones are transformed (above): in the pieces' tasks where they can be, or all after.
/// Both give the same bits.
enum class ZoneOrder { in_tasks, after };

/// The forward or inverse linear transform of `v` in `pieces` frame pieces (as above) on `threads`
/// threads: whole rows per piece (lane blocks `piece_block` wide, `piece_window` rows per step)
/// and, with ZoneOrder::after, lane blocks `zone_block` wide, `zone_window` rows, in the zones (with
/// the zones in the tasks every zone is one block of whole rows, the pieces' window, wherever it
/// runs). Contract: 2 <= pieces <=
/// linear_frame_pieces(v.frames, levels, threads); d is forward or inverse.
template <class T>
void run_linear_frame_pieces(const kernels::ArchKernels<T>& k, const kernels::PlanesView<T>& v, kernels::Direction d,
                             int levels, std::size_t pieces, int threads, std::size_t piece_block,
                             std::size_t piece_window, std::size_t zone_block, std::size_t zone_window,
                             ZoneOrder order = ZoneOrder::in_tasks);

}  // namespace qlift
