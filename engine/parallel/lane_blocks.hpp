#pragma once
// A tbb::parallel_for over a range of blocks [first, last), with every copy and split of the
// range and body announced to ThreadSanitizer (engine/parallel/thread_order.hpp). Used by the transforms
// (engine/transform/transform.cpp), the threshold denoiser (engine/denoise/denoise.cpp) and resampling
// (engine/analysis/resample.cpp), inside run_in_arena.

#include <cstddef>

#include <tbb/parallel_for.h>

#include "engine/parallel/thread_order.hpp"

namespace qlift {

// tbb::parallel_for's range and body as oneTBB needs them (its Range and Body concepts), with
// every copy and split, which oneTBB makes on one thread for another inside its uninstrumented
// library, announced to ThreadSanitizer (engine/parallel/thread_order.hpp). No effect outside TSan builds.
// oneTBB also recycles a finished task's memory for a task on another thread (its small-object
// pool): each object announces its end on its address, and a new one takes that order first.
struct LaneBlocks {
    std::size_t first, last;
    LaneBlocks(std::size_t f, std::size_t l) noexcept {
        QLIFT_ORDER_AFTER(this);
        first = f, last = l;
        QLIFT_ORDER_BEFORE(this);
    }
    ~LaneBlocks() { QLIFT_ORDER_BEFORE(this); }
    LaneBlocks(const LaneBlocks& o) noexcept {
        QLIFT_ORDER_AFTER(this);
        QLIFT_ORDER_AFTER(&o);
        first = o.first, last = o.last;
        QLIFT_ORDER_BEFORE(this);
    }
    LaneBlocks(LaneBlocks& o, tbb::split) noexcept {
        QLIFT_ORDER_AFTER(this);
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
    explicit LaneBlocksBody(const F& f) noexcept {
        QLIFT_ORDER_AFTER(this);
        run = &f;
        QLIFT_ORDER_BEFORE(this);
    }
    ~LaneBlocksBody() { QLIFT_ORDER_BEFORE(this); }
    LaneBlocksBody(const LaneBlocksBody& o) noexcept {
        QLIFT_ORDER_AFTER(this);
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

/// body(first, last) over [0, blocks) by tbb::parallel_for in the current arena: the caller's writes
/// before every task, every task's before the caller's reads after the join, ordered by oneTBB and
/// announced to ThreadSanitizer.
template <class F>
void parallel_blocks(std::size_t blocks, const F& body) {
    char order = 0;
    QLIFT_ORDER_BEFORE(&order);
    auto task = [&](std::size_t b0, std::size_t b1) {
        QLIFT_ORDER_AFTER(&order);
        body(b0, b1);
        QLIFT_ORDER_BEFORE(&order);
    };
    tbb::parallel_for(LaneBlocks(0, blocks), LaneBlocksBody(task));
    QLIFT_ORDER_AFTER(&order);
}

}  // namespace qlift
