#include "engine/transform/frame_pieces.hpp"

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <new>
#include <utility>
#include <vector>

#include "engine/transform/frame_blocks.hpp"
#include "engine/parallel/tasks.hpp"
#include "engine/transform/planes.hpp"
#include "engine/transform/transform.hpp"

namespace qlift {

namespace {
// The reach of the linear scheme's artificial ends: block_context() proves that a coefficient
// depends on samples less than 2^(levels+1) frames away, forward and inverse, and takes twice that
// for room; tests/engine/test_frame_blocks.cpp measures 2^(levels+1) as the least exact context (levels 1 to
// 6), and tests/kernels/test_kernels.cpp holds the pieces to one thread's bits. Half of block_context():
// each inner boundary costs 4 of them in extra rows, 1/16 of 1,000 x 8,192 at 6 levels.
std::size_t piece_context(int levels) noexcept { return block_context(Scheme::linear, levels) / 2; }
}  // namespace

std::size_t linear_frame_pieces(std::size_t frames, int levels, int threads) noexcept {
    const std::size_t context = piece_context(levels);
    std::size_t pieces = threads > 1 ? std::size_t(threads) : 1;
    // Pieces of at least 16C frames: the zones' rows (4C per inner boundary), extra work and
    // extra memory, stay within a quarter of the signal's.
    while (pieces > 1 && frames / pieces < 16 * context) --pieces;
    return pieces;
}

namespace {

template <class T>
kernels::PlanesView<T> rows_of(const kernels::PlanesView<T>& v, std::size_t first, std::size_t count) noexcept {
    return kernels::rows_from(v, first, count);
}

// The zones' memory, kept for the next call: a fresh block of a few MiB is page-faulted in on
// every call (glibc maps it anew), which costs more than the zones' transform. One block is kept
// (the largest returned), freed at exit.
struct KeptZoneMemory {
    std::mutex guard;
    void* p = nullptr;
    std::size_t bytes = 0;
    ~KeptZoneMemory() { std::free(p); }
};
KeptZoneMemory& kept_zone_memory() {
    static KeptZoneMemory k;
    return k;
}
struct ZoneMemory {
    void* p = nullptr;
    std::size_t bytes = 0;
    explicit ZoneMemory(std::size_t want) {
        KeptZoneMemory& k = kept_zone_memory();
        {
            const std::lock_guard<std::mutex> lock(k.guard);
            if (k.p && k.bytes >= want) {
                p = k.p, bytes = k.bytes, k.p = nullptr, k.bytes = 0;
                return;
            }
        }
        bytes = (want + simd_alignment - 1) / simd_alignment * simd_alignment;
        p = std::aligned_alloc(simd_alignment, bytes);
        if (!p) throw std::bad_alloc();
    }
    ~ZoneMemory() {
        KeptZoneMemory& k = kept_zone_memory();
        const std::lock_guard<std::mutex> lock(k.guard);
        if (bytes > k.bytes) std::swap(p, k.p), std::swap(bytes, k.bytes);
        std::free(p);
    }
    ZoneMemory(const ZoneMemory&) = delete;
    ZoneMemory& operator=(const ZoneMemory&) = delete;
};

// Lanes [lane0, lane0 + lanes) of `count` rows from row `from` of src to lanes [to_lane, to_lane + lanes)
// of row `to` of dst (each view with its own stride).
template <class T>
void copy_rows(const kernels::PlanesView<T>& src, std::size_t from, std::size_t lane0, const kernels::PlanesView<T>& dst,
               std::size_t to, std::size_t to_lane, std::size_t count, std::size_t lanes) noexcept {
    for (std::size_t p = 0; p < 4; ++p)
        for (std::size_t r = 0; r < count; ++r)
            std::memcpy(dst.plane[p] + (to + r) * dst.stride + to_lane, src.plane[p] + (from + r) * src.stride + lane0,
                        lanes * sizeof(T));
}

}  // namespace

template <class T>
void run_linear_frame_pieces(const kernels::ArchKernels<T>& k, const kernels::PlanesView<T>& v, kernels::Direction d,
                             int levels, std::size_t pieces, int threads, std::size_t piece_block,
                             std::size_t piece_window, std::size_t zone_block, std::size_t zone_window,
                             ZoneOrder order) {
    const std::size_t period = std::size_t(1) << levels, context = piece_context(levels);
    const std::size_t zone_rows = 4 * context, half = 2 * context;
    const std::size_t piece_blocks = (v.stride + piece_block - 1) / piece_block;
    // Zones in the pieces' tasks (below) when each piece is one task of whole rows; a zone is then
    // one block of whole rows too, its piece's window.
    const bool in_tasks = order == ZoneOrder::in_tasks && piece_blocks == 1;
    if (in_tasks) zone_block = v.stride, zone_window = piece_window;
    // Piece p is frames [bound[p], bound[p + 1]), every inner bound a multiple of 2^levels. With the
    // zones in the tasks, piece p < pieces - 1 also transforms zone p (4C rows, as many as 4C rows
    // of a piece cost), so it is 4C frames shorter than the last, which has none: the same work per
    // task, (frames + (pieces - 1) 4C) / pieces.
    std::vector<std::size_t> bound(pieces + 1);
    const std::size_t extra = in_tasks ? zone_rows : 0;
    const std::size_t share = (v.frames + (pieces - 1) * extra) / pieces;
    for (std::size_t p = 0; p < pieces; ++p) bound[p] = (p * share - (p > 0 ? p * extra : 0)) / period * period;
    bound[pieces] = v.frames;
    // Zone i: rows [bound[i + 1] - 2C, bound[i + 1] + 2C) of the signal, as it was before step 1,
    // one buffer per zone lane block (zone_block lanes wide, its own rows' stride): a block's rows are
    // then whole rows of its buffer, which its transform walks as it walks a piece's (lane blocks
    // inside the signal's rows, half rows each, take as long on two threads as the whole zone on
    // one). (Every row of every zone is copied in by step 1 before it is read.)
    const std::size_t zone_blocks = (v.stride + zone_block - 1) / zone_block;
    const std::size_t block_elems = zone_rows * zone_block;  // per plane
    const ZoneMemory memory(4 * block_elems * zone_blocks * (pieces - 1) * sizeof(T));
    // zone(i, b): zone i's lane block b, lanes [b zone_block, b zone_block + its width) of the signal.
    auto zone = [&](std::size_t i, std::size_t b) {
        T* z = static_cast<T*>(memory.p) + 4 * block_elems * (i * zone_blocks + b);
        return kernels::PlanesView<T>{{z, z + block_elems, z + 2 * block_elems, z + 3 * block_elems}, zone_block, zone_rows};
    };
    auto zone_width = [&](std::size_t b) { return std::min(zone_block, v.stride - b * zone_block); };
    // Lanes [lane0, lane0 + lanes) of `count` signal rows from `from` into zone i's rows from `to`.
    auto copy_in = [&](std::size_t i, std::size_t from, std::size_t to, std::size_t count, std::size_t lane0,
                       std::size_t lanes) {
        for (std::size_t b = lane0 / zone_block; b < zone_blocks && b * zone_block < lane0 + lanes; ++b) {
            const std::size_t l0 = std::max(lane0, b * zone_block), l1 = std::min(lane0 + lanes, b * zone_block + zone_width(b));
            copy_rows(v, from, l0, zone(i, b), to, l0 - b * zone_block, count, l1 - l0);
        }
    };
    auto transform_zone = [&](std::size_t i, std::size_t b) {
        k.levels(d, zone(i, b), Scheme::linear, levels, 0, zone_width(b), zone_window, nullptr);
    };
    // Zone i's exact rows into the signal: the lower half [b - C, b) (piece i's rows), the upper
    // half [b, b + C) (piece i + 1's), each only once its piece is transformed.
    auto copy_out = [&](std::size_t i, std::size_t b, bool lower) {
        copy_rows(zone(i, b), lower ? context : half, 0, v, bound[i + 1] - (lower ? context : 0), b * zone_block, context,
                  zone_width(b));
    };
    // With the zones in the tasks (no task waits for another: oneTBB may run them in any order, on
    // any thread): task p saves its rows into its zones (the lower half of zone p, the upper half of
    // zone p - 1, then says so: saved[p - 1]) and transforms its piece; then, if zone p's upper half
    // is saved, it transforms zone p and writes the zone's lower half into its own rows (done[p]),
    // and, if zone p - 1 is done, that zone's upper half into its own rows (out[p - 1]). What no
    // task could do is done after them.
    std::vector<std::atomic<bool>> saved(pieces), done(pieces), out(pieces);  // all false
    auto run_pieces = [&](std::size_t t0, std::size_t t1) {
        for (std::size_t t = t0; t < t1; ++t) {
            const std::size_t p = t / piece_blocks, lane0 = t % piece_blocks * piece_block;
            const std::size_t lanes = std::min(piece_block, v.stride - lane0);
            if (p > 0) copy_in(p - 1, bound[p], half, half, lane0, lanes);
            if (p + 1 < pieces) copy_in(p, bound[p + 1] - half, 0, half, lane0, lanes);
            if (in_tasks && p > 0) saved[p - 1].store(true, std::memory_order_release);
            k.levels(d, rows_of(v, bound[p], bound[p + 1] - bound[p]), Scheme::linear, levels, lane0, lanes,
                     piece_window, nullptr);
            if (!in_tasks) continue;
            if (p + 1 < pieces && saved[p].load(std::memory_order_acquire)) {
                transform_zone(p, 0);
                copy_out(p, 0, true);
                done[p].store(true, std::memory_order_release);
            }
            if (p > 0 && done[p - 1].load(std::memory_order_acquire)) {
                copy_out(p - 1, 0, false);
                out[p - 1].store(true, std::memory_order_relaxed);
            }
        }
    };
    auto run_zones = [&](std::size_t t0, std::size_t t1) {
        for (std::size_t t = t0; t < t1; ++t) {
            const std::size_t i = t / zone_blocks, b = t % zone_blocks;
            if (!done[i].load(std::memory_order_relaxed)) {
                transform_zone(i, b);
                copy_out(i, b, true);
                copy_out(i, b, false);
            } else if (!out[i].load(std::memory_order_relaxed)) {
                copy_out(i, b, false);
            }
        }
    };
    run_in_arena(threads, [&] {
        parallel_tasks(pieces * piece_blocks, run_pieces);
        parallel_tasks((pieces - 1) * zone_blocks, run_zones);
    });
}

template void run_linear_frame_pieces<float>(const kernels::ArchKernels<float>&, const kernels::PlanesView<float>&,
                                             kernels::Direction, int, std::size_t, int, std::size_t, std::size_t,
                                             std::size_t, std::size_t, ZoneOrder);
template void run_linear_frame_pieces<double>(const kernels::ArchKernels<double>&, const kernels::PlanesView<double>&,
                                              kernels::Direction, int, std::size_t, int, std::size_t, std::size_t,
                                              std::size_t, std::size_t, ZoneOrder);

}  // namespace qlift
