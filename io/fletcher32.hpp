#pragma once
// HDF5's Fletcher-32 checksum (the H5Z_FILTER_FLETCHER32 filter, built into every HDF5), computed
// by qlift for the chunks it encodes and decodes itself (io/chunks.hpp), so that a chunk written
// by H5Dwrite_chunk is what HDF5's filter would have stored and a chunk read by H5Dread_chunk is
// checked as HDF5's filter would check it.
//
// The filter appends the checksum of the chunk's bytes (after the filters before it) as 4 bytes,
// little-endian. The checksum reads the bytes as big-endian 16-bit words (an odd last byte as the
// high byte of a word), sums them modulo 65535 into sum1 and the running sums of sum1 into sum2,
// and is (sum2 << 16) | sum1, both sums folded to 16 bits (0xffff is kept, not reduced to 0: HDF5
// folds, it does not take the remainder). HDF5 also accepts the checksum with its two middle bytes
// swapped (what versions before 1.6.3 wrote on some hosts); so does chunk_checksum_ok.

#include <cstddef>
#include <cstdint>

namespace qlift::io {

/// Bytes the Fletcher-32 filter adds to a chunk.
inline constexpr std::size_t kFletcher32Bytes = 4;

/// HDF5's H5_checksum_fletcher32 of `size` bytes.
std::uint32_t fletcher32(const unsigned char* data, std::size_t size) noexcept;

/// Appends the checksum of data[0, size) at data + size (4 bytes, little-endian), as the filter
/// does on write. data must have room for size + 4 bytes.
void append_fletcher32(unsigned char* data, std::size_t size) noexcept;

/// True if the last 4 bytes of data[0, size) are the checksum of the bytes before them, as the
/// filter checks on read. False for size < 4.
bool chunk_checksum_ok(const unsigned char* data, std::size_t size) noexcept;

}  // namespace qlift::io
