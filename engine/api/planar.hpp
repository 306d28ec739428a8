#pragma once
// qlift's public C++ API for bindings that hand results to another runtime without copies (the
// Python module): a decomposition kept in the engine's own layout, transforms into a result
// buffer that doubles as the engine's scratch, and the memory such buffers come from. A program
// that only transforms arrays needs engine/api/transforms.hpp alone.

#include <cstddef>
#include <memory>
#include <type_traits>

#include "engine/api/transforms.hpp"

namespace qlift {

/// Memory for a large result array (64-byte aligned; from 16 MiB on, advised to use
/// transparent huge pages, and kept for reuse when freed, like the engine's own buffers: a
/// fresh array's page faults and zeroing cost as much as the transform): what the Python
/// module gives numpy for its results. Free with free_array_memory. Throws std::bad_alloc.
void* allocate_array_memory(std::size_t bytes);
void free_array_memory(void* p) noexcept;
/// The default of the most memory the kept blocks may hold together (at most six blocks, each
/// the size of a large signal's planes or result; a block larger than the limit is never kept,
/// and the smallest kept blocks make room for a larger one). What a process keeps between calls
/// is bounded by it. A round trip through a PlanarDecomposition (the Python module's) of a
/// [frames, joints, 4] signal of B bytes uses three large blocks of about B (coefficient planes,
/// their copy the inverse works in, result): past about 170 MB signals pay page faults again
/// unless the limit is raised, and a fresh block's page faults cost as much as the transform.
inline constexpr std::size_t kept_memory_limit = std::size_t(512) << 20;
/// Sets the limit (bytes; 0 keeps nothing), releasing kept blocks beyond it; returns the old one.
std::size_t set_cached_memory_limit(std::size_t bytes) noexcept;
/// Returns the kept blocks to the system; the number of bytes released.
std::size_t release_cached_memory() noexcept;
/// The bytes the kept blocks hold now (<= kept_memory_limit).
std::size_t cached_memory() noexcept;

/// A decomposition kept in the engine's own layout (four planes w, x, y, z; the bands' rows
/// interleaved in place, as the lifting leaves them): decompose_planar() returns it without
/// transposing the bands out, and reconstruct() reads it without transposing them in. Its bands
/// are strided views into that memory: view() read-only, span() writable (after span() has been
/// called, reconstruct() checks every coefficient as for any DecompositionView, and renormalizes
/// a copy; the memory itself is never changed by the library). Copies share the memory; it is
/// freed with the last of them. What the Python module's Decomposition holds.
template <class T>
class PlanarDecomposition {
public:
    struct Memory;  ///< the planes (engine/api/planar.cpp)
    Scheme scheme = Scheme::linear;
    int levels = 0;
    std::size_t frames = 0, joints = 0;

    PlanarDecomposition() = default;
    PlanarDecomposition(Scheme s, int l, std::size_t f, std::size_t j, std::shared_ptr<Memory> m) noexcept
        : scheme(s), levels(l), frames(f), joints(j), memory_(std::move(m)) {}
    /// The bands (coarse, details finest first) as views into the planes.
    DecompositionView<T> view() const;
    /// The same, writable; from now on reconstruct() checks the coefficients.
    DecompositionSpan<T> span();
    /// Whether span() was ever called (on this object or a copy).
    bool edited() const noexcept;
    /// The memory kept alive by this object (for a numpy base object, say).
    const std::shared_ptr<Memory>& memory() const noexcept { return memory_; }

private:
    std::shared_ptr<Memory> memory_;
};

/// decompose() into the engine's layout: the checks of decompose(), then one pass through the
/// input and one through the planes (engine/interleaved/transpose.hpp).
template <class T>
PlanarDecomposition<T> decompose_planar(QuatView<const T> q, const DecomposeOptions& o = {});
/// decompose_planar(q, o) into `into` (a decomposition's memory reused for the next clip of the
/// same shape: no allocation): its planes are overwritten when they have q's frames and joints and
/// nothing else holds them (no copy of `into`, no band view: memory().use_count() == 1), else it
/// gets new ones, as decompose_planar() makes them. Bitwise decompose_planar(q, o). On an
/// exception `into` is left empty.
template <class T>
void decompose_planar_into(QuatView<const T> q, const DecomposeOptions& o, PlanarDecomposition<T>& into);
/// reconstruct() of a planar decomposition into `out` ([d.frames, d.joints, 4], any strides):
/// one pass through the planes and one through `out`; bitwise reconstruct(d.view(), out).
template <class T>
void reconstruct(const PlanarDecomposition<T>& d, QuatView<T> out, const ReconstructOptions& o = {});
template <class T>
    requires(!std::is_const_v<T>)
PlanarDecomposition<T> decompose_planar(QuatView<T> q, const DecomposeOptions& o = {}) {
    return decompose_planar(QuatView<const T>(q), o);
}

/// The elements of a result buffer for reconstruct_in_buffer() and denoise_in_buffer(): at least
/// frames * joints * 4, with room for the engine's planes, which a one-thread transform then keeps
/// in the buffer itself instead of planes of its own (a third less memory traffic).
template <class T>
std::size_t result_buffer_elements(std::size_t frames, std::size_t joints) noexcept;
/// reconstruct(d, out) with out the C-contiguous [d.frames, d.joints, 4] at the start of `buffer`
/// (64-byte aligned, result_buffer_elements(d.frames, d.joints) elements; the rest is scratch):
/// bitwise the same. With o.exec.threads == 1 and d not edited, the inverse runs in the buffer.
template <class T>
void reconstruct_in_buffer(const PlanarDecomposition<T>& d, T* buffer, const ReconstructOptions& o = {});

/// The same into the C-contiguous [frames, joints, 4] at the start of `buffer` (64-byte aligned,
/// result_buffer_elements() elements, not overlapping q): with method zero and o.exec.threads == 1
/// the transform runs in the buffer itself.
template <class T>
void denoise_in_buffer(QuatView<const T> q, T* buffer, const DenoiseOptions& o = {}, DenoiseReport* report = nullptr);

}  // namespace qlift
