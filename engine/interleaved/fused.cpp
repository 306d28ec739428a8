#include "engine/interleaved/fused.hpp"

#include <algorithm>
#include <atomic>
#include <bit>
#include <cstdint>
#include <cstring>
#include <memory>
#include <utility>

#include "engine/interleaved/transpose.hpp"
#include "engine/interleaved/rows.hpp"
#include "kernels/dispatch.hpp"
#include "kernels/interleave.hpp"

namespace qlift {
namespace {

// The least row some hook offered (an atomic minimum; `none` if none).
struct FirstRow {
    std::atomic<std::size_t> row{0};
    FirstRow() noexcept = default;
    explicit FirstRow(std::size_t none) noexcept : row(none) {}
    void offer(std::size_t r) noexcept {
        for (std::size_t seen = row.load(std::memory_order_relaxed); r < seen && !row.compare_exchange_weak(seen, r);) {
        }
    }
};

// A hook's block (transform_blocks() passes a const HookBlock* as ctx) and the job behind it.
const HookBlock& block_of(void* ctx) noexcept { return *static_cast<const HookBlock*>(ctx); }
template <class Job>
Job& job_of(const HookBlock& b) noexcept {
    return *static_cast<Job*>(b.ctx);
}

// Whether some off_unit hook was called (the direct ways' look found a quaternion off unit).
struct OffUnit {
    std::atomic<bool> seen{false};
};
template <class Job>
void off_unit(void* ctx) noexcept {
    job_of<Job>(block_of(ctx)).off.seen.store(true, std::memory_order_relaxed);
}

// The block's lanes that hold joints (the last block may reach into the padding).
struct Lanes {
    std::size_t l0, l1;
};
Lanes joint_lanes(const HookBlock& b, std::size_t joints) noexcept {
    const std::size_t l1 = std::min(b.lane0 + b.width, joints);
    return {std::min(b.lane0, l1), l1};
}

// Row (2i + 1) 2^(level - 1) of the block's hooks, and the band row it is: hooks count a
// level's details from the block's first frame, a multiple of 2^levels.
std::size_t detail_row(const HookBlock& b, int level, std::size_t i) noexcept {
    return b.frame0 + ((2 * i + 1) << (level - 1));
}
std::size_t detail_index(const HookBlock& b, int level, std::size_t i) noexcept { return (b.frame0 >> level) + i; }

template <class T>
void set_identity(QuatPlanes<T>& p, std::size_t r, std::size_t l0, std::size_t l1) noexcept {
    const kernels::Row<T> row = p.row(r);
    std::fill(row.w + l0, row.w + l1, T(1));
    std::fill(row.x + l0, row.x + l1, T(0));
    std::fill(row.y + l0, row.y + l1, T(0));
    std::fill(row.z + l0, row.z + l1, T(0));
}

// ---- the rows' copies: engine/interleaved/rows.hpp ---------------------------------------------

using rows::Interleave;
using rows::interleave_for;
using rows::interleaved;
using rows::load_flags;
using rows::load_unit;
using rows::store;
using rows::unit_copy_row;

kernels::LevelHooks hooks(void* ctx, void (*feed)(void*, std::size_t, std::size_t) noexcept,
                          void (*details)(void*, int, std::size_t, std::size_t) noexcept,
                          void (*done)(void*, std::size_t, std::size_t) noexcept) noexcept {
    kernels::LevelHooks h;
    h.ctx = ctx, h.feed = feed, h.details = details, h.done = done;
    return h;
}

// ---- the jobs' hooks ----------------------------------------------------------------------

// The input's rows into the planes as unit_planes_checked() writes them.
template <class T>
struct FromView {
    QuatView<const T> q;
    QuatPlanes<T>& p;
    Interleave<T> k;
    FirstRow doubt;
    FromView(QuatView<const T> v, QuatPlanes<T>& planes, const Interleave<T>& kernels) noexcept
        : q(v), p(planes), k(kernels), doubt(v.frames) {}

    void feed(const HookBlock& b, std::size_t r0, std::size_t r1) noexcept {
        const Lanes l = joint_lanes(b, q.joints);
        // The planes' padding lanes within the block (the last block reaches them): the identity,
        // as QuatPlanes sets them (forward_of_view's planes leave them to this).
        const std::size_t pad0 = std::max(b.lane0, q.joints), pad1 = b.lane0 + b.width;
        for (std::size_t r = b.frame0 + r0; r < b.frame0 + r1; ++r) {
            if (pad0 < pad1) set_identity(p, r, pad0, pad1);
            if (load_unit(k, q, r, p.row(r), l.l0, l.l1) & rows::doubtful) doubt.offer(r);
        }
    }
};

template <class T>
struct Decompose : FromView<T> {
    const DecompositionSpan<T>* bands;
    OffUnit off;
    Decompose(QuatView<const T> v, QuatPlanes<T>& planes, const DecompositionSpan<T>* b, const Interleave<T>& k) noexcept
        : FromView<T>(v, planes, k), bands(b) {}

    static void feed(void* ctx, std::size_t r0, std::size_t r1) noexcept {
        const HookBlock& b = block_of(ctx);
        job_of<Decompose>(b).FromView<T>::feed(b, r0, r1);
    }
    static void details(void* ctx, int level, std::size_t d0, std::size_t d1) noexcept {
        const HookBlock& b = block_of(ctx);
        Decompose& j = job_of<Decompose>(b);
        const Lanes l = joint_lanes(b, j.q.joints);
        const QuatView<T>& out = j.bands->details[std::size_t(level - 1)];
        for (std::size_t i = d0; i < d1; ++i)
            store(j.k, std::as_const(j.p).row(detail_row(b, level, i)), out, detail_index(b, level, i), l.l0, l.l1);
    }
};

// The rows written out to a view as they become final.
template <class T>
void store_rows(const Interleave<T>& k, const QuatPlanes<T>& p, QuatView<T> out, const HookBlock& b, std::size_t r0,
                std::size_t r1) noexcept {
    const Lanes l = joint_lanes(b, out.joints);
    for (std::size_t r = b.frame0 + r0; r < b.frame0 + r1; ++r) store(k, p.row(r), out, r, l.l0, l.l1);
}

// ---- the reconstructs' jobs -----------------------------------------------------------------
// The inverse first reads the coefficients directly (inverse_blocks_from, with the job's done and
// off_unit hooks): no copy of them into the planes. It runs optimistically, as if no quaternion
// needed the copy's renormalization, and takes the look unit_copy_row() takes (its off_unit flag:
// NaN too) in its row kernels, at every quaternion it reads (the blocks' lanes: the padding too).
// If one is off unit, the off_unit hook says so and the caller redoes the whole inverse the
// copying way (the same job with its feed hook: unit_copy()'s rows), which writes every row of
// the output again. Without such a quaternion the copy leaves every row bitwise as it is
// (renormalize_flagged() changes only flagged rows), so both ways give its bits.

template <class T>
kernels::PlanesView<const T> source_of(const QuatPlanes<T>& c) noexcept {
    return {{c.plane(0), c.plane(1), c.plane(2), c.plane(3)}, c.stride(), c.frames()};
}

template <class T>
struct FromPlanes {
    const QuatPlanes<T>& c;
    QuatPlanes<T>& p;
    QuatView<T> out;
    Interleave<T> k;
    OffUnit off;

    // unit_copy()'s rows: the block's lanes as they are (padding too), renormalized where the
    // 16 eps look says so.
    static void feed(void* ctx, std::size_t r0, std::size_t r1) noexcept {
        const HookBlock& b = block_of(ctx);
        FromPlanes& j = job_of<FromPlanes>(b);
        for (std::size_t r = b.frame0 + r0; r < b.frame0 + r1; ++r)
            unit_copy_row(j.k, std::as_const(j.c).row(r), j.p.row(r), b.lane0, b.lane0 + b.width);
    }
    static void done(void* ctx, std::size_t r0, std::size_t r1) noexcept {
        const HookBlock& b = block_of(ctx);
        FromPlanes& j = job_of<FromPlanes>(b);
        store_rows(j.k, j.p, j.out, b, r0, r1);
    }
};

template <class T>
struct FromBands {
    const DecompositionView<T>& d;
    QuatPlanes<T>& p;
    QuatView<T> out;
    std::unique_ptr<FirstRow[]> doubt;  // coarse, detail_1, ...
    Interleave<T> k;

    static void feed(void* ctx, std::size_t r0, std::size_t r1) noexcept {
        const HookBlock& b = block_of(ctx);
        FromBands& j = job_of<FromBands>(b);
        const Lanes l = joint_lanes(b, j.out.joints);
        const unsigned levels = unsigned(j.d.levels);
        const std::size_t coarse_mask = (std::size_t(1) << levels) - 1;
        for (std::size_t r = b.frame0 + r0; r < b.frame0 + r1; ++r) {
            // Row r of the in-place layout: coarse row r / 2^L, or detail_k row r / 2^k with
            // k - 1 the trailing zeros of r.
            const unsigned k = (r & coarse_mask) == 0 ? 0 : unsigned(std::countr_zero(r)) + 1;
            const std::size_t i = r >> (k == 0 ? levels : k);
            const QuatView<const T>& band = k == 0 ? j.d.coarse : j.d.details[k - 1];
            const kernels::Row<T> row = j.p.row(r);
            if (rows::renormalize_flagged(load_flags(j.k, band, i, row, l.l0, l.l1), row, l.l0, l.l1) & rows::doubtful)
                j.doubt[k].offer(i);
        }
    }
    static void done(void* ctx, std::size_t r0, std::size_t r1) noexcept {
        const HookBlock& b = block_of(ctx);
        FromBands& j = job_of<FromBands>(b);
        store_rows(j.k, j.p, j.out, b, r0, r1);
    }
};

template <class T>
struct ZeroDenoise : FromView<T> {
    QuatView<T> out;
    int zero;
    ZeroDenoise(QuatView<const T> v, QuatPlanes<T>& planes, QuatView<T> o, int z, const Interleave<T>& k) noexcept
        : FromView<T>(v, planes, k), out(o), zero(z) {}

    static void feed(void* ctx, std::size_t r0, std::size_t r1) noexcept {
        const HookBlock& b = block_of(ctx);
        job_of<ZeroDenoise>(b).FromView<T>::feed(b, r0, r1);
    }
    // reset_details(): the finest `zero` levels' details become the identity (every lane of
    // the block; padding lanes are the identity already).
    static void details(void* ctx, int level, std::size_t d0, std::size_t d1) noexcept {
        const HookBlock& b = block_of(ctx);
        ZeroDenoise& j = job_of<ZeroDenoise>(b);
        if (level > j.zero) return;
        for (std::size_t i = d0; i < d1; ++i) set_identity(j.p, detail_row(b, level, i), b.lane0, b.lane0 + b.width);
    }
    static void done(void* ctx, std::size_t r0, std::size_t r1) noexcept {
        const HookBlock& b = block_of(ctx);
        ZeroDenoise& j = job_of<ZeroDenoise>(b);
        store_rows(j.k, j.p, j.out, b, r0, r1);
    }
};

// ---- planes inside the result's own buffer --------------------------------------------------
// Frame r's four plane rows side by side at buffer + 4 S r (S: the joints padded to lane_pad<T>),
// the result's frame r at buffer + 4 J r. Result row r covers plane rows r - 1 and r at most, so
// with one block of all lanes (rows done in order, each saved before it is overwritten) the rows
// are transposed in place as they become final: no planes of their own to fill and write back.

std::size_t padded_lanes(std::size_t joints, std::size_t pad) noexcept { return (joints + pad - 1) / pad * pad; }

template <class T>
struct InBuffer {
    T* buffer;
    std::size_t frames, joints;
    std::size_t width;                  // S: joints rounded up to lane_pad<T>, padding lanes included
    std::vector<T> row;                 // the frame being transposed out
    Interleave<T> k;
    kernels::PlanesView<T> planes() const noexcept {
        return {{buffer, buffer + width, buffer + 2 * width, buffer + 3 * width}, 4 * width, frames};
    }
    kernels::Row<T> plane_row(std::size_t r) const noexcept { return kernels::row_at(planes().plane, 4 * width, r); }
    void pad(std::size_t r) noexcept {  // the padding lanes: the identity
        const kernels::Row<T> p = plane_row(r);
        std::fill(p.w + joints, p.w + width, T(1));
        std::fill(p.x + joints, p.x + width, T(0));
        std::fill(p.y + joints, p.y + width, T(0));
        std::fill(p.z + joints, p.z + width, T(0));
    }
    // Result frame r is [4 J r, 4 J (r + 1)), plane row r [4 S r, 4 S (r + 1)): from the first r
    // with J (r + 1) <= S r (when S > J) they are apart and the row goes out directly; before,
    // through `row`.
    void transpose_out(std::size_t r0, std::size_t r1) noexcept {
        const QuatView<T> out = QuatView<T>::contiguous(buffer, frames, joints);
        for (std::size_t r = r0; r < r1; ++r) {
            if (joints * (r + 1) <= width * r) {
                store(k, kernels::Row<const T>(plane_row(r)), out, r, 0, joints);
                continue;
            }
            std::memcpy(row.data(), buffer + 4 * width * r, 4 * width * sizeof(T));
            const kernels::Row<const T> p{row.data(), row.data() + width, row.data() + 2 * width, row.data() + 3 * width};
            store(k, p, out, r, 0, joints);
        }
    }
};

template <class T>
struct PlanesInBuffer : InBuffer<T> {
    const QuatPlanes<T>& c;
    OffUnit off;
    PlanesInBuffer(const QuatPlanes<T>& coefficients, T* buffer, const Interleave<T>& k)
        : InBuffer<T>{buffer, coefficients.frames(), coefficients.lanes(), padded_lanes(coefficients.lanes(), lane_pad<T>),
                      std::vector<T>(4 * padded_lanes(coefficients.lanes(), lane_pad<T>)), k},
          c(coefficients) {}
    // unit_copy()'s rows (the padding lanes too: the identity).
    static void feed(void* ctx, std::size_t r0, std::size_t r1) noexcept {
        PlanesInBuffer& j = job_of<PlanesInBuffer>(block_of(ctx));
        for (std::size_t r = r0; r < r1; ++r) unit_copy_row(j.k, std::as_const(j.c).row(r), j.plane_row(r), 0, j.width);
    }
    static void done(void* ctx, std::size_t r0, std::size_t r1) noexcept {
        job_of<PlanesInBuffer>(block_of(ctx)).transpose_out(r0, r1);
    }
};

template <class T>
struct DenoiseInBuffer : InBuffer<T> {
    QuatView<const T> q;
    int zero;
    FirstRow doubt;
    DenoiseInBuffer(QuatView<const T> v, T* buffer, int z, const Interleave<T>& k)
        : InBuffer<T>{buffer, v.frames, v.joints, padded_lanes(v.joints, lane_pad<T>),
                      std::vector<T>(4 * padded_lanes(v.joints, lane_pad<T>)), k},
          q(v), zero(z), doubt(v.frames) {}
    static void feed(void* ctx, std::size_t r0, std::size_t r1) noexcept {
        DenoiseInBuffer& j = job_of<DenoiseInBuffer>(block_of(ctx));
        for (std::size_t r = r0; r < r1; ++r) {
            j.pad(r);
            if (load_unit(j.k, j.q, r, j.plane_row(r), 0, j.joints) & rows::doubtful) j.doubt.offer(r);
        }
    }
    static void details(void* ctx, int level, std::size_t d0, std::size_t d1) noexcept {
        const HookBlock& b = block_of(ctx);
        DenoiseInBuffer& j = job_of<DenoiseInBuffer>(b);
        if (level > j.zero) return;
        for (std::size_t i = d0; i < d1; ++i) {
            const kernels::Row<T> p = j.plane_row(detail_row(b, level, i));
            std::fill(p.w, p.w + j.width, T(1));
            std::fill(p.x, p.x + j.width, T(0));
            std::fill(p.y, p.y + j.width, T(0));
            std::fill(p.z, p.z + j.width, T(0));
        }
    }
    static void done(void* ctx, std::size_t r0, std::size_t r1) noexcept {
        job_of<DenoiseInBuffer>(block_of(ctx)).transpose_out(r0, r1);
    }
};

// The first and one-past-last element a view addresses (as integers: the views may be unrelated).
template <class T>
std::pair<std::uintptr_t, std::uintptr_t> extent(QuatView<const T> v) noexcept {
    std::ptrdiff_t lo = 0, hi = 0;
    for (const auto& [n, s] : {std::pair{v.frames, v.frame_stride}, std::pair{v.joints, v.joint_stride},
                              std::pair{std::size_t(4), v.component_stride}}) {
        const std::ptrdiff_t span = std::ptrdiff_t(n - 1) * s;
        (span < 0 ? lo : hi) += span;
    }
    const auto base = reinterpret_cast<std::uintptr_t>(v.data);
    return {base + std::uintptr_t(lo * std::ptrdiff_t(sizeof(T))), base + std::uintptr_t((hi + 1) * std::ptrdiff_t(sizeof(T)))};
}

}  // namespace

// The forward first reads an interleaved input directly (forward_blocks_from: level 1's row
// kernels deinterleave it in registers), optimistically, as if no quaternion needed the feed's
// renormalization, with the feed's look (its off_unit flag: NaN too) taken in the row kernels.
// If one is off unit, the off_unit hook says so and the whole forward is redone the feeding way
// (the same job with its feed hook), which writes every row of the planes and every detail again.
// Without such a quaternion the feed renormalizes nothing and none is doubtful (the doubt's slack
// is wider than the look's 16 eps), so both ways give the same bits and first_doubtful = frames.
template <class T>
void forward_of_view(QuatView<const T> q, Scheme scheme, int levels, const Exec& exec, std::size_t& first_doubtful,
                     QuatPlanes<T>& p, const DecompositionSpan<T>* bands, InputWay way) {
    Decompose<T> job(q, p, bands, interleave_for<T>(exec));
    if (interleaved(q) && way == InputWay::direct_first) {
        kernels::LevelHooks direct = hooks(&job, nullptr, bands ? &Decompose<T>::details : nullptr, nullptr);
        direct.off_unit = &off_unit<Decompose<T>>;
        forward_blocks_from(kernels::InterleavedView<T>{q.data, q.frame_stride, q.joints}, p, scheme, levels, direct, exec);
        if (!job.off.seen.load()) {
            if (bands) gather_band(p, coarse_band(q.frames, levels), bands->coarse, exec);
            first_doubtful = q.frames;
            return;
        }
    }
    transform_blocks(p, kernels::Direction::forward, scheme, levels,
                     hooks(&job, &Decompose<T>::feed, bands ? &Decompose<T>::details : nullptr, nullptr), exec);
    if (bands) gather_band(p, coarse_band(q.frames, levels), bands->coarse, exec);
    first_doubtful = job.doubt.row.load();
}

template <class T>
QuatPlanes<T> forward_of_view(QuatView<const T> q, Scheme scheme, int levels, const Exec& exec, std::size_t& first_doubtful,
                              const DecompositionSpan<T>* bands, InputWay way) {
    QuatPlanes<T> p(q.frames, q.joints, padding_unset);  // every row is fed, its padding lanes too
    forward_of_view(q, scheme, levels, exec, first_doubtful, p, bands, way);
    return p;
}

template <class T>
void inverse_of_planes(const QuatPlanes<T>& c, Scheme scheme, int levels, QuatView<T> out, const Exec& exec) {
    QuatPlanes<T> p(c.frames(), c.lanes(), rows_unset);  // every row is written (or fed) before it is read
    FromPlanes<T> job{c, p, out, interleave_for<T>(exec), {}};
    kernels::LevelHooks direct = hooks(&job, nullptr, nullptr, &FromPlanes<T>::done);
    direct.off_unit = &off_unit<FromPlanes<T>>;
    inverse_blocks_from(source_of(c), p, scheme, levels, direct, exec);
    if (!job.off.seen.load()) return;
    // Some coefficient is off unit: the copying way (out is written again in full).
    transform_blocks(p, kernels::Direction::inverse, scheme, levels,
                     hooks(&job, &FromPlanes<T>::feed, nullptr, &FromPlanes<T>::done), exec);
}

template <class T>
void inverse_of_bands(const DecompositionView<T>& d, QuatView<T> out, const Exec& exec,
                      std::vector<std::size_t>& first_doubtful) {
    QuatPlanes<T> p(d.frames, d.joints, rows_unset);  // the bands cover every row
    FromBands<T> job{d, p, out, std::make_unique<FirstRow[]>(std::size_t(d.levels) + 1), interleave_for<T>(exec)};
    job.doubt[0].row = d.coarse.frames;
    for (int j = 1; j <= d.levels; ++j) job.doubt[j].row = d.details[std::size_t(j - 1)].frames;
    transform_blocks(p, kernels::Direction::inverse, d.scheme, d.levels,
                     hooks(&job, &FromBands<T>::feed, nullptr, &FromBands<T>::done), exec);
    first_doubtful.resize(std::size_t(d.levels) + 1);
    for (int j = 0; j <= d.levels; ++j) first_doubtful[std::size_t(j)] = job.doubt[j].row.load();
}

template <class T>
void zero_denoise_of_view(QuatView<const T> q, QuatView<T> out, Scheme scheme, int levels, int zero, const Exec& exec,
                          std::size_t& first_doubtful) {
    QuatPlanes<T> p(q.frames, q.joints, rows_unset);  // every row is fed
    ZeroDenoise<T> job(q, p, out, zero, interleave_for<T>(exec));
    transform_blocks(p, kernels::Direction::round_trip, scheme, levels,
                     hooks(&job, &ZeroDenoise<T>::feed, &ZeroDenoise<T>::details, &ZeroDenoise<T>::done), exec);
    first_doubtful = job.doubt.row.load();
}

template <class T>
std::size_t result_buffer_elements(std::size_t frames, std::size_t joints) noexcept {
    return frames * 4 * padded_lanes(joints, lane_pad<T>);
}

template <class T>
void inverse_of_planes_in_buffer(const QuatPlanes<T>& c, Scheme scheme, int levels, T* buffer, const Exec& exec) {
    PlanesInBuffer<T> job(c, buffer, interleave_for<T>(exec));
    kernels::LevelHooks direct = hooks(&job, nullptr, nullptr, &PlanesInBuffer<T>::done);
    direct.off_unit = &off_unit<PlanesInBuffer<T>>;
    inverse_blocks_from(source_of(c), job.planes(), job.width, scheme, levels, direct, exec);
    if (!job.off.seen.load()) return;
    // Some coefficient is off unit: the copying way (every row of the buffer written again).
    transform_blocks(job.planes(), job.width, kernels::Direction::inverse, scheme, levels,
                     hooks(&job, &PlanesInBuffer<T>::feed, nullptr, &PlanesInBuffer<T>::done), exec);
}

template <class T>
void zero_denoise_in_buffer(QuatView<const T> q, T* buffer, Scheme scheme, int levels, int zero, const Exec& exec,
                            std::size_t& first_doubtful) {
    DenoiseInBuffer<T> job(q, buffer, zero, interleave_for<T>(exec));
    transform_blocks(job.planes(), job.width, kernels::Direction::round_trip, scheme, levels,
                     hooks(&job, &DenoiseInBuffer<T>::feed, &DenoiseInBuffer<T>::details, &DenoiseInBuffer<T>::done), exec);
    first_doubtful = job.doubt.row.load();
}

template <class T>
bool views_overlap(QuatView<const T> a, QuatView<const T> b) noexcept {
    if (a.frames == 0 || a.joints == 0 || b.frames == 0 || b.joints == 0) return false;
    const auto [a0, a1] = extent(a);
    const auto [b0, b1] = extent(b);
    return a0 < b1 && b0 < a1;
}

#define QLIFT_INSTANTIATE(T)                                                                                        \
    template QuatPlanes<T> forward_of_view<T>(QuatView<const T>, Scheme, int, const Exec&, std::size_t&,            \
                                              const DecompositionSpan<T>*, InputWay);                               \
    template void forward_of_view<T>(QuatView<const T>, Scheme, int, const Exec&, std::size_t&, QuatPlanes<T>&,     \
                                     const DecompositionSpan<T>*, InputWay);                                                     \
    template void inverse_of_planes<T>(const QuatPlanes<T>&, Scheme, int, QuatView<T>, const Exec&);                \
    template void inverse_of_bands<T>(const DecompositionView<T>&, QuatView<T>, const Exec&, std::vector<std::size_t>&); \
    template void zero_denoise_of_view<T>(QuatView<const T>, QuatView<T>, Scheme, int, int, const Exec&, std::size_t&); \
    template bool views_overlap<T>(QuatView<const T>, QuatView<const T>) noexcept;                                 \
    template std::size_t result_buffer_elements<T>(std::size_t, std::size_t) noexcept;                            \
    template void inverse_of_planes_in_buffer<T>(const QuatPlanes<T>&, Scheme, int, T*, const Exec&);             \
    template void zero_denoise_in_buffer<T>(QuatView<const T>, T*, Scheme, int, int, const Exec&, std::size_t&);
QLIFT_INSTANTIATE(float)
QLIFT_INSTANTIATE(double)
#undef QLIFT_INSTANTIATE

}  // namespace qlift
