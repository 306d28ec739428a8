#include <sys/mman.h>

#include <algorithm>
#include <array>
#include <cstdlib>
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
    std::array<Block, 4> kept{};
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

void* allocate_array_memory(std::size_t bytes) {
    const std::size_t align = bytes >= large ? huge_page : simd_alignment;
    const std::size_t capacity = round_up(std::max<std::size_t>(bytes, 1), align);
    void* p = std::aligned_alloc(align, capacity);
    if (!p) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
    if (align == huge_page) ::madvise(p, capacity, MADV_HUGEPAGE);
#endif
    return p;
}

void free_array_memory(void* p) noexcept { std::free(p); }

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
