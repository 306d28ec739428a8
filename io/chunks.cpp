#include "io/chunks.hpp"

#include <libdeflate.h>

#include <cstring>
#include <memory>
#include <stdexcept>

namespace qlift::io {

template <class T>
std::vector<EncodedChunk> encode_chunks(const ChunkLayout& layout, const QuatArray<T>& q) {
    const std::size_t row_values = layout.joints * 4;
    const std::size_t chunk_values = layout.chunk_rows * row_values;
    const std::size_t chunk_bytes = chunk_values * sizeof(T);
    const std::unique_ptr<libdeflate_compressor, decltype(&libdeflate_free_compressor)> compressor(
        layout.deflate_level >= 0 ? libdeflate_alloc_compressor(layout.deflate_level) : nullptr, &libdeflate_free_compressor);
    if (layout.deflate_level >= 0 && !compressor) throw std::bad_alloc();

    std::vector<EncodedChunk> chunks;
    std::vector<unsigned char> plain(chunk_bytes), shuffled(chunk_bytes);
    for (std::size_t row = 0; row < layout.rows; row += layout.chunk_rows) {
        // An edge chunk is stored full size; HDF5 ignores the values past the dataset's end.
        const std::size_t values = std::min(layout.chunk_rows, layout.rows - row) * row_values;
        std::memcpy(plain.data(), q.data.data() + row * row_values, values * sizeof(T));
        std::memset(plain.data() + values * sizeof(T), 0, chunk_bytes - values * sizeof(T));
        const unsigned char* in = plain.data();
        if (layout.shuffle) {
            // HDF5's shuffle: byte k of element i goes to k * count + i.
            for (std::size_t i = 0; i < chunk_values; ++i)
                for (std::size_t k = 0; k < sizeof(T); ++k) shuffled[k * chunk_values + i] = plain[i * sizeof(T) + k];
            in = shuffled.data();
        }
        EncodedChunk c{row, {}};
        if (compressor) {
            c.bytes.resize(libdeflate_zlib_compress_bound(compressor.get(), chunk_bytes));
            const std::size_t n = libdeflate_zlib_compress(compressor.get(), in, chunk_bytes, c.bytes.data(), c.bytes.size());
            if (n == 0) throw std::runtime_error("libdeflate: output larger than its bound");
            c.bytes.resize(n);
        } else {
            c.bytes.assign(in, in + chunk_bytes);
        }
        chunks.push_back(std::move(c));
    }
    return chunks;
}

template std::vector<EncodedChunk> encode_chunks<float>(const ChunkLayout&, const QuatArray<float>&);
template std::vector<EncodedChunk> encode_chunks<double>(const ChunkLayout&, const QuatArray<double>&);

}  // namespace qlift::io
