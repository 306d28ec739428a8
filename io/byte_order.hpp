#pragma once
// The archive's datasets are little-endian (H5T_IEEE_F32LE / F64LE, io/hdf5_dataset.hpp). HDF5
// converts what it writes and reads itself; the bytes qlift moves past it (the chunks it encodes,
// io/chunks.hpp, and the raw rows, io/raw_rows.hpp) are converted here: on a big-endian host
// (s390x) each value's bytes are reversed, on a little-endian one nothing is done.

#include <algorithm>
#include <bit>
#include <cstddef>

namespace qlift::io {

/// Values of `size` bytes each, `count` of them at p, between the host's byte order and
/// little-endian, in place (the same reversal both ways).
template <std::size_t size>
inline void little_endian_in_place(unsigned char* p, std::size_t count) noexcept {
    if constexpr (std::endian::native == std::endian::big && size > 1)
        for (std::size_t i = 0; i < count; ++i) std::reverse(p + i * size, p + (i + 1) * size);
    else
        (void)p, (void)count;
}

}  // namespace qlift::io
