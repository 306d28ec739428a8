#pragma once
// Structure-of-arrays storage for a set of quaternion signals.
//
// Class invariant: four planes (w, x, y, z), each `frames` rows of `stride()` elements; row r
// of a plane holds lane 0 .. lanes-1 contiguously (a lane is one joint of one clip), padded
// to a multiple of `lane_pad<T>` with identity quaternions so that every SIMD width up to
// 64 bytes sees whole, finite rows. Every row starts on a 64-byte boundary.
//
// Names, here and in every engine folder: `lanes` (QuatPlanes::lanes(), the denoiser's and the
// jobs' `lanes`) counts the signals, never the padding; the padding lanes are those from
// lanes() to stride(), and a count that includes them is `stride` or a lane block's width
// (engine/transform/transform.hpp, which names lane blocks and frame pieces;
// engine/transform/frame_blocks.hpp names frame blocks).

#include <algorithm>
#include <cstddef>
#include <cstdlib>
#include <memory>
#include <new>
#include <span>

#include "engine/parallel/exec.hpp"  // default_arch
#include "kernels/interleave.hpp"
#include "kernels/views.hpp"

namespace qlift {

/// The planes' memory (engine/transform/planes_memory.cpp): 64-byte aligned; throws std::bad_alloc.
/// Large blocks are placed on 2 MiB boundaries and advised to use transparent huge pages, and
/// the last six large blocks freed (planes, or result arrays: allocate_array_memory) are kept for the next planes of about their size: a fresh
/// block's page faults and the kernel's zeroing cost as much as the transform itself, and
/// serialize two threads' calls in the kernel's memory management. At most six blocks are held,
/// freed at exit.
void* allocate_planes(std::size_t bytes);
void free_planes(void* p, std::size_t bytes) noexcept;

/// The kept blocks' default limit, bytes (the public API's kept_memory_limit).
inline constexpr std::size_t default_kept_planes_limit = std::size_t(512) << 20;
/// A result array's memory: a planes block with its size in a 64-byte header, so that the block
/// returns to the kept blocks when it is freed (the public allocate_array_memory).
void* allocate_result_memory(std::size_t bytes);
void free_result_memory(void* p) noexcept;
/// Returns the kept blocks to the system; the bytes released.
std::size_t release_kept_planes() noexcept;
/// Sets the kept blocks' limit (0 keeps nothing), releasing blocks beyond it; the old limit.
std::size_t set_kept_planes_limit(std::size_t bytes) noexcept;
/// The bytes the kept blocks hold now.
std::size_t kept_planes_bytes() noexcept;

inline constexpr std::size_t simd_alignment = 64;  // widest vector register (AVX-512), bytes
template <class T>
inline constexpr std::size_t lane_pad = simd_alignment / sizeof(T);

/// QuatPlanes(frames, lanes, rows_unset): the caller writes every lane of every row itself.
struct RowsUnset {};
inline constexpr RowsUnset rows_unset{};
/// QuatPlanes(frames, lanes, padding_unset): the caller writes the padding lanes too (e.g. as it
/// writes each row, while it is in cache: the padding's own pass touches a line of every row).
struct PaddingUnset {};
inline constexpr PaddingUnset padding_unset{};

template <class T>
class QuatPlanes {
public:
    QuatPlanes() = default;
    /// Only the padding lanes [lanes, stride()) are set (to the identity); lanes [0, lanes) of
    /// every row are left for the caller to write (one pass over the memory fewer).
    QuatPlanes(std::size_t frames, std::size_t lanes, RowsUnset)
        : frames_(frames), lanes_(lanes), stride_(padded_stride(lanes)), data_(allocate(4 * frames_ * stride_)) {
        for (std::size_t p = 0; p < 4; ++p) {
            T* base = plane(p);
            const T fill = p == 0 ? T(1) : T(0);
            for (std::size_t f = 0; f < frames_; ++f) std::fill(base + f * stride_ + lanes_, base + (f + 1) * stride_, fill);
        }
    }
    QuatPlanes(std::size_t frames, std::size_t lanes, PaddingUnset)
        : frames_(frames), lanes_(lanes), stride_(padded_stride(lanes)), data_(allocate(4 * frames_ * stride_)) {}
    QuatPlanes(std::size_t frames, std::size_t lanes)
        : frames_(frames), lanes_(lanes), stride_(padded_stride(lanes)), data_(allocate(4 * frames_ * stride_)) {
        for (std::size_t p = 0; p < 4; ++p) {
            T* base = plane(p);
            const T fill = p == 0 ? T(1) : T(0);
            for (std::size_t i = 0; i < frames_ * stride_; ++i) base[i] = fill;
        }
    }

    /// From interleaved [frames, lanes, 4] (w, x, y, z), by the kernels' rows (kernels/interleave.hpp).
    static QuatPlanes from_interleaved(const T* src, std::size_t frames, std::size_t lanes) {
        QuatPlanes q(frames, lanes, rows_unset);  // every row is written below
        q.scatter_rows(0, 1, frames, src);
        return q;
    }
    /// To interleaved [frames, lanes, 4] (w, x, y, z); `dst` holds frames * lanes * 4.
    void to_interleaved(T* dst) const { gather_rows(0, 1, frames_, dst); }
    /// Rows first, first + step, ..., (count of them) to interleaved [count, lanes, 4].
    void gather_rows(std::size_t first, std::size_t step, std::size_t count, T* dst) const {
        const kernels::InterleaveKernels<T> k = kernels::interleave_kernels_for<T>(default_arch());
        for (std::size_t i = 0; i < count; ++i) k.store(row(first + i * step), dst + i * lanes_ * 4, lanes_);
    }
    /// The inverse of gather_rows.
    void scatter_rows(std::size_t first, std::size_t step, std::size_t count, const T* src) {
        const kernels::InterleaveKernels<T> k = kernels::interleave_kernels_for<T>(default_arch());
        for (std::size_t i = 0; i < count; ++i) (void)k.load(src + i * lanes_ * 4, row(first + i * step), lanes_, T(1));
    }

    std::size_t frames() const noexcept { return frames_; }
    std::size_t lanes() const noexcept { return lanes_; }
    /// Elements from one row to the next in a plane (lanes rounded up to lane_pad<T>).
    std::size_t stride() const noexcept { return stride_; }

    /// Plane p: 0 = w, 1 = x, 2 = y, 3 = z.
    T* plane(std::size_t p) noexcept { return data_.get() + p * frames_ * stride_; }
    const T* plane(std::size_t p) const noexcept { return data_.get() + p * frames_ * stride_; }

    /// Row r of the four planes from lane `lane0` (kernels/views.hpp, row_at).
    kernels::Row<T> row(std::size_t r, std::size_t lane0 = 0) noexcept {
        T* const p[4] = {plane(0), plane(1), plane(2), plane(3)};
        return kernels::row_at(p, stride_, r, lane0);
    }
    kernels::Row<const T> row(std::size_t r, std::size_t lane0 = 0) const noexcept {
        const T* const p[4] = {plane(0), plane(1), plane(2), plane(3)};
        return kernels::row_at(p, stride_, r, lane0);
    }
    /// Every row, as the kernels see the planes.
    kernels::PlanesView<T> view() noexcept { return {{plane(0), plane(1), plane(2), plane(3)}, stride_, frames_}; }

    QuatPlanes clone() const {
        QuatPlanes q(frames_, lanes_);
        std::copy(data_.get(), data_.get() + 4 * frames_ * stride_, q.data_.get());
        return q;
    }

private:
    // Lanes rounded up to lane_pad<T>, plus one more pad when a row would be a multiple of 4 KiB:
    // rows 64 KiB apart (16384 float lanes) all fall into the same cache sets, and a lane block
    // walking down them runs no faster on two threads than on one.
    static std::size_t padded_stride(std::size_t lanes) noexcept {
        std::size_t s = (lanes + lane_pad<T> - 1) / lane_pad<T> * lane_pad<T>;
        if (s * sizeof(T) % 4096 == 0) s += lane_pad<T>;
        return s;
    }

    struct Free {
        std::size_t bytes = 0;
        void operator()(T* p) const noexcept { free_planes(p, bytes); }
    };
    static std::unique_ptr<T[], Free> allocate(std::size_t n) {
        const std::size_t bytes = n * sizeof(T);
        return std::unique_ptr<T[], Free>(static_cast<T*>(allocate_planes(bytes)), Free{bytes});
    }

    std::size_t frames_ = 0;
    std::size_t lanes_ = 0;
    std::size_t stride_ = 0;
    std::unique_ptr<T[], Free> data_;
};

}  // namespace qlift
