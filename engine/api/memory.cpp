// The public API's result memory (engine/api/qlift.hpp): the engine's kept planes blocks
// (engine/transform/planes.hpp), so that an array numpy frees returns to them.
#include "engine/api/qlift.hpp"
#include "engine/transform/planes.hpp"

namespace qlift {

static_assert(kept_memory_limit == default_kept_planes_limit);

void* allocate_array_memory(std::size_t bytes) { return allocate_result_memory(bytes); }
void free_array_memory(void* p) noexcept { free_result_memory(p); }
std::size_t set_cached_memory_limit(std::size_t bytes) noexcept { return set_kept_planes_limit(bytes); }
std::size_t release_cached_memory() noexcept { return release_kept_planes(); }
std::size_t cached_memory() noexcept { return kept_planes_bytes(); }

}  // namespace qlift
