#include <sys/mman.h>

#include <algorithm>
#include <array>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <new>
#include <unordered_map>

#include "engine/transform/planes.hpp"

namespace qlift {
namespace {

constexpr std::size_t huge_page = std::size_t(2) << 20;
constexpr std::size_t large = 8 * huge_page;  // blocks from 16 MiB are huge-page advised and cached

struct Block {
    void* p = nullptr;
    std::size_t bytes = 0;
};

// The kept blocks (at most kept_blocks, default_kept_planes_limit bytes in all); freed at exit. `out`
// holds the capacity of every large block handed out, so that a reused block (up to twice the
// size asked) is accounted at its true size when it comes back.
constexpr std::size_t kept_blocks = 6;
struct Cache {
    std::mutex guard;
    std::array<Block, kept_blocks> kept{};
    std::size_t kept_bytes = 0;
    std::size_t limit = default_kept_planes_limit;
    std::unordered_map<void*, std::size_t> out;
    ~Cache() {
        for (Block& b : kept) std::free(b.p);
    }
};
Cache& cache() {
    static Cache c;
    return c;
}

std::size_t round_up(std::size_t n, std::size_t a) noexcept { return (n + a - 1) / a * a; }

}  // namespace

void* allocate_planes(std::size_t bytes) {
    if (bytes < large) {
        void* p = std::aligned_alloc(simd_alignment, round_up(std::max<std::size_t>(bytes, 1), simd_alignment));
        if (!p) throw std::bad_alloc();
        return p;
    }
    const std::size_t capacity = round_up(bytes, huge_page);
    {
        Cache& c = cache();
        const std::lock_guard<std::mutex> lock(c.guard);
        c.out.reserve(16);  // may throw bad_alloc before anything is taken
        for (Block& b : c.kept)
            if (b.p && b.bytes >= capacity && b.bytes <= 2 * capacity) {
                void* p = b.p;
                c.out.emplace(p, b.bytes);
                c.kept_bytes -= b.bytes;
                b = {};
                return p;
            }
    }
    void* p = std::aligned_alloc(huge_page, capacity);
    if (!p) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
    ::madvise(p, capacity, MADV_HUGEPAGE);  // only advice
#endif
    try {
        Cache& c = cache();
        const std::lock_guard<std::mutex> lock(c.guard);
        c.out.emplace(p, capacity);
    } catch (...) {
        std::free(p);
        throw;
    }
    return p;
}

// A result array is a planes block with its size in a 64-byte header, so that the block
// returns to the cache when numpy frees the array.
void* allocate_result_memory(std::size_t bytes) {
    char* block = static_cast<char*>(allocate_planes(bytes + simd_alignment));
    std::memcpy(block, &bytes, sizeof bytes);
    return block + simd_alignment;
}

void free_result_memory(void* p) noexcept {
    if (!p) return;
    char* block = static_cast<char*>(p) - simd_alignment;
    std::size_t bytes = 0;
    std::memcpy(&bytes, block, sizeof bytes);
    free_planes(block, bytes + simd_alignment);
}

std::size_t release_kept_planes() noexcept {
    std::size_t bytes = 0;
    Cache& c = cache();
    const std::lock_guard<std::mutex> lock(c.guard);
    for (Block& b : c.kept) {
        bytes += b.bytes;
        std::free(b.p);
        b = {};
    }
    c.kept_bytes = 0;
    return bytes;
}

std::size_t set_kept_planes_limit(std::size_t bytes) noexcept {
    Cache& c = cache();
    const std::lock_guard<std::mutex> lock(c.guard);
    const std::size_t old = c.limit;
    c.limit = bytes;
    while (c.kept_bytes > c.limit) {  // the smallest go first
        Block* smallest = nullptr;
        for (Block& b : c.kept)
            if (b.p && (!smallest || b.bytes < smallest->bytes)) smallest = &b;
        c.kept_bytes -= smallest->bytes;
        std::free(smallest->p);
        *smallest = {};
    }
    return old;
}

std::size_t kept_planes_bytes() noexcept {
    Cache& c = cache();
    const std::lock_guard<std::mutex> lock(c.guard);
    return c.kept_bytes;
}

void free_planes(void* p, std::size_t bytes) noexcept {
    if (!p) return;
    if (bytes >= large) {
        Cache& c = cache();
        const std::lock_guard<std::mutex> lock(c.guard);
        Block mine{p, round_up(bytes, huge_page)};
        if (const auto it = c.out.find(p); it != c.out.end()) {
            mine.bytes = it->second;  // its true capacity (a reused block may be larger than asked)
            c.out.erase(it);
        }
        // Kept unless it alone passes the limit; the smallest kept blocks make room for a larger
        // one (large signals' blocks are the ones worth keeping), within kept_blocks and the limit.
        if (mine.bytes > c.limit) {
            std::free(mine.p);
            return;
        }
        for (;;) {
            Block* free_slot = nullptr;
            Block* smallest = nullptr;
            for (Block& b : c.kept) {
                if (!b.p) free_slot = free_slot ? free_slot : &b;
                else if (!smallest || b.bytes < smallest->bytes) smallest = &b;
            }
            if (free_slot && c.kept_bytes + mine.bytes <= c.limit) {
                *free_slot = mine;
                c.kept_bytes += mine.bytes;
                return;
            }
            if (!smallest || smallest->bytes >= mine.bytes) {  // keep what is kept
                std::free(mine.p);
                return;
            }
            c.kept_bytes -= smallest->bytes;
            std::free(smallest->p);
            *smallest = {};
        }
    }
    std::free(p);
}

}  // namespace qlift
