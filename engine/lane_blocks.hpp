#pragma once
// A tbb::parallel_for over a range of blocks [first, last), with every copy and split of the
// range and body announced to ThreadSanitizer (engine/thread_order.hpp). Used by the transforms
// (engine/transform.cpp) and the threshold denoiser (engine/denoise.cpp), inside run_in_arena.

#include <cstddef>

#include <tbb/parallel_for.h>

#include "engine/thread_order.hpp"

namespace qlift {

// tbb::parallel_for's range and body as oneTBB needs them (its Range and Body concepts), with
// every copy and split, which oneTBB makes on one thread for another inside its uninstrumented
// library, announced to ThreadSanitizer (engine/thread_order.hpp). No effect outside TSan builds.
struct LaneBlocks {
    std::size_t first, last;
    LaneBlocks(std::size_t f, std::size_t l) noexcept : first(f), last(l) { QLIFT_ORDER_BEFORE(this); }
    LaneBlocks(const LaneBlocks& o) noexcept {
        QLIFT_ORDER_AFTER(&o);
        first = o.first, last = o.last;
        QLIFT_ORDER_BEFORE(this);
    }
    LaneBlocks(LaneBlocks& o, tbb::split) noexcept {
        QLIFT_ORDER_AFTER(&o);
        first = o.first + (o.last - o.first) / 2, last = o.last, o.last = first;
        QLIFT_ORDER_BEFORE(&o);
        QLIFT_ORDER_BEFORE(this);
    }
    bool empty() const noexcept {
        QLIFT_ORDER_AFTER(this);
        return first >= last;
    }
    bool is_divisible() const noexcept {
        QLIFT_ORDER_AFTER(this);
        return last - first > 1;
    }
};
template <class F>
struct LaneBlocksBody {
    const F* run;
    explicit LaneBlocksBody(const F& f) noexcept : run(&f) { QLIFT_ORDER_BEFORE(this); }
    LaneBlocksBody(const LaneBlocksBody& o) noexcept {
        QLIFT_ORDER_AFTER(&o);
        run = o.run;
        QLIFT_ORDER_BEFORE(this);
    }
    void operator()(const LaneBlocks& r) const {
        QLIFT_ORDER_AFTER(this);
        QLIFT_ORDER_AFTER(&r);
        (*run)(r.first, r.last);
    }
};

}  // namespace qlift
