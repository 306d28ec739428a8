#pragma once
// Long signals in frame blocks: each block is transformed alone, over a window of the signal
// that holds it plus enough context, and gives bitwise what the whole signal's transform gives
// on the block's frames. Memory then follows the block length, not the signal length.
//
// Why it is exact: a window starts on a multiple of 2^levels, so every level sees the same
// even/odd split as in the whole signal, and each coefficient is computed by the same row
// kernels from the same samples. Only the window's artificial ends differ (boundary rules stand
// in for samples outside it), and their effect reaches a bounded number of frames inward:
// block_context() frames, 0 for Haar, whose groups of 2^levels frames are independent.

#include <cstddef>
#include <vector>

#include "base/scheme.hpp"

namespace qlift {

/// One block of a plan: frames [first, last) of the result come from the window [begin, end)
/// of the input, transformed as a signal of its own. begin is a multiple of 2^levels; so is
/// end, unless it is the signal's end.
struct FrameBlock {
    std::size_t first, last;
    std::size_t begin, end;
};

/// Frames of context a block needs on each side (a multiple of 2^levels).
std::size_t block_context(Scheme scheme, int levels) noexcept;

/// Consecutive blocks covering frames [0, frames): block lengths are block_frames rounded up
/// to a multiple of 2^levels and of `align` (e.g. the rows of a stored chunk, so that blocks
/// write whole chunks; the last block takes up to twice that). Each window holds at least
/// 2^levels frames, or the whole signal, so it allows `levels` levels whenever the signal
/// does. One block when block_frames >= frames.
std::vector<FrameBlock> frame_blocks(std::size_t frames, Scheme scheme, int levels, std::size_t block_frames,
                                     std::size_t align = 1);
/// The same plan with `context` frames (a multiple of 2^levels) in place of block_context():
/// tests measure with it how much context exactness takes.
std::vector<FrameBlock> frame_blocks_with_context(std::size_t frames, int levels, std::size_t block_frames,
                                                  std::size_t align, std::size_t context);

/// Rows [first, first + count) of a band (a level's details, or the coarse signal) as indices
/// into the whole signal's band; `local` is the index of `first` in the window's own band.
struct BandSlice {
    std::size_t first, count, local;
};
/// The rows of detail_level the window of `b` holds (all of them, context included), and the rows
/// the block gives (its share of the result).
BandSlice window_detail_rows(const FrameBlock& b, std::size_t frames, int level) noexcept;
BandSlice block_detail_rows(const FrameBlock& b, std::size_t frames, int level) noexcept;
/// The same for the coarse signal after `levels` levels.
BandSlice window_coarse_rows(const FrameBlock& b, std::size_t frames, int levels) noexcept;
BandSlice block_coarse_rows(const FrameBlock& b, std::size_t frames, int levels) noexcept;

}  // namespace qlift
