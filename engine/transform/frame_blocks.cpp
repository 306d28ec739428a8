#include "engine/transform/frame_blocks.hpp"

#include <algorithm>
#include <numeric>

#include "engine/transform/transform.hpp"

namespace qlift {

std::size_t block_context(Scheme scheme, int levels) noexcept {
    // Linear: level j's coefficients reach 2^j frames of the level below on each side (an
    // update reads the details either side, each predicted from the evens either side), so the
    // forward transform reaches sum_j 2^j < 2^(levels+1) frames and so does the inverse; an
    // artificial end's boundary rule perturbs only samples already within that reach. 2^(levels+2)
    // covers both with room; tests/engine/test_frame_blocks.cpp measures the least exact context on white
    // noise (2^(levels+1) for levels 1 to 6) and holds it below this one.
    return scheme == Scheme::haar ? 0 : std::size_t(1) << (levels + 2);
}

std::vector<FrameBlock> frame_blocks(std::size_t frames, Scheme scheme, int levels, std::size_t block_frames,
                                     std::size_t align) {
    return frame_blocks_with_context(frames, levels, block_frames, align, block_context(scheme, levels));
}

std::vector<FrameBlock> frame_blocks_with_context(std::size_t frames, int levels, std::size_t block_frames,
                                                  std::size_t align, std::size_t context) {
    const std::size_t unit = std::lcm(std::size_t(1) << levels, std::max<std::size_t>(align, 1));
    const std::size_t step = (std::max<std::size_t>(block_frames, 1) + unit - 1) / unit * unit;
    std::vector<FrameBlock> blocks;
    // A block shorter than `step` at the end joins the one before, so every window is at least
    // `step` frames long (enough for the levels) or the whole signal.
    for (std::size_t first = 0; first < frames; first += step) {
        const std::size_t last = frames - first < 2 * step ? frames : first + step;
        blocks.push_back({first, last, first > context ? first - context : 0, std::min(frames, last + context)});
        if (last == frames) break;
    }
    return blocks;
}

BandSlice window_detail_rows(const FrameBlock& b, std::size_t, int level) noexcept {
    return {b.begin >> level, detail_length(b.end - b.begin, level), 0};
}

BandSlice block_detail_rows(const FrameBlock& b, std::size_t frames, int level) noexcept {
    const std::size_t first = b.first >> level;
    const std::size_t end = b.last == frames ? detail_length(frames, level) : b.last >> level;
    return {first, end - first, first - (b.begin >> level)};
}

BandSlice window_coarse_rows(const FrameBlock& b, std::size_t, int levels) noexcept {
    return {b.begin >> levels, level_length(b.end - b.begin, levels), 0};
}

BandSlice block_coarse_rows(const FrameBlock& b, std::size_t frames, int levels) noexcept {
    const std::size_t first = b.first >> levels;
    const std::size_t end = b.last == frames ? level_length(frames, levels) : b.last >> levels;
    return {first, end - first, first - (b.begin >> levels)};
}

}  // namespace qlift
