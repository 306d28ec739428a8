#include "io/chunks.hpp"

#include "io/byte_order.hpp"
#include "io/fletcher32.hpp"

#include <libdeflate.h>

#include <algorithm>
#include <cstring>
#include <string>
#include <memory>
#include <stdexcept>

namespace qlift::io {
namespace {

// HDF5's shuffle filter: byte k of value i goes to k * n + i. One output stream per byte
// lane, so the compiler turns each loop into strided vector loads and contiguous stores.
template <std::size_t S>
void shuffle(const unsigned char* in, unsigned char* out, std::size_t n) noexcept {
    for (std::size_t k = 0; k < S; ++k) {
        unsigned char* lane = out + k * n;
        for (std::size_t i = 0; i < n; ++i) lane[i] = in[i * S + k];
    }
}

template <std::size_t S>
void unshuffle(const unsigned char* in, unsigned char* out, std::size_t n) noexcept {
    for (std::size_t k = 0; k < S; ++k) {
        const unsigned char* lane = in + k * n;
        for (std::size_t i = 0; i < n; ++i) out[i * S + k] = lane[i];
    }
}

}  // namespace

template <class T>
std::vector<EncodedChunk> encode_chunks(const ChunkLayout& layout, const QuatArray<T>& q) {
    return encode_chunks(layout, q, 0);
}

template <class T>
std::vector<EncodedChunk> encode_chunks(const ChunkLayout& layout, const QuatArray<T>& q, std::size_t first_row) {
    return encode_chunks(layout, std::span<const T>(q.data.data(), q.frames * q.joints * 4), first_row);
}

template <class T>
std::vector<EncodedChunk> encode_chunks(const ChunkLayout& layout, std::span<const T> values, std::size_t first_row) {
    const std::size_t row_values = layout.row_values();
    const std::size_t chunk_values = layout.chunk_rows * row_values;
    const std::size_t chunk_bytes = chunk_values * sizeof(T);
    const std::unique_ptr<libdeflate_compressor, decltype(&libdeflate_free_compressor)> compressor(
        layout.deflate_level >= 0 ? libdeflate_alloc_compressor(layout.deflate_level) : nullptr, &libdeflate_free_compressor);
    if (layout.deflate_level >= 0 && !compressor) throw std::bad_alloc();

    std::vector<EncodedChunk> chunks;
    std::vector<unsigned char> plain(chunk_bytes), shuffled(chunk_bytes);
    const std::size_t end = first_row + values.size() / row_values;
    for (std::size_t row = first_row; row < end; row += layout.chunk_rows) {
        // An edge chunk is stored full size; HDF5 ignores the values past the dataset's end.
        const std::size_t count = std::min(layout.chunk_rows, end - row) * row_values;
        if (!layout.shuffle && !compressor) {  // unfiltered: the values, zeros past the end, one copy
            const auto* src = reinterpret_cast<const unsigned char*>(values.data() + (row - first_row) * row_values);
            EncodedChunk c{row, {}};
            c.bytes.reserve(chunk_bytes + kFletcher32Bytes);
            c.bytes.assign(src, src + count * sizeof(T));
            c.bytes.resize(chunk_bytes);
            little_endian_in_place<sizeof(T)>(c.bytes.data(), count);
            if (layout.fletcher32) {
                c.bytes.resize(chunk_bytes + kFletcher32Bytes);
                append_fletcher32(c.bytes.data(), chunk_bytes);
            }
            chunks.push_back(std::move(c));
            continue;
        }
        std::memcpy(plain.data(), values.data() + (row - first_row) * row_values, count * sizeof(T));
        std::memset(plain.data() + count * sizeof(T), 0, chunk_bytes - count * sizeof(T));
        little_endian_in_place<sizeof(T)>(plain.data(), count);
        const unsigned char* in = plain.data();
        if (layout.shuffle) {
            // HDF5's shuffle: byte k of element i goes to k * count + i.
            shuffle<sizeof(T)>(plain.data(), shuffled.data(), chunk_values);
            in = shuffled.data();
        }
        EncodedChunk c{row, {}};
        if (compressor) {
            c.bytes.resize(libdeflate_zlib_compress_bound(compressor.get(), chunk_bytes) + kFletcher32Bytes);
            const std::size_t n = libdeflate_zlib_compress(compressor.get(), in, chunk_bytes, c.bytes.data(),
                                                           c.bytes.size() - kFletcher32Bytes);
            if (n == 0) throw std::runtime_error("libdeflate: output larger than its bound");
            c.bytes.resize(n);
        } else {
            c.bytes.assign(in, in + chunk_bytes);
        }
        if (layout.fletcher32) {  // the last filter: the checksum of what the others made
            const std::size_t n = c.bytes.size();
            c.bytes.resize(n + kFletcher32Bytes);
            append_fletcher32(c.bytes.data(), n);
        }
        chunks.push_back(std::move(c));
    }
    return chunks;
}

template <class T>
QuatArray<T> decode_chunks(const ChunkLayout& layout, const std::vector<EncodedChunk>& chunks) {
    return decode_chunks<T>(layout, chunks, 0, layout.rows);
}

template <class T>
QuatArray<T> decode_chunks(const ChunkLayout& layout, const std::vector<EncodedChunk>& chunks, std::size_t first_row,
                           std::size_t rows) {
    const std::size_t row_values = layout.row_values();
    const std::size_t chunk_values = layout.chunk_rows * row_values;
    const std::size_t chunk_bytes = chunk_values * sizeof(T);
    const std::unique_ptr<libdeflate_decompressor, decltype(&libdeflate_free_decompressor)> decompressor(
        libdeflate_alloc_decompressor(), &libdeflate_free_decompressor);
    if (!decompressor) throw std::bad_alloc();
    const unsigned shuffle_bit = 1u << 0, deflate_bit = 1u << (layout.shuffle ? 1 : 0);

    if (first_row > layout.rows || rows > layout.rows - first_row)
        throw std::runtime_error("rows " + std::to_string(first_row) + " to " + std::to_string(first_row + rows) +
                                 " asked for, the dataset has " + std::to_string(layout.rows));
    const std::size_t end = first_row + rows;
    // Filled by appending while the chunks come in order (no zeroing pass first), by copying
    // into place otherwise.
    QuatArray<T> q{rows, layout.joints, {}};
    const std::size_t total = rows * row_values;
    q.data.reserve(total);
    std::size_t covered = 0;
    std::vector<unsigned char> inflated(chunk_bytes), plain(chunk_bytes);
    for (const EncodedChunk& c : chunks) {
        const unsigned char* in = c.bytes.data();
        std::size_t size = c.bytes.size();
        if (layout.fletcher32 && !(c.filter_mask & layout.fletcher32_bit())) {
            if (!chunk_checksum_ok(in, size))
                throw std::runtime_error("chunk at row " + std::to_string(c.first_row) +
                                         ": checksum mismatch (Fletcher-32): the stored data is damaged");
            size -= kFletcher32Bytes;
        }
        if (layout.deflate_level >= 0 && !(c.filter_mask & deflate_bit)) {
            std::size_t got = 0;
            if (libdeflate_zlib_decompress(decompressor.get(), in, size, inflated.data(), chunk_bytes, &got) !=
                    LIBDEFLATE_SUCCESS ||
                got != chunk_bytes)
                throw std::runtime_error("chunk at row " + std::to_string(c.first_row) + " does not inflate to " +
                                         std::to_string(chunk_bytes) + " bytes");
            in = inflated.data(), size = got;
        }
        if (size != chunk_bytes)
            throw std::runtime_error("chunk at row " + std::to_string(c.first_row) + " holds " + std::to_string(size) +
                                     " bytes, expected " + std::to_string(chunk_bytes));
        if (layout.shuffle && !(c.filter_mask & shuffle_bit)) {
            unshuffle<sizeof(T)>(in, plain.data(), chunk_values);
            in = plain.data();
        }
        if (c.first_row >= layout.rows || c.first_row % layout.chunk_rows != 0)
            throw std::runtime_error("chunk at row " + std::to_string(c.first_row) + " is outside the dataset");
        // The chunk's rows that fall in [first_row, end).
        const std::size_t from = std::max(c.first_row, first_row);
        const std::size_t to = std::min({c.first_row + layout.chunk_rows, layout.rows, end});
        if (from >= to) continue;
        const T* src = reinterpret_cast<const T*>(in + (from - c.first_row) * row_values * sizeof(T));
        if (q.data.size() < total && (from - first_row) * row_values == q.data.size()) {
            q.data.insert(q.data.end(), src, src + (to - from) * row_values);
        } else {
            q.data.resize(total);
            std::memcpy(q.data.data() + (from - first_row) * row_values, src, (to - from) * row_values * sizeof(T));
        }
        // The stored bytes are little-endian: the host's order now.
        little_endian_in_place<sizeof(T)>(reinterpret_cast<unsigned char*>(q.data.data() + (from - first_row) * row_values),
                                          (to - from) * row_values);
        covered += to - from;
    }
    q.data.resize(total);
    if (covered != rows)
        throw std::runtime_error("the chunks cover " + std::to_string(covered) + " of rows " + std::to_string(first_row) +
                                 " to " + std::to_string(end));
    return q;
}

template QuatArray<float> decode_chunks<float>(const ChunkLayout&, const std::vector<EncodedChunk>&);
template QuatArray<double> decode_chunks<double>(const ChunkLayout&, const std::vector<EncodedChunk>&);
template QuatArray<float> decode_chunks<float>(const ChunkLayout&, const std::vector<EncodedChunk>&, std::size_t,
                                               std::size_t);
template QuatArray<double> decode_chunks<double>(const ChunkLayout&, const std::vector<EncodedChunk>&, std::size_t,
                                                 std::size_t);
template std::vector<EncodedChunk> encode_chunks<float>(const ChunkLayout&, const QuatArray<float>&);
template std::vector<EncodedChunk> encode_chunks<double>(const ChunkLayout&, const QuatArray<double>&);
template std::vector<EncodedChunk> encode_chunks<float>(const ChunkLayout&, const QuatArray<float>&, std::size_t);
template std::vector<EncodedChunk> encode_chunks<double>(const ChunkLayout&, const QuatArray<double>&, std::size_t);
template std::vector<EncodedChunk> encode_chunks<float>(const ChunkLayout&, std::span<const float>, std::size_t);
template std::vector<EncodedChunk> encode_chunks<double>(const ChunkLayout&, std::span<const double>, std::size_t);

}  // namespace qlift::io
