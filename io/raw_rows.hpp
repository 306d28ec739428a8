#pragma once
// Values of unfiltered chunked [rows, joints, 4] datasets moved by pread/pwrite at their
// chunks' file offsets, outside HDF5: from any thread, concurrently, without HDF5's global lock
// or its chunk cache. HDF5 only allocates the chunks (ArchiveWriter, raw allocation) or says
// where they are (ArchiveReader::raw_rotations); the bytes in the file are what H5Dread returns,
// since an unfiltered chunk is the row-major values themselves, little-endian on any host
// (io/byte_order.hpp).

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "io/archive.hpp"

namespace qlift::io {

/// An open file whose chunks are read or written raw. Owned by the reader or writer that made it.
struct RawFile {
    int fd = -1;
    std::uint64_t size = 0;                  ///< reading: the file's size when opened
    mutable std::atomic<std::size_t> unsynced{0};  ///< writing: bytes since the last write-behind hint
};

/// Where the rows of one dataset are: chunk i holds rows [i * chunk_rows, (i + 1) * chunk_rows).
struct RawRows {
    const RawFile* file = nullptr;
    std::size_t rows = 0, joints = 0, chunk_rows = 0, element_size = 0;
    std::vector<std::uint64_t> chunk_offsets;
    bool valid() const noexcept { return file != nullptr && file->fd >= 0 && !chunk_offsets.empty(); }
};

/// Writes q's rows as rows [first_row, first_row + q.frames) of the dataset (pwrite; no HDF5
/// call: safe on any thread, concurrently, for distinct rows). Every 32 MiB written asks the
/// kernel to start writing the file back (sync_file_range, no wait). Throws std::runtime_error
/// (what failed and errno; the caller names the file) if a write fails. Contract: sizeof(T) == element_size, q.joints
/// == joints, rows in range.
template <class T>
void write_raw_rows(const RawRows& r, std::size_t first_row, const QuatArray<T>& q);
/// As above, for `count` rows of `data` (count * joints * 4 values).
template <class T>
void write_raw_rows(const RawRows& r, std::size_t first_row, const T* data, std::size_t count);

/// Rows [first_row, first_row + count) of the dataset (pread; no HDF5 call: safe on any thread).
/// Throws std::runtime_error if a chunk lies outside the file or a read comes short.
template <class T>
QuatArray<T> read_raw_rows(const RawRows& r, std::size_t first_row, std::size_t count);

}  // namespace qlift::io
