#pragma once
// A tbb::parallel_for over a range of task indices [first, last), with every copy and split of the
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
struct TaskRange {
    std::size_t first, last;
    TaskRange(std::size_t f, std::size_t l) noexcept {
        QLIFT_ORDER_AFTER(this);
        first = f, last = l;
        QLIFT_ORDER_BEFORE(this);
    }
    ~TaskRange() { QLIFT_ORDER_BEFORE(this); }
    TaskRange(const TaskRange& o) noexcept {
        QLIFT_ORDER_AFTER(this);
        QLIFT_ORDER_AFTER(&o);
        first = o.first, last = o.last;
        QLIFT_ORDER_BEFORE(this);
    }
    TaskRange(TaskRange& o, tbb::split) noexcept {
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
struct TaskRangeBody {
    const F* run;
    explicit TaskRangeBody(const F& f) noexcept {
        QLIFT_ORDER_AFTER(this);
        run = &f;
        QLIFT_ORDER_BEFORE(this);
    }
    ~TaskRangeBody() { QLIFT_ORDER_BEFORE(this); }
    TaskRangeBody(const TaskRangeBody& o) noexcept {
        QLIFT_ORDER_AFTER(this);
        QLIFT_ORDER_AFTER(&o);
        run = o.run;
        QLIFT_ORDER_BEFORE(this);
    }
    void operator()(const TaskRange& r) const {
        QLIFT_ORDER_AFTER(this);
        QLIFT_ORDER_AFTER(&r);
        (*run)(r.first, r.last);
    }
};

/// body(first, last) over task indices [0, tasks) by tbb::parallel_for in the current arena (a
/// task index is whatever the caller splits its work into: lane blocks, frame pieces, groups of
/// them): the caller's writes before every task, every task's before the caller's reads after the
/// join, ordered by oneTBB and announced to ThreadSanitizer.
template <class F>
void parallel_tasks(std::size_t tasks, const F& body) {
    char order = 0;
    QLIFT_ORDER_BEFORE(&order);
    auto task = [&](std::size_t b0, std::size_t b1) {
        QLIFT_ORDER_AFTER(&order);
        body(b0, b1);
        QLIFT_ORDER_BEFORE(&order);
    };
    tbb::parallel_for(TaskRange(0, tasks), TaskRangeBody(task));
    QLIFT_ORDER_AFTER(&order);
}

}  // namespace qlift
