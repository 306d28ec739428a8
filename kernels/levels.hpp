#pragma once
// Multi-level lifting, in place, over a block of lanes; one body for every element type V
// (see rows.hpp). Level j (1 = finest) works on the rows k * 2^(j-1), k < n_(j-1), of the
// previous level's coarse signal: evens (k = 2i) become coarse, odds (k = 2i+1) details.
//
// Boundary rules (whole-sample symmetric extension, linear scheme): a missing e_(i+1) is e_i,
// a missing d_(-1) is d_0, and with odd length the last even's missing d_i is d_(i-1).
// Haar with odd length: the last even passes to the coarse signal unchanged.

#include <cstddef>

#include "base/levels.hpp"
#include "base/scheme.hpp"
#include "kernels/rows.hpp"

namespace qlift::kernels {

namespace detail {

struct LevelShape {
    std::size_t n, n_even, n_odd, step;  // input length, its evens and odds, row step
};

// Steps done at one level: forward a = predicts (Haar: pairs), b = updates; inverse a = undone
// updates (Haar: pairs), b = undone predicts.
struct Progress {
    std::size_t a = 0, b = 0;
};

// Every function here is templated on V, including this plain arithmetic: a function that an
// architecture's file emits must not have a twin of the same name compiled for another
// architecture (the linker would keep just one; see kernels/arch_impl.hpp).
// A lane block: lanes [lane0, lane0 + width) of the planes s (width a multiple of the vector, so it
// may reach into the padding lanes), transformed through every level by one driver call.
template <class V, class T>
struct LaneBlock {
    const PlanesView<T>& s;
    std::size_t lane0, width;
    const PlanesView<const T>* source = nullptr;  // the out-of-place inverse's coefficients
    UnitLooks<V>* look = nullptr;                 // and the look at them (or at the forward's input)
    const InterleavedView<T>* input = nullptr;    // the forward's interleaved input (its frame 0, lane 0)
    Row<T> row(std::size_t r) const noexcept { return row_at(s.plane, s.stride, r, lane0); }
    // Row r where the inverse first reads it: the source's (sourced) or the planes' own.
    template <bool sourced>
    Row<const T> in(std::size_t r) const noexcept {
        if constexpr (sourced) {
            return row_at(source->plane, source->stride, r, lane0);
        } else {
            return row(r);
        }
    }
    // Frame r of the forward's input, the block's lanes (kept: also stored into row r).
    InterleavedRow<T> from(std::size_t r, bool kept) const noexcept {
        const std::size_t real = input->joints > lane0 ? input->joints - lane0 : 0;
        return {input->q + std::ptrdiff_t(r) * input->frame_stride + std::ptrdiff_t(4 * lane0), real < width ? real : width,
                kept ? row(r) : Row<T>{}};
    }
    Row<T> even(const LevelShape& l, std::size_t i) const noexcept { return row(2 * i * l.step); }
    Row<T> odd(const LevelShape& l, std::size_t i) const noexcept { return row((2 * i + 1) * l.step); }
    // Shapes of levels 1..levels into shape[0..levels-1].
    void shapes(int levels, LevelShape* shape) const noexcept {
        for (int j = 1; j <= levels; ++j) {
            const std::size_t n = level_length(s.frames, j - 1);
            shape[j - 1] = {n, level_length(s.frames, j), detail_length(s.frames, j), std::size_t(1) << (j - 1)};
        }
    }
};

// Runs level l forward as far as its first `ready` input samples allow and returns how many of
// its coarse samples are final. Those may be handed to the next level at once: no later step
// of this level reads them (pending predicts read evens >= a >= b, updates read odds).
//
// Sourced (level 1 of the forward from an interleaved input): every row a step reads for the
// first time comes from the input (deinterleaved in the row kernel, looked at by x.look), the
// results go to the planes. Linear: predict i reads o_i and e_(i+1) first (e_0 too, for i = 0)
// and also stores the even into its planes' row (the update reads it there, cache-hot): every
// input row is read once. Haar: the pairs read both rows; with odd length the last even, which
// no pair reads, is copied in once final (p.b: copied).
template <bool sourced, class V, class T>
std::size_t forward_advance(const LaneBlock<V, T>& x, Scheme scheme, const LevelShape& l, Progress& p,
                            std::size_t ready) noexcept {
    if (scheme == Scheme::haar) {
        for (; p.a < l.n_odd && 2 * p.a + 1 < ready; ++p.a) {
            if constexpr (sourced)
                haar_forward_row<V, T>(x.from(2 * p.a, false), x.from(2 * p.a + 1, false), x.even(l, p.a), x.odd(l, p.a),
                                       x.width, *x.look);
            else
                haar_forward_row<V>(x.even(l, p.a), x.odd(l, p.a), x.width);
        }
        // With odd length the last even passes to the coarse signal unchanged.
        const bool final = p.a == l.n_odd && ready >= l.n;
        if constexpr (sourced) {
            if (final && l.n_even > l.n_odd && p.b == 0) {
                copy_in_row<V, T>(x.from(2 * l.n_odd, true), x.width, *x.look);
                p.b = 1;
            }
        }
        return final ? l.n_even : p.a;
    }
    // Predict i, or false if its input rows are not all ready.
    const auto predict = [&](std::size_t i) -> bool {
        const bool has_next = i + 1 < l.n_even;  // else e_(i+1) is e_i
        if ((has_next ? 2 * i + 2 : 2 * i + 1) >= ready) return false;
        if constexpr (sourced) {
            if (i == 0)  // e_0 from the input too (and, without e_1, read again as e_(i+1))
                linear_predict_row<V, T>(x.from(0, true), x.from(has_next ? 2 : 0, has_next), x.from(1, false), x.odd(l, 0),
                                         x.width, *x.look);
            // The next predict's two input rows prefetched: without it the direct way is slower
            // than the feeding one (bench/decompose_parts.cpp; the loads of the input stall in
            // these compute-heavy loops); prefetching 2-8 predicts ahead, or the planes' rows to be
            // written, is no faster.
            else if (has_next && 2 * i + 4 < l.n)
                linear_predict_row<V, T>(Row<const T>(x.even(l, i)), x.from(2 * i + 2, true), x.from(2 * i + 1, false),
                                         x.odd(l, i), x.width, *x.look,
                                         PrefetchInterleaved<V, T, 2>{x.from(2 * i + 3, false).q, x.input->frame_stride});
            else if (has_next)
                linear_predict_row<V, T>(Row<const T>(x.even(l, i)), x.from(2 * i + 2, true), x.from(2 * i + 1, false),
                                         x.odd(l, i), x.width, *x.look);
            else
                linear_predict_row<V, T>(Row<const T>(x.even(l, i)), Row<const T>(x.even(l, i)), x.from(2 * i + 1, false),
                                         x.odd(l, i), x.width, *x.look);
        } else {
            linear_predict_row<V, T>(x.even(l, i), x.even(l, has_next ? i + 1 : i), x.odd(l, i), x.width);
        }
        return true;
    };
    // Update i, or false if d_i is not made yet.
    const auto update = [&](std::size_t i) -> bool {
        const std::size_t d1 = i < l.n_odd ? i : i - 1;  // odd length: the last even's d_i is d_(i-1)
        if (d1 >= p.a) return false;
        linear_update_row<V, T>(x.odd(l, i > 0 ? i - 1 : 0), x.odd(l, d1), x.even(l, i), x.width);  // d_(-1) is d_0
        return true;
    };
    // Step 0 alone (update 0 reads d_0 twice), then predict i and update i in one pass
    // (linear_predict_update_row) while the updates keep up with the predicts, up to the last
    // predict; then the rest one step at a time (the last even's update with odd length, and the
    // predicts the wavefront's window allows before their updates can run). Each step still runs
    // after the steps whose results it reads, so the bits are the row kernels' in any order.
    if (p.a == 0 && predict(0)) ++p.a;
    if (p.b == 0 && p.a > 0 && update(0)) ++p.b;
    for (; p.a >= 1 && p.a == p.b && p.a < l.n_odd; ++p.a, ++p.b) {
        const std::size_t i = p.a;
        const bool has_next = i + 1 < l.n_even;  // else e_(i+1) is e_i
        if ((has_next ? 2 * i + 2 : 2 * i + 1) >= ready) break;
        const Row<const T> d_prev(x.odd(l, i - 1));
        if constexpr (sourced) {
            if (has_next && 2 * i + 4 < l.n)  // the next step's two input rows prefetched, as in predict
                linear_predict_update_row<V, T>(Row<const T>(x.even(l, i)), x.from(2 * i + 2, true), x.from(2 * i + 1, false),
                                                d_prev, x.odd(l, i), x.even(l, i), x.width, *x.look,
                                                PrefetchInterleaved<V, T, 2>{x.from(2 * i + 3, false).q, x.input->frame_stride});
            else if (has_next)
                linear_predict_update_row<V, T>(Row<const T>(x.even(l, i)), x.from(2 * i + 2, true), x.from(2 * i + 1, false),
                                                d_prev, x.odd(l, i), x.even(l, i), x.width, *x.look);
            else
                linear_predict_update_row<V, T>(Row<const T>(x.even(l, i)), Row<const T>(x.even(l, i)),
                                                x.from(2 * i + 1, false), d_prev, x.odd(l, i), x.even(l, i), x.width, *x.look);
        } else {
            NoLook none;
            linear_predict_update_row<V, T>(Row<const T>(x.even(l, i)), Row<const T>(x.even(l, has_next ? i + 1 : i)),
                                            Row<const T>(x.odd(l, i)), d_prev, x.odd(l, i), x.even(l, i), x.width, none);
        }
    }
    while (p.a < l.n_odd && predict(p.a)) ++p.a;
    while (p.b < l.n_even && update(p.b)) ++p.b;
    return p.b;
}

// Lanes of row `from` into row `to` (the out-of-place inverse's rows that no level writes).
template <class V, class T, class L>
void copy_row(Row<const T> from, Row<T> to, std::size_t n, L& look) noexcept {
    for (std::size_t i = 0; i < n; i += lanes_per<V>) {
        const Quat<V> q = load<V>(from, i);
        look(q);
        store(to, i, q);
    }
}

// Runs level l's inverse as far as its first `ready` coarse samples allow and returns how many
// of its output samples are final and never read again by this level, so that the next finer
// level may overwrite them: pending undo-updates read odds >= 2a - 1, pending undo-predicts
// read samples >= 2b.
//
// Sourced (the out-of-place inverse): every operand a step reads for the first time comes from
// the source, the results go to the planes. Level l's details are read only from the source and
// written once, by the undo-predicts (Haar: the pairs); its evens come from the planes, written
// by level l + 1, except at the coarsest level, whose coarse samples come from the source. The
// one row no level writes (Haar, odd length at the coarsest level: the last even passes through)
// is copied into the planes once final. In place (not sourced), in and out are the same rows.
// look_even takes the evens read (the coarse samples at the coarsest level), look_odd the
// details, each detail once (sourced: x.look, or NoLook for the evens the planes hold).
template <bool sourced, class V, class T, class LE, class LO>
std::size_t inverse_advance(const LaneBlock<V, T>& x, Scheme scheme, const LevelShape& l, Progress& p, std::size_t ready,
                            bool coarsest, LE& look_even, LO& look_odd) noexcept {
    const auto in_even = [&](std::size_t i) -> Row<const T> {
        return coarsest ? x.template in<sourced>(2 * i * l.step) : Row<const T>(x.even(l, i));
    };
    const auto in_odd = [&](std::size_t i) { return x.template in<sourced>((2 * i + 1) * l.step); };
    if (scheme == Scheme::haar) {
        for (; p.a < l.n_odd && p.a < ready; ++p.a)
            haar_inverse_row<V, T>(in_even(p.a), in_odd(p.a), x.even(l, p.a), x.odd(l, p.a), x.width, look_even, look_odd);
        const bool final = p.a == l.n_odd && ready >= l.n_even;
        if constexpr (sourced) {  // p.b: the passed-through even copied
            if (final && coarsest && l.n_even > l.n_odd && p.b == 0) {
                copy_row<V, T>(in_even(l.n_odd), x.even(l, l.n_odd), x.width, look_even);
                p.b = 1;
            }
        }
        return final ? l.n : 2 * p.a;
    }
    // Undo-update i, or false if c_i is not ready.
    const auto undo_update = [&](std::size_t i) -> bool {
        if (i >= ready) return false;
        const std::size_t d1 = i < l.n_odd ? i : i - 1;
        // Sourced: the next undo-update's new detail is prefetched from the source as this one
        // runs (the rows of a step are 2^(level - 1) rows apart, and the hardware prefetchers
        // start anew on each: the prefetch is what overlaps the coefficients' reads with the work).
        if (sourced && i + 1 < l.n_odd)
            linear_undo_update_row<V, T>(in_odd(i > 0 ? i - 1 : 0), in_odd(d1), in_even(i), x.even(l, i), x.width, look_even,
                                         look_odd, Prefetch<T, 0>{in_odd(i + 1)});
        else
            linear_undo_update_row<V, T>(in_odd(i > 0 ? i - 1 : 0), in_odd(d1), in_even(i), x.even(l, i), x.width,
                                         look_even, look_odd);
        return true;
    };
    // Undo-predict i, or false if e_i and e_(i+1) are not restored yet.
    const auto undo_predict = [&](std::size_t i) -> bool {
        const bool has_next = i + 1 < l.n_even;
        if ((has_next ? i + 1 : i) >= p.a) return false;
        // Sourced: the next undo-predict's output row, written for the first time, prefetched to
        // be written.
        if (sourced && i + 1 < l.n_odd) {
            Prefetch<T, 1> next{x.odd(l, i + 1)};
            linear_undo_predict_row<V, T>(x.even(l, i), x.even(l, has_next ? i + 1 : i), in_odd(i), x.odd(l, i), x.width,
                                          next);
        } else {
            linear_undo_predict_row<V, T>(x.even(l, i), x.even(l, has_next ? i + 1 : i), in_odd(i), x.odd(l, i), x.width);
        }
        return true;
    };
    // In place: undo-update 0 alone (it reads d_0 twice), then undo-update i and undo-predict
    // i - 1 in one pass (linear_undo_update_predict_row) while the undo-predicts keep up, up to the
    // last detail; then the rest one step at a time, as in forward_advance. Sourced, the steps one
    // at a time only: the fused loop's 24 row pointers (source and planes, with the prefetched
    // rows') are reloaded from the stack on every vector, more instructions than the two loops
    // (bench/hot_loops; a Python decompose + reconstruct counted 2% more in the inverse).
    if constexpr (!sourced) {
        if (p.a == 0 && undo_update(0)) ++p.a;
        for (; p.a >= 1 && p.b + 1 == p.a && p.a < l.n_odd && p.a < ready; ++p.a, ++p.b) {
            const std::size_t i = p.a;
            // The rows named as the rows written (not through in_odd / in_even), so that the
            // compiler sees they are the same and keeps 16 row pointers, not 24.
            linear_undo_update_predict_row<V, T>(x.odd(l, i - 1), x.odd(l, i), x.even(l, i), Row<const T>(x.even(l, i - 1)),
                                                 x.even(l, i), x.odd(l, i - 1), x.width, look_even, look_odd);
        }
    }
    while (p.a < l.n_even && undo_update(p.a)) ++p.a;
    while (p.b < l.n_odd && undo_predict(p.b)) ++p.b;
    const std::size_t after_updates = p.a == l.n_even ? l.n : (p.a > 0 ? 2 * p.a - 1 : 0);
    const std::size_t after_predicts = p.b == l.n_odd ? l.n : 2 * p.b;
    return after_updates < after_predicts ? after_updates : after_predicts;
}

// inverse_advance with its looks: sourced, x.look takes every quaternion of the source read.
template <bool sourced, class V, class T>
std::size_t inverse_advance(const LaneBlock<V, T>& x, Scheme scheme, const LevelShape& l, Progress& p, std::size_t ready,
                            bool coarsest) noexcept {
    NoLook none;
    if constexpr (sourced) {
        if (coarsest) return inverse_advance<sourced>(x, scheme, l, p, ready, true, *x.look, *x.look);
        return inverse_advance<sourced>(x, scheme, l, p, ready, false, none, *x.look);
    } else {
        return inverse_advance<sourced>(x, scheme, l, p, ready, coarsest, none, none);
    }
}

// Haar, levels l and u = l + 1 together (haar_forward_rows4) as far as the wavefront allows: group
// g is l's pairs 2g and 2g + 1 and u's pair g, run while neither level has gone past the group's
// start, and l's samples 4g .. 4g + 3 are final. The same row operations on the same rows, each
// after the ones it reads: forward_advance of l and u then go on from where this stopped (odd
// tails), with the results and progress of the two levels run one after the other.
// Sourced (l is level 1 of the forward from an interleaved input): the four rows from the input.
template <bool sourced, class V, class T>
void haar_forward_two_levels(const LaneBlock<V, T>& x, const LevelShape& l, const LevelShape& u, Progress& p, Progress& q,
                             std::size_t ready) noexcept {
    for (; q.a < u.n_odd && p.a == 2 * q.a && 4 * q.a + 3 < ready; p.a += 2, ++q.a) {
        const std::size_t r = 4 * q.a;
        if constexpr (sourced) {
            if (r + 8 <= l.n)  // the next group's four input rows prefetched (it makes the direct Haar decompose faster)
                haar_forward_rows4<V, T>(x.from(r, false), x.from(r + 1, false), x.from(r + 2, false), x.from(r + 3, false),
                                         x.row(r), x.row(r + 1), x.row(r + 2), x.row(r + 3), x.width, *x.look,
                                         PrefetchInterleaved<V, T, 4>{x.from(r + 4, false).q, x.input->frame_stride});
            else
                haar_forward_rows4<V, T>(x.from(r, false), x.from(r + 1, false), x.from(r + 2, false), x.from(r + 3, false),
                                         x.row(r), x.row(r + 1), x.row(r + 2), x.row(r + 3), x.width, *x.look);
        } else {
            haar_forward_rows4<V>(x.row(r * l.step), x.row((r + 1) * l.step), x.row((r + 2) * l.step),
                                  x.row((r + 3) * l.step), x.width);
        }
    }
}

// Haar inverse, levels u and l = u - 1 together (haar_inverse_rows4): group g is u's pair g and
// l's pairs 2g and 2g + 1, run while neither level has gone past the group's start, u's pair g
// is ready and l's details 2g, 2g + 1 have been released (< l_free). inverse_advance of u and l
// then go on from where this stopped, as in haar_forward_two_levels. Sourced: u's coarse sample
// from the source where u is the coarsest level, the three details from the source.
template <bool sourced, class V, class T>
void haar_inverse_two_levels(const LaneBlock<V, T>& x, const LevelShape& u, const LevelShape& l, Progress& q, Progress& p,
                             std::size_t ready, std::size_t l_free, bool u_coarsest) noexcept {
    for (; q.a < u.n_odd && q.a < ready && p.a == 2 * q.a && 2 * q.a + 1 < l.n_odd && 2 * q.a + 1 < l_free;
         ++q.a, p.a += 2) {
        const std::size_t r = 4 * q.a;
        const Row<T> r0 = x.row(r * l.step), r1 = x.row((r + 1) * l.step), r2 = x.row((r + 2) * l.step),
                     r3 = x.row((r + 3) * l.step);
        const Row<const T> i1 = x.template in<sourced>((r + 1) * l.step), i2 = x.template in<sourced>((r + 2) * l.step),
                           i3 = x.template in<sourced>((r + 3) * l.step);
        NoLook none;
        if constexpr (sourced) {
            if (u_coarsest)
                haar_inverse_rows4<V, T>(x.template in<sourced>(r * l.step), i1, i2, i3, r0, r1, r2, r3, x.width, *x.look,
                                         *x.look);
            else
                haar_inverse_rows4<V, T>(r0, i1, i2, i3, r0, r1, r2, r3, x.width, none, *x.look);
        } else {
            haar_inverse_rows4<V, T>(r0, i1, i2, i3, r0, r1, r2, r3, x.width, none, none);
        }
    }
}

}  // namespace detail

namespace detail {

// The hooks' calls, each a no-op without its hook.
struct Hooks {
    const LevelHooks* h;
    std::size_t fed = 0, done = 0;  // rows fed, rows reported done
    std::size_t hooked[max_supported_levels] = {};  // per level: details handed to the details hook
    void feed(std::size_t to) noexcept {
        if (to > fed && h && h->feed) h->feed(h->ctx, fed, to);
        fed = to > fed ? to : fed;
    }
    void details(int j, std::size_t to) noexcept {
        std::size_t& from = hooked[j - 1];
        if (to > from && h && h->details) h->details(h->ctx, j, from, to);
        from = to > from ? to : from;
    }
    bool has_details() const noexcept { return h && h->details; }
    void finished(std::size_t to) noexcept {
        if (to > done && h && h->done) h->done(h->ctx, done, to);
        done = to > done ? to : done;
    }
    void off_unit() noexcept {
        if (h && h->off_unit) h->off_unit(h->ctx);
    }
};

// One forward step of the wavefront with the first `fed` rows available; the details that
// became final go to the details hook level by level. Returns the coarsest level's final count.
// Sourced: level 1 reads the input (forward_advance); the feed hook is called all the same.
template <bool sourced, class V, class T>
std::size_t forward_step(const LaneBlock<V, T>& x, Scheme scheme, int levels, const LevelShape* shape, Progress* progress,
                         std::size_t fed, Hooks& hooks) noexcept {
    hooks.feed(fed);
    std::size_t ready = fed;
    for (int j = 0; j < levels; ++j) {
        const LevelShape& l = shape[j];
        const Progress& p = progress[j];
        // Haar: levels 1 and 2, 3 and 4, 5 and 6 in one pass over their rows where they can.
        bool first = false;  // level 1 from the input
        if constexpr (sourced) {
            if (j == 0) {
                if (scheme == Scheme::haar && j + 1 < levels)
                    haar_forward_two_levels<true, V>(x, l, shape[j + 1], progress[j], progress[j + 1], ready);
                ready = forward_advance<true, V>(x, scheme, l, progress[j], ready);
                first = true;
            }
        }
        if (!first) {
            if (scheme == Scheme::haar && j % 2 == 0 && j + 1 < levels)
                haar_forward_two_levels<false, V>(x, l, shape[j + 1], progress[j], progress[j + 1], ready);
            ready = forward_advance<false, V>(x, scheme, l, progress[j], ready);
        }
        // Details this level's forward never reads again. Haar: pairs done. Linear: d_i is read
        // by the updates of e_i and e_(i+1).
        const std::size_t free = scheme == Scheme::haar ? p.a : p.b == l.n_even ? l.n_odd : p.b > 0 ? p.b - 1 : 0;
        hooks.details(j + 1, free);
    }
    return ready;
}

// One inverse step with the coarsest level's first `coarse_ready` samples available; details go
// to the details hook before a step first reads them, unless `hooked` (a forward step did: then
// each level's steps stop short of the details the forward has not released yet). Returns the
// output rows that are final. Sourced: see inverse_advance (no hook may change a detail then).
template <bool sourced, class V, class T>
std::size_t inverse_step(const LaneBlock<V, T>& x, Scheme scheme, int levels, const LevelShape* shape, Progress* progress,
                         std::size_t coarse_ready, bool hooked, Hooks& hooks) noexcept {
    std::size_t ready = coarse_ready;
    for (int j = levels - 1; j >= 0; --j) {
        // A level's steps with `ready` coarse samples read details < min(ready, n_odd).
        if (!hooked) hooks.details(j + 1, ready < shape[j].n_odd ? ready : shape[j].n_odd);
        else if (const std::size_t free = hooks.hooked[j]; free < shape[j].n_odd && ready > free) ready = free;
        // Haar: levels 6 and 5, 4 and 3, 2 and 1 in one pass, as the forward pairs them; without
        // `hooked`, only when no details hook is waiting to see level j - 1's details first.
        if (scheme == Scheme::haar && j % 2 == 1 && (hooked || !hooks.has_details()))
            haar_inverse_two_levels<sourced, V>(x, shape[j], shape[j - 1], progress[j], progress[j - 1], ready,
                                                hooked ? hooks.hooked[j - 1] : shape[j - 1].n_odd, j == levels - 1);
        ready = inverse_advance<sourced, V>(x, scheme, shape[j], progress[j], ready, j == levels - 1);
    }
    hooks.finished(ready);
    return ready;
}

}  // namespace detail

namespace detail {
template <bool sourced, class V, class T>
void forward_levels(const LaneBlock<V, T>& x, Scheme scheme, int levels, std::size_t window, Hooks& h) noexcept {
    LevelShape shape[max_supported_levels];
    Progress progress[max_supported_levels];
    x.shapes(levels, shape);
    for (std::size_t fed = 0; fed < x.s.frames;) {
        fed = fed + window < x.s.frames ? fed + window : x.s.frames;
        forward_step<sourced, V>(x, scheme, levels, shape, progress, fed, h);
    }
}
}  // namespace detail

/// Contract: 1 <= levels <= max_levels(s.frames); lane0 and width multiples of lanes_per<V>.
/// All levels advance together as a wavefront over the frames, `window` input rows at a time,
/// so that a block of lanes stays in cache across levels; every step computes exactly what
/// the level-by-level order computes (any window gives bitwise the same result). `hooks`
/// (optional) feed the input rows as they are first read and see each detail once it is final.
///
/// With an `input` (from an interleaved input): level 1 reads the input's frames (s's frames;
/// the block's lanes from input->q + 4 lane0; lanes from input->joints on are padding, the
/// identity) in its row kernels, deinterleaved in registers, and the planes' rows need hold
/// nothing before: every row of `s` in the block's lanes is written before it is read. Bitwise
/// forward_levels on planes holding the input (padding lanes the identity) when every input
/// quaternion passes the 16 eps look (kernels/interleave.hpp's UnitLook, its first flag): the
/// driver takes that look at every quaternion it reads and, if one fails (NaN too), calls the
/// off_unit hook once, at the end (the caller then redoes the forward with the renormalizing
/// feed). The feed hook is called as without an input (the rows may be ignored).
template <class V, class T>
void forward_levels(const PlanesView<T>& s, Scheme scheme, int levels, std::size_t lane0, std::size_t width,
                    std::size_t window = 256, const LevelHooks* hooks = nullptr,
                    const InterleavedView<T>* input = nullptr) noexcept {
    detail::Hooks h{hooks};
    if (input) {
        UnitLooks<V> look;
        const detail::LaneBlock<V, T> x{s, lane0, width, nullptr, &look, input};
        detail::forward_levels<true, V>(x, scheme, levels, window, h);
        if (look.seen()) h.off_unit();
    } else {
        const detail::LaneBlock<V, T> x{s, lane0, width};
        detail::forward_levels<false, V>(x, scheme, levels, window, h);
    }
}

namespace detail {
template <bool sourced, class V, class T>
void inverse_levels(const LaneBlock<V, T>& x, Scheme scheme, int levels, std::size_t window, Hooks& h) noexcept {
    LevelShape shape[max_supported_levels];
    Progress progress[max_supported_levels];
    x.shapes(levels, shape);
    const std::size_t frames = x.s.frames;
    const std::size_t coarse = shape[levels - 1].n_even;
    const std::size_t step = window >> levels > 0 ? window >> levels : 1;
    for (std::size_t fed = 0, done = 0; done < frames;) {
        fed = fed + step < coarse ? fed + step : coarse;
        // With `fed` coarse samples, every level's steps read rows below fed 2^levels.
        const std::size_t rows = fed == coarse ? frames : fed << levels;
        h.feed(rows < frames ? rows : frames);
        done = inverse_step<sourced, V>(x, scheme, levels, shape, progress, fed, false, h);
    }
}
}  // namespace detail

/// The exact inverse of forward_levels with the same scheme and levels (any window). `hooks`
/// (optional) feed the coefficients' rows as they are first read, see each detail before it is
/// first read, and take the output rows as they become final.
///
/// With a `source` (out of place): the coefficients are read from `source` (same frames, rows
/// 64-byte aligned, its own stride; never written) and the result is built in `s`, whose rows
/// need not hold anything before: each row of `s` is written before it is read, and the done hook
/// sees only rows written in full. Bitwise the in-place inverse of a copy of `source`. The feed
/// hook is called as without a source (the rows may be ignored), the details hook sees the
/// source's details (read-only: changing them is not allowed here). The driver looks at every
/// quaternion of the source it reads (all of the block's lanes, in the row kernels: no pass of
/// its own) and, if one is off unit norm by the 16 eps look (kernels/interleave.hpp's UnitLook,
/// its first flag; NaN too), calls the off_unit hook once, after the last done hook.
template <class V, class T>
void inverse_levels(const PlanesView<T>& s, Scheme scheme, int levels, std::size_t lane0, std::size_t width,
                    std::size_t window = 256, const LevelHooks* hooks = nullptr,
                    const PlanesView<const T>* source = nullptr) noexcept {
    detail::Hooks h{hooks};
    if (source) {
        UnitLooks<V> look;
        const detail::LaneBlock<V, T> x{s, lane0, width, source, &look};
        detail::inverse_levels<true, V>(x, scheme, levels, window, h);
        if (look.seen()) h.off_unit();
    } else {
        const detail::LaneBlock<V, T> x{s, lane0, width};
        detail::inverse_levels<false, V>(x, scheme, levels, window, h);
    }
}

/// forward_levels then inverse_levels as one wavefront: the inverse follows the forward as
/// closely as the coarsest level allows, so a block's rows are transformed, changed by the
/// details hook and restored while they are in cache. Bitwise the same as the two calls with
/// the details hook run between them. (In place: the inverse writes only rows the forward
/// never reads again, engine tests hold it.)
template <class V, class T>
void round_trip_levels(const PlanesView<T>& s, Scheme scheme, int levels, std::size_t lane0, std::size_t width,
                       std::size_t window = 256, const LevelHooks* hooks = nullptr) noexcept {
    const detail::LaneBlock<V, T> x{s, lane0, width};
    detail::LevelShape shape[max_supported_levels];
    detail::Progress forward[max_supported_levels], inverse[max_supported_levels];
    detail::Hooks h{hooks};
    x.shapes(levels, shape);
    for (std::size_t fed = 0; fed < s.frames;) {
        fed = fed + window < s.frames ? fed + window : s.frames;
        const std::size_t coarse = detail::forward_step<false, V>(x, scheme, levels, shape, forward, fed, h);
        detail::inverse_step<false, V>(x, scheme, levels, shape, inverse, coarse, true, h);
    }
}

}  // namespace qlift::kernels
