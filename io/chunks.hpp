#pragma once
// Direct chunk writing: chunks of a [rows, joints, 4] dataset shuffled and deflated by qlift
// itself, so that compression runs on every core (HDF5's own filter pipeline runs serially,
// inside H5Dwrite) and with libdeflate, which is several times faster than zlib at the same
// level. The output is what HDF5's shuffle and deflate filters produce (zlib format): any
// HDF5 reader, h5py included, decodes it with the standard filters.

#include <cstddef>
#include <vector>

#include "io/archive.hpp"

namespace qlift::io {

/// How a [rows, joints, 4] dataset is stored, as far as writing its chunks directly needs.
struct ChunkLayout {
    bool direct = false;          ///< chunked [chunk_rows, joints, 4], filters a prefix-free subset of
                                  ///< (shuffle, deflate) in that order; otherwise write through HDF5
    std::size_t rows = 0, joints = 0;
    std::size_t chunk_rows = 0;
    std::size_t element_size = 0; ///< bytes per value in the file: 4 or 8
    bool shuffle = false;
    int deflate_level = -1;       ///< -1: no deflate
};

struct EncodedChunk {
    std::size_t first_row = 0;
    std::vector<unsigned char> bytes;
    unsigned filter_mask = 0;  ///< HDF5's: bit i set = filter i was skipped for this chunk
};

/// The chunks of q encoded for `layout`. No HDF5 call: safe on any thread, concurrently.
/// Contract: layout.direct, q's shape is [layout.rows, layout.joints, 4], sizeof(T) ==
/// layout.element_size (little-endian host).
template <class T>
std::vector<EncodedChunk> encode_chunks(const ChunkLayout& layout, const QuatArray<T>& q);

/// The inverse: the values of chunks read with ArchiveReader::read_rotation_chunks, decoded
/// (inflate, unshuffle) as HDF5's filters would. No HDF5 call: safe on any thread. Throws
/// std::runtime_error for a chunk that does not decode to its full size.
template <class T>
QuatArray<T> decode_chunks(const ChunkLayout& layout, const std::vector<EncodedChunk>& chunks);

}  // namespace qlift::io
