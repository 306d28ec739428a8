#include "io/raw_rows.hpp"

#include "io/byte_order.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <system_error>

namespace qlift::io {
namespace {

constexpr std::size_t kWriteBehindBytes = std::size_t(32) << 20;

[[noreturn]] void fail_io(const char* what, int err) {
    throw std::runtime_error(std::string(what) + " (" + std::generic_category().message(err) + ")");
}

// Calls f(offset in the file, byte offset in the rows' data, bytes) for each chunk's share of
// rows [first, first + count): within a chunk, consecutive rows are consecutive bytes.
template <class F>
void for_each_piece(const RawRows& r, std::size_t first, std::size_t count, F&& f) {
    const std::size_t row_bytes = r.joints * 4 * r.element_size;
    if (first > r.rows || count > r.rows - first || r.chunk_rows == 0)
        throw std::runtime_error("rows " + std::to_string(first) + " to " +
                                 std::to_string(first + count) + " asked for, the dataset has " + std::to_string(r.rows) +
                                 " (internal error)");
    for (std::size_t row = first, end = first + count; row < end;) {
        const std::size_t chunk = row / r.chunk_rows, in_chunk = row - chunk * r.chunk_rows;
        const std::size_t n = std::min(end - row, r.chunk_rows - in_chunk);
        if (chunk >= r.chunk_offsets.size())
            throw std::runtime_error("no chunk holds row " + std::to_string(row) + " (internal error)");
        f(r.chunk_offsets[chunk] + in_chunk * row_bytes, (row - first) * row_bytes, n * row_bytes);
        row += n;
    }
}

}  // namespace

template <class T>
void write_raw_rows(const RawRows& r, std::size_t first_row, const T* data, std::size_t count) {
    const auto* bytes = reinterpret_cast<const unsigned char*>(data);
    // The file's values are little-endian: a big-endian host writes a reversed copy.
    std::vector<unsigned char> little;
    if constexpr (std::endian::native == std::endian::big) {
        little.assign(bytes, bytes + count * r.joints * 4 * sizeof(T));
        little_endian_in_place<sizeof(T)>(little.data(), count * r.joints * 4);
        bytes = little.data();
    }
    std::size_t total = 0;
    for_each_piece(r, first_row, count, [&](std::uint64_t at, std::size_t from, std::size_t n) {
        for (std::size_t done = 0; done < n;) {
            const ssize_t k = ::pwrite(r.file->fd, bytes + from + done, n - done, off_t(at + done));
            if (k < 0) {
                if (errno == EINTR) continue;
                fail_io("cannot write the values", errno);
            }
            done += std::size_t(k);
        }
        total += n;
    });
    // Write-behind (as ArchiveWriter does for HDF5's writes): only a hint, failures ignored;
    // commit() syncs and checks.
    const RawFile* file = r.file;
    if (file->unsynced.fetch_add(total, std::memory_order_relaxed) + total >= kWriteBehindBytes) {
        file->unsynced.store(0, std::memory_order_relaxed);
        (void)::sync_file_range(file->fd, 0, 0, SYNC_FILE_RANGE_WRITE);
    }
}

template <class T>
void write_raw_rows(const RawRows& r, std::size_t first_row, const QuatArray<T>& q) {
    write_raw_rows(r, first_row, q.data.data(), q.frames);
}

template <class T>
QuatArray<T> read_raw_rows(const RawRows& r, std::size_t first_row, std::size_t count) {
    QuatArray<T> q{count, r.joints, {}};
    q.data.resize(count * r.joints * 4);
    auto* bytes = reinterpret_cast<unsigned char*>(q.data.data());
    for_each_piece(r, first_row, count, [&](std::uint64_t at, std::size_t to, std::size_t n) {
        if (at > r.file->size || n > r.file->size - at)
            throw std::runtime_error("a chunk holding frames " + std::to_string(first_row) + " to " +
                                     std::to_string(first_row + count) + " lies past the end of the file");
        for (std::size_t done = 0; done < n;) {
            const ssize_t k = ::pread(r.file->fd, bytes + to + done, n - done, off_t(at + done));
            if (k < 0) {
                if (errno == EINTR) continue;
                fail_io("cannot read the values", errno);
            }
            if (k == 0) throw std::runtime_error("a chunk ends past the end of the file (it was truncated)");
            done += std::size_t(k);
        }
    });
    little_endian_in_place<sizeof(T)>(bytes, q.data.size());
    return q;
}

template void write_raw_rows<float>(const RawRows&, std::size_t, const float*, std::size_t);
template void write_raw_rows<double>(const RawRows&, std::size_t, const double*, std::size_t);
template void write_raw_rows<float>(const RawRows&, std::size_t, const QuatArray<float>&);
template void write_raw_rows<double>(const RawRows&, std::size_t, const QuatArray<double>&);
template QuatArray<float> read_raw_rows<float>(const RawRows&, std::size_t, std::size_t);
template QuatArray<double> read_raw_rows<double>(const RawRows&, std::size_t, std::size_t);

}  // namespace qlift::io
