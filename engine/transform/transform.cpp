#include "engine/transform/transform.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <utility>
#include <vector>

#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "base/quat.hpp"
#include "engine/transform/frame_pieces.hpp"
#include "engine/parallel/tasks.hpp"
#include "engine/parallel/thread_order.hpp"
#include "kernels/dispatch.hpp"

namespace qlift {

void check_levels(std::size_t frames, int levels) {
    const int allowed = max_levels(frames);
    if (levels < 1 || levels > allowed)
        throw TransformError("cannot decompose " + std::to_string(frames) + " frames into " +
                             std::to_string(levels) + " levels: " +
                             (allowed == 0 ? std::string("a level needs at least 2 frames")
                                           : "allowed 1 to " + std::to_string(allowed) +
                                                 " (each level needs at least 2 samples)"));
}

Band detail_band(std::size_t frames, int level) noexcept {
    return {std::size_t(1) << (level - 1), std::size_t(1) << level, detail_length(frames, level)};
}

Band coarse_band(std::size_t frames, int levels) noexcept {
    return {0, std::size_t(1) << levels, level_length(frames, levels)};
}

namespace {

template <class T>
kernels::PlanesView<T> view(QuatPlanes<T>& q) noexcept {
    return q.view();
}

// How a transform splits the lanes into blocks, each transformed by one task through all levels
// as a wavefront over the frames (kernels/levels.hpp), `window` rows at a time.
//
// Memory: a block is as wide as possible, whole rows when they fit (up to `widest_block` bytes of
// each plane's row): a block walks down its columns, and narrow blocks (256 bytes of a 4 KiB row)
// leave the hardware prefetchers half-used pages, clearly slower than whole rows. The window keeps
// the rows of one step within about half of L2 (1 MiB). Threads: at least one block per thread, a
// multiple of the thread count (TBB halves the range), never narrower than 256 bytes of a row (4
// lines: two tasks sharing each row's line pairs each pull the whole rows through memory). Lanes are
// independent and any window computes the same: every split gives bitwise the same result.
template <class T>
constexpr std::size_t widest_block = 4096 / sizeof(T);  // lanes: 4 KiB of each plane's row
template <class T>
constexpr std::size_t narrowest_block = 4 * lane_pad<T>;  // lanes: 256 bytes

struct Split {
    std::size_t block, blocks, window;
};

template <class T>
Split split_lanes(std::size_t stride, int threads) noexcept {
    const std::size_t pad = lane_pad<T>;
    std::size_t blocks = (stride + widest_block<T> - 1) / widest_block<T>;
    if (threads > 1) blocks = (std::max(blocks, std::size_t(threads)) + threads - 1) / threads * threads;
    std::size_t block = ((stride + blocks - 1) / blocks + pad - 1) / pad * pad;
    block = std::max(block, std::min(stride, narrowest_block<T>));
    blocks = (stride + block - 1) / block;
    const std::size_t rows = (std::size_t(512) << 10) / (block * 4 * sizeof(T));
    return {block, blocks, std::clamp<std::size_t>(rows, 16, 256)};
}

// One arena per thread count, kept for the process: an arena made per call can lose its worker
// on back-to-back calls (one thread's throughput with two asked).
tbb::task_arena& arena_for(int threads) {
    static std::mutex guard;
    static std::map<int, std::unique_ptr<tbb::task_arena>> arenas;
    const std::lock_guard<std::mutex> lock(guard);
    auto& a = arenas[threads];
    if (!a) a = std::make_unique<tbb::task_arena>(threads);
    return *a;
}

// Planes in another layout, as run() sees them (Request::one_block): stride() is the
// lanes, view() the rows' own stride. Always one block: the frame pieces, which offset rows by
// stride(), are never taken for them.
template <class T>
struct ViewedPlanes {
    kernels::PlanesView<T> v;
    std::size_t width;  // the lanes transformed, padding lanes included
    std::size_t frames() const noexcept { return v.frames; }
    std::size_t stride() const noexcept { return width; }
};
template <class T>
kernels::PlanesView<T> view(ViewedPlanes<T>& q) noexcept {
    return q.v;
}

// One block of all lanes (one_block).
template <class T>
Split whole_block(std::size_t stride) noexcept {
    const std::size_t rows = (std::size_t(512) << 10) / (stride * 4 * sizeof(T));
    return {stride, 1, std::clamp<std::size_t>(rows, 16, 256)};
}

// What run() is asked for: which transform, of which planes' rows, with which hooks. Each entry
// point below names the fields it sets; the others keep these defaults (all lanes split among
// threads, rows transformed in place, no hooks).
template <class T>
struct Request {
    kernels::Direction direction;
    Scheme scheme;
    int levels;
    const Exec& exec;
    /// Each lane block's hooks (kernels/views.hpp), their ctx a `const HookBlock*`; none: no hooks.
    const kernels::LevelHooks* per_block = nullptr;
    /// One block of all lanes on the calling thread, no frame pieces (planes in another layout).
    bool one_block = false;
    /// The out-of-place inverse: the coefficients are read from here (direction: inverse).
    const kernels::PlanesView<const T>* coefficients = nullptr;
    /// The forward from an interleaved input: level 1 reads these frames (direction: forward).
    const kernels::InterleavedView<T>* interleaved_input = nullptr;
};

// Every entry point's body: the request's transform of q's rows, in lane blocks (and frame pieces)
// over the threads, each block by one driver call of the kernels.
template <class T, template <class> class Planes>
void run(Planes<T>& q, const Request<T>& request) {
    const kernels::Direction d = request.direction;
    const Scheme scheme = request.scheme;
    const int levels = request.levels;
    const Exec& exec = request.exec;
    const kernels::LevelHooks* per_block = request.per_block;
    const bool one_block = request.one_block;
    const kernels::PlanesView<const T>* source = request.coefficients;
    const kernels::InterleavedView<T>* input = request.interleaved_input;
    check_levels(q.frames(), levels);
    const Arch arch = exec.arch ? *exec.arch : default_arch();
    if (!arch_supported(arch))
        throw TransformError("architecture " + std::string(arch_name(arch)) + " is not supported by this CPU (best: " +
                             std::string(arch_name(best_arch())) + ")");
    const kernels::ArchKernels<T> k = kernels::kernels_for<T>(arch);
    const kernels::PlanesView<T> v = view(q);
    const std::size_t stride = q.stride();
    const int threads = exec.threads > 0 ? exec.threads : tbb::info::default_concurrency();
    // Haar with no more lane blocks than threads (tall, thin shapes such as 64 x 131072, and
    // 1000 x 8192 double on two cores) splits the frames too (below): a task per lane block
    // would be one per thread, and a static split waits for the slower core (the cores of a shared
    // machine need not run at the same speed); several pieces per thread balance themselves.
    const std::size_t period = std::size_t(1) << levels;
    const bool frame_pieces = !one_block && scheme == Scheme::haar && threads > 1 &&
                              split_lanes<T>(stride, 1).blocks <= std::size_t(threads) && q.frames() >= 8 * period;
    // Linear: the same for fewer lane blocks than threads, in pieces with their context
    // (engine/transform/frame_pieces.hpp); not with per-block hooks (a piece's rows are transformed twice).
    const bool plain = !one_block && !per_block && !source && !input;
    const std::size_t linear_pieces = plain && scheme == Scheme::linear && threads > 1 &&
                                              d != kernels::Direction::round_trip &&
                                              split_lanes<T>(stride, 1).blocks < std::size_t(threads)
                                          ? linear_frame_pieces(q.frames(), levels, threads)
                                          : 1;
    if (linear_pieces > 1) {
        const Split whole = split_lanes<T>(stride, 1), zones = split_lanes<T>(stride, threads);
        run_linear_frame_pieces(k, v, d, levels, linear_pieces, threads, whole.block, whole.window, zones.block,
                                zones.window);
        return;
    }
    const Split split = one_block ? whole_block<T>(stride) : split_lanes<T>(stride, frame_pieces ? 1 : threads);
    const std::size_t block = split.block, blocks = split.blocks, window = split.window;
    // One block's driver, with its hooks (transform_blocks) if any.
    auto levels_of = [&](const kernels::PlanesView<T>& part, std::size_t frame0, std::size_t lane0) {
        const std::size_t width = std::min(block, stride - lane0);
        HookBlock b{per_block ? per_block->ctx : nullptr, lane0, width, frame0};
        kernels::LevelHooks h = per_block ? *per_block : kernels::LevelHooks{};
        h.ctx = &b;
        if (source) {  // the out-of-place inverse: the source's rows of the same frames
            const kernels::PlanesView<const T> from = kernels::rows_from(*source, frame0, part.frames);
            return k.inverse_from(from, part, scheme, levels, lane0, width, window, per_block ? &h : nullptr);
        }
        if (input) {  // the forward from an interleaved input: its frames of the same rows
            const kernels::InterleavedView<T> from{input->q + std::ptrdiff_t(frame0) * input->frame_stride,
                                                   input->frame_stride, input->joints};
            return k.forward_from(from, part, scheme, levels, lane0, width, window, per_block ? &h : nullptr);
        }
        if (!per_block) return k.levels(d, part, scheme, levels, lane0, width, window, nullptr);
        k.levels(d, part, scheme, levels, lane0, width, window, &h);
    };
    auto run_blocks = [&](std::size_t b0, std::size_t b1) {
        for (std::size_t b = b0; b < b1; ++b) levels_of(v, 0, b * block);
    };
    // Haar: blocks of 2^levels frames are independent (each level pairs rows within its block),
    // so when there are fewer lane blocks than threads the frames are split too, into pieces of
    // whole 2^levels blocks; the last piece takes the rest, as one transform would. The same
    // arithmetic on the same rows: bitwise the same.
    const std::size_t pieces_per_block =
        frame_pieces ? std::min<std::size_t>(4 * std::size_t(threads), q.frames() / (4 * period)) : 1;
    if (pieces_per_block > 1) {
        const std::size_t piece = (q.frames() / pieces_per_block) / period * period;  // >= 4 periods
        auto run_pieces = [&](std::size_t t0, std::size_t t1) {
            for (std::size_t t = t0; t < t1; ++t) {
                const std::size_t b = t / pieces_per_block, p = t % pieces_per_block;
                const std::size_t f0 = p * piece, f1 = p + 1 == pieces_per_block ? q.frames() : f0 + piece;
                const kernels::PlanesView<T> part = kernels::rows_from(v, f0, f1 - f0);
                levels_of(part, f0, b * block);
            }
        };
        arena_for(threads).execute([&] { parallel_tasks(blocks * pieces_per_block, run_pieces); });
        return;
    }
    if (threads == 1 || blocks == 1) {
        run_blocks(0, blocks);
        return;
    }
    arena_for(threads).execute([&] { parallel_tasks(blocks, run_blocks); });
}

}  // namespace

void run_in_arena(int threads, const std::function<void()>& f) { arena_for(threads).execute(f); }

template <class T>
void forward(QuatPlanes<T>& q, Scheme scheme, int levels, const Exec& exec) {
    run(q, Request<T>{.direction = kernels::Direction::forward, .scheme = scheme, .levels = levels, .exec = exec});
}

template <class T>
void inverse(QuatPlanes<T>& q, Scheme scheme, int levels, const Exec& exec) {
    run(q, Request<T>{.direction = kernels::Direction::inverse, .scheme = scheme, .levels = levels, .exec = exec});
}

template <class T>
void transform_blocks(QuatPlanes<T>& q, kernels::Direction d, Scheme scheme, int levels,
                      const kernels::LevelHooks& per_block, const Exec& exec) {
    run(q, Request<T>{.direction = d, .scheme = scheme, .levels = levels, .exec = exec, .per_block = &per_block});
}

template <class T>
void transform_blocks(const kernels::PlanesView<T>& v, std::size_t width, kernels::Direction d, Scheme scheme, int levels,
                      const kernels::LevelHooks& per_block, const Exec& exec) {
    ViewedPlanes<T> q{v, width};
    run(q, Request<T>{
               .direction = d, .scheme = scheme, .levels = levels, .exec = exec, .per_block = &per_block, .one_block = true});
}

template <class T>
void inverse_blocks_from(const kernels::PlanesView<const T>& source, QuatPlanes<T>& q, Scheme scheme, int levels,
                         const kernels::LevelHooks& per_block, const Exec& exec) {
    run(q, Request<T>{.direction = kernels::Direction::inverse,
                      .scheme = scheme,
                      .levels = levels,
                      .exec = exec,
                      .per_block = &per_block,
                      .coefficients = &source});
}

template <class T>
void inverse_blocks_from(const kernels::PlanesView<const T>& source, const kernels::PlanesView<T>& v, std::size_t width,
                         Scheme scheme, int levels, const kernels::LevelHooks& per_block, const Exec& exec) {
    ViewedPlanes<T> q{v, width};
    run(q, Request<T>{.direction = kernels::Direction::inverse,
                      .scheme = scheme,
                      .levels = levels,
                      .exec = exec,
                      .per_block = &per_block,
                      .one_block = true,
                      .coefficients = &source});
}

template <class T>
void forward_blocks_from(const kernels::InterleavedView<T>& input, QuatPlanes<T>& q, Scheme scheme, int levels,
                         const kernels::LevelHooks& per_block, const Exec& exec) {
    run(q, Request<T>{.direction = kernels::Direction::forward,
                      .scheme = scheme,
                      .levels = levels,
                      .exec = exec,
                      .per_block = &per_block,
                      .interleaved_input = &input});
}

template <class T>
void renormalize(QuatPlanes<T>& q) noexcept {
    renormalize_rows(q, 0, q.frames());
}

template <class T>
void renormalize_rows(QuatPlanes<T>& q, std::size_t first, std::size_t last) noexcept {
    const kernels::Row<T> r = q.row(first);
    renormalize_span(r.w, r.x, r.y, r.z, (last - first) * q.stride());
}

template <class T>
void renormalize_span(T* w, T* x, T* y, T* z, std::size_t n) noexcept {
    constexpr T unit_to_rounding = 64 * std::numeric_limits<T>::epsilon();
    for (std::size_t i = 0; i < n; ++i) {
        const Quat<T> p{w[i], x[i], y[i], z[i]};
        if (std::abs(norm2(p) - T(1)) <= unit_to_rounding) continue;
        const Quat<T> u = normalize(p);
        w[i] = u.w, x[i] = u.x, y[i] = u.y, z[i] = u.z;
    }
}

template <class T>
void reset_details(QuatPlanes<T>& q, int zero) {
    for (int j = 1; j <= zero; ++j) {
        const Band b = detail_band(q.frames(), j);
        for (std::size_t k = 0; k < b.count; ++k) {
            const std::size_t r = b.first + k * b.step;
            for (std::size_t p = 0; p < 4; ++p) {
                T* row = q.plane(p) + r * q.stride();
                std::fill(row, row + q.stride(), p == 0 ? T(1) : T(0));
            }
        }
    }
}

template <class T>
void denoise(QuatPlanes<T>& q, Scheme scheme, int levels, int zero, const Exec& exec) {
    check_levels(q.frames(), levels);
    if (zero < 0 || zero > levels)
        throw TransformError("cannot reset the details of " + std::to_string(zero) + " levels of a " +
                             std::to_string(levels) + "-level decomposition (allowed 0 to " +
                             std::to_string(levels) + ")");
    forward(q, scheme, levels, exec);
    reset_details(q, zero);
    inverse(q, scheme, levels, exec);
}

void check_gains(const std::vector<double>& gains, int levels, const std::string& where) {
    for (std::size_t j = 0; j < gains.size(); ++j) {
        if (!(gains[j] >= 0) || !std::isfinite(gains[j])) {
            char g[32];
            std::snprintf(g, sizeof g, "%g", gains[j]);
            throw OptionError(Option::gains, "level " + std::to_string(j + 1) + " = " + g, "must be a finite number >= 0",
                              where);
        }
        if (levels > 0 && int(j) >= levels && gains[j] != 1)
            throw OptionError(Option::gains, "level " + std::to_string(j + 1),
                              Phrase("must be between 1 and ").add(Option::levels).add(" " + std::to_string(levels)), where);
    }
}

void check_coarse_gain(double gain) {
    if (gain >= 0 && std::isfinite(gain)) return;
    char g[32];
    std::snprintf(g, sizeof g, "%g", gain);
    throw OptionError(Option::coarse_gain, g, "must be a finite number >= 0");
}

template <class T>
std::size_t scale_details(QuatPlanes<T>& q, const LevelGains<T>& gains, const Exec& exec,
                          const std::vector<std::pair<std::size_t, std::size_t>>* counted) {
    const kernels::ArchKernels<T> k = kernels::kernels_for<T>(exec.arch.value_or(default_arch()));
    const std::size_t stride = q.stride();
    // The rows to visit, in order; a level of gains 1 only is skipped.
    struct Visit {
        int level;
        std::size_t row;
        bool counted;
    };
    std::vector<Visit> rows;
    for (int j = 1; j <= int(gains.frames()); ++j) {
        const T* g = gains.plane(0) + std::size_t(j - 1) * gains.stride();
        if (std::all_of(g, g + stride, [](T v) { return v == T(1); })) continue;
        const Band b = detail_band(q.frames(), j);
        for (std::size_t i = 0; i < b.count; ++i) {
            const bool c = !counted || (i >= (*counted)[std::size_t(j - 1)].first && i < (*counted)[std::size_t(j - 1)].second);
            rows.push_back({j, b.first + i * b.step, c});
        }
    }
    // Rows are independent: any split gives bitwise the same rows, and the clamped counts are
    // whole numbers summed per task, then in task order.
    auto visit = [&](std::size_t r0, std::size_t r1) {
        std::size_t clamped = 0;
        for (std::size_t i = r0; i < r1; ++i) {
            const std::size_t c =
                k.gain(q.row(rows[i].row), gains.plane(0) + std::size_t(rows[i].level - 1) * gains.stride(), stride);
            if (rows[i].counted) clamped += c;
        }
        return clamped;
    };
    const int threads = exec.threads > 0 ? exec.threads : tbb::info::default_concurrency();
    constexpr std::size_t rows_per_task = 64;
    const std::size_t tasks = (rows.size() + rows_per_task - 1) / rows_per_task;
    if (threads <= 1 || tasks <= 1) return visit(0, rows.size());
    std::vector<std::size_t> counts(tasks, 0);
    run_in_arena(threads, [&] {
        parallel_tasks(tasks, [&](std::size_t t0, std::size_t t1) {
            for (std::size_t t = t0; t < t1; ++t)
                counts[t] = visit(t * rows_per_task, std::min(rows.size(), (t + 1) * rows_per_task));
        });
    });
    std::size_t total = 0;
    for (std::size_t c : counts) total += c;
    return total;
}

namespace {

// edit()'s details hook: each detail, once final in the forward and before the inverse reads it,
// scaled by its lane's gain of its level (the row kernel over the lane block's lanes), the clamps
// of the counted band indices summed (whole numbers: the same total in any order).
template <class T>
struct GainHook {
    kernels::ArchKernels<T> k;
    QuatPlanes<T>* q;
    const LevelGains<T>* gains;
    const std::vector<std::pair<std::size_t, std::size_t>>* counted;
    std::vector<char> active;  // per level: some gain is not 1
    std::atomic<std::size_t> clamped{0};

    static void details(void* c, int level, std::size_t d0, std::size_t d1) noexcept {
        const HookBlock& b = *static_cast<const HookBlock*>(c);
        GainHook& h = *static_cast<GainHook*>(b.ctx);
        if (std::size_t(level) > h.active.size() || !h.active[std::size_t(level - 1)]) return;
        const T* g = h.gains->plane(0) + std::size_t(level - 1) * h.gains->stride() + b.lane0;
        std::size_t n = 0;
        for (std::size_t i = d0; i < d1; ++i) {
            const std::size_t row = b.frame0 + ((2 * i + 1) << (level - 1)), index = (b.frame0 >> level) + i;
            const std::size_t c = h.k.gain(h.q->row(row, b.lane0), g, b.width);
            if (!h.counted || (index >= (*h.counted)[std::size_t(level - 1)].first &&
                               index < (*h.counted)[std::size_t(level - 1)].second))
                n += c;
        }
        if (n) h.clamped.fetch_add(n, std::memory_order_relaxed);
    }
};

}  // namespace

template <class T>
std::size_t edit(QuatPlanes<T>& q, Scheme scheme, int levels, const LevelGains<T>& gains, const Exec& exec,
                 const std::vector<std::pair<std::size_t, std::size_t>>* counted, const CoarseGains* coarse,
                 const std::pair<std::size_t, std::size_t>* coarse_counted) {
    check_levels(q.frames(), levels);
    if (int(gains.frames()) > levels)
        throw TransformError("cannot scale the details of level " + std::to_string(gains.frames()) + " of a " +
                             std::to_string(levels) + "-level decomposition");
    if (coarse && std::any_of(coarse->gain.begin(), coarse->gain.end(), [](double g) { return g != 1; })) {
        // The coarse band is final only when the forward is done: the three steps (the details
        // bitwise as the wavefront scales them).
        forward(q, scheme, levels, exec);
        std::size_t clamped = scale_details(q, gains, exec, counted);
        clamped += scale_coarse(q, levels, *coarse, coarse_counted ? *coarse_counted : std::pair<std::size_t, std::size_t>{0, std::size_t(-1)});
        inverse(q, scheme, levels, exec);
        return clamped;
    }
    // One wavefront: forward, the gains in the details hook while the rows are in cache, inverse
    // (bitwise forward, scale_details, inverse: tests/engine/test_edit.cpp).
    GainHook<T> h;
    h.k = kernels::kernels_for<T>(exec.arch.value_or(default_arch()));
    h.q = &q, h.gains = &gains, h.counted = counted;
    for (std::size_t j = 0; j < gains.frames(); ++j) {
        const T* g = gains.plane(0) + j * gains.stride();
        h.active.push_back(!std::all_of(g, g + gains.stride(), [](T v) { return v == T(1); }));
    }
    kernels::LevelHooks hooks;
    hooks.ctx = &h;
    hooks.details = &GainHook<T>::details;
    transform_blocks(q, kernels::Direction::round_trip, scheme, levels, hooks, exec);
    return h.clamped.load();
}

#define QLIFT_INSTANTIATE(T)                                   \
    template void forward<T>(QuatPlanes<T>&, Scheme, int, const Exec&); \
    template void inverse<T>(QuatPlanes<T>&, Scheme, int, const Exec&); \
    template void reset_details<T>(QuatPlanes<T>&, int);       \
    template void renormalize<T>(QuatPlanes<T>&) noexcept;     \
    template void renormalize_rows<T>(QuatPlanes<T>&, std::size_t, std::size_t) noexcept; \
    template void renormalize_span<T>(T*, T*, T*, T*, std::size_t) noexcept; \
    template void transform_blocks<T>(QuatPlanes<T>&, kernels::Direction, Scheme, int, const kernels::LevelHooks&, const Exec&); \
    template void transform_blocks<T>(const kernels::PlanesView<T>&, std::size_t, kernels::Direction, Scheme, int, \
                                      const kernels::LevelHooks&, const Exec&);                                  \
    template void denoise<T>(QuatPlanes<T>&, Scheme, int, int, const Exec&);                                       \
    template std::size_t scale_details<T>(QuatPlanes<T>&, const LevelGains<T>&, const Exec&,                       \
                                          const std::vector<std::pair<std::size_t, std::size_t>>*);                      \
    template std::size_t edit<T>(QuatPlanes<T>&, Scheme, int, const LevelGains<T>&, const Exec&,                   \
                                 const std::vector<std::pair<std::size_t, std::size_t>>*, const CoarseGains*,        \
                                 const std::pair<std::size_t, std::size_t>*);                                         \
    template void inverse_blocks_from<T>(const kernels::PlanesView<const T>&, QuatPlanes<T>&, Scheme, int,          \
                                         const kernels::LevelHooks&, const Exec&);                                  \
    template void inverse_blocks_from<T>(const kernels::PlanesView<const T>&, const kernels::PlanesView<T>&,        \
                                         std::size_t, Scheme, int, const kernels::LevelHooks&, const Exec&); \
    template void forward_blocks_from<T>(const kernels::InterleavedView<T>&, QuatPlanes<T>&, Scheme, int,           \
                                         const kernels::LevelHooks&, const Exec&);
QLIFT_INSTANTIATE(float)
QLIFT_INSTANTIATE(double)
#undef QLIFT_INSTANTIATE

}  // namespace qlift
