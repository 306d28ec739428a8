#pragma once
// The default size of a frame block, for the jobs that process long clips block by block (the
// archive transforms, export, import's conversion): about 64 MiB of a block's per-frame values.
// A few blocks are in flight at once (read ahead, computed on each thread, being written), so
// this bounds memory well below a clip's size while keeping each block's work large.

#include <algorithm>
#include <cstddef>

namespace qlift {

/// About this many bytes of per-frame values per block when no block length is given.
inline constexpr std::size_t default_block_bytes = std::size_t(64) << 20;

/// Frames per block of default_block_bytes for frames of `frame_bytes` bytes (at least 1).
constexpr std::size_t default_block_frames(std::size_t frame_bytes) noexcept {
    return std::max<std::size_t>(1, default_block_bytes / frame_bytes);
}

}  // namespace qlift
