#include <sys/mman.h>

#include <algorithm>
#include <array>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <new>

#include "engine/planes.hpp"
#include "engine/qlift.hpp"

namespace qlift {
namespace {

constexpr std::size_t huge_page = std::size_t(2) << 20;
constexpr std::size_t large = 8 * huge_page;  // blocks from 16 MiB are huge-page advised and cached

struct Block {
    void* p = nullptr;
    std::size_t bytes = 0;
};

// The kept blocks; freed at exit.
struct Cache {
    std::mutex guard;
    std::array<Block, 6> kept{};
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
        for (Block& b : c.kept)
            if (b.p && b.bytes >= capacity && b.bytes <= 2 * capacity) {
                void* p = b.p;
                b = {};
                return p;
            }
    }
    void* p = std::aligned_alloc(huge_page, capacity);
    if (!p) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
    ::madvise(p, capacity, MADV_HUGEPAGE);  // only advice
#endif
    return p;
}

// A result array is a planes block with its size in a 64-byte header, so that the block
// returns to the cache when numpy frees the array.
void* allocate_array_memory(std::size_t bytes) {
    char* block = static_cast<char*>(allocate_planes(bytes + simd_alignment));
    std::memcpy(block, &bytes, sizeof bytes);
    return block + simd_alignment;
}

void free_array_memory(void* p) noexcept {
    if (!p) return;
    char* block = static_cast<char*>(p) - simd_alignment;
    std::size_t bytes = 0;
    std::memcpy(&bytes, block, sizeof bytes);
    free_planes(block, bytes + simd_alignment);
}

std::size_t release_cached_memory() noexcept {
    std::size_t bytes = 0;
    Cache& c = cache();
    const std::lock_guard<std::mutex> lock(c.guard);
    for (Block& b : c.kept) {
        bytes += b.bytes;
        std::free(b.p);
        b = {};
    }
    return bytes;
}

void free_planes(void* p, std::size_t bytes) noexcept {
    if (!p) return;
    if (bytes >= large) {
        // Kept with the capacity it was allocated with at least (a reused block may be larger).
        Block mine{p, round_up(bytes, huge_page)};
        Cache& c = cache();
        const std::lock_guard<std::mutex> lock(c.guard);
        for (Block& b : c.kept)
            if (!b.p) {
                b = mine;
                return;
            }
        // Full: keep the larger blocks.
        Block* smallest = &c.kept[0];
        for (Block& b : c.kept)
            if (b.bytes < smallest->bytes) smallest = &b;
        if (smallest->bytes < mine.bytes) std::swap(*smallest, mine);
        std::free(mine.p);
        return;
    }
    std::free(p);
}

}  // namespace qlift
