#pragma once
// Direct chunk writing: chunks of a [rows, joints, 4] (or [rows, joints, 3]) dataset shuffled and deflated by qlift
// itself, so that compression runs on every core (HDF5's own filter pipeline runs serially,
// inside H5Dwrite) and with libdeflate, which is several times faster than zlib at the same
// level. The output is what HDF5's shuffle and deflate filters produce (zlib format): any
// HDF5 reader, h5py included, decodes it with the standard filters.

#include <cstddef>
#include <span>
#include <vector>

#include "io/archive.hpp"

namespace qlift::io {

/// How a [rows, joints, components] dataset is stored, as far as writing its chunks directly needs.
struct ChunkLayout {
    bool direct = false;          ///< chunked [chunk_rows, joints, components], filters a subset of
                                  ///< (shuffle, deflate, fletcher32) in that order, shuffle only with deflate;
                                  ///< otherwise write through HDF5
    std::size_t rows = 0, joints = 0;
    std::size_t components = 4;   ///< values per joint: 4 (quaternions), 3 (translations)
    std::size_t chunk_rows = 0;
    std::size_t element_size = 0; ///< bytes per value in the file: 4 or 8
    bool shuffle = false;
    int deflate_level = -1;       ///< -1: no deflate
    bool codec = false;           ///< a compressed clip's stream (io/archive.hpp), decoded by the reader; not direct
    bool fletcher32 = false;      ///< each chunk ends in HDF5's Fletcher-32 checksum (io/fletcher32.hpp)

    /// Chunked with no filter: each chunk's bytes are its rows' values, as raw reads and writes
    /// move them (io/raw_rows.hpp). A checksummed chunk is not: its checksum covers the whole chunk.
    bool unfiltered() const noexcept {
        return direct && !shuffle && deflate_level < 0 && !fletcher32 && chunk_rows > 0;
    }
    /// HDF5's filter-mask bit of the Fletcher-32 filter (its place in the pipeline).
    unsigned fletcher32_bit() const noexcept { return 1u << ((shuffle ? 1 : 0) + (deflate_level >= 0 ? 1 : 0)); }
    std::size_t row_values() const noexcept { return joints * components; }
    bool operator==(const ChunkLayout&) const = default;
};

struct EncodedChunk {
    std::size_t first_row = 0;
    std::vector<unsigned char> bytes;
    unsigned filter_mask = 0;  ///< HDF5's: bit i set = filter i was skipped for this chunk
};

/// The chunks of q encoded for `layout` (with layout.fletcher32, each followed by its checksum,
/// as HDF5's filter appends it). No HDF5 call: safe on any thread, concurrently.
/// Contract: layout.direct, q's shape is [layout.rows, layout.joints, 4], sizeof(T) ==
/// layout.element_size. The chunks hold little-endian values on any host (io/byte_order.hpp).
template <class T>
std::vector<EncodedChunk> encode_chunks(const ChunkLayout& layout, const QuatArray<T>& q);
/// The same for rows [first_row, first_row + values.size() / layout.row_values()) of any
/// [rows, joints, components] dataset (values in row order), with first_row and the row count
/// as below.
template <class T>
std::vector<EncodedChunk> encode_chunks(const ChunkLayout& layout, std::span<const T> values, std::size_t first_row);
/// The chunks of rows [first_row, first_row + q.frames) of the dataset, from q (a frame block).
/// Contract as above, with first_row a multiple of layout.chunk_rows, and q.frames one too
/// unless the rows reach the dataset's end.
template <class T>
std::vector<EncodedChunk> encode_chunks(const ChunkLayout& layout, const QuatArray<T>& q, std::size_t first_row);

/// The inverse: the values of chunks read with ArchiveReader::read_rotation_chunks, decoded
/// (checksum checked, inflate, unshuffle) as HDF5's filters would. No HDF5 call: safe on any
/// thread. Throws std::runtime_error for a chunk whose checksum fails (the message says so:
/// "checksum mismatch") or that does not decode to its full size.
template <class T>
QuatArray<T> decode_chunks(const ChunkLayout& layout, const std::vector<EncodedChunk>& chunks);
/// Rows [first_row, first_row + rows) of the dataset, from chunks that cover them
/// (ArchiveReader::read_rotation_chunks for that range); throws std::runtime_error as above, or
/// if a row is not covered.
template <class T>
QuatArray<T> decode_chunks(const ChunkLayout& layout, const std::vector<EncodedChunk>& chunks, std::size_t first_row,
                           std::size_t rows);

}  // namespace qlift::io
